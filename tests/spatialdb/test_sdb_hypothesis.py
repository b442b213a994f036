"""Property tests: parse(write(b)) == b for random models; the parser fuzzed with mutations."""

from __future__ import annotations

import math

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from executive.datatypes import Secret
from executive.errors import ConfigError
from executive.spatialdb import (
    BranchLink,
    Building,
    CodeEntry,
    Corridor,
    Office,
    Topology,
    WallElement,
    WallSide,
    building_summary,
    floor_geometry,
    parse_text,
    validate_building,
    write_text,
)
from executive.spatialdb.model import CODE_KINDS, USAGES
from tests.spatialdb.conftest import TINY

# Values are built the way the parser builds them: file text -> float -> / 100.
lengths_m = st.integers(-10**9, 10**9).map(lambda k: (k / 100) / 100)
angles_rad = st.integers(-360 * 10**6, 360 * 10**6).map(lambda k: math.radians(k / 10**6))
small_ints = st.integers(-1000, 10**6)
tokens = st.from_regex(r"[A-Za-z0-9äöüÄÖÜß][A-Za-z0-9äöüß_./+-]{0,11}", fullmatch=True)
colours = st.from_regex(r"[0-9a-fA-F]{6}", fullmatch=True)

elements = st.builds(
    WallElement, st.integers(0, 60), colours, lengths_m, lengths_m, lengths_m, lengths_m,
    st.integers(0, 9), lengths_m, tokens, lengths_m, tokens,
)
walls = st.builds(WallSide, st.lists(elements, max_size=5).map(tuple), st.booleans())
offices = st.builds(Office, tokens, st.sampled_from("RL"), lengths_m, lengths_m, lengths_m,
                    st.sampled_from(USAGES))
codes = st.builds(CodeEntry, st.sampled_from(CODE_KINDS), small_ints, tokens.map(Secret))
points = st.tuples(lengths_m, lengths_m, lengths_m)
corridors = st.builds(
    Corridor,
    number=small_ints,
    name=tokens,
    type=st.integers(-2, 9),
    width_m=lengths_m,
    length_m=lengths_m,
    height_m=lengths_m,
    orientation_rad=angles_rad,
    origin_m=points,
    branch_points=st.lists(points, max_size=4).map(tuple),
    branches=st.lists(st.builds(BranchLink, small_ints, small_ints, small_ints),
                      max_size=3).map(tuple),
    right_wall=walls,
    left_wall=walls,
    offices=st.lists(offices, max_size=3).map(tuple),
    codes=st.lists(codes, max_size=3).map(tuple),
    elided=st.sets(st.sampled_from(["Corridor", "Branch", "Office", "Codes"])).map(frozenset),
)


@st.composite
def buildings(draw: st.DrawFn) -> Building:
    name = draw(st.none() | tokens)
    ref = draw(st.none() | tokens)
    elided = set()
    if name is not None and draw(st.booleans()):
        elided.add("Building")
    if ref is not None and draw(st.booleans()):
        elided.add("Persons")
    return Building(name=name, persons_ref=ref, corridors=tuple(draw(st.lists(corridors,
                    max_size=3))), elided=frozenset(elided))


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(buildings())
def test_model_round_trip(building: Building) -> None:
    text = write_text(building)
    parsed = parse_text(text)
    assert parsed == building
    assert write_text(parsed) == text


# --------------------------------------------------------------------------- fuzzing

VALID = (TINY / "tiny.sdb").read_text(encoding="utf-8")
VALID_LINES = VALID.split("\n")


@st.composite
def mutated(draw: st.DrawFn) -> str:
    lines = list(VALID_LINES)
    for _ in range(draw(st.integers(1, 4))):
        op = draw(st.sampled_from(["delete", "duplicate", "swap", "flip", "truncate", "insert"]))
        i = draw(st.integers(0, len(lines) - 1))
        if op == "delete" and len(lines) > 1:
            del lines[i]
        elif op == "duplicate":
            lines.insert(i, lines[i])
        elif op == "swap":
            j = draw(st.integers(0, len(lines) - 1))
            lines[i], lines[j] = lines[j], lines[i]
        elif op == "flip" and lines[i]:
            k = draw(st.integers(0, len(lines[i]) - 1))
            ch = draw(st.characters(codec="utf-8"))
            lines[i] = lines[i][:k] + ch + lines[i][k + 1:]
        elif op == "truncate":
            lines = lines[: i + 1]
        elif op == "insert":
            raw = draw(st.binary(max_size=30)).decode("utf-8", errors="replace")
            lines.insert(i, raw)
    return "\n".join(lines)


def _exercise(text: str) -> None:
    try:
        building = parse_text(text, "fuzz.sdb")
    except ConfigError as exc:
        assert str(exc).startswith("fuzz.sdb:")
        return
    for error in validate_building(building):
        assert isinstance(error, ConfigError)
    building_summary(building)
    Topology.from_building(building)
    for level in range(len(building.levels)):
        floor_geometry(building, level)


@settings(max_examples=300, deadline=None)
@given(mutated())
def test_mutated_files_raise_only_config_errors(text: str) -> None:
    _exercise(text)


@settings(max_examples=150, deadline=None)
@given(st.binary(max_size=400))
def test_random_bytes_raise_only_config_errors(data: bytes) -> None:
    _exercise(data.decode("utf-8", errors="replace"))

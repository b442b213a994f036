"""Parser and writer: the paper's Fig. 3, canonical round trips, syntax errors, secrets."""

from __future__ import annotations

import importlib.util
import math

import pytest

from executive.errors import ConfigError
from executive.spatialdb import parse_file, parse_text, write_text
from tests.spatialdb.conftest import FIG3, ROBOBENCH, TINY


def test_fig3_parses_with_converted_fields() -> None:
    building = parse_file(FIG3)
    (corridor,) = building.corridors
    assert corridor.number == 0
    assert corridor.name == "T0-Roboter"
    assert corridor.type == 0
    assert corridor.width_m == pytest.approx(2.06)
    assert corridor.length_m == pytest.approx(21.9)
    assert corridor.height_m == pytest.approx(3.0)
    assert corridor.orientation_rad == pytest.approx(-math.pi / 2)
    assert corridor.origin_m == (0.0, 0.0, 0.0)
    assert corridor.branch_points == ((0.0, -1.03, 0.0),)
    assert [(b.branch, b.corridor, b.other_branch) for b in corridor.branches] == [
        (0, 2, 0), (1, 3, 2)]
    wall = corridor.right_wall
    assert len(wall.elements) == 6
    assert wall.elided is True
    assert [e.position_m for e in wall.elements] == pytest.approx(
        [0, 0.74, 1.27, 2.44, 4.04, 4.19])
    assert [e.length_m for e in wall.elements] == pytest.approx(
        [0.74, 0.53, 1.17, 1.6, 0.15, 0.15])
    extinguisher, sign = wall.elements[1], wall.elements[5]
    assert extinguisher.is_fire_extinguisher and extinguisher.colour == "ff0000"
    assert extinguisher.depth_m == pytest.approx(-0.16)
    assert extinguisher.height_m == pytest.approx(1.2)
    assert wall.elements[3].is_protrusion
    assert sign.is_door_sign and sign.phone_ref == "C2-T11"
    assert sign.local_height_m == pytest.approx(1.57)
    assert sign.line == 17
    assert corridor.left_wall.elements == ()


@pytest.mark.parametrize("path", [FIG3, ROBOBENCH / "robobench.sdb", TINY / "tiny.sdb"],
                         ids=["fig3", "robobench", "tiny"])
def test_canonical_files_round_trip_byte_for_byte(path) -> None:
    text = path.read_text(encoding="utf-8")
    assert write_text(parse_text(text, str(path))) == text


def test_robobench_files_are_the_generator_output() -> None:
    spec = importlib.util.spec_from_file_location("robobench_generate", ROBOBENCH / "generate.py")
    assert spec and spec.loader
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    building = module.build()
    assert write_text(building) == (ROBOBENCH / "robobench.sdb").read_text(encoding="utf-8")
    assert building.persons is not None
    assert building.persons.to_csv_text() == (ROBOBENCH / "persons.csv").read_text(
        encoding="utf-8")


def test_comments_blank_lines_and_triple_dot_are_accepted() -> None:
    text = ("# a building\n\n<Corridor>\n# the corridor\n1 A 0 200 500 300 0\n\n0 0 0\n"
            "...\n</Corridor>\n")
    building = parse_text(text)
    assert building.corridors[0].elided == frozenset({"Corridor"})
    assert write_text(building).splitlines()[-2] == ".."


def test_fractional_values_are_written_shortest() -> None:
    text = "<Corridor>\n1 A 0 206.5 500 300 12.25\n0 0 0 20.5 -0.75 0\n</Corridor>\n"
    assert write_text(parse_text(text)) == text


def test_codes_never_show(tiny) -> None:
    assert "F1RE42" not in repr(tiny)
    assert "F1RE42" not in repr(tiny.corridor(1).codes)
    assert tiny.corridor(1).code("door", 1).reveal() == "F1RE42"
    with pytest.raises(ConfigError) as info:
        parse_text("<Corridor>\n1 A 0 200 500 300 0\n0 0 0\n</Corridor>\n"
                   "<Codes>\ndoor X1SECRET 3\n</Codes>\n")
    assert "X1SECRET" not in str(info.value)
    assert str(info.value).startswith("<input>:6: field 'number' must be an integer")


@pytest.mark.parametrize(
    ("text", "prefix", "fragment"),
    [
        ("<Corridor>\n1 A 0 200\n0 0 0\n</Corridor>\n", "<input>:2: ",
         "needs 7 fields (number name type width length height orientation), got 4"),
        ("<Corridor>\n1 A 0 200 500 300 0\n0 0\n</Corridor>\n", "<input>:3: ", "multiple of 3"),
        ("<Corridor>\n1 A x 200 500 300 0\n0 0 0\n</Corridor>\n", "<input>:2: ",
         "field 'type' must be an integer, got 'x'"),
        ("<Corridor>\n1 A 0 nan 500 300 0\n0 0 0\n</Corridor>\n", "<input>:2: ", "'width'"),
        ("<Corridor>\n1 A 0 200 500 300 0\n</Corridor>\n", "<input>:1: ", "needs 2 lines"),
        ("</Branch>\n", "<input>:1: ", "</Branch> without an open <Branch>"),
        ("<Corridor>\n<Branch>\n", "<input>:2: ", "<Branch> inside <Corridor>"),
        ("<Persons>\nsql x\n</Persons>\n", "<input>:2: ", "must be 'csv'"),
    ],
)
def test_syntax_errors_name_line_and_field(text: str, prefix: str, fragment: str) -> None:
    with pytest.raises(ConfigError) as info:
        parse_text(text)
    assert str(info.value).startswith(prefix)
    assert fragment in str(info.value)


def test_non_utf8_file_is_a_config_error(tmp_path) -> None:
    path = tmp_path / "x.sdb"
    path.write_bytes(b"<Corridor>\n1 \xff 0 200 500 300 0\n")
    with pytest.raises(ConfigError) as info:
        parse_file(path)
    assert str(info.value) == f"{path}:2: file is not valid UTF-8"

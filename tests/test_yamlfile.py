"""The YAML front door (executive/yamlfile.py): its limits, and the CLI on hostile files."""

from __future__ import annotations

import shutil
import time
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from executive.errors import ConfigError, UserError
from executive.missions.loader import check_mission
from executive.missions.schedules import check_schedule
from executive.yamlfile import DEFAULT_LIMITS, YamlLimits, compose_yaml, escape_controls

ROOT = Path(__file__).resolve().parents[1]
MISSION = ROOT / "missions" / "night_patrol.yaml"
SCHEDULE = ROOT / "missions" / "schedules" / "weekday.yaml"


def refused(data: bytes | str, limits: YamlLimits = DEFAULT_LIMITS) -> str:
    with pytest.raises(ConfigError) as caught:
        compose_yaml(data, source="f.yaml", limits=limits)
    message = str(caught.value)
    assert "\n" not in message
    return message


def billion_laughs() -> str:
    lines = ["a: &a [lol, lol, lol, lol, lol, lol, lol, lol, lol]"]
    for previous, name in zip("abcdefghi", "bcdefghij", strict=True):
        lines.append(f"{name}: &{name} [" + ", ".join([f"*{previous}"] * 9) + "]")
    return "\n".join(lines) + "\n"


def test_same_nodes_as_pyyaml() -> None:
    text = MISSION.read_text(encoding="utf-8") + "extra: &x [1, {b: 'é'}]\nagain: *x\n"
    mine, theirs = compose_yaml(text, source="m"), yaml.compose(text, Loader=yaml.SafeLoader)
    assert yaml.serialize(mine) == yaml.serialize(theirs)
    assert [(k.start_mark.line, k.start_mark.column) for k, _ in mine.value] == \
        [(k.start_mark.line, k.start_mark.column) for k, _ in theirs.value]


#: Plain scalars that PyYAML resolves to every implicit tag, and near misses.
TRICKY_SCALARS = ["1", "-2", "0x1F", "0o17", "017", "1_000", "1:30", "1.5", "-.5", "1e3",
                  ".inf", "-.Inf", ".nan", "true", "False", "yes", "off", "y", "~", "null",
                  "", "2026-12-25", "2026-12-25 10:00:00", "=", "<<", "1.2.3", "+", "-",
                  "step 7", "nan", "infinity", "0b101", "é", "12:60:00"]


def _documents() -> st.SearchStrategy[str]:
    text = st.text(st.characters(exclude_categories=("Cc", "Cs")), max_size=8)
    scalars = st.one_of(st.sampled_from(TRICKY_SCALARS), st.integers(), st.floats(),
                        st.booleans(), st.none(), text)
    data = st.recursive(scalars, lambda inner: st.one_of(
        st.lists(inner, max_size=4),
        st.dictionaries(st.sampled_from(TRICKY_SCALARS[:20]) | text, inner,
                        max_size=4)), max_leaves=25)
    plain = st.lists(st.sampled_from(TRICKY_SCALARS), min_size=1, max_size=6).map(
        lambda values: "".join(f"k{i}: {v}\n" for i, v in enumerate(values)))
    dumped = st.tuples(data, st.sampled_from([None, True, False])).map(
        lambda pair: yaml.safe_dump(pair[0], default_flow_style=pair[1], allow_unicode=True))
    return st.one_of(plain, dumped)


@settings(max_examples=300, deadline=None)
@given(_documents())
def test_same_nodes_as_pyyaml_on_any_document(text: str) -> None:
    """The composer resolves tags and builds nodes as PyYAML's own composer does."""
    try:
        theirs = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.YAMLError:
        with pytest.raises(ConfigError):
            compose_yaml(text, source="m")
        return
    mine = compose_yaml(text, source="m")
    assert (mine is None) == (theirs is None)
    if mine is not None:
        assert yaml.serialize(mine) == yaml.serialize(theirs)
        assert mine.end_mark.index == theirs.end_mark.index


def test_nesting_beyond_libyaml_is_the_depth_limit_without_a_reparse(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """libyaml gives up at 1,000 open levels; PyYAML's scanner, quadratic in open levels,
    took seconds to re-parse that for its wording, so the limit is reported at once."""
    def no_reparse(*args: object) -> None:
        raise AssertionError("re-parsed with PyYAML")

    monkeypatch.setattr("executive.yamlfile._familiar", no_reparse)
    assert refused("[" * 500_000 + "]" * 500_000) == \
        "f.yaml:1:1001: nested deeper than 100 lists and mappings"
    assert refused("a:\n" + "  [" * 5_000) == \
        "f.yaml:2:300: nested deeper than 100 lists and mappings"


def test_a_long_line_is_reparsed_only_near_the_error(monkeypatch: pytest.MonkeyPatch) -> None:
    """The re-parse for PyYAML's wording reads up to 2,000 characters past the error, not
    the rest of a 1 MB line."""
    import executive.yamlfile as front_door

    seen: list[int] = []
    composer = front_door._Composer

    class Recording(composer):  # type: ignore[misc, valid-type]
        def __init__(self, text: str, *args: object, **kwargs: object) -> None:
            seen.append(len(text))
            super().__init__(text, *args, **kwargs)

    monkeypatch.setattr(front_door, "_Composer", Recording)
    message = refused("a: [1, 2]]" + " x" * 500_000)
    assert message.startswith("f.yaml:1:10: YAML syntax error")
    assert seen[0] > 1_000_000 and max(seen[1:]) <= 9 + 2_000 + 1


def test_empty_document_is_none() -> None:
    assert compose_yaml(b"# nothing\n", source="f.yaml") is None


def test_not_utf8_names_the_byte() -> None:
    assert refused(b"name: caf\xe9\n") == "f.yaml:1:10: not UTF-8 at byte 9"
    assert refused(b"a: 1\nname: caf\xe9\n") == "f.yaml:2:10: not UTF-8 at byte 14"


def test_size_limit() -> None:
    assert refused("a: 1\n" * 10, YamlLimits(max_bytes=20)) == \
        "f.yaml: file is larger than 20 bytes"


def test_depth_limit() -> None:
    assert refused("a: " + "[" * 101 + "]" * 101) == \
        "f.yaml:1:103: nested deeper than 100 lists and mappings"
    compose_yaml("a: " + "[" * 99 + "]" * 99, source="f.yaml")


def test_deep_nesting_is_refused_without_recursion_error() -> None:
    assert refused("[" * 100_000).endswith("nested deeper than 100 lists and mappings")
    block = "".join(" " * i + "- \n" for i in range(2_000))
    assert refused(block) == "f.yaml:101:101: nested deeper than 100 lists and mappings"


def test_alias_count_limit() -> None:
    text = "a: &a 1\nb: [" + ", ".join(["*a"] * 11) + "]\n"
    assert refused(text, YamlLimits(max_aliases=10)).endswith("more than 10 aliases")


def test_self_referencing_anchor() -> None:
    assert refused("a: &x [*x]\n") == \
        "f.yaml:1:8: alias *x is inside its own anchor &x (a recursive structure)"


def test_billion_laughs_fails_fast() -> None:
    start = time.perf_counter()
    assert refused(billion_laughs()).endswith("aliases expand to more than 100,000 nodes")
    assert time.perf_counter() - start < 5.0  # a generous guard; it takes about a millisecond


def test_alias_counts_towards_depth() -> None:
    text = "a: &a " + "[" * 10 + "]" * 10 + "\nb: " + "[" * 95 + "*a" + "]" * 95 + "\n"
    assert "alias *a nests deeper than 100" in refused(text)


def test_long_integer() -> None:
    assert refused("a: " + "7" * 5_000) == \
        "f.yaml:1:4: integer of about 5,000 digits; at most 4,000 are allowed"
    assert "integer of about" in refused("a: 0x" + "f" * 3_500)
    compose_yaml("a: '" + "7" * 5_000 + "'", source="f.yaml")  # a string is fine


@pytest.mark.parametrize("tag", ["!!python/object/apply:os.system", "!foo", "!!binary",
                                 "!!set"])
def test_tags_are_refused(tag: str) -> None:
    assert refused(f"a: {tag} x\n") == f"f.yaml:1:4: tag {tag!r} is not allowed (no tags, no code)"


def test_core_tags_are_allowed() -> None:
    node = compose_yaml("a: !!str 12\nb: !!int '3'\n", source="f.yaml")
    assert [v.tag for _, v in node.value] == ["tag:yaml.org,2002:str", "tag:yaml.org,2002:int"]


@pytest.mark.parametrize(("text", "shown"), [('a: "x\\e[31m"', "\\x1b"), ('a: "\\0"', "\\x00"),
                                             ('"k\\x07": 1', "\\x07"), ('a: "\\x9b"', "\\x9b")])
def test_control_characters_in_values(text: str, shown: str) -> None:
    message = refused(text)
    assert message.endswith(f"control character {shown} is not allowed in a value")
    assert escape_controls(message) == message


def test_raw_control_character_is_escaped() -> None:
    assert refused("a: 1\nb: x\x1by\n") == \
        "f.yaml:2:5: YAML syntax error: character \\x1b is not allowed in YAML"


def test_syntax_errors_keep_pyyaml_wording() -> None:
    assert refused("a: [1, 2\nb: 3\n").startswith("f.yaml:2:2: YAML syntax error: ")
    with pytest.raises(ConfigError, match=r"^z:1:5: invalid YAML: mapping values"):
        compose_yaml("a: b: c", source="z", syntax_label="invalid YAML")


# --------------------------------------------------------------------------- loaders, CLI


def cli(*args: str, capsys: pytest.CaptureFixture[str]) -> tuple[int, str]:
    from executive.cli.main import main

    with pytest.raises(SystemExit) as caught:
        main(list(args))
    return int(caught.value.code or 0), capsys.readouterr().err


HOSTILE = {
    "not_utf8.yaml": (b"name: caf\xe9\ntree: {type: wait}\n", "not UTF-8 at byte 9"),
    "laughs.yaml": (billion_laughs().encode(), ":6:"),
    "self.yaml": (b"name: &x [*x]\n", ":1:11: alias *x"),
    "deep.yaml": (b"name: " + b"[" * 100_000, "nested deeper than 100"),
    "digits.yaml": (b"name: m\ntree: {type: retry, attempts: " + b"9" * 5000 + b"}\n",
                    ":2:31: integer of about 5,000 digits"),
    "tag.yaml": (b"name: !!python/name:os.system m\n", ":1:7: tag"),
    "nul.yaml": (b'name: "m\\0"\n', ":1:7: control character \\x00"),
}


@pytest.mark.parametrize("name", sorted(HOSTILE))
def test_cli_mission_check_hostile(name: str, tmp_path: Path,
                                   capsys: pytest.CaptureFixture[str]) -> None:
    data, expected = HOSTILE[name]
    path = tmp_path / name
    path.write_bytes(data)
    start = time.perf_counter()
    code, err = cli("mission", "check", str(path), capsys=capsys)
    assert time.perf_counter() - start < 5.0
    assert code == 2
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"{path}:") and expected in lines[0], err


def copy_schedule(tmp_path: Path, text: str) -> Path:
    for mission in (ROOT / "missions").glob("*.yaml"):
        shutil.copy(mission, tmp_path / mission.name)
    (tmp_path / "schedules").mkdir()
    path = tmp_path / "schedules" / "weekday.yaml"
    path.write_text(text, encoding="utf-8")
    return path


def test_cli_schedule_nul_in_mission_path(tmp_path: Path,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    text = SCHEDULE.read_text(encoding="utf-8").replace("../coffee_round.yaml",
                                                         '"../coffee\\0round.yaml"')
    path = copy_schedule(tmp_path, text)
    code, err = cli("mission", "check", str(path), capsys=capsys)
    assert code == 2 and "Traceback" not in err
    assert err.strip().startswith(f"{path}:") and "control character \\x00" in err


def test_schedule_on_demand_must_be_a_boolean(tmp_path: Path) -> None:
    text = SCHEDULE.read_text(encoding="utf-8").replace("on_demand: true", 'on_demand: "false"')
    path = copy_schedule(tmp_path, text)
    errors = check_schedule(path)
    assert [str(e) for e in errors] == [f"{path}:11:16: on_demand must be true or false, "
                                        "got 'false'"]


@pytest.mark.parametrize("value", [".inf", ".nan", "-.inf"])
def test_timeout_must_be_finite(value: str, tmp_path: Path) -> None:
    path = tmp_path / "m.yaml"
    path.write_text(f"name: m\ntree:\n  type: timeout\n  timeout_s: {value}\n  child:\n"
                    "    type: go_to\n    place: post\n", encoding="utf-8")
    errors = check_mission(path)
    assert len(errors) == 1 and str(errors[0]).startswith(f"{path}:4:14: timeout timeout_s "
                                                          "must be a finite number")


# --------------------------------------------------------------------------- fuzzing


def mutations() -> st.SearchStrategy[list[tuple[str, int, int]]]:
    op = st.tuples(st.sampled_from(["flip", "insert", "delete"]), st.integers(0, 10**6),
                   st.integers(0, 255))
    return st.lists(op, min_size=1, max_size=6)


def mutate(data: bytes, ops: list[tuple[str, int, int]]) -> bytes:
    out = bytearray(data)
    for kind, where, byte in ops:
        at = where % (len(out) + 1)
        if kind == "insert":
            out[at:at] = bytes([byte])
        elif out and at < len(out):
            if kind == "flip":
                out[at] ^= 1 << (byte % 8)
            else:
                del out[at]
    return bytes(out)


@pytest.mark.parametrize("original", [MISSION, SCHEDULE], ids=["mission", "schedule"])
@settings(max_examples=200, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(ops=mutations())
def test_fuzz_loads_or_reports(original: Path, ops: list[tuple[str, int, int]],
                               tmp_path: Path) -> None:
    target = tmp_path / "missions" / "schedules" if original == SCHEDULE else tmp_path / "m"
    if not target.exists():
        target.mkdir(parents=True)
        for mission in (ROOT / "missions").glob("*.yaml"):
            shutil.copy(mission, target.parent / mission.name)
    path = target / original.name
    path.write_bytes(mutate(original.read_bytes(), ops))
    start = time.perf_counter()
    try:
        errors = check_schedule(path) if original == SCHEDULE else check_mission(path)
    except UserError as error:  # the loaders collect; a raise is fine as long as it is ours
        errors = [error]
    assert time.perf_counter() - start < 5.0
    for error in errors:
        assert str(error).startswith(str(path.parent)), str(error)

"""Every broken mission in tests/data/missions/bad gives its one-line error, exit status 2."""

from __future__ import annotations

import re

import pytest

from executive.missions.loader import check_mission
from tests.missions.conftest import BAD, run_mission

CASES = sorted(BAD.glob("*.yaml"))


def _expected(path) -> tuple[str, str]:
    first = path.read_text(encoding="utf-8").splitlines()[0]
    match = re.match(r"^# (\d+:\d+): (.+)$", first)
    assert match, f"{path.name}: first line must be '# LINE:COL: message'"
    return match.group(1), match.group(2)


def test_at_least_fifteen_kinds() -> None:
    assert len(CASES) >= 15


@pytest.mark.parametrize("path", CASES, ids=lambda p: p.stem)
def test_bad_mission_reports_its_error(path, registry) -> None:
    where, fragment = _expected(path)
    errors = check_mission(path, registry=registry)
    assert errors, f"{path.name} was accepted"
    own = [str(e) for e in errors if str(e).startswith(f"{path}:")]
    assert own, errors
    first = own[0]
    assert first.startswith(f"{path}:{where}: "), first
    assert fragment in first, first


def test_cli_check_all_bad_files_at_once() -> None:
    result = run_mission("check", *map(str, CASES))
    assert result.returncode == 2, result.stderr
    assert "Traceback" not in result.stderr
    lines = result.stderr.strip().splitlines()
    for path in CASES:
        where, fragment = _expected(path)
        hits = [ln for ln in lines if ln.startswith(f"{path}:{where}: ")]
        assert any(fragment in h for h in hits), (path.name, lines)
    assert all(re.match(r"^\S+:\d+(:\d+)?: \S", ln) for ln in lines), lines


@pytest.mark.parametrize("path", CASES[:3], ids=lambda p: p.stem)
def test_cli_check_one_bad_file(path) -> None:
    result = run_mission("check", str(path))
    assert result.returncode == 2
    assert "Traceback" not in result.stderr
    where, _ = _expected(path)
    assert result.stderr.startswith(f"{path}:{where}: ")

"""``ariadne building check|show``: the contract keys and one-line errors with exit status 2."""

from __future__ import annotations

import json

import pytest

from tests.conftest import BUILDINGS, DATA, run_ariadne

CONTRACT_INTS = (
    "levels",
    "corridors",
    "offices",
    "doors",
    "automatic_doors",
    "elevators",
    "persons",
)


def test_show_json_reports_the_papers_robobench() -> None:
    result = run_ariadne("building", "show", str(BUILDINGS / "robobench"), "--json")
    assert result.returncode == 0, result.stderr
    summary = json.loads(result.stdout)
    for key in CONTRACT_INTS:
        assert isinstance(summary[key], int), key
    assert isinstance(summary["area_m2"], float | int)
    assert summary["levels"] == 3
    assert summary["corridors"] == 15
    assert summary["offices"] == 84
    assert summary["automatic_doors"] == 17
    assert summary["elevators"] >= 1
    assert 1500 <= summary["area_m2"] <= 1700


def test_show_without_json_is_a_table() -> None:
    result = run_ariadne("building", "show", str(BUILDINGS / "tiny"))
    assert result.returncode == 0, result.stderr
    assert "automatic_doors" in result.stdout and "per level" in result.stdout


@pytest.mark.parametrize("name", ["robobench", "tiny"])
def test_check_shipped_buildings(name: str) -> None:
    result = run_ariadne("building", "check", str(BUILDINGS / name))
    assert result.returncode == 0, result.stderr
    assert ": ok (" in result.stdout


def test_check_reports_every_problem_as_file_line_and_exits_2() -> None:
    bad = sorted((DATA / "buildings" / "bad").glob("*.sdb"))
    assert bad
    result = run_ariadne("building", "check", str(bad[0]))
    assert result.returncode == 2
    assert "Traceback" not in result.stderr
    for line in result.stderr.strip().splitlines():
        path, lineno, message = line.split(":", 2)
        assert path.endswith(".sdb") and lineno.isdigit() and message.startswith(" ")


def test_no_code_in_show_output() -> None:
    from executive.spatialdb import load_building

    building = load_building(BUILDINGS / "robobench")
    codes = {entry.code.reveal() for c in building.corridors for entry in c.codes}
    result = run_ariadne("building", "show", str(BUILDINGS / "robobench"), "--json")
    assert not any(code in result.stdout for code in codes)

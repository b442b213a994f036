"""``ariadne plan route`` / ``plan jobs`` / ``building route``: JSON contracts, no codes."""

from __future__ import annotations

import json

import pytest
import typer
from typer.testing import CliRunner

from executive.cli import plan
from executive.errors import ConfigErrors

from .conftest import JOBS, ROOT

ROBOBENCH = str(ROOT / "buildings" / "robobench")
runner = CliRunner()


def _codes(building) -> list[str]:
    return [entry.code.reveal() for c in building.corridors for entry in c.codes]


def test_route_json_contract_without_codes(robobench) -> None:
    result = runner.invoke(plan.app, ["route", ROBOBENCH, "Müller, Anna", "C3-T39", "--json"])
    assert result.exit_code == 0, result.output
    data = json.loads(result.output)
    for key, kind in (("corridors", list), ("floors", list), ("elevator_rides", int),
                      ("doors", list), ("estimated_s", float), ("actions", list)):
        assert isinstance(data[key], kind), key
    assert data["floors"] == [0, 2] and data["elevator_rides"] == 1
    assert {"corridor", "at_m", "action"} <= set(data["actions"][0])
    kinds = {a["action"] for a in data["actions"]}
    assert {"call_elevator", "select_floor", "stop_at_door", "follow_line"} <= kinds
    for code in _codes(robobench):
        assert code not in result.output


def test_route_text_and_blocking(robobench) -> None:
    result = runner.invoke(plan.app, ["route", ROBOBENCH, "C2-T11", "C2-T13"])
    assert result.exit_code == 0 and "open_door" in result.output
    for code in _codes(robobench):
        assert code not in result.output
    blocked = runner.invoke(plan.app, ["route", ROBOBENCH, "C2-T11", "C2-T13",
                                       "--block-door", "1"])
    assert "the cut is blocked door 1" in str(blocked.exception)


def test_building_route_command() -> None:
    app = typer.Typer()
    app.command("route")(plan.route_command)
    app.command("other")(lambda: None)
    result = runner.invoke(app, ["route", ROBOBENCH, "post", "kitchen", "--json"])
    assert result.exit_code == 0, result.output
    assert json.loads(result.output)["corridors"]


@pytest.mark.parametrize("scheduler", ["shortest-remain", "ortools"])
def test_jobs_json_contract(scheduler: str) -> None:
    if scheduler == "ortools":
        pytest.importorskip("ortools")
    result = runner.invoke(plan.app, ["jobs", ROBOBENCH, str(JOBS / "mixed.yaml"),
                                      "--robots", "2", "--scheduler", scheduler, "--json",
                                      "--explain", "--time-limit", "1"])
    assert result.exit_code == 0, result.output
    data = json.loads(result.output)
    assert set(data["assignments"]) == {"r1", "r2"}
    assert {u["job"] for u in data["unassigned"]} == {"nowhere", "tight", "heavy"}
    assert isinstance(data["late"], list)
    assert isinstance(data["travel_s"], float | int) and data["compute_s"] >= 0
    assert "explain" in data
    assert sum(len(v) for v in data["assignments"].values()) + len(data["unassigned"]) == 4


def test_jobs_bad_file_is_a_config_error() -> None:
    result = runner.invoke(plan.app, ["jobs", ROBOBENCH, str(JOBS / "bad" / "unknown_key.yaml")])
    assert isinstance(result.exception, ConfigErrors)
    assert str(result.exception).startswith(f"{JOBS / 'bad' / 'unknown_key.yaml'}:3:3:")

"""Scenario files: the shipped ones load; every mistake is one FILE:LINE:COL: line."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from executive.errors import ConfigError, ConfigErrors
from executive.simulation.scenario import load_scenario, parse_scenario
from tests.conftest import DATA, ROOT, run_ariadne

BAD = sorted((DATA / "scenarios" / "bad").glob("*.yaml"))
SHIPPED = sorted((ROOT / "missions" / "scenarios").glob("*.yaml"))


def test_there_are_many_kinds_of_bad_scenario() -> None:
    assert len(BAD) >= 15


@pytest.mark.parametrize("path", BAD, ids=lambda p: p.stem)
def test_bad_scenario_is_reported_at_its_place(path: Path) -> None:
    expected = path.read_text(encoding="utf-8").splitlines()[0].lstrip("# ").strip()
    where, message = expected.split(": ", 1)
    with pytest.raises((ConfigError, ConfigErrors)) as info:
        load_scenario(path)
    lines = str(info.value).splitlines()
    assert any(line.startswith(f"{path}:{where}: ") and message in line for line in lines), lines


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_shipped_scenarios_load(path: Path) -> None:
    scenario = load_scenario(path)
    assert scenario.building.exists()
    assert scenario.duration_s > 0 and scenario.end_s > scenario.start_s
    assert len(set(scenario.robots.names)) == len(scenario.robots.names)


def test_default_scenario_is_the_working_day() -> None:
    scenario = load_scenario(ROOT / "missions" / "scenarios" / "working_day.yaml")
    assert scenario.robots.names == ("ariadne-1", "ariadne-2", "ariadne-3")
    assert scenario.on_demand and scenario.on_demand[0].name == "coffee"
    assert len(scenario.jobs) == 2


def test_all_problems_of_a_file_at_once(tmp_path: Path) -> None:
    text = ("building: nowhere\nduration: '0:00'\nseed: x\nfaults:\n"
            "  - {at: '00:10', kind: jam}\n")
    with pytest.raises(ConfigErrors) as info:
        parse_scenario(text, path=tmp_path / "s.yaml")
    assert len(info.value.errors) == 4


def test_fault_fields(tmp_path: Path) -> None:
    (tmp_path / "b").mkdir()
    text = ("building: b\nduration: '02:00'\nstart: '08:00'\nrobots: {count: 2}\nfaults:\n"
            "  - {at: '08:10', kind: robot_dies, robot: r2}\n"
            "  - {at: '08:20', kind: corridor_blocked, corridor: 3, by: person, "
            "duration: '00:05'}\n")
    scenario = parse_scenario(text, path=tmp_path / "s.yaml")
    dies, blocked = scenario.faults
    assert dies.params == {"robot": "r2"} and math.isinf(dies.until_s)
    assert blocked.until_s == 8 * 3600 + 25 * 60 and blocked.params["by"] == "person"


def test_simulate_command_reports_a_bad_scenario_in_one_line() -> None:
    path = DATA / "scenarios" / "bad" / "unknown_key.yaml"
    result = run_ariadne("simulate", str(path), "--out", "/nonexistent/never-written")
    if "No such command" in result.stderr:
        pytest.skip("the lead has not mounted `ariadne simulate` yet")
    assert result.returncode == 2
    assert result.stderr.strip().startswith(f"{path}:4:1: unknown scenario key")
    assert "Traceback" not in result.stderr


def test_run_time_mistakes_name_the_scenario_line(scenario_text, sim_catalog) -> None:  # type: ignore[no-untyped-def]
    from executive.simulation.run import Simulation

    text = ("building: {robobench}\nduration: '01:00'\nscheduler: fastest\n"
            "robots: {count: 1, start: [Nowhere-Room]}\n")
    with pytest.raises(ConfigError) as info:
        Simulation(scenario_text(text), catalog=sim_catalog)
    assert ":4:9: robot start: unknown place 'Nowhere-Room'" in str(info.value)
    fixed = text.replace("[Nowhere-Room]", "[post]")
    with pytest.raises(ConfigError) as info:
        Simulation(scenario_text(fixed), catalog=sim_catalog)
    assert ":3:12: unknown scheduler 'fastest'; known: " in str(info.value)
    stuck = fixed.replace("scheduler: fastest\n", "") + (
        "faults:\n  - {at: '00:10', kind: elevator_stuck, elevator: 99}\n")
    with pytest.raises(ConfigErrors) as errors:
        Simulation(scenario_text(stuck), catalog=sim_catalog)
    assert ":5:3: fault elevator_stuck: no elevator 99 in the building" in str(errors.value)

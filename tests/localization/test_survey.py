"""Survey: wall elements from a simulated ride, the CARMEN round trip and the command."""

from __future__ import annotations

import typer
from typer.testing import CliRunner

from executive.cli.survey import survey_command
from executive.localization.ride import RideSimulator, true_poses
from executive.localization.survey import (
    compare_walls,
    corridor_section,
    record_ride,
    survey_corridor,
)
from executive.spatialdb import parse_text


def _ride(robobench, number: int):
    c = robobench.corridor(number)
    floor = robobench.level_of(c)
    wps = [(*c.to_global(0.5, 0.0), floor), (*c.to_global(c.length_m - 0.5, 0.0), floor)]
    return list(RideSimulator(robobench, noise_std_m=0.02, seed=3).steps(true_poses(wps)))


def test_survey_reproduces_doors_niches_protrusions(robobench) -> None:
    steps = _ride(robobench, 0)
    surveyed = survey_corridor(robobench, 0, [(s.scans, s.odometry) for s in steps])
    found, total, errors = compare_walls(robobench.corridor(0), surveyed)
    assert total == 14 and found >= 12
    assert sorted(errors)[len(errors) // 2] <= 0.05
    text = corridor_section(surveyed)
    assert "<RightWall>" in text and "<Codes>" not in text
    assert parse_text(text).corridor(0).right_wall == surveyed.right_wall


def test_survey_command_reads_a_recorded_ride(robobench, tmp_path) -> None:
    steps = _ride(robobench, 1)
    log = tmp_path / "ride.log"
    assert record_ride(((s.scans[0], s.odometry) for s in steps), log) == len(steps)
    app = typer.Typer()
    app.command()(survey_command)
    out = tmp_path / "c1.sdb"
    result = CliRunner().invoke(app, [str(log), "--corridor", "1", "--building",
                                      str(robobench.source), "-o", str(out)])
    assert result.exit_code == 0, result.output
    surveyed = parse_text(out.read_text()).corridor(1)
    found, total, _ = compare_walls(robobench.corridor(1), surveyed)
    assert total and found == total


def test_survey_command_rejects_an_unknown_corridor(robobench, tmp_path) -> None:
    log = tmp_path / "empty.log"
    log.write_text("# nothing\n")
    app = typer.Typer()
    app.command()(survey_command)
    result = CliRunner().invoke(app, [str(log), "--corridor", "99", "--building",
                                      str(robobench.source)])
    assert result.exit_code != 0
    assert "there is no corridor 99" in str(result.exception) + result.output

"""``ariadne scans features``: the JSON-lines contract, on a generated log and the real ones."""

from __future__ import annotations

import gzip
import json
import math

import pytest
import typer
from feature_scenes import corridor_segments
from typer.testing import CliRunner

from executive.cli.scan_features import features_record, make_extractor, register
from executive.datatypes import Features, Landmark, LandmarkType, Obstacle, Pose
from executive.errors import UserError
from plugins.sensors.simulated_laser import Circle, SimulatedLaserSensor

KEYS = {
    "stamp", "corridor", "width_m", "wall_orientation_deg", "robot_orientation_deg",
    "navigation_orientation_deg", "quality_m", "landmarks", "obstacles",
}


@pytest.fixture(autouse=True)
def catalog(monkeypatch):
    """A catalog of just the plugins these commands use (independent of other plugins)."""
    from executive import pluginmanager

    cat = pluginmanager.make_catalog(
        [("roco", "plugins.features.roco"), ("split_merge", "plugins.features.split_merge"),
         ("carmen_log", "plugins.sensors.carmen_log")],
        load_entry_points=False,
    )
    monkeypatch.setattr(pluginmanager, "_catalog", cat)
    return cat


def _app() -> typer.Typer:
    app = typer.Typer()

    @app.callback()
    def scans() -> None:
        """The scans group."""

    register(app)
    return app


def _write_carmen(path, *, scans: int = 12) -> None:
    """A CARMEN FLASER log of a robot driving and turning in a 2 m corridor (361 beams)."""
    sensor = SimulatedLaserSensor(segments=corridor_segments(2.0, end_wall=True, length_m=12.0),
                                  noise_std_m=0.01, seed=4, dynamic=[Circle(6.0, 0.4, 0.22)])
    lines = []
    for k in range(scans):
        pose = Pose(0.2 * k, 0.1, math.radians(-10 + 2 * k))
        r = sensor.scan_at(pose, k * 0.1).ranges_m
        ranges = " ".join(f"{v:.3f}" if math.isfinite(v) else "81.910" for v in r)
        p = f"{pose.x_m:.4f} {pose.y_m:.4f} {pose.yaw_rad:.5f}"
        lines.append(f"FLASER 361 {ranges} {p} {p} {k * 0.1 + 100:.3f} sim {k * 0.1:.3f}")
    lines.append("FLASER 3 1.0 2.0")  # a broken line is reported, not fatal
    with gzip.open(path, "wt") as out:
        out.write("\n".join(lines) + "\n")


@pytest.mark.parametrize("extractor", ["roco", "split-merge", "split_merge"])
def test_json_lines_follow_the_contract(tmp_path, extractor):
    log = tmp_path / "corridor.log.gz"
    _write_carmen(log)
    result = CliRunner().invoke(_app(), ["features", str(log), "--extractor", extractor, "--json"])
    assert result.exit_code == 0, result.output
    records = [json.loads(line) for line in result.stdout.splitlines() if line.startswith("{")]
    assert len(records) == 12
    for rec in records:
        assert set(rec) >= KEYS
        if rec["corridor"]:
            assert -90 < rec["wall_orientation_deg"] <= 90
            assert rec["robot_orientation_deg"] == pytest.approx(-rec["wall_orientation_deg"])
            assert rec["width_m"] == pytest.approx(2.0, abs=0.05)
        else:
            assert rec["reason"]
    found = [r for r in records if r["corridor"]]
    assert len(found) >= 10
    # Heading -10 deg + 2 deg per scan: the walls lie at +10, +8, ... in the robot frame.
    for k, rec in enumerate(records):
        if rec["corridor"]:
            assert rec["wall_orientation_deg"] == pytest.approx(10 - 2 * k, abs=0.5)
    assert any(o["class"] == "person" for r in found for o in r["obstacles"])
    assert any(lm["type"] == "end_of_corridor" for r in found for lm in r["landmarks"])


def test_human_output_has_one_line_per_scan(tmp_path):
    log = tmp_path / "corridor.log.gz"
    _write_carmen(log, scans=5)
    result = CliRunner().invoke(_app(), ["features", str(log)])
    assert result.exit_code == 0, result.output
    assert sum("width" in line or "no corridor" in line for line in result.stdout.splitlines()) == 5


def test_unknown_extractor_is_a_user_error():
    with pytest.raises(UserError, match="--extractor"):
        make_extractor("hough")


def test_nan_becomes_null_and_degrees_are_printed():
    f = Features(stamp_s=1.5, extractor="roco", corridor=False, reason="empty scan")
    rec = features_record(f)
    assert rec["reason"] == "empty scan"
    assert rec["width_m"] is None and rec["wall_orientation_deg"] is None
    json.dumps(rec, allow_nan=False)
    f = Features(stamp_s=0.0, extractor="roco", corridor=True, width_m=2.0,
                 wall_orientation_rad=math.radians(10), robot_orientation_rad=math.radians(-10),
                 navigation_orientation_rad=0.0, quality_m=5.0,
                 landmarks=(Landmark(LandmarkType.DOOR, 3.0, 1.0, 1.0, side="left"),),
                 obstacles=(Obstacle(2.0, 0.0, 0.4),))
    rec = features_record(f)
    assert "reason" not in rec
    assert rec["wall_orientation_deg"] == pytest.approx(10.0)
    assert rec["landmarks"][0] == {"type": "door", "x_m": 3.0, "y_m": 1.0, "extent_m": 1.0,
                                   "side": "left"}
    assert rec["obstacles"][0]["class"] == "unknown"


def test_real_log_streams_one_record_per_scan(shared_dir):
    log = shared_dir / "data" / "laser" / "csail-corrected.log.gz"
    result = CliRunner().invoke(_app(), ["features", str(log), "--json"])
    assert result.exit_code == 0, result.output
    records = [json.loads(line) for line in result.stdout.splitlines() if line.startswith("{")]
    assert len(records) == 406
    assert all(set(r) >= KEYS for r in records)
    assert sum(r["corridor"] for r in records) > 50

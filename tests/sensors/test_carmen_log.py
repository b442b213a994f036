"""CARMEN log replay: the three real office logs, broken lines, gzip, formats, stamps."""

from __future__ import annotations

import gzip
import io
import math
import shutil
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from structlog.testing import capture_logs

from executive.datalayer import DataLayer, polar_to_xy
from executive.datatypes import Pose, ZoneState
from executive.errors import ConfigError, UserError
from executive.logs import configure_logging
from executive.pluginmanager import load_catalog
from plugins.sensors.carmen_log import (
    NO_RETURN_CODES_M,
    CarmenLogSensor,
    clean_ranges,
    flaser_angles,
)

HERE = Path(__file__).resolve()
BROKEN = HERE.parents[1] / "data" / "laser" / "broken.log"
LASER_DIR = HERE.parents[2].parent / "shared" / "data" / "laser"

# (file, scans, beams, stamp mode) from /work/shared/data/laser/README.md
REAL_LOGS = [
    ("intel-corrected.log.gz", 910, 180, "repaired"),
    ("freiburg-079-corrected.log.gz", 4791, 360, "log"),
    ("csail-corrected.log.gz", 406, 361, "line"),
]
GOOD_LINES = [3, 9, 11, 14]
BAD_LINES = [5, 6, 7, 8, 10, 12, 13, 16, 17]


@pytest.fixture(autouse=True)
def _quiet_logs() -> None:
    configure_logging(level="warning", stream=io.StringIO())


@pytest.fixture
def laser_dir() -> Path:
    if not LASER_DIR.is_dir():
        pytest.skip(f"shared laser logs not found at {LASER_DIR} (the 'shared' folder "
                    "beside the checkout)")
    return LASER_DIR


def _world_points(scan) -> np.ndarray:  # noqa: ANN001 - a Scan
    pose = scan.reference_pose.compose(scan.sensor_pose)
    x, y = polar_to_xy(scan.ranges_m, scan.angles_rad)
    keep = np.isfinite(x) & (np.hypot(x, y) < 10.0)
    x, y = x[keep], y[keep]
    c, s = math.cos(pose.yaw_rad), math.sin(pose.yaw_rad)
    return np.c_[pose.x_m + c * x - s * y, pose.y_m + s * x + c * y]


@pytest.mark.parametrize(("name", "count", "beams", "stamps"), REAL_LOGS,
                         ids=[r[0].split("-")[0] for r in REAL_LOGS])
def test_real_logs_replay_completely(laser_dir: Path, name: str, count: int, beams: int,
                                     stamps: str) -> None:
    sensor = CarmenLogSensor(path=laser_dir / name)
    with sensor:
        scans = list(sensor.scans())
    assert len(scans) == count
    assert sensor.malformed_lines == 0
    assert {s.beams for s in scans} == {beams}
    assert sensor.metadata.beams == beams
    assert sensor.metadata.fov_rad == pytest.approx(math.pi)
    assert sensor.stamp_mode == stamps
    stamps_s = np.array([s.stamp_s for s in scans])
    assert np.all(np.diff(stamps_s) > 0), "stamps must increase in line order"
    assert all(s.odometry is not None and s.reference_pose is not None for s in scans)
    # walls are plausible: most beams see something, at office distances
    valid = np.mean([s.valid.mean() for s in scans])
    median = np.median([np.median(s.ranges_m[s.valid]) for s in scans])
    assert valid > 0.9 and 1.0 < median < 5.0
    assert max(float(s.ranges_m[s.valid].max()) for s in scans) < 50.0
    # and consistent: consecutive scans placed with the corrected poses overlap to a few cm
    for i in np.linspace(0, count - 2, 12).astype(int):
        a, b = _world_points(scans[i]), _world_points(scans[i + 1])
        gap = np.sqrt(((b[:, None, :] - a[None, :, :]) ** 2).sum(-1)).min(axis=1)
        assert np.median(gap) < 0.1, f"scans {i} and {i + 1} do not line up"


def test_real_log_runs_through_the_data_layer(laser_dir: Path) -> None:
    layer = DataLayer()
    states = {layer.process(s).verdict.state for s in
              CarmenLogSensor(path=laser_dir / "csail-corrected.log.gz").scans()}
    assert ZoneState.WARNING in states and ZoneState.FREE in states


def test_broken_lines_are_reported_and_skipped() -> None:
    configure_logging(level="info", stream=io.StringIO())
    sensor = CarmenLogSensor(path=BROKEN)
    with capture_logs() as logs:
        scans = list(sensor.scans())
    assert len(scans) == len(GOOD_LINES)
    assert sensor.malformed_lines == len(BAD_LINES)
    assert [line for line, _ in sensor.malformed] == BAD_LINES
    warned = [e for e in logs if e["event"] == "malformed_line"]
    assert [e["line"] for e in warned] == BAD_LINES
    assert all(e["reason"] and e["layer"] == "I" for e in warned)
    reasons = dict(sensor.malformed)
    assert "non-number" in reasons[5] and "unknown message type" in reasons[8]
    assert "too many" in reasons[10]
    summary = [e for e in logs if e["event"] == "malformed_lines_skipped"]
    assert summary and summary[0]["count"] == len(BAD_LINES)


def test_broken_log_values() -> None:
    scans = list(CarmenLogSensor(path=BROKEN).scans())
    first, second, robot, short = scans
    assert first.ranges_m[:2].tolist() == [1.0, 2.0]
    assert np.isinf(first.ranges_m[2:4]).all()  # 81.91 and 32.767 mean no return
    assert first.sensor_pose == Pose(0.1)  # PARAM robot_frontlaser_offset
    assert first.stamp_s == 10.0 and short.beams == 3
    assert second.odometry == Pose(1.0, 2.0, 0.1)
    # ROBOTLASER1: angles from the line, mounting pose from laser vs robot pose
    assert robot.angles_rad[0] == pytest.approx(-math.pi / 2)
    assert np.diff(robot.angles_rad) == pytest.approx(np.full(4, math.pi / 4))
    assert robot.max_range_m == 30.0 and np.isinf(robot.ranges_m[4])
    assert robot.sensor_pose.x_m == pytest.approx(0.2)
    assert robot.sensor_pose.y_m == pytest.approx(0.0, abs=1e-6)
    assert robot.sensor_pose.yaw_rad == pytest.approx(0.2)
    assert robot.odometry == Pose(1.0, 0.3, 1.5707963)
    assert first.reference_pose is None  # not a corrected log by name


def test_gzip_and_plain_replay_alike(tmp_path: Path) -> None:
    packed = tmp_path / "broken.log.gz"
    with BROKEN.open("rb") as src, gzip.open(packed, "wb") as dst:
        shutil.copyfileobj(src, dst)
    plain = list(CarmenLogSensor(path=BROKEN).scans())
    zipped = CarmenLogSensor(path=packed)
    again = list(zipped.scans())
    assert zipped.malformed_lines == len(BAD_LINES)
    assert [s.stamp_s for s in again] == [s.stamp_s for s in plain]


def test_cut_gzip_stream_is_reported_not_raised(tmp_path: Path) -> None:
    lines = "".join(f"FLASER 3 1 2 3 0 0 0 0 0 0 {i}.0 h {i}.0\n" for i in range(2000))
    data = gzip.compress(lines.encode())
    cut = tmp_path / "cut.log.gz"
    cut.write_bytes(data[: len(data) // 2])
    sensor = CarmenLogSensor(path=cut)
    scans = list(sensor.scans())
    assert 0 < len(scans) < 2000 and sensor.malformed_lines == 1
    assert "unreadable" in sensor.malformed[0][1]


def test_unreliable_stamps_fall_back_to_line_order(tmp_path: Path) -> None:
    log = tmp_path / "flat.log"
    log.write_text("".join("FLASER 2 1 1 0 0 0 0 0 0 5.0 h 5.0\n" for _ in range(4)))
    sensor = CarmenLogSensor(path=log, fallback_rate_hz=4.0)
    stamps = [s.stamp_s for s in sensor.scans()]
    assert stamps == [5.0, 5.25, 5.5, 5.75] and sensor.stamp_mode == "line"
    assert sensor.metadata.rate_hz == pytest.approx(4.0)


def test_a_few_backward_stamps_are_repaired_in_place(tmp_path: Path) -> None:
    stamps_in = [float(i) for i in range(40)]
    stamps_in[20] = 18.5  # one jump back
    log = tmp_path / "glitch.log"
    log.write_text("".join(f"FLASER 2 1 1 0 0 0 0 0 0 {t} h {t}\n" for t in stamps_in))
    sensor = CarmenLogSensor(path=log)
    stamps = np.array([s.stamp_s for s in sensor.scans()])
    assert sensor.stamp_mode == "repaired" and np.all(np.diff(stamps) > 0)
    assert stamps[30] == 30.0 and sensor.metadata.rate_hz == pytest.approx(39 / 39.0)


def test_angle_conventions() -> None:
    for n in (181, 361):
        angles = flaser_angles(n)
        assert angles[0] == pytest.approx(-math.pi / 2) and angles[-1] == pytest.approx(math.pi / 2)
    step = np.degrees(flaser_angles(180))
    assert step[0] == pytest.approx(-90) and step[-1] == pytest.approx(89)
    span = np.degrees(flaser_angles(180, "span"))
    assert span[-1] == pytest.approx(90)
    gm = np.degrees(flaser_angles(180, "gmapping"))
    assert gm[-1] == pytest.approx(90) and not np.isclose(gm, 0.0).any()
    with pytest.raises(ValueError):
        flaser_angles(10, "other")
    with pytest.raises(ConfigError):
        CarmenLogSensor(path=BROKEN, angle_convention="other")


def test_range_codes() -> None:
    r = clean_ranges(np.array([1.0, 49.99, 50.0, 81.83, 81.91, 32.767, 0.0, -1.0, math.nan]))
    assert r[:2].tolist() == [1.0, 49.99]
    assert np.isinf(r[2:6]).all() and np.isnan(r[6:]).all()


def test_missing_log_is_a_user_error(tmp_path: Path) -> None:
    with pytest.raises(UserError, match="log file not found"):
        CarmenLogSensor(path=tmp_path / "none.log").open()


def test_registered_as_carmen() -> None:
    assert load_catalog().get("sensor", "carmen") is CarmenLogSensor


@settings(max_examples=50, deadline=None)
@given(
    # real ranges: not the SICK "no return" codes (32.767 m ...), which read back as inf
    st.lists(st.floats(0.01, 49.9).filter(
        lambda r: all(abs(r - code) >= 5e-4 for code in NO_RETURN_CODES_M)),
        min_size=1, max_size=400),
    st.lists(st.floats(-100, 100), min_size=6, max_size=6),
    st.floats(0, 1e6),
)
def test_flaser_round_trip(tmp_path_factory: pytest.TempPathFactory, ranges: list[float],
                           pose: list[float], stamp: float) -> None:
    log = tmp_path_factory.mktemp("rt") / "one.log"
    fields = [repr(v) for v in [*ranges, *pose, stamp]]
    log.write_text(f"FLASER {len(ranges)} {' '.join(fields[:-1])} {fields[-1]} host {stamp!r}\n")
    (scan,) = CarmenLogSensor(path=log).scans()
    assert scan.ranges_m.tolist() == ranges
    assert scan.stamp_s == stamp
    assert (scan.odometry.x_m, scan.odometry.y_m) == (pose[3], pose[4])

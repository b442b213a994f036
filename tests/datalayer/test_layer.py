"""DataLayer: single scans, merged scanners, downsampling, batches, the watchdog."""

from __future__ import annotations

import io
import math

import numpy as np
import pytest
from structlog.testing import capture_logs

from executive.datalayer import WATCHDOG_ZONE, DataLayer, Zone, ZoneSet, ZoneShape, default_zones
from executive.datatypes import Pose, ProcessedScan, Scan, SensorMetadata, ZoneState
from executive.logs import configure_logging

ANGLES = np.linspace(-math.pi / 2, math.pi / 2, 361)


def scan_at(stamp_s: float, ahead_m: float = 5.0, *, pose: Pose | None = None) -> Scan:
    ranges = np.full(361, 5.0)
    ranges[178:183] = ahead_m
    return Scan(stamp_s=stamp_s, ranges_m=ranges, angles_rad=ANGLES, max_range_m=30.0,
                sensor_pose=pose or Pose())


def test_process_returns_points_and_verdict() -> None:
    layer = DataLayer()
    out = layer.process(scan_at(1.0, 0.3))
    assert isinstance(out, ProcessedScan)
    assert out.x_m.shape == (361,) and out.x_m[180] == pytest.approx(0.3)
    assert out.verdict.state is ZoneState.PROTECTION and out.verdict.zone == "protection"
    assert out.verdict.stamp_s == 1.0 and out.verdict.nearest_m == pytest.approx(0.3)
    assert layer.last_verdict == out.verdict and layer.scans_processed == 1


def test_speed_selects_the_fast_field() -> None:
    layer = DataLayer()
    slow = layer.process(scan_at(0.0, 0.8), speed_mps=0.2).verdict
    fast = layer.process(scan_at(0.1, 0.8), speed_mps=0.9).verdict
    assert (slow.state, slow.zone) == (ZoneState.WARNING, "warning")
    assert (fast.state, fast.zone) == (ZoneState.PROTECTION, "protection_fast")
    layer.speed_mps = 0.9
    assert layer.process(scan_at(0.2, 0.8)).verdict.zone == "protection_fast"


def test_mounting_pose_shifts_the_verdict() -> None:
    layer = DataLayer()
    # 0.5 m from a scanner mounted 0.3 m behind the robot origin: 0.2 m from the origin
    verdict = layer.process(scan_at(0.0, 0.5, pose=Pose(-0.3, 0.0))).verdict
    assert verdict.state is ZoneState.PROTECTION
    assert verdict.nearest_m == pytest.approx(0.2)


def test_downsampled_output_keeps_the_full_resolution_verdict() -> None:
    layer = DataLayer(downsample_to=126)
    ranges = np.full(361, 5.0)
    ranges[100] = 0.35
    out = layer.process(Scan(stamp_s=0.0, ranges_m=ranges, angles_rad=ANGLES,
                             max_range_m=30.0))
    assert out.scan.beams == 126 and out.x_m.shape == (126,)
    assert out.verdict.state is ZoneState.PROTECTION and out.verdict.valid_beams == 361
    assert np.nanmin(np.hypot(out.x_m, out.y_m)) == pytest.approx(0.35)


def test_process_merged_sees_behind_the_robot() -> None:
    front = scan_at(1.0, 5.0, pose=Pose(0.3, 0.0, 0.0))
    rear = scan_at(1.01, 0.2, pose=Pose(-0.3, 0.0, math.pi))
    forward_only = DataLayer(zones=default_zones()).process_merged([front, rear])
    assert forward_only.scan.beams == 722 and forward_only.scan.sensor == "merged"
    assert forward_only.verdict.state is ZoneState.FREE  # the object is behind the robot
    assert forward_only.verdict.nearest_m == pytest.approx(0.5, abs=1e-3)
    rear_zone = Zone(name="rear", state=ZoneState.PROTECTION, shape=ZoneShape.SEMICIRCLE,
                     radius_m=1.0, heading_rad=math.pi)
    both = DataLayer(zones=ZoneSet([rear_zone])).process_merged([front, rear])
    assert (both.verdict.state, both.verdict.zone) == (ZoneState.PROTECTION, "rear")
    assert both.verdict.stamp_s == 1.01


def test_batch_equals_single_scans() -> None:
    rng = np.random.default_rng(5)
    ranges = rng.uniform(0.1, 4.0, (700, 361))  # more than one internal chunk
    ranges[rng.random(ranges.shape) < 0.05] = math.inf
    pose = Pose(0.2, -0.1, 0.05)
    layer = DataLayer()
    batch = layer.process_batch(ranges, ANGLES, sensor_pose=pose, speed_mps=0.7, points=True)
    assert len(batch) == 700 and batch.x_m is not None and batch.x_m.shape == (700, 361)
    for i in range(0, 700, 23):
        single = layer.process(Scan(stamp_s=0.0, ranges_m=ranges[i], angles_rad=ANGLES,
                                    max_range_m=30.0, sensor_pose=pose), speed_mps=0.7)
        got = batch.verdict(i)
        assert (got.state, got.zone, got.valid_beams) == (
            single.verdict.state, single.verdict.zone, single.verdict.valid_beams)
        assert got.nearest_m == pytest.approx(single.verdict.nearest_m)
        assert got.cluster_length_m == pytest.approx(single.verdict.cluster_length_m)
        np.testing.assert_allclose(batch.x_m[i], single.x_m, equal_nan=True)


def test_batch_rejects_bad_shapes() -> None:
    layer = DataLayer()
    with pytest.raises(ValueError):
        layer.process_batch(np.zeros((2, 5)), np.zeros(4))
    with pytest.raises(ValueError):
        layer.process_batch(np.zeros((2, 5)), np.zeros(5), speed_mps=np.zeros(3))


def test_watchdog_protects_before_the_first_scan() -> None:
    layer = DataLayer(cycle_s=0.06)
    verdict = layer.verdict_at(0.0)
    assert verdict.state is ZoneState.PROTECTION and verdict.zone == WATCHDOG_ZONE
    assert verdict.speed_limit_mps == 0.0


def test_watchdog_trips_after_two_cycles_and_recovers() -> None:
    configure_logging(level="info", stream=io.StringIO())
    layer = DataLayer(cycle_s=0.06)
    layer.process(scan_at(10.0), now_s=10.0)
    assert layer.check_timeout(10.06) is None
    assert layer.check_timeout(10.12) is None  # exactly two cycles: still in time
    assert layer.verdict_at(10.1).state is ZoneState.FREE
    with capture_logs() as logs:
        tripped = layer.check_timeout(10.13)
        again = layer.verdict_at(10.5)
    assert tripped is not None and tripped.state is ZoneState.PROTECTION
    assert again.zone == WATCHDOG_ZONE and again.stamp_s == 10.5
    timeouts = [e for e in logs if e["event"] == "scan_timeout"]
    assert len(timeouts) == 1 and timeouts[0]["layer"] == "I"  # logged once per silence
    with capture_logs() as logs:
        layer.process(scan_at(10.6), now_s=10.6)
    assert [e["event"] for e in logs] == ["scans_resumed"]
    assert layer.verdict_at(10.65).state is ZoneState.FREE


def test_for_sensor_uses_the_scan_period() -> None:
    meta = SensorMetadata("x", 361, math.pi, math.pi / 360, 30.0, 10.0)
    layer = DataLayer.for_sensor(meta)
    assert layer.cycle_s == pytest.approx(0.1) and layer.timeout_s == pytest.approx(0.2)

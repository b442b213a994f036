"""Layer I's compiled loops give the very floats of their numpy reference."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from executive.datalayer.points import BeamGeometry, merge_scans
from executive.datalayer.zones import Zone, ZoneSet, ZoneShape, default_zones
from executive.datatypes import Pose, Scan, ZoneState

ANGLES = np.linspace(-math.pi / 2, math.pi / 2, 181)
ZONES = ZoneSet([
    Zone(name="stop", state=ZoneState.PROTECTION, shape=ZoneShape.SEMICIRCLE, radius_m=0.4,
         max_speed_mps=0.5, speed_limit_mps=0.0),
    Zone(name="stop_fast", state=ZoneState.PROTECTION, shape=ZoneShape.RECTANGLE,
         x_min_m=0.0, x_max_m=1.0, y_min_m=-0.35, y_max_m=0.35, min_speed_mps=0.5,
         speed_limit_mps=0.0),
    Zone(name="warn", state=ZoneState.WARNING, shape=ZoneShape.SEMICIRCLE, radius_m=1.5,
         centre_x_m=0.1, centre_y_m=-0.2, heading_rad=0.4, speed_limit_mps=0.3),
    Zone(name="side", state=ZoneState.WARNING, shape=ZoneShape.RECTANGLE, x_min_m=-0.5,
         x_max_m=0.5, y_min_m=-1.0, y_max_m=1.0, speed_limit_mps=0.2),
])


def _ranges(seed: int, n: int = 181) -> np.ndarray:
    rng = np.random.default_rng(seed)
    ranges = rng.uniform(-0.2, 4.0, n)
    ranges[rng.random(n) < 0.1] = math.inf
    ranges[rng.random(n) < 0.1] = math.nan
    ranges[rng.random(n) < 0.05] = 0.0
    return ranges


POSES = st.builds(Pose, st.sampled_from([0.0, 0.4, -0.4]) | st.floats(-1.0, 1.0),
                  st.sampled_from([0.0]) | st.floats(-1.0, 1.0),
                  st.sampled_from([0.0, math.pi, -0.0]) | st.floats(-math.pi, math.pi))


@settings(max_examples=150, deadline=None)
@given(st.integers(0, 2**32 - 1), POSES)
def test_project_equals_numpy(seed: int, pose: Pose) -> None:
    geometry = BeamGeometry(ANGLES, pose)
    ranges = _ranges(seed)
    x, y = geometry.project(ranges)
    rx, ry = geometry._project_numpy(ranges)
    np.testing.assert_array_equal(x, rx)
    np.testing.assert_array_equal(y, ry)
    assert np.array_equal(np.signbit(x), np.signbit(rx))  # even the sign of a zero


@settings(max_examples=150, deadline=None)
@given(st.integers(0, 2**32 - 1), POSES, st.floats(-0.5, 1.5),
       st.sampled_from([ZONES, default_zones()]))
def test_check_points_equals_numpy(seed: int, pose: Pose, speed: float, zones: ZoneSet) -> None:
    x, y = BeamGeometry(ANGLES, pose).project(_ranges(seed) * 0.5)
    assert zones.check_points(x, y, speed_mps=speed, stamp_s=2.0) == zones._check_points_numpy(
        x, y, speed_mps=speed, stamp_s=2.0)


def test_check_points_of_nothing_valid() -> None:
    x = np.full(5, np.nan)
    verdict = ZONES.check_points(x, x)
    assert verdict == ZONES._check_points_numpy(x, x, speed_mps=0.0, stamp_s=0.0)
    assert verdict.valid_beams == 0 and verdict.nearest_m == math.inf


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(0, 2**32 - 1))
def test_merge_with_cached_geometries_equals_fresh_ones(seed_front: int, seed_rear: int) -> None:
    """The merge keeps its scanners' geometries; the result is that of fresh ones."""
    front = Scan(1.0, _ranges(seed_front), ANGLES, 30.0, "front", Pose(0.4, 0.0, 0.0))
    rear = Scan(1.0, _ranges(seed_rear), ANGLES, 30.0, "rear", Pose(-0.4, 0.0, math.pi))
    for _ in range(2):  # the second time from the cache
        merged = merge_scans([front, rear])
        ranges, bearings = [], []
        for scan in (front, rear):
            geometry = BeamGeometry(scan.angles_rad, scan.sensor_pose)
            x, y = geometry._project_numpy(scan.ranges_m)
            valid = np.isfinite(x)
            bearings.append(np.where(valid, np.arctan2(y, x),
                                     np.arctan2(geometry.sin, geometry.cos)))
            ranges.append(np.where(valid, np.hypot(x, y), scan.ranges_m))
        order = np.argsort(np.concatenate(bearings), kind="stable")
        np.testing.assert_array_equal(merged.ranges_m, np.concatenate(ranges)[order])
        np.testing.assert_array_equal(merged.angles_rad, np.concatenate(bearings)[order])

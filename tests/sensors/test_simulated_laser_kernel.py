"""The simulated laser's compiled cast against the numpy reference, and scans of both mounts
in one call (``scan_many``) against one ``scan_at`` per laser."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from executive.datatypes import Pose
from plugins.sensors.simulated_laser import (
    Box,
    Circle,
    SimulatedLaserSensor,
    raycast,
    scan_many,
)

ROOT = Path(__file__).resolve().parents[2]
FRONT, REAR = Pose(0.4, 0.0, 0.0), Pose(-0.4, 0.0, math.pi)
segment = st.tuples(*[st.floats(-15, 15, allow_nan=False)] * 4)
circle = st.builds(Circle, st.floats(-8, 8), st.floats(-8, 8), st.floats(0.1, 1.0))
box = st.builds(Box, st.floats(-8, 8), st.floats(-8, 8), st.floats(0.2, 1.5),
                st.floats(0.2, 1.5), st.floats(-math.pi, math.pi))


def _reference(sensor: SimulatedLaserSensor, pose: Pose, dynamic: list) -> tuple:
    """:func:`raycast` (numpy) on the sensor's open geometry plus the dynamic objects."""
    at = pose.compose(sensor.mount)
    circles = [(o.x_m, o.y_m, o.radius_m) for o in dynamic if isinstance(o, Circle)]
    boxes = [o.segments() for o in dynamic if isinstance(o, Box)]
    static = sensor.segments[sensor._active_ids]
    seg = np.vstack([static, *boxes]) if boxes else static
    ranges, hits = raycast((at.x_m, at.y_m), at.yaw_rad, sensor.angles_rad, seg,
                           max_range_m=sensor.max_range_m,
                           circles=np.array(circles) if circles else None, return_hits=True)
    n = len(sensor._active_ids)
    mapped = np.where((hits >= 0) & (hits < n), sensor._active_ids[np.clip(hits, 0, n - 1)],
                      hits)
    return ranges, np.where(hits >= n, -1000 - (hits - n), mapped)


@settings(max_examples=120, deadline=None)
@given(segs=st.lists(segment, min_size=1, max_size=25), x=st.floats(-6, 6),
       y=st.floats(-6, 6), yaw=st.floats(-math.pi, math.pi),
       fov=st.sampled_from([math.pi, 2 * math.pi, 1.0]) | st.floats(0.3, 2 * math.pi),
       beams=st.sampled_from([181, 2, 37]), dynamic=st.lists(circle | box, max_size=4),
       mount=st.sampled_from([Pose(), FRONT, REAR]))
def test_the_compiled_cast_equals_the_numpy_reference(segs, x, y, yaw, fov, beams, dynamic,
                                                      mount):
    sensor = SimulatedLaserSensor(segments=np.array(segs), beams=beams, fov_rad=fov,
                                  max_range_m=10.0, mount=mount, cell_m=1.5)
    pose = Pose(x, y, yaw)
    ranges, hits = sensor.ranges_at(pose, dynamic=dynamic, return_hits=True)
    ref_ranges, ref_hits = _reference(sensor, pose, dynamic)
    np.testing.assert_array_equal(ranges, ref_ranges)  # the very floats
    np.testing.assert_array_equal(hits, ref_hits)


@pytest.fixture(scope="module")
def building():
    from executive.spatialdb import load_building

    return load_building(ROOT / "buildings" / "robobench")


def _lasers(building, level: int, **options) -> tuple[SimulatedLaserSensor, ...]:
    return tuple(SimulatedLaserSensor(building=building, level=level, beams=181, seed=seed,
                                      mount=mount, **options)
                 for seed, mount in ((11, FRONT), (12, REAR)))


def test_a_robots_two_lasers_share_the_floor_geometry(building):
    front, rear = _lasers(building, 1)
    assert front._static is rear._static and front.angles_rad is rear.angles_rad
    door = int(next(d for d in front.door_numbers if d >= 0))
    front.set_open_doors([door])
    assert front._static is not rear._static  # only sensors with the same doors share
    rear.set_open_doors([door])
    assert front._static is rear._static


def test_scan_many_is_one_scan_at_per_laser(building):
    """Same ranges, the same noise draws from each laser's own RNG, in the same order."""
    options = {"noise_std_m": 0.01, "dropout_prob": 0.02, "max_range_prob": 0.01}
    together, apart = _lasers(building, 0, **options), _lasers(building, 0, **options)
    sample = SimulatedLaserSensor(building=building, level=0)
    from plugins.sensors.simulated_laser import _sample_poses

    poses = _sample_poses(sample, building, 0)[:12]
    odometry = Pose(1.0, 2.0, 0.5)
    for k, pose in enumerate(poses):
        dynamic = [Circle(pose.x_m + 1.5, pose.y_m + 0.2), Box(pose.x_m - 2.0, pose.y_m)]
        many = scan_many(together, pose, k / 16.0, dynamic=dynamic, odometry=odometry)
        one = [s.scan_at(pose, k / 16.0, dynamic=dynamic) for s in apart]
        for a, b in zip(many, one, strict=True):
            np.testing.assert_array_equal(a.ranges_m, b.ranges_m)
            assert (a.sensor, a.sensor_pose, a.stamp_s) == (b.sensor, b.sensor_pose, b.stamp_s)
            assert a.odometry == odometry and a.reference_pose == pose


def test_scan_many_casts_lasers_on_different_geometry_apart(building):
    front, _ = _lasers(building, 0)
    _, rear = _lasers(building, 1)
    pose = Pose(3.0, 3.0, 0.0)
    got = scan_many([front, rear], pose, 0.0, dynamic=[])
    np.testing.assert_array_equal(got[0].ranges_m, front.ranges_at(pose, dynamic=[]))
    np.testing.assert_array_equal(got[1].ranges_m, rear.ranges_at(pose, dynamic=[]))

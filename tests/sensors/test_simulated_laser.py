"""The simulated laser: raycasting core, spatial index, dynamic objects, doors, noise."""

from __future__ import annotations

import math
from importlib.metadata import entry_points

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from executive.datatypes import Pose, Scan
from executive.errors import ConfigError
from executive.pluginmanager import make_catalog
from plugins.sensors.simulated_laser import (
    Box,
    Circle,
    SegmentGrid,
    SimulatedLaserSensor,
    beam_angles,
    benchmark_scans_per_s,
    raycast,
)

ROOM = np.array([[-5, -5, 5, -5], [5, -5, 5, 5], [5, 5, -5, 5], [-5, 5, -5, -5]], dtype=float)


def test_registered_through_its_entry_point():
    eps = {ep.name: ep.value for ep in entry_points(group="ariadne")}
    assert eps["simulated_laser"] == "plugins.sensors.simulated_laser"
    catalog = make_catalog([("simulated_laser", "plugins.sensors.simulated_laser")],
                           load_entry_points=False)
    assert catalog.get("sensor", "simulated_laser") is SimulatedLaserSensor


def test_default_beams_cover_180_degrees():
    sensor = SimulatedLaserSensor(segments=ROOM)
    meta = sensor.metadata
    assert meta.beams == 361
    assert meta.fov_rad == pytest.approx(math.pi)
    assert meta.angular_resolution_rad == pytest.approx(math.radians(0.5))
    assert sensor.angles_rad[0] == pytest.approx(-math.pi / 2)
    assert sensor.angles_rad[-1] == pytest.approx(math.pi / 2)


def test_ranges_to_the_walls_of_a_square_room():
    sensor = SimulatedLaserSensor(segments=ROOM)
    scan = sensor.scan_at(Pose(1.0, 2.0, 0.0), 0.5)
    r = scan.ranges_m
    assert scan.stamp_s == 0.5
    assert r[180] == pytest.approx(4.0)  # straight ahead to x = 5
    assert r[0] == pytest.approx(7.0)  # right, to y = -5
    assert r[360] == pytest.approx(3.0)  # left, to y = 5
    k = 270  # 45 degrees to the left: whichever wall comes first
    a = sensor.angles_rad[k]
    expected = min(4.0 / math.cos(a), 3.0 / math.sin(a))
    assert r[k] == pytest.approx(expected)


def test_mounting_pose_shifts_and_turns_the_sensor():
    mount = Pose(0.5, 0.0, math.pi / 2)
    sensor = SimulatedLaserSensor(segments=ROOM, mount=mount)
    scan = sensor.scan_at(Pose(0.0, 0.0, 0.0), 0.0)
    assert scan.sensor_pose == mount
    assert scan.ranges_m[180] == pytest.approx(5.0)  # now looking along +y
    assert scan.ranges_m[0] == pytest.approx(4.5)  # right of the sensor = +x, from x = 0.5


def test_beyond_max_range_is_inf():
    sensor = SimulatedLaserSensor(segments=ROOM, max_range_m=4.5)
    r = sensor.scan_at(Pose(0.0, 0.0, 0.0), 0.0).ranges_m
    assert math.isinf(r[180])  # the wall 5 m ahead is beyond 4.5 m
    k = 90  # 45 degrees to the right: the wall at 5 / cos(45) = 7.07 m, beyond range too
    assert math.isinf(r[k])
    sensor = SimulatedLaserSensor(segments=ROOM, max_range_m=5.5)
    assert sensor.scan_at(Pose(0.0, 0.0, 0.0), 0.0).ranges_m[180] == pytest.approx(5.0)


def test_circles_and_boxes_block_beams():
    sensor = SimulatedLaserSensor(segments=ROOM)
    pose = Pose(0.0, 0.0, 0.0)
    r = sensor.scan_at(pose, 0.0, dynamic=[Circle(2.0, 0.0, 0.25)]).ranges_m
    assert r[180] == pytest.approx(1.75)
    r = sensor.scan_at(pose, 0.0, dynamic=[Box(3.0, 0.0, 1.0, 0.6)]).ranges_m
    assert r[180] == pytest.approx(2.5)
    # Objects given to the constructor are used when scan_at gets none.
    sensor = SimulatedLaserSensor(segments=ROOM, dynamic=[Circle(2.0, 0.0, 0.25)])
    assert sensor.scan_at(pose, 0.0).ranges_m[180] == pytest.approx(1.75)
    assert sensor.scan_at(pose, 0.0, dynamic=()).ranges_m[180] == pytest.approx(5.0)


def test_open_door_leaves_let_beams_through():
    # A door leaf (kind 2 = DOOR) across the corridor at x = 2, number 7, a wall behind at 5.
    segs = np.vstack([ROOM, [[2.0, -1.0, 2.0, 1.0]]])
    kinds = np.array([0, 0, 0, 0, 2])
    doors = np.array([-1, -1, -1, -1, 7])
    sensor = SimulatedLaserSensor(segments=segs, kinds=kinds, door_numbers=doors)
    pose = Pose(0.0, 0.0, 0.0)
    assert sensor.scan_at(pose, 0.0).ranges_m[180] == pytest.approx(2.0)
    sensor.set_open_doors({7})
    assert sensor.scan_at(pose, 0.0).ranges_m[180] == pytest.approx(5.0)
    sensor.set_open_doors(())
    assert sensor.scan_at(pose, 0.0).ranges_m[180] == pytest.approx(2.0)


def test_noise_dropouts_and_max_range_returns_are_seeded():
    def make(seed: int) -> SimulatedLaserSensor:
        return SimulatedLaserSensor(segments=ROOM, noise_std_m=0.02, dropout_prob=0.1,
                                    max_range_prob=0.05, seed=seed)

    a = make(3).scan_at(Pose(), 0.0).ranges_m
    b = make(3).scan_at(Pose(), 0.0).ranges_m
    c = make(4).scan_at(Pose(), 0.0).ranges_m
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c, equal_nan=True)
    assert 10 < np.isnan(a).sum() < 80
    assert np.isinf(a).sum() > 3
    clean = SimulatedLaserSensor(segments=ROOM).scan_at(Pose(), 0.0).ranges_m
    ok = np.isfinite(a)
    err = a[ok] - clean[ok]
    assert 0.01 < err.std() < 0.03
    assert abs(err.mean()) < 0.006


def test_scans_from_a_callable_and_from_an_iterable():
    poses = [Pose(0.0, 0.0, 0.0), Pose(1.0, 0.0, 0.0)]
    sensor = SimulatedLaserSensor(segments=ROOM, pose_fn=poses, rate_hz=10.0)
    scans = list(sensor.scans())
    assert [s.stamp_s for s in scans] == [0.0, 0.1]
    assert scans[1].ranges_m[180] == pytest.approx(4.0)
    assert all(isinstance(s, Scan) for s in scans)
    sensor = SimulatedLaserSensor(segments=ROOM, pose_fn=lambda t: Pose(t, 0.0, 0.0),
                                  count=3, rate_hz=2.0)
    ranges = [s.ranges_m[180] for s in sensor.scans()]
    assert ranges == pytest.approx([5.0, 4.5, 4.0])
    stamped = SimulatedLaserSensor(segments=ROOM, pose_fn=[(7.5, Pose())])
    assert [s.stamp_s for s in stamped.scans()] == [7.5]


@pytest.mark.parametrize(
    "options",
    [{"beams": 1}, {"fov_rad": 0.0}, {"max_range_m": -1.0}, {"dropout_prob": 1.5}],
)
def test_bad_options_are_config_errors(options):
    with pytest.raises(ConfigError):
        SimulatedLaserSensor(segments=ROOM, **options)


segment = st.tuples(*[st.floats(-20, 20, allow_nan=False)] * 4)


@settings(max_examples=60, deadline=None)
@given(
    segs=st.lists(segment, min_size=1, max_size=30),
    x=st.floats(-10, 10),
    y=st.floats(-10, 10),
    yaw=st.floats(-math.pi, math.pi),
    fov=st.floats(0.5, 2 * math.pi),
)
def test_indexed_raycast_equals_brute_force(segs, x, y, yaw, fov):
    seg = np.array(segs)
    angles = beam_angles(181, fov)
    grid = SegmentGrid(seg, cell_m=1.5)
    fast = raycast((x, y), yaw, angles, seg, max_range_m=12.0, candidates=grid.near(x, y, 12.0))
    # Brute force: every beam against every segment, no angular culling.
    d = np.stack([np.cos(angles + yaw), np.sin(angles + yaw)], axis=1)
    p = seg[:, :2] - [x, y]
    e = seg[:, 2:] - seg[:, :2]
    den = d[:, None, 0] * e[None, :, 1] - d[:, None, 1] * e[None, :, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (p[None, :, 0] * e[None, :, 1] - p[None, :, 1] * e[None, :, 0]) / den
        u = (p[None, :, 0] * d[:, None, 1] - p[None, :, 1] * d[:, None, 0]) / den
    ok = (np.abs(den) > 1e-12) & (u >= -1e-9) & (u <= 1 + 1e-9) & (t > 1e-6)
    brute = np.where(ok, t, np.inf).min(axis=1)
    brute[brute > 12.0] = np.inf
    both = np.isfinite(fast) & np.isfinite(brute)
    np.testing.assert_allclose(fast[both], brute[both], rtol=1e-7, atol=1e-7)
    # Beams grazing an end point may differ in whether they hit; anything else must agree.
    assert (np.isfinite(fast) != np.isfinite(brute)).sum() <= 2


def test_the_grid_returns_only_nearby_segments():
    segs = np.array([[0, 0, 1, 0], [100, 100, 101, 100], [5, 5, 5, 6]], dtype=float)
    grid = SegmentGrid(segs, cell_m=2.0)
    assert grid.near(0.0, 0.0, 3.0).tolist() == [0]
    assert sorted(grid.near(3.0, 3.0, 4.0).tolist()) == [0, 2]
    assert grid.near(100.0, 100.0, 1.0).tolist() == [1]


def test_a_generated_building_is_scanned_and_timed():
    from executive.spatialdb import floor_geometry, generate_building

    building = generate_building(corridors=3, wall_elements=60, levels=1, seed=2)
    geo = floor_geometry(building, 0)
    sensor = SimulatedLaserSensor(building=building, level=0)
    assert len(sensor.segments) == int(geo.obstacles().sum())
    outline = np.asarray(geo.corridor_outlines[0])
    centre = outline.mean(axis=0)
    scan = sensor.scan_at(Pose(float(centre[0]), float(centre[1]), 0.0), 0.0)
    assert np.isfinite(scan.ranges_m).sum() > 100
    assert benchmark_scans_per_s(building=building, scans=50) > 0.0

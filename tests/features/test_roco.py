"""ROCO: corridor width and orientations, landmarks, obstacles, degenerate input, streams."""

from __future__ import annotations

import math
from importlib.metadata import entry_points

import numpy as np
import pytest
from feature_scenes import angle_error_deg, corridor_segments, points_scan, scan_of
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from executive.datatypes import Features, LandmarkType, ObstacleClass, Pose, ZoneState
from executive.errors import ConfigError
from executive.pluginmanager import make_catalog
from plugins.features.roco import RocoExtractor, RocoOptions
from plugins.sensors.simulated_laser import Box, Circle


def test_registered_through_its_entry_point():
    eps = {ep.name: ep.value for ep in entry_points(group="ariadne")}
    assert eps["roco"] == "plugins.features.roco"
    catalog = make_catalog([("roco", "plugins.features.roco")], load_entry_points=False)
    assert catalog.get("feature_extractor", "roco") is RocoExtractor


@pytest.mark.parametrize("width", [1.6, 2.06, 3.0])
@pytest.mark.parametrize("yaw_deg", [0.0, 20.0, -35.0])
def test_width_and_orientations_in_a_straight_corridor(width, yaw_deg):
    yaw = math.radians(yaw_deg)
    f = RocoExtractor().extract(scan_of(corridor_segments(width), Pose(0.0, 0.1, yaw),
                                        noise_std_m=0.02, seed=1))
    assert f.corridor, f.reason
    assert f.width_m == pytest.approx(width, abs=0.02)
    # The walls run along world x: in the robot frame they lie at -yaw.
    assert angle_error_deg(f.wall_orientation_rad, -yaw) < 0.3
    assert f.robot_orientation_rad == pytest.approx(-f.wall_orientation_rad)
    assert -math.pi / 2 < f.wall_orientation_rad <= math.pi / 2
    assert f.quality_m > 3.0
    assert f.left_wall_m + f.right_wall_m == pytest.approx(width, abs=0.03)


def test_sign_conventions_follow_rep_103():
    # Robot turned 20 degrees to the right of the corridor axis: the walls run off to its left.
    f = RocoExtractor().extract(scan_of(corridor_segments(2.0), Pose(0.0, 0.0, math.radians(-20))))
    assert math.degrees(f.wall_orientation_rad) == pytest.approx(20.0, abs=0.2)
    assert math.degrees(f.robot_orientation_rad) == pytest.approx(-20.0, abs=0.2)
    # Centred and turned right, the corridor centre ahead is to the left: steer left.
    assert f.navigation_orientation_rad > 0.0


def test_navigation_points_to_the_centre_and_keep_right_target_is_half_a_metre_off():
    # Heading along the corridor, 0.5 m left of the centre line of a 2 m corridor.
    f = RocoExtractor().extract(scan_of(corridor_segments(2.0), Pose(0.0, 0.5, 0.0)))
    assert f.corridor
    assert f.left_wall_m == pytest.approx(0.5, abs=0.01)
    assert f.right_wall_m == pytest.approx(1.5, abs=0.01)
    assert f.navigation_orientation_rad < 0.0  # steer right, to the centre
    x, y = f.keep_right_target
    assert y == pytest.approx(-1.5 + 0.5, abs=0.02)
    assert x > 3.0
    left = RocoExtractor(keep_side="left", keep_distance_m=0.3).extract(
        scan_of(corridor_segments(2.0), Pose(0.0, 0.5, 0.0)))
    assert left.keep_right_target[1] == pytest.approx(0.5 - 0.3, abs=0.02)


@settings(max_examples=40, deadline=None)
@given(
    width=st.floats(1.2, 4.0),
    yaw_deg=st.floats(-40.0, 40.0),
    offset=st.floats(-0.8, 0.8),
    noise=st.floats(0.0, 0.03),
    seed=st.integers(0, 1000),
)
def test_property_random_straight_corridors(width, yaw_deg, offset, noise, seed):
    lateral = offset * (width / 2.0 - 0.3)
    scan = scan_of(corridor_segments(width), Pose(0.0, lateral, math.radians(yaw_deg)),
                   noise_std_m=noise, seed=seed)
    f = RocoExtractor().extract(scan)
    assert f.corridor, f.reason
    assert f.width_m == pytest.approx(width, abs=0.04)
    assert angle_error_deg(f.wall_orientation_rad, math.radians(-yaw_deg)) < 0.6


@settings(max_examples=150, deadline=None)
@given(
    data=hnp.arrays(np.float64, st.integers(0, 400),
                    elements=st.floats(allow_nan=True, allow_infinity=True, width=64)),
    split=st.integers(0, 400),
)
def test_property_never_raises_on_random_arrays(data, split):
    half = len(data) // 2
    x, y = data[:half], data[half : 2 * half]
    f = RocoExtractor().extract_xy(x, y)
    assert isinstance(f, Features)
    assert f.corridor or f.reason
    prev = Features(stamp_s=0.0, extractor="roco", corridor=True, wall_orientation_rad=0.3)
    assert isinstance(RocoExtractor().extract_xy(x, y, previous=prev), Features)
    assert isinstance(RocoExtractor(options=RocoOptions.core()).extract_xy(data, data), Features)


@pytest.mark.parametrize(
    ("x", "y", "words"),
    [
        (np.zeros(0), np.zeros(0), "empty"),
        (np.full(361, np.nan), np.full(361, np.nan), "no valid points"),
        (np.array([1.0, 2.0, 3.0]), np.array([1.0, -1.0, 1.0]), "too few"),
        (np.linspace(0.5, 8, 200), np.full(200, 1.0), "no parallel walls"),
    ],
)
def test_degenerate_input_says_no_corridor(x, y, words):
    f = RocoExtractor().extract(points_scan(x, y))
    assert not f.corridor
    assert words in f.reason
    assert math.isnan(f.width_m)


def test_all_max_range_scan_is_no_corridor():
    f = RocoExtractor().extract(scan_of(np.zeros((0, 4)), Pose()))
    assert not f.corridor and f.reason == "no valid points"


def test_open_hall_is_no_corridor():
    # A 14 m x 14 m hall: walls farther apart than any corridor.
    h = 7.0
    hall = np.array([[-h, -h, h, -h], [h, -h, h, h], [h, h, -h, h], [-h, h, -h, -h]])
    f = RocoExtractor().extract(scan_of(hall, Pose(), noise_std_m=0.02))
    assert not f.corridor


def test_perpendicular_walls_without_a_previous_orientation_are_not_guessed():
    # The robot faces across a corridor (walls 65 and 80 degrees off its heading).
    for yaw_deg in (65.0, 80.0):
        f = RocoExtractor().extract(scan_of(corridor_segments(2.0, start_m=-20, length_m=20),
                                            Pose(0.0, 0.0, math.radians(yaw_deg))))
        assert not f.corridor
        assert f.reason


def test_a_junction_does_not_flip_the_orientation_on_a_stream():
    # A 2 m corridor along x crossed by a 2 m corridor along y at x = 4.
    segs = np.array([
        [-5, 1, 3, 1], [5, 1, 30, 1], [-5, -1, 3, -1], [5, -1, 30, -1],
        [3, 1, 3, 20], [5, 1, 5, 20], [3, -1, 3, -20], [5, -1, 5, -20],
    ], dtype=float)
    extractor = RocoExtractor()
    previous = None
    for x0 in np.linspace(0.0, 3.5, 8):
        f = extractor.extract(scan_of(segs, Pose(float(x0), 0.0, 0.05), noise_std_m=0.01),
                              previous=previous)
        if f.corridor:
            assert angle_error_deg(f.wall_orientation_rad, -0.05) < 1.0
            previous = f
        else:
            assert f.reason
    assert previous is not None


def test_door_niche_and_protrusion_are_found_with_positions_within_10_cm():
    h = 1.0
    segs = np.array([
        [-5, h, 4, h], [4, h, 4, h + 0.12], [4, h + 0.12, 5, h + 0.12], [5, h + 0.12, 5, h],
        [5, h, 30, h],
        [-5, -h, 3, -h], [3, -h, 3, -h + 0.25], [3, -h + 0.25, 3.6, -h + 0.25],
        [3.6, -h + 0.25, 3.6, -h], [3.6, -h, 30, -h],
    ])
    f = RocoExtractor().extract(scan_of(segs, Pose(0.0, 0.0, 0.0), noise_std_m=0.01))
    assert f.corridor
    kinds = {(lm.type, lm.side): lm for lm in f.landmarks}
    door = kinds[(LandmarkType.DOOR, "left")]
    assert door.x_m == pytest.approx(4.5, abs=0.1)
    assert door.extent_m == pytest.approx(1.0, abs=0.15)
    bump = kinds[(LandmarkType.PROTRUSION, "right")]
    assert bump.x_m == pytest.approx(3.3, abs=0.1)
    assert bump.depth_m == pytest.approx(0.25, abs=0.04)


def test_end_of_corridor():
    f = RocoExtractor().extract(scan_of(corridor_segments(2.0, length_m=8.0, end_wall=True),
                                        Pose(0.0, 0.2, 0.1), noise_std_m=0.01))
    assert f.corridor
    ends = [lm for lm in f.landmarks if lm.type is LandmarkType.END_OF_CORRIDOR]
    assert len(ends) == 1
    world = Pose(0.0, 0.2, 0.1).compose(Pose(ends[0].x_m, ends[0].y_m))
    assert world.x_m == pytest.approx(8.0, abs=0.1)
    assert not f.obstacles  # the end wall is not an obstacle


@pytest.mark.parametrize(
    ("obj", "cls"),
    [
        (Circle(3.0, 0.3, 0.22), ObstacleClass.PERSON),
        (Box(4.0, -0.2, 0.9, 0.7), ObstacleClass.ROBOT),
    ],
)
def test_obstacles_get_a_class_and_an_alternate_orientation(obj, cls):
    f = RocoExtractor().extract(scan_of(corridor_segments(2.5), Pose(), noise_std_m=0.01,
                                        dynamic=(obj,)))
    assert f.corridor
    assert len(f.obstacles) == 1
    ob = f.obstacles[0]
    assert ob.cls is cls
    assert ob.x_m == pytest.approx(obj.x_m, abs=0.45)
    # The wider gap is on the other side of the obstacle's offset.
    assert np.sign(ob.alternate_orientation_rad) == -np.sign(obj.y_m)
    # the free widths beside it, to the walls at y = -1.25 and +1.25 (its points' extent
    # across the corridor: what a robot needs to pass it)
    half = obj.radius_m if isinstance(obj, Circle) else obj.width_m / 2.0
    assert ob.right_gap_m == pytest.approx(obj.y_m - half + 1.25, abs=0.06)
    assert ob.left_gap_m == pytest.approx(1.25 - obj.y_m - half, abs=0.06)


def test_previous_orientation_seeds_the_frame():
    scan = scan_of(corridor_segments(2.0), Pose(0.0, 0.0, math.radians(30)), noise_std_m=0.02)
    prev = RocoExtractor().extract(scan)
    again = RocoExtractor().extract(scan, previous=prev)
    assert again.corridor
    assert angle_error_deg(again.wall_orientation_rad, prev.wall_orientation_rad) < 0.05


def test_the_papers_core_alone_works_and_the_refinements_help():
    scan = scan_of(corridor_segments(2.0), Pose(0.0, 0.2, math.radians(25)), noise_std_m=0.02,
                   seed=5)
    core = RocoExtractor(options=RocoOptions.core()).extract(scan)
    full = RocoExtractor().extract(scan)
    assert core.corridor and full.corridor
    truth = math.radians(-25)
    assert angle_error_deg(core.wall_orientation_rad, truth) < 3.0
    assert angle_error_deg(full.wall_orientation_rad, truth) <= angle_error_deg(
        core.wall_orientation_rad, truth) + 0.05


def test_unknown_option_is_a_config_error():
    with pytest.raises(ConfigError, match="unknown roco option 'bins'"):
        RocoExtractor(bins=3)
    with pytest.raises(ConfigError):
        RocoExtractor(keep_side="middle")


def test_batch_api_matches_the_single_scan_api():
    poses = [Pose(0.0, 0.1, math.radians(a)) for a in (-20.0, 0.0, 15.0, 30.0)]
    scans = [scan_of(corridor_segments(2.0), p, noise_std_m=0.02, seed=i)
             for i, p in enumerate(poses)]
    extractor = RocoExtractor()
    xs = np.stack([s.x_m for s in scans])
    ys = np.stack([s.y_m for s in scans])
    batch = extractor.extract_batch(xs, ys, stamps_s=[1.0, 2.0, 3.0, 4.0])
    assert [f.stamp_s for f in batch] == [1.0, 2.0, 3.0, 4.0]
    for f, scan in zip(batch, scans, strict=True):
        one = extractor.extract(scan)
        assert f.corridor and one.corridor
        assert f.wall_orientation_rad == one.wall_orientation_rad
        assert f.width_m == one.width_m
    # On a stream each row seeds the next (a 70 degree turn is then refused, not guessed).
    turned = scan_of(corridor_segments(2.0), Pose(0.0, 0.0, math.radians(-40)), seed=9)
    stream = extractor.extract_batch(np.stack([xs[3], turned.x_m]),
                                     np.stack([ys[3], turned.y_m]), stream=True)
    assert stream[0].corridor and not stream[1].corridor
    assert stream[1].reason
    assert extractor.extract_batch(turned.x_m[None], turned.y_m[None])[0].corridor
    with pytest.raises(ConfigError):
        extractor.extract_batch(xs[0], ys[0])


def test_a_niche_close_by_does_not_pose_as_the_wall():
    # 1.6 m corridor; a 1.8 m niche 0.4 m deep right beside the robot fills more bins of
    # the right list than the far, sparsely hit wall: the wall check keeps the real wall.
    h = 0.8
    segs = np.array([
        [-5, h, 12, h],
        [-5, -h, 0.8, -h], [0.8, -h, 0.8, -h - 0.4], [0.8, -h - 0.4, 2.6, -h - 0.4],
        [2.6, -h - 0.4, 2.6, -h], [2.6, -h, 12, -h], [12, -h, 12, h],
    ])
    scan = scan_of(segs, Pose(0.0, 0.15, 0.03), noise_std_m=0.01, seed=2)
    f = RocoExtractor().extract(scan)
    assert f.corridor, f.reason
    assert f.width_m == pytest.approx(1.6, abs=0.03)
    niches = [lm for lm in f.landmarks if lm.type is LandmarkType.NICHE]
    assert len(niches) == 1 and niches[0].side == "right"


def test_a_robot_standing_by_the_wall_is_not_a_bump():
    box = Box(5.0, -0.55, 0.9, 0.7)  # its long side 0.1 m off the right wall of a 2.5 m corridor
    scan = scan_of(corridor_segments(2.5), Pose(0.0, 0.3, 0.0), noise_std_m=0.01,
                   dynamic=(box,))
    f = RocoExtractor().extract(scan)
    assert f.corridor
    bumps = [lm for lm in f.landmarks
             if lm.type in (LandmarkType.PROTRUSION, LandmarkType.FIRE_EXTINGUISHER)]
    assert not bumps


def test_kernels_warm_up_and_agree_with_a_fresh_extractor():
    from plugins.features.roco_jit import warm_up

    warm_up()
    scan = scan_of(corridor_segments(2.0), Pose(0.0, 0.0, 0.2), noise_std_m=0.01)
    a, b = RocoExtractor().extract(scan), RocoExtractor().extract(scan)
    assert a == b


def _wall_points(*parts: tuple[float, float, float, float]) -> tuple[np.ndarray, np.ndarray]:
    """Robot-frame points along x from ``(u0, u1, step, v)`` stretches, in the given order."""
    us = [np.arange(u0, u1, step) for u0, u1, step, _ in parts]
    vs = [np.full(u.size, v) for u, (_, _, _, v) in zip(us, parts, strict=True)]
    return np.concatenate(us), np.concatenate(vs)


def test_walls_seen_one_at_a_time_far_ahead_still_span_the_corridor():
    # A 2 m corridor: beside the robot a door recess (left) and a protrusion (right) take
    # the bins where both lists are filled; beyond, the protrusion's shadow and grazing
    # angles leave one wall per bin (left and right points 0.25 m apart, never in one bin).
    xr, yr = _wall_points((0.0, 1.2, 0.03, -0.67), (1.2, 1.8, 0.03, -0.42),
                          (3.05, 8.1, 0.5, -0.67))
    xl, yl = _wall_points((0.0, 0.4, 0.03, 1.33), (0.4, 1.4, 0.03, 1.45),
                          (1.4, 3.0, 0.03, 1.33), (3.25, 8.3, 0.5, 1.33))
    scan = points_scan(np.concatenate([xr, xl[::-1]]), np.concatenate([yr, yl[::-1]]))
    f = RocoExtractor().extract(scan)
    assert f.corridor, f.reason  # was "y-span 0.30 m too short"
    assert f.width_m == pytest.approx(2.0, abs=0.01)
    assert f.quality_m > 7.0
    assert abs(f.wall_orientation_rad) < math.radians(0.1)
    found = {(lm.type, lm.side): lm.x_m for lm in f.landmarks}
    assert found[(LandmarkType.DOOR, "left")] == pytest.approx(0.9, abs=0.1)
    assert found[(LandmarkType.PROTRUSION, "right")] == pytest.approx(1.5, abs=0.1)
    # Without the fit (the paper's core) the span stays what the paired bins give.
    assert not RocoExtractor(options=RocoOptions.core()).extract(scan).corridor


@pytest.mark.parametrize("noise_u", [0.3, 0.4, 0.95])
def test_a_noise_point_beside_an_extinguisher_does_not_stretch_it(noise_u):
    # A 0.25 m x 0.12 m extinguisher on the left wall at x 0.5-0.75 (its shadow on the wall
    # ends at 0.85); one wall point 7 cm off the wall nearby (2 sigma of 3 cm range noise).
    xr, yr = _wall_points((-0.5, 8.0, 0.03, -1.0))
    xl, yl = _wall_points((-0.5, 0.5, 0.03, 1.0), (0.5, 0.76, 0.02, 0.88),
                          (0.86, 8.0, 0.03, 1.0))
    yl[np.argmin(np.abs(xl - noise_u))] = 0.93
    scan = points_scan(np.concatenate([xr, xl[::-1]]), np.concatenate([yr, yl[::-1]]))
    f = RocoExtractor().extract(scan)
    assert f.corridor, f.reason
    (lm,) = f.landmarks
    assert lm.type is LandmarkType.FIRE_EXTINGUISHER  # was a 0.45 m protrusion
    assert lm.side == "left"
    assert lm.x_m == pytest.approx(0.625, abs=0.02)
    assert lm.extent_m == pytest.approx(0.25, abs=0.02)


def test_a_jump_from_the_previous_orientation_is_no_corridor_with_its_size():
    scan = scan_of(corridor_segments(2.0), Pose(0.0, 0.0, 0.0), noise_std_m=0.01)
    extractor = RocoExtractor(max_jump_rad=math.radians(5.0))
    prev = extractor.extract(scan_of(corridor_segments(2.0), Pose(0.0, 0.0, 0.15)))
    assert prev.corridor
    f = extractor.extract(scan, previous=prev)
    assert not f.corridor
    assert f.reason == "orientation jumped 9 deg from the previous scan (junction or room)"
    assert extractor.extract(scan, previous=extractor.extract(scan)).corridor


@pytest.mark.parametrize(("distance", "zone"), [
    (0.45, ZoneState.PROTECTION), (1.2, ZoneState.WARNING), (4.0, ZoneState.FREE),
])
def test_an_obstacle_implies_the_zone_of_its_distance(distance, zone):
    person = Circle(distance + 0.2, 0.0, 0.2)  # nearest point ``distance`` ahead
    f = RocoExtractor().extract(scan_of(corridor_segments(2.5), Pose(), dynamic=(person,)))
    assert f.corridor, f.reason
    (ob,) = f.obstacles
    assert ob.implied_zone is zone
    assert ob.cls is ObstacleClass.PERSON

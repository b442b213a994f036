"""Zone model and checks: shapes, speed switching, verdict rules, both check paths agree."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from executive.datalayer import (
    BeamGeometry,
    Zone,
    ZoneSet,
    ZoneShape,
    default_zones,
    polar_to_xy,
)
from executive.datatypes import Pose, ZoneState

ANGLES = np.linspace(-math.pi / 2, math.pi / 2, 361)
P, W = ZoneState.PROTECTION, ZoneState.WARNING


def semicircle(name: str, radius_m: float, state: ZoneState = P, **kw: float) -> Zone:
    return Zone(name=name, state=state, shape=ZoneShape.SEMICIRCLE, radius_m=radius_m, **kw)


def rectangle(name: str, box: tuple[float, float, float, float], state: ZoneState = P,
              **kw: float) -> Zone:
    x0, x1, y0, y1 = box
    return Zone(name=name, state=state, shape=ZoneShape.RECTANGLE, x_min_m=x0, x_max_m=x1,
                y_min_m=y0, y_max_m=y1, **kw)


def test_semicircle_contains_only_the_front_half() -> None:
    zone = semicircle("z", 1.0)
    x = np.array([0.5, 0.99, -0.1, 0.0, 1.01, math.nan])
    y = np.array([0.5, 0.0, 0.0, 0.99, 0.0, 0.0])
    assert zone.contains(x, y).tolist() == [True, True, False, True, False, False]


def test_turned_semicircle_faces_its_heading() -> None:
    zone = semicircle("rear", 1.0, heading_rad=math.pi, centre_x_m=-0.2)
    assert zone.contains(np.array([-0.5, 0.1]), np.array([0.0, 0.0])).tolist() == [True, False]


def test_rectangle_bounds_are_inclusive() -> None:
    zone = rectangle("r", (0.0, 1.0, -0.5, 0.5))
    x = np.array([0.0, 1.0, 1.0001, 0.5])
    y = np.array([0.5, -0.5, 0.0, 0.5001])
    assert zone.contains(x, y).tolist() == [True, True, False, False]


def test_invalid_zones_are_rejected() -> None:
    with pytest.raises(ValueError):
        semicircle("z", 0.0)
    with pytest.raises(ValueError):
        rectangle("r", (1.0, 0.0, 0.0, 1.0))
    with pytest.raises(ValueError):
        ZoneSet([semicircle("a", 1.0), semicircle("a", 2.0)])


def test_free_scan_gets_the_free_speed_limit() -> None:
    zones = ZoneSet([semicircle("p", 0.5)], free_speed_limit_mps=1.3)
    x, y = polar_to_xy(np.full(361, 3.0), ANGLES)
    verdict = zones.check_points(x, y, stamp_s=4.0)
    assert verdict.state is ZoneState.FREE and verdict.zone is None
    assert verdict.speed_limit_mps == 1.3 and verdict.cluster_length_m == 0.0
    assert verdict.nearest_m == pytest.approx(3.0) and verdict.valid_beams == 361
    assert verdict.stamp_s == 4.0


def test_protection_beats_warning_and_limit_is_the_lowest() -> None:
    zones = ZoneSet([
        semicircle("warn", 2.0, W, speed_limit_mps=0.3),
        semicircle("stop", 0.5, P, speed_limit_mps=0.0),
    ])
    ranges = np.full(361, 5.0)
    ranges[170:191] = 1.0  # an object at 1 m: only the warning zone
    x, y = polar_to_xy(ranges, ANGLES)
    verdict = zones.check_points(x, y)
    assert (verdict.state, verdict.zone, verdict.speed_limit_mps) == (W, "warn", 0.3)
    ranges[180] = 0.4  # one return inside the protection field too
    x, y = polar_to_xy(ranges, ANGLES)
    verdict = zones.check_points(x, y)
    assert (verdict.state, verdict.zone, verdict.speed_limit_mps) == (P, "stop", 0.0)
    assert verdict.nearest_m == pytest.approx(0.4)


def test_cluster_length_is_the_extent_of_the_violating_points() -> None:
    zones = ZoneSet([semicircle("warn", 2.0, W)])
    ranges = np.full(361, 5.0)
    ranges[170:191] = 1.0  # beams -5 deg .. +5 deg at 1 m
    x, y = polar_to_xy(ranges, ANGLES)
    verdict = zones.check_points(x, y)
    assert verdict.cluster_length_m == pytest.approx(2 * math.sin(math.radians(5)), rel=1e-9)


def test_speed_switches_to_the_longer_field() -> None:
    zones = ZoneSet([
        semicircle("slow", 0.5, max_speed_mps=0.6),
        rectangle("fast", (0.0, 1.5, -0.4, 0.4), min_speed_mps=0.6),
    ])
    ranges = np.full(361, 5.0)
    ranges[180] = 1.0  # 1 m straight ahead
    x, y = polar_to_xy(ranges, ANGLES)
    assert zones.check_points(x, y, speed_mps=0.3).state is ZoneState.FREE
    fast = zones.check_points(x, y, speed_mps=0.9)
    assert (fast.state, fast.zone) == (P, "fast")
    assert zones.active_indices(0.6) == (0, 1)  # both ends inclusive
    assert zones.active_indices(-1.0) == (0,)


def test_default_zones_are_documented_three() -> None:
    zones = default_zones()
    assert zones.names == ("protection", "protection_fast", "warning")
    assert zones.source == "<default>"


# --------------------------------------------------------------- the two paths agree

zone_strategy = st.one_of(
    st.builds(lambda r, cx, cy, h: semicircle("s", r, centre_x_m=cx, centre_y_m=cy,
                                              heading_rad=h),
              st.floats(0.2, 3.0), st.floats(-0.5, 0.5), st.floats(-0.5, 0.5),
              st.floats(-math.pi, math.pi)),
    st.builds(lambda x0, w, y0, h: rectangle("r", (x0, x0 + w, y0, y0 + h)),
              st.floats(-2, 2), st.floats(0.1, 3), st.floats(-2, 2), st.floats(0.1, 3)),
)


@settings(max_examples=120, deadline=None)
@given(zone_strategy, st.integers(0, 2**32 - 1),
       st.builds(Pose, st.floats(-0.6, 0.6), st.floats(-0.6, 0.6),
                 st.floats(-math.pi, math.pi)))
def test_beam_thresholds_equal_point_geometry(zone: Zone, seed: int, pose: Pose) -> None:
    rng = np.random.default_rng(seed)
    ranges = rng.uniform(0.0, 4.0, 361)
    ranges[rng.random(361) < 0.05] = math.inf
    ranges[rng.random(361) < 0.05] = math.nan
    geometry = BeamGeometry(ANGLES, pose)
    lo, hi = zone.beam_intervals(geometry)
    x, y = geometry.project(ranges)
    with np.errstate(invalid="ignore"):
        by_threshold = (ranges >= lo) & (ranges <= hi)
    inside = zone.contains(x, y)
    # A point rounded onto the zone's edge (a beam grazing it) may fall either way: the
    # two computations may differ there only.
    for k in np.flatnonzero(by_threshold != inside):
        assert _on_the_edge(zone, float(x[k]), float(y[k])), (k, x[k], y[k])


def _on_the_edge(zone: Zone, x: float, y: float, eps: float = 1e-9) -> bool:
    """Points within ``eps`` of ``(x, y)`` lie both inside and outside the zone."""
    near = [(x + dx, y + dy) for dx in (-eps, 0.0, eps) for dy in (-eps, 0.0, eps)]
    got = zone.contains(np.array([p[0] for p in near]), np.array([p[1] for p in near]))
    return bool(got.any() and not got.all())


def _scene(seed: int, m: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    ranges = rng.uniform(0.05, 3.0, (m, 361))
    ranges[rng.random((m, 361)) < 0.03] = math.inf
    ranges[rng.random((m, 361)) < 0.03] = math.nan
    return ranges


SPEEDY = ZoneSet([
    semicircle("stop", 0.4, max_speed_mps=0.5),
    rectangle("stop_fast", (0.0, 1.0, -0.35, 0.35), min_speed_mps=0.5),
    semicircle("warn", 1.5, W, speed_limit_mps=0.3),
    rectangle("side_warn", (-0.5, 0.5, -1.0, 1.0), W, speed_limit_mps=0.2),
])


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1),
       st.builds(Pose, st.floats(-0.4, 0.4), st.floats(-0.4, 0.4),
                 st.floats(-math.pi, math.pi)),
       st.floats(-0.5, 1.5))
def test_compiled_single_and_batch_agree_with_points(seed: int, pose: Pose,
                                                     speed: float) -> None:
    ranges = _scene(seed, 6)
    geometry = BeamGeometry(ANGLES, pose)
    compiled = SPEEDY.compile(geometry)
    speeds = np.full(6, speed)
    batch = compiled.check_batch(ranges, speed_mps=speed)
    batch_per_row_speed = compiled.check_batch(ranges, speed_mps=speeds)
    x, y = geometry.project(ranges)
    point_batch = SPEEDY.check_points_batch(x, y, speed_mps=speed)
    for i in range(6):
        by_points = SPEEDY.check_points(x[i], y[i], speed_mps=speed)
        for other in (compiled.check(ranges[i], speed_mps=speed), batch.verdict(i),
                      batch_per_row_speed.verdict(i), point_batch.verdict(i)):
            assert other.state == by_points.state
            assert other.zone == by_points.zone
            assert other.valid_beams == by_points.valid_beams
            assert other.speed_limit_mps == by_points.speed_limit_mps
            assert other.nearest_m == pytest.approx(by_points.nearest_m, rel=1e-9)
            assert other.cluster_length_m == pytest.approx(by_points.cluster_length_m,
                                                           rel=1e-9, abs=1e-12)


def test_batch_with_one_speed_per_scan_switches_per_row() -> None:
    ranges = np.full((2, 361), 5.0)
    ranges[:, 180] = 0.8  # inside the fast rectangle, outside the slow semicircle
    geometry = BeamGeometry(ANGLES, Pose())
    batch = SPEEDY.compile(geometry).check_batch(ranges, speed_mps=np.array([0.2, 0.9]))
    assert batch.verdict(0).zone == "warn"
    assert batch.verdict(1).zone == "stop_fast"


def test_compile_is_cached_per_geometry() -> None:
    zones = default_zones()
    a = zones.compile(BeamGeometry(ANGLES, Pose()))
    assert zones.compile(BeamGeometry(ANGLES.copy(), Pose())) is a
    assert zones.compile(BeamGeometry(ANGLES, Pose(0.1))) is not a

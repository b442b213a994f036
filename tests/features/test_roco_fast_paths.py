"""ROCO's fast paths give exactly what the plain code gives.

- :func:`plugins.features.roco_jit.tangent_seed` takes libm's ``atan`` only near histogram
  cell edges and around the peak: its seed must equal the all-libm reference bit for bit.
- :func:`plugins.features.roco_landmarks.builder` fills a frozen dataclass's ``__dict__``:
  the objects must equal (and behave like) the constructor's.
- :func:`plugins.features.roco_jit._median_inplace` selects in place instead of copying:
  its median must be ``np.median``'s bit for bit.
- :func:`plugins.features.roco_jit._one_pass` works in views of a workspace and replaces a
  workspace too small for its bins: the pass must not depend on the workspace given.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from feature_scenes import corridor_segments, scan_of
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from numba import njit

from executive.datatypes import (
    Features,
    Landmark,
    LandmarkType,
    Obstacle,
    ObstacleClass,
    Pose,
    ZoneState,
)
from plugins.features.roco import RocoExtractor
from plugins.features.roco_jit import (
    _atan_ratio_deg,
    _median_inplace,
    _one_pass,
    _pass_workspace,
    tangent_seed,
)
from plugins.features.roco_landmarks import builder


def running_argmax(hist: np.ndarray, tol: int) -> int:
    """The index of the largest running window sum over ``[i - tol, i + tol]`` (first on ties)."""
    nz = np.flatnonzero(hist)
    if nz.size == 0:
        return 0
    n = hist.size
    lo, hi = max(int(nz[0]) - tol, 0), min(int(nz[-1]) + tol, n - 1)
    total = 0.0
    for j in range(max(lo - tol, 0), min(lo + tol + 1, n)):
        total += float(hist[j])
    best, arg = total, lo
    for i in range(lo + 1, hi + 1):
        if i + tol < n:
            total += float(hist[i + tol])
        if i - tol - 1 >= 0:
            total -= float(hist[i - tol - 1])
        if total > best:
            best, arg = total, i
    return arg


def reference_seed(x: np.ndarray, y: np.ndarray, seed: float, min_points: int,
                   max_orient: float) -> float:
    """The seed with one libm ``atan`` per step (the session-2 kernel, in plain Python)."""
    limit = math.degrees(max_orient)
    tan_max = math.tan(max_orient) if max_orient < math.pi / 2.0 else math.inf
    nh = int(2 * limit) + 1
    hist = np.zeros(nh)
    c, s = math.cos(seed), math.sin(seed)
    n_ok = 0
    kept: list[tuple[float, float]] = []
    for i in range(x.size - 1):
        dx = float(x[i + 1] - x[i])
        dy = float(y[i + 1] - y[i])
        step2 = dx * dx + dy * dy
        ok = 0.005 * 0.005 < step2 < 0.3 * 0.3
        n_ok += ok
        a = dx * c + dy * s
        b = dy * c - dx * s
        if a < 0.0:
            a, b = -a, -b
        d = math.degrees(math.atan(b / a)) if a > 0.0 else 90.0
        if ok and abs(b) <= tan_max * a and abs(d) <= limit:
            step = math.sqrt(step2)
            kept.append((d, step))
            cell = int(math.floor(d + limit + 0.5))
            if 0 <= cell < nh:
                hist[cell] += step
    if n_ok < min_points or not kept:
        return seed
    peak = running_argmax(hist, 2) - limit
    sw = sd = 0.0
    for d, step in kept:
        if abs(d - peak) <= 2.5:
            sw += step
            sd += step * d
    return seed if sw <= 0.0 else seed + math.radians(sd / sw)


def test_polynomial_atan_is_within_a_thousandth_of_a_degree():
    rng = np.random.default_rng(3)
    b = rng.normal(size=20000) * rng.choice([1e-6, 1.0, 1e3], 20000)
    a = np.abs(rng.normal(size=20000)) + 1e-12
    err = [abs(_atan_ratio_deg(p, q) - math.degrees(math.atan(p / q)))
           for p, q in zip(b, a, strict=True)]
    assert max(err) < 1e-3  # far below the 0.01 deg band that takes libm's atan


@settings(max_examples=60, deadline=None)
@given(
    pts=hnp.arrays(np.float64, st.integers(2, 120),
                   elements=st.floats(-3.0, 3.0, allow_nan=False)),
    seed=st.floats(-0.8, 0.8),
    limit_deg=st.sampled_from([60.0, 45.0, 60.3, 89.0]),
)
def test_property_seed_equals_the_all_libm_reference(pts, seed, limit_deg):
    # A random walk (neighbour steps of a few centimetres, as in a scan) from random deltas.
    x = np.cumsum(pts[: pts.size // 2 + 1] * 0.05)
    y = np.cumsum(pts[pts.size // 2 :][: x.size] * 0.05)
    x = np.ascontiguousarray(x[: y.size])
    y = np.ascontiguousarray(y)
    max_orient = math.radians(limit_deg)
    assert tangent_seed(x, y, seed, 3, max_orient) == reference_seed(x, y, seed, 3, max_orient)


@pytest.mark.parametrize("yaw_deg", [0.0, 17.0, -41.0])
def test_seed_of_a_corridor_scan_equals_the_reference(yaw_deg):
    scan = scan_of(corridor_segments(2.2), Pose(0.0, 0.2, math.radians(yaw_deg)),
                   noise_std_m=0.02, seed=5)
    ok = np.isfinite(scan.x_m) & np.isfinite(scan.y_m)
    x = np.ascontiguousarray(scan.x_m[ok])
    y = np.ascontiguousarray(scan.y_m[ok])
    got = tangent_seed(x, y, 0.0, 10, math.radians(60.0))
    assert got == reference_seed(x, y, 0.0, 10, math.radians(60.0))
    assert abs(math.degrees(got) + yaw_deg) < 3.0  # the walls lie at -yaw


@pytest.mark.parametrize(
    ("cls", "values"),
    [
        (Landmark, {"type": LandmarkType.DOOR, "x_m": 1.0, "y_m": -0.5, "extent_m": 0.9,
                    "side": "right", "depth_m": 0.12}),
        (Obstacle, {"x_m": 2.0, "y_m": 0.1, "extent_m": 0.4, "cls": ObstacleClass.PERSON,
                    "alternate_orientation_rad": 0.2, "implied_zone": ZoneState.WARNING}),
        (Features, {"stamp_s": 1.5, "extractor": "roco", "corridor": True, "reason": None,
                    "width_m": 2.0, "wall_orientation_rad": 0.1,
                    "robot_orientation_rad": -0.1, "navigation_orientation_rad": 0.05,
                    "quality_m": 6.0, "keep_right_target": (6.0, -0.5), "right_wall_m": 1.0,
                    "left_wall_m": 1.0, "landmarks": (), "obstacles": (), "lines": ()}),
    ],
)
def test_builder_makes_the_constructors_object(cls, values):
    fast = builder(cls)(dict(values))
    plain = cls(**values)
    assert type(fast) is cls
    assert fast == plain and hash(fast) == hash(plain) and repr(fast) == repr(plain)
    assert vars(fast) == vars(plain)
    assert list(vars(fast)) == [f.name for f in dataclasses.fields(cls)]
    with pytest.raises(dataclasses.FrozenInstanceError):
        fast.x_m = 0.0  # type: ignore[misc]
    assert dataclasses.replace(fast) == plain


def test_builder_falls_back_to_the_constructor_when_a_field_is_left_out():
    lm = builder(Landmark)({"type": LandmarkType.NICHE, "x_m": 1.0, "y_m": 1.0, "extent_m": 1.8})
    assert lm == Landmark(LandmarkType.NICHE, 1.0, 1.0, 1.8)
    assert lm.side is None and lm.depth_m == 0.0


def test_builder_falls_back_for_a_class_with_post_init():
    @dataclasses.dataclass(frozen=True)
    class Checked:
        value: float

        def __post_init__(self) -> None:
            if self.value < 0:
                raise ValueError("negative")

    with pytest.raises(ValueError, match="negative"):
        builder(Checked)({"value": -1.0})


def test_extract_results_are_plain_features_objects():
    scan = scan_of(corridor_segments(2.0), Pose(0.0, 0.0, 0.1), noise_std_m=0.01, seed=2)
    f = RocoExtractor().extract(scan)
    assert f.corridor
    assert f == dataclasses.replace(f)  # the constructor rebuilds an equal object
    assert set(vars(f)) == {fl.name for fl in dataclasses.fields(Features)}


@njit(cache=False)
def _numba_median(values: np.ndarray, n: int) -> float:
    return np.median(values[:n])


@settings(max_examples=150, deadline=None)
@given(
    values=hnp.arrays(np.float64, st.integers(1, 200),
                      elements=st.floats(-5.0, 5.0, allow_nan=False)
                      | st.sampled_from([0.0, -0.0, 1.0, 1.0 + 2e-16, -2.5])),
    data=st.data(),
)
def test_property_median_inplace_is_numpys_median(values, data):
    n = data.draw(st.integers(1, values.size))
    work = values.copy()
    got = _median_inplace(work, n)
    want = _numba_median(values, n)  # what the kernels took before (numba's np.median)
    assert got == want  # the same order statistic (of 0.0 and -0.0 either may come back)
    assert got == np.median(values[:n])
    assert sorted(work[:n]) == sorted(values[:n])  # reordered, nothing lost
    assert np.array_equal(work[n:], values[n:])  # the rest is untouched


@pytest.mark.parametrize("yaw_deg", [0.0, 23.0])
def test_pass_does_not_depend_on_its_workspace(yaw_deg):
    scan = scan_of(corridor_segments(2.4), Pose(0.0, -0.3, math.radians(yaw_deg)),
                   noise_std_m=0.02, seed=7)
    ok = np.isfinite(scan.x_m) & np.isfinite(scan.y_m)
    x = np.ascontiguousarray(scan.x_m[ok])
    y = np.ascontiguousarray(scan.y_m[ok])
    prm = RocoExtractor()._prm
    roomy = _one_pass(x, y, 0.1, prm, *_pass_workspace(x.size, 2000, 3000, 600), 3000)
    tiny = _one_pass(x, y, 0.1, prm, *_pass_workspace(x.size, 1, 1, 1), 1)  # replaced
    assert roomy[0] == 0 == tiny[0]
    for a, b in zip(roomy, tiny, strict=True):
        if isinstance(a, np.ndarray):
            assert np.array_equal(a, b)
        else:
            assert a == b

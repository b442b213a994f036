"""ROCO (Rapid Orientation Calculation in Office environments), the paper's section 3.4.1.

Core, as the paper describes it (``RocoOptions(iterate=False, subbin=False, fit=False)``):

1. The points are rotated into the corridor frame of the current orientation estimate (the
   previous scan's wall orientation on a stream, else the robot heading): ``u`` along the
   corridor = the paper's y, ``v`` across it, positive left (the paper's x grows to the
   right, so its ``x_left``/``x_right`` are our left/right wall ``v`` with the sign flipped).
2. Two lists indexed by ``u`` (bins of ``bin_m``, default 10 cm) collect the largest ``v``
   (``wall_left``) and the smallest ``v`` (``wall_right``) per bin: one O(n) pass
   (``np.maximum.at``/``np.minimum.at``).
3. The per-bin differences, quantised to ``width_resolution_m``, form a frequency
   distribution; its most frequent value (counted within ``width_tolerance_m``) is the
   average corridor width Gb.
4. The smallest and largest bins whose difference matches Gb (``y_min``, ``y_max``) give the
   wall orientation (the slope of the walls between them); ``y_max - y_min`` is the quality
   index. The robot orientation is its negative (the paper's 180° - wall orientation in its
   frame); the navigation orientation points to the corridor centre at ``y_max``; the
   keep-right target lies ``keep_distance_m`` off the right (or left) wall at ``y_max``.
5. Runs of bins whose list entries deviate from the walls give niches and door frames
   (recesses), protrusions and fire extinguishers (bumps), the end of the corridor (a wall
   across the whole width) and obstacles in the passage (points between the walls), each with
   position, extent and distance from the list index (``u``).

Refinements (O(n), on by default, measured separately by the harness):

- ``iterate``: re-run with the orientation found (the paper's "transform with the previous
  orientation"), until the change is below ``converged_rad`` or ``max_iterations``.
- ``subbin``: use the ``u`` of the point that set each list entry instead of the bin centre.
- ``fit``: a least-squares fit of two parallel lines over the wall points ROCO selected
  (the matching bins), re-selected symmetrically around the first fit.

Angles: ``wall_orientation_rad`` is the direction of the walls in the robot frame, 0 =
parallel to the heading, positive = the walls run off to the left, in (-pi/2, pi/2].
Degenerate input never raises: it returns ``Features(corridor=False, reason=...)``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
import structlog

from executive.datatypes import Features, ProcessedScan
from executive.errors import ConfigError
from executive.hookspecs import hookimpl
from executive.interfaces import FeatureExtractor
from plugins.features.corridor import (
    LandmarkRules,
    ObstacleRules,
    find_obstacles,
    no_corridor,
    to_robot,
    wrap_half,
)
from plugins.features.roco_landmarks import find_landmarks

log = structlog.get_logger()


@dataclass(frozen=True)
class RocoOptions:
    """Every ROCO parameter (metres, radians); see the module docstring for the steps."""

    bin_m: float = 0.10
    width_resolution_m: float = 0.01
    width_tolerance_m: float = 0.05
    min_width_m: float = 0.6
    max_width_m: float = 6.0
    max_along_m: float = 20.0
    min_points: int = 10
    min_bins: int = 4
    min_span_m: float = 1.0
    min_support: float = 0.15
    max_orientation_rad: float = math.radians(60.0)
    max_jump_rad: float = math.radians(20.0)
    tangent_seed: bool = True
    iterate: bool = True
    max_iterations: int = 4
    converged_rad: float = math.radians(0.5)
    subbin: bool = True
    fit: bool = True
    fit_tolerance_m: float = 0.07
    keep_side: str = "right"
    keep_distance_m: float = 0.5
    landmarks: bool = True
    obstacles: bool = True
    edge_gap_m: float = 1.5
    landmark_min_points: int = 3
    landmark_max_spacing_m: float = 0.25
    landmark_min_share: float = 0.6
    bump_flatness_m: float = 0.03
    end_min_points: int = 6
    end_min_cover: float = 0.6
    landmark_rules: LandmarkRules = field(default_factory=LandmarkRules)
    obstacle_rules: ObstacleRules = field(default_factory=ObstacleRules)

    @classmethod
    def core(cls, **overrides: Any) -> RocoOptions:
        """The paper's algorithm alone: no iteration, bin centres, no least-squares fit."""
        return cls(iterate=False, subbin=False, fit=False, tangent_seed=False, **overrides)


@dataclass
class _Pass:
    """One ROCO pass in the frame rotated by ``theta``."""

    theta: float
    u: np.ndarray
    v: np.ndarray
    k: np.ndarray
    u0: float
    left: np.ndarray
    right: np.ndarray
    ub_left: np.ndarray
    ub_right: np.ndarray
    match: np.ndarray
    kmin: int
    kmax: int
    width: float
    slope: float
    c_left: float
    c_right: float
    support_left: float = math.inf
    support_right: float = math.inf
    bump_points: np.ndarray | None = None


class RocoExtractor(FeatureExtractor):
    """ROCO: corridor width, wall/robot/navigation orientation, landmarks and obstacles."""

    name: ClassVar[str] = "roco"

    def __init__(self, *, options: RocoOptions | None = None, **overrides: Any) -> None:
        base = options or RocoOptions()
        known = {f.name for f in dataclasses.fields(RocoOptions)}
        unknown = sorted(set(overrides) - known)
        if unknown:
            raise ConfigError(
                f"unknown roco option {unknown[0]!r}; known: {', '.join(sorted(known))}"
            )
        self.options = dataclasses.replace(base, **overrides)
        if self.options.keep_side not in ("right", "left"):
            raise ConfigError(
                f"roco keep_side must be 'right' or 'left', not {self.options.keep_side!r}"
            )
        if self.options.bin_m <= 0 or self.options.width_resolution_m <= 0:
            raise ConfigError("roco bin_m and width_resolution_m must be positive")

    # ----------------------------------------------------------------- public

    def extract(self, scan: ProcessedScan, *, previous: Features | None = None) -> Features:
        """Features of ``scan``; ``previous`` (the last result on this stream) seeds the frame."""
        return self.extract_xy(scan.x_m, scan.y_m, stamp_s=scan.stamp_s, previous=previous)

    def extract_xy(
        self, x_m: Any, y_m: Any, *, stamp_s: float = 0.0, previous: Features | None = None
    ) -> Features:
        """Features of robot-frame points ``x_m``/``y_m`` (``nan`` = invalid); never raises."""
        o = self.options
        try:
            x = np.asarray(x_m, dtype=np.float64).ravel()
            y = np.asarray(y_m, dtype=np.float64).ravel()
        except (TypeError, ValueError):
            return no_corridor(stamp_s, self.name, "points are not numeric")
        if x.shape != y.shape:
            return no_corridor(stamp_s, self.name, "x and y differ in length")
        with np.errstate(invalid="ignore", over="ignore"):
            ok = np.isfinite(x) & np.isfinite(y) & (np.abs(x) < o.max_along_m) & (
                np.abs(y) < o.max_along_m
            )
        if x.size == 0:
            return no_corridor(stamp_s, self.name, "empty scan")
        n_ok = int(ok.sum())
        if n_ok < o.min_points:
            reason = "no valid points" if n_ok == 0 else f"too few valid points ({n_ok})"
            return no_corridor(stamp_s, self.name, reason)
        if n_ok < x.size:
            x, y = x[ok], y[ok]
        seeded = previous is not None and previous.corridor and math.isfinite(
            previous.wall_orientation_rad
        )
        theta = previous.wall_orientation_rad if seeded else 0.0  # type: ignore[union-attr]
        if o.tangent_seed and not seeded:
            theta = self._tangent_seed(x, y, theta)
        with np.errstate(all="ignore"):
            result = self._iterate(x, y, theta)
        if isinstance(result, str):
            return no_corridor(stamp_s, self.name, result)
        p = result
        wall = wrap_half(p.theta + math.atan(p.slope))
        if seeded:
            jump = abs(wrap_half(wall - previous.wall_orientation_rad))  # type: ignore[union-attr]
            if jump > o.max_jump_rad:
                return no_corridor(
                    stamp_s, self.name,
                    f"orientation jumped {math.degrees(jump):.0f} deg from the previous scan "
                    "(junction or room)",
                )
        elif abs(wall) > o.max_orientation_rad:
            return no_corridor(
                stamp_s, self.name,
                f"walls at {math.degrees(wall):.0f} deg to the heading (junction or room)",
            )
        with np.errstate(all="ignore"):
            return self._features(p, wall, stamp_s)

    # ----------------------------------------------------------------- the passes

    def _tangent_seed(self, x: np.ndarray, y: np.ndarray, seed: float) -> float:
        """A first frame from the local wall tangents (consecutive points, length-weighted).

        Walls, door leaves and niche backs all run along the corridor, so the most frequent
        direction of short steps between neighbouring points (within ``max_orientation_rad``
        of ``seed``) is the wall direction; jambs and end walls are short or excluded.
        """
        o = self.options
        dx, dy = np.diff(x), np.diff(y)
        step = np.hypot(dx, dy)
        ok = (step > 0.005) & (step < 0.3)
        if int(np.count_nonzero(ok)) < o.min_points:
            return seed
        ang = np.arctan2(dy[ok], dx[ok]) - seed
        rel = (ang + math.pi / 2.0) % math.pi - math.pi / 2.0
        w = step[ok]
        limit = math.degrees(o.max_orientation_rad)
        keep = np.abs(rel) <= o.max_orientation_rad
        if not keep.any():
            return seed
        deg = np.degrees(rel[keep])
        cells = np.rint(deg + limit).astype(np.intp)
        hist = np.bincount(cells, weights=w[keep], minlength=int(2 * limit) + 1)
        csum = np.concatenate(([0.0], np.cumsum(hist)))
        idx = np.arange(hist.size)
        smooth = csum[np.minimum(idx + 3, hist.size)] - csum[np.maximum(idx - 2, 0)]
        peak = int(np.argmax(smooth)) - limit
        near = np.abs(deg - peak) <= 2.5
        if not near.any():
            return seed
        return seed + math.radians(float(np.average(deg[near], weights=w[keep][near])))

    def _iterate(self, x: np.ndarray, y: np.ndarray, theta: float) -> _Pass | str:
        """Passes until the frame is stable; the least-squares fit runs in the last one."""
        o = self.options
        rounds = max(o.max_iterations if o.iterate else 1, 1)
        result: _Pass | str = "no parallel walls"
        for i in range(rounds):
            result = self._pass(x, y, theta)
            if isinstance(result, str):
                return result
            if o.fit:
                # The frame is near the walls' (seeded): fit the wall points of this pass and
                # turn the frame by the fitted slope, not by two list entries.
                self._fit_selected(result)
                if min(result.support_left, result.support_right) < 0.5 * o.min_span_m:
                    return "the walls are not confirmed by their points (junction or room)"
            delta = math.atan(result.slope)
            if abs(delta) < o.converged_rad or i == rounds - 1:
                break
            theta = result.theta + delta
        return result

    def _match_sides(
        self, left: np.ndarray, right: np.ndarray, diff: np.ndarray, gb: float
    ) -> np.ndarray | None:
        """Bins where each list sits at its own wall's most frequent offset, if that differs.

        A door or niche moves one list entry only, so per side the plain wall is the most
        frequent offset (in a frame near the corridor's) even where recesses on one side and
        bumps on the other make a misleading peak in the differences. ``None``: keep Gb.
        """
        o = self.options
        res = o.width_resolution_m
        tol_q = max(int(round(o.width_tolerance_m / res)), 1)
        offsets = []
        for lst, positive in ((left, True), (right, False)):
            ok = np.isfinite(lst) & ((lst > 0.0) if positive else (lst < 0.0))
            if int(np.count_nonzero(ok)) < o.min_bins:
                return None
            q = np.rint(np.abs(lst[ok]) * (1.0 / res)).astype(np.intp)
            hist = np.bincount(q)
            csum = np.concatenate(([0], np.cumsum(hist)))
            idx = np.arange(hist.size)
            smooth = csum[np.minimum(idx + tol_q + 1, hist.size)] - csum[np.maximum(idx - tol_q, 0)]
            offsets.append(int(np.argmax(smooth)) * res * (1.0 if positive else -1.0))
        c_left, c_right = offsets
        width = c_left - c_right
        if abs(width - gb) <= o.width_tolerance_m or not o.min_width_m <= width <= o.max_width_m:
            return None
        tol = o.width_tolerance_m
        match = (np.abs(left - c_left) <= tol) & (np.abs(right - c_right) <= tol)
        match &= np.abs(diff - width) <= tol
        return match if int(np.count_nonzero(match)) >= o.min_bins else None

    def _pass(self, x: np.ndarray, y: np.ndarray, theta: float) -> _Pass | str:
        o = self.options
        c, s = math.cos(theta), math.sin(theta)
        u = x * c + y * s
        v = y * c - x * s
        u0 = math.floor(float(u.min()) / o.bin_m) * o.bin_m
        k = ((u - u0) * (1.0 / o.bin_m)).astype(np.intp)
        nb = int(k.max()) + 1
        left = np.full(nb, -np.inf)
        right = np.full(nb, np.inf)
        np.maximum.at(left, k, v)
        np.minimum.at(right, k, v)
        diff = left - right
        res = o.width_resolution_m
        lo_q = int(o.min_width_m / res)
        hi_q = int(math.ceil(o.max_width_m / res))
        usable = (diff >= o.min_width_m) & (diff <= o.max_width_m)
        n_usable = int(usable.sum())
        if n_usable < o.min_bins:
            return "no parallel walls within range"
        q = np.rint(diff[usable] * (1.0 / res)).astype(np.intp) - lo_q
        hist = np.bincount(q, minlength=hi_q - lo_q + 1)
        tol_q = max(int(round(o.width_tolerance_m / res)), 0)
        if tol_q:
            csum = np.concatenate(([0], np.cumsum(hist)))
            idx = np.arange(hist.size)
            smooth = csum[np.minimum(idx + tol_q + 1, hist.size)] - csum[np.maximum(idx - tol_q, 0)]
        else:
            smooth = hist
        # The most frequent difference (counted within the tolerance) is Gb.
        mode = int(np.argmax(smooth))
        gb = gb_of(mode, lo_q, res)
        match = usable & (np.abs(diff - gb) <= o.width_tolerance_m + 0.5 * res)
        if o.fit:
            sides = self._match_sides(left, right, diff, gb)
            if sides is not None and np.count_nonzero(sides) >= 0.5 * np.count_nonzero(match):
                match = sides
        n_match = int(match.sum())
        if n_match < o.min_bins:
            return "no parallel walls (too few bins at the corridor width)"
        if n_match < o.min_support * n_usable:
            return "no dominant width (open area or room)"
        hits = np.flatnonzero(match)
        kmin, kmax = int(hits[0]), int(hits[-1])
        centres = u0 + (np.arange(nb) + 0.5) * o.bin_m
        if o.subbin:
            ub_left = centres.copy()
            ub_right = centres.copy()
            at_left = v == left[k]
            at_right = v == right[k]
            ub_left[k[at_left]] = u[at_left]
            ub_right[k[at_right]] = u[at_right]
        else:
            ub_left = ub_right = centres
        span = max(ub_left[kmax] - ub_left[kmin], ub_right[kmax] - ub_right[kmin])
        if span < o.min_span_m:
            return f"y-span {span:.2f} m too short"
        slope_left = (left[kmax] - left[kmin]) / (ub_left[kmax] - ub_left[kmin] or o.bin_m)
        slope_right = (right[kmax] - right[kmin]) / (ub_right[kmax] - ub_right[kmin] or o.bin_m)
        slope = 0.5 * (slope_left + slope_right)
        if o.fit and o.tangent_seed:
            slope = 0.0  # trust the seeded frame; the least-squares fit measures the rest
        elif o.fit and hits.size >= 8:
            # A robust start for the fit: the centre line between the medians of the first
            # and the last quarter of the matching bins (two single bins can be a bump).
            q = hits.size // 4
            ub_mid = 0.5 * (ub_left + ub_right)
            mid = 0.5 * (left + right)
            a, b = hits[:q], hits[-q:]
            du = float(np.median(ub_mid[b]) - np.median(ub_mid[a]))
            if du > 0.5 * o.min_span_m:
                slope = float(np.median(mid[b]) - np.median(mid[a])) / du
        width = float(diff[match].sum()) / n_match if o.subbin else gb
        width *= 1.0 / math.sqrt(1.0 + slope * slope)
        # Median offsets: a minority of matching bins may still hold a recess on one side
        # and a bump on the other.
        c_left = float(np.median(left[match] - slope * ub_left[match]))
        c_right = float(np.median(right[match] - slope * ub_right[match]))
        if not (c_left > 0.0 > c_right):
            return "robot is not between two walls"
        p = _Pass(
            theta=theta, u=u, v=v, k=k, u0=u0, left=left, right=right, ub_left=ub_left,
            ub_right=ub_right, match=match, kmin=kmin, kmax=kmax, width=width, slope=slope,
            c_left=c_left, c_right=c_right,
        )
        return p

    def _fit_selected(self, p: _Pass) -> None:
        """Least squares over the wall points of the matching span, twice re-selected.

        The first selection lies around the lines through the list entries of the matching
        bins (median offsets); each fit re-selects symmetrically around its own lines.
        """
        self._refit(p)
        self._refit(p)

    def _refit(self, p: _Pass) -> None:
        """Re-select the wall points symmetrically around the fitted lines and fit again."""
        tol = self.options.fit_tolerance_m
        lo = min(p.ub_left[p.kmin], p.ub_right[p.kmin]) - self.options.bin_m
        hi = max(p.ub_left[p.kmax], p.ub_right[p.kmax]) + self.options.bin_m
        span = (p.u >= lo) & (p.u <= hi)
        line = p.slope * p.u
        sel_l = span & (np.abs(p.v - line - p.c_left) < tol)
        sel_r = span & (np.abs(p.v - line - p.c_right) < tol)
        self._fit(p, sel_l, sel_r)

    @staticmethod
    def _fit(p: _Pass, sel_l: np.ndarray, sel_r: np.ndarray) -> None:
        nl, nr = int(sel_l.sum()), int(sel_r.sum())
        if nl < 3 or nr < 3:
            p.support_left = p.support_right = 0.0
            return
        ul, vl = p.u[sel_l], p.v[sel_l]
        ur, vr = p.u[sel_r], p.v[sel_r]
        mul, mvl = float(ul.sum()) / nl, float(vl.sum()) / nl
        mur, mvr = float(ur.sum()) / nr, float(vr.sum()) / nr
        dul, dur = ul - mul, ur - mur
        sxx = float(dul @ dul + dur @ dur)
        if sxx <= 1e-9:
            return
        slope = float(dul @ (vl - mvl) + dur @ (vr - mvr)) / sxx
        c_left = float(mvl - slope * mul)
        c_right = float(mvr - slope * mur)
        if not (c_left > 0.0 > c_right):
            return
        p.slope = slope
        p.c_left, p.c_right = c_left, c_right
        p.support_left = float(ul.max() - ul.min())
        p.support_right = float(ur.max() - ur.min())
        p.width = (c_left - c_right) / math.sqrt(1.0 + slope * slope)

    # ----------------------------------------------------------------- features

    def _features(self, p: _Pass, wall: float, stamp_s: float) -> Features:
        o = self.options
        cos_d = 1.0 / math.sqrt(1.0 + p.slope * p.slope)
        left_m = p.c_left * cos_d
        right_m = -p.c_right * cos_d
        # The navigation point lies at y_max, in the frame of this pass (walls v = slope*u + c).
        u_max = max(p.ub_left[p.kmax], p.ub_right[p.kmax])
        u_min = min(p.ub_left[p.kmin], p.ub_right[p.kmin])
        quality = u_max - u_min
        centre_v = p.slope * u_max + 0.5 * (p.c_left + p.c_right)
        nx, ny = to_robot(u_max, centre_v, p.theta)
        navigation = math.atan2(ny, nx)
        if o.keep_side == "right":
            keep_v = p.slope * u_max + p.c_right + o.keep_distance_m / cos_d
        else:
            keep_v = p.slope * u_max + p.c_left - o.keep_distance_m / cos_d
        kx, ky = to_robot(u_max, keep_v, p.theta)
        landmarks: tuple = ()
        obstacles: tuple = ()
        until = math.inf
        if o.landmarks or o.obstacles:
            lms, until = find_landmarks(p, o)
            if o.landmarks:
                landmarks = lms
        if o.obstacles:
            line = p.slope * p.u
            u, v = p.u, p.v - line
            if p.bump_points is not None and p.bump_points.any():
                keep = ~p.bump_points  # protrusions and extinguishers are not obstacles
                u, v = u[keep], v[keep]
            obstacles = find_obstacles(
                u, v, theta=p.theta, left_m=p.c_left, right_m=p.c_right,
                until_u_m=until - 0.15, rules=o.obstacle_rules,
            )
        return Features(
            stamp_s=stamp_s,
            extractor=self.name,
            corridor=True,
            width_m=float(p.width),
            wall_orientation_rad=wall,
            robot_orientation_rad=-wall,
            navigation_orientation_rad=navigation,
            quality_m=float(quality),
            keep_right_target=(float(kx), float(ky)),
            right_wall_m=float(right_m),
            left_wall_m=float(left_m),
            landmarks=landmarks,
            obstacles=obstacles,
        )


def gb_of(index: int, lo_q: int, res: float) -> float:
    """The width of histogram cell ``index`` (cells start at ``lo_q`` resolution steps)."""
    return (index + lo_q) * res


@hookimpl
def register_feature_extractors() -> list[type[FeatureExtractor]]:
    """ROCO."""
    return [RocoExtractor]

"""Split-and-merge line extraction, the standard peer of ROCO (registered as ``split_merge``).

The scan points (in scan order) are cut where consecutive points lie more than ``gap_m``
apart; each run is split recursively at the point farthest from the chord while that
distance exceeds ``split_m`` (iterative end-point fit); runs of at least ``min_points``
become lines fitted by total least squares (end points projected, RMS residual kept);
neighbouring lines that are collinear within ``merge_rad`` and ``split_m`` are merged.

Corridor features from the lines: the wall direction is the length-weighted mode of the line
directions (seeded by the previous orientation on a stream, and limited as ROCO is so it
never flips to perpendicular walls); the wall lines are the lines of that direction at the
most supported offset on each side; orientation and width come from a least-squares fit of
two parallel lines over their points; quality is the along-corridor span of the wall lines.
Recesses and bumps are lines of the wall direction behind or in front of a wall, the end of
the corridor a perpendicular line across most of the width, obstacles the points between
the walls (the same clustering as ROCO). Angles as in :mod:`plugins.features.roco`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from executive.datatypes import Features, LandmarkType, LineSegment, ProcessedScan
from executive.hookspecs import hookimpl
from executive.interfaces import FeatureExtractor
from plugins.features.corridor import (
    LandmarkRules,
    ObstacleRules,
    classify_bump,
    classify_recess,
    find_obstacles,
    landmark,
    no_corridor,
    to_robot,
    with_overrides,
    wrap_half,
)


@dataclass(frozen=True)
class SplitMergeOptions:
    """Parameters of the line extraction and of the corridor features (metres, radians)."""

    gap_m: float = 0.3
    split_m: float = 0.05
    min_points: int = 5
    min_length_m: float = 0.15
    merge_rad: float = math.radians(3.0)
    max_along_m: float = 20.0
    min_width_m: float = 0.6
    max_width_m: float = 6.0
    parallel_rad: float = math.radians(5.0)
    offset_bin_m: float = 0.03
    min_span_m: float = 1.0
    min_points_total: int = 10
    max_orientation_rad: float = math.radians(60.0)
    max_jump_rad: float = math.radians(20.0)
    edge_gap_m: float = 1.5
    end_min_cover: float = 0.6
    keep_distance_m: float = 0.5
    landmark_rules: LandmarkRules = field(default_factory=LandmarkRules)
    obstacle_rules: ObstacleRules = field(default_factory=ObstacleRules)


def extract_lines(x: np.ndarray, y: np.ndarray, options: SplitMergeOptions) -> list[LineSegment]:
    """Split-and-merge lines from valid points ``x``/``y`` given in scan order."""
    o = options
    n = x.size
    if n < o.min_points:
        return []
    jumps = np.flatnonzero(np.hypot(np.diff(x), np.diff(y)) > o.gap_m) + 1
    bounds = np.concatenate(([0], jumps, [n]))
    pieces: list[tuple[int, int]] = []
    stack = [(int(a), int(b)) for a, b in zip(bounds[:-1], bounds[1:], strict=True)]
    while stack:
        a, b = stack.pop()
        if b - a < o.min_points:
            continue
        px, py = x[a:b], y[a:b]
        dx, dy = px[-1] - px[0], py[-1] - py[0]
        norm = math.hypot(dx, dy)
        if norm < 1e-9:
            continue
        dist = np.abs((px - px[0]) * dy - (py - py[0]) * dx) / norm
        i = int(np.argmax(dist))
        if dist[i] > o.split_m and 0 < i < b - a - 1:
            stack.append((a, a + i + 1))
            stack.append((a + i, b))
        else:
            pieces.append((a, b))
    pieces.sort()
    merged: list[tuple[int, int]] = []
    for a, b in pieces:
        if merged:
            pa, pb = merged[-1]
            if a <= pb + 1 and _collinear(x, y, pa, pb, a, b, o):
                merged[-1] = (pa, b)
                continue
        merged.append((a, b))
    lines = []
    for a, b in merged:
        seg = _fit(x[a:b], y[a:b])
        if math.hypot(seg.x1_m - seg.x0_m, seg.y1_m - seg.y0_m) >= o.min_length_m:
            lines.append(seg)
    return lines


def _collinear(x: np.ndarray, y: np.ndarray, a0: int, b0: int, a1: int, b1: int,
               o: SplitMergeOptions) -> bool:
    s0, s1 = _fit(x[a0:b0], y[a0:b0]), _fit(x[a1:b1], y[a1:b1])
    t0 = math.atan2(s0.y1_m - s0.y0_m, s0.x1_m - s0.x0_m)
    t1 = math.atan2(s1.y1_m - s1.y0_m, s1.x1_m - s1.x0_m)
    if abs(wrap_half(t0 - t1)) > o.merge_rad:
        return False
    both = _fit(x[a0:b1], y[a0:b1])
    return both.rms_m <= o.split_m / 2.0


def _fit(px: np.ndarray, py: np.ndarray) -> LineSegment:
    """Total least squares line over the points, end points projected onto it."""
    mx, my = float(px.mean()), float(py.mean())
    dx, dy = px - mx, py - my
    sxx, syy, sxy = float(dx @ dx), float(dy @ dy), float(dx @ dy)
    phi = 0.5 * math.atan2(2.0 * sxy, sxx - syy)
    c, s = math.cos(phi), math.sin(phi)
    along = dx * c + dy * s
    across = -dx * s + dy * c
    rms = float(math.sqrt(float(across @ across) / px.size))
    t0, t1 = float(along[0]), float(along[-1])
    return LineSegment(mx + t0 * c, my + t0 * s, mx + t1 * c, my + t1 * s, rms, int(px.size))


class SplitMergeExtractor(FeatureExtractor):
    """Split-and-merge lines and the corridor features derived from them."""

    name: ClassVar[str] = "split_merge"

    def __init__(self, *, options: SplitMergeOptions | None = None, **overrides: Any) -> None:
        self.options = with_overrides(
            options or SplitMergeOptions(), overrides, extractor="split_merge"
        )

    def extract(self, scan: ProcessedScan, *, previous: Features | None = None) -> Features:
        """Features of ``scan``; ``previous`` seeds the wall direction on a stream."""
        return self.extract_xy(scan.x_m, scan.y_m, stamp_s=scan.stamp_s, previous=previous)

    def extract_xy(
        self, x_m: Any, y_m: Any, *, stamp_s: float = 0.0, previous: Features | None = None
    ) -> Features:
        """Features of robot-frame points (``nan`` = invalid), in scan order; never raises."""
        o = self.options
        try:
            x = np.asarray(x_m, dtype=np.float64).ravel()
            y = np.asarray(y_m, dtype=np.float64).ravel()
        except (TypeError, ValueError):
            return no_corridor(stamp_s, self.name, "points are not numeric")
        if x.shape != y.shape:
            return no_corridor(stamp_s, self.name, "x and y differ in length")
        if x.size == 0:
            return no_corridor(stamp_s, self.name, "empty scan")
        with np.errstate(invalid="ignore", over="ignore"):
            ok = np.isfinite(x) & np.isfinite(y) & (np.abs(x) < o.max_along_m) & (
                np.abs(y) < o.max_along_m
            )
        n_ok = int(ok.sum())
        if n_ok < o.min_points_total:
            reason = "no valid points" if n_ok == 0 else f"too few valid points ({n_ok})"
            return no_corridor(stamp_s, self.name, reason)
        x, y = x[ok], y[ok]
        with np.errstate(all="ignore"):
            lines = extract_lines(x, y, o)
            return self._corridor(x, y, lines, stamp_s, previous)

    def _corridor(self, x: np.ndarray, y: np.ndarray, lines: list[LineSegment], stamp_s: float,
                  previous: Features | None) -> Features:
        o = self.options
        if len(lines) < 2:
            return no_corridor(stamp_s, self.name, "fewer than two lines", lines=tuple(lines))
        seg = np.array([[s.x0_m, s.y0_m, s.x1_m, s.y1_m] for s in lines])
        length = np.hypot(seg[:, 2] - seg[:, 0], seg[:, 3] - seg[:, 1])
        ang = np.arctan2(seg[:, 3] - seg[:, 1], seg[:, 2] - seg[:, 0])
        ang = (ang + math.pi / 2.0) % math.pi - math.pi / 2.0
        seeded = previous is not None and previous.corridor and math.isfinite(
            previous.wall_orientation_rad
        )
        centre = previous.wall_orientation_rad if seeded else 0.0  # type: ignore[union-attr]
        limit = o.max_jump_rad if seeded else o.max_orientation_rad
        diff = (ang - centre + math.pi / 2.0) % math.pi - math.pi / 2.0
        allowed = np.abs(diff) <= limit
        if not allowed.any():
            return no_corridor(
                stamp_s, self.name, "no lines along the corridor", lines=tuple(lines)
            )
        # Length-weighted mode of the directions (1 degree bins, +-parallel_rad window).
        deg = np.degrees(diff[allowed])
        w = length[allowed]
        cand = np.arange(-round(math.degrees(limit)), round(math.degrees(limit)) + 1)
        win = math.degrees(o.parallel_rad)
        support = (np.abs(deg[None, :] - cand[:, None]) <= win) @ w
        phi = centre + math.radians(float(cand[int(np.argmax(support))]))
        near = allowed & (
            np.abs((ang - phi + math.pi / 2.0) % math.pi - math.pi / 2.0) <= o.parallel_rad
        )
        c, s = math.cos(phi), math.sin(phi)
        mid_v = -((seg[:, 0] + seg[:, 2]) / 2.0) * s + ((seg[:, 1] + seg[:, 3]) / 2.0) * c
        walls = {}
        for side, mask in (("left", near & (mid_v > 0)), ("right", near & (mid_v < 0))):
            if not mask.any():
                return no_corridor(stamp_s, self.name, f"no {side} wall line", lines=tuple(lines))
            q = np.rint(mid_v[mask] / o.offset_bin_m).astype(np.int64)
            qs = q - q.min()
            best = int(np.argmax(np.bincount(qs, weights=length[mask]))) + int(q.min())
            walls[side] = np.flatnonzero(mask)[np.abs(q - best) <= 1]
        width0 = float(np.median(mid_v[walls["left"]]) - np.median(mid_v[walls["right"]]))
        if not o.min_width_m <= width0 <= o.max_width_m:
            return no_corridor(stamp_s, self.name, f"no parallel walls ({width0:.2f} m apart)",
                               lines=tuple(lines))
        # Least squares of two parallel lines over the points near the wall lines.
        u = x * c + y * s
        v = y * c - x * s
        fit = _parallel_fit(u, v, seg, walls, c, s, o.split_m)
        if fit is None:
            return no_corridor(stamp_s, self.name, "wall fit failed", lines=tuple(lines))
        slope, c_left, c_right, span_lo, span_hi = fit
        wall = wrap_half(phi + math.atan(slope))
        if seeded:
            if abs(wrap_half(wall - previous.wall_orientation_rad)) > o.max_jump_rad:  # type: ignore[union-attr]
                return no_corridor(stamp_s, self.name, "orientation jump (junction or room)",
                                   lines=tuple(lines))
        elif abs(wall) > o.max_orientation_rad:
            return no_corridor(stamp_s, self.name, "walls across the heading (junction or room)",
                               lines=tuple(lines))
        quality = span_hi - span_lo
        if quality < o.min_span_m:
            return no_corridor(stamp_s, self.name, f"y-span {quality:.2f} m too short",
                               lines=tuple(lines))
        cos_d = 1.0 / math.sqrt(1.0 + slope * slope)
        width = (c_left - c_right) * cos_d
        centre_v = slope * span_hi + 0.5 * (c_left + c_right)
        nx, ny = to_robot(span_hi, centre_v, phi)
        kx, ky = to_robot(span_hi, slope * span_hi + c_right + o.keep_distance_m / cos_d, phi)
        lms, until = self._landmarks(seg, length, ang, phi, slope, c_left, c_right, walls)
        vv = v - slope * u
        obstacles = find_obstacles(u, vv, theta=phi, left_m=c_left, right_m=c_right,
                                   until_u_m=until - 0.15, rules=o.obstacle_rules)
        return Features(
            stamp_s=stamp_s,
            extractor=self.name,
            corridor=True,
            width_m=float(width),
            wall_orientation_rad=wall,
            robot_orientation_rad=-wall,
            navigation_orientation_rad=math.atan2(ny, nx),
            quality_m=float(quality),
            keep_right_target=(float(kx), float(ky)),
            right_wall_m=float(-c_right * cos_d),
            left_wall_m=float(c_left * cos_d),
            landmarks=lms,
            obstacles=obstacles,
            lines=tuple(lines),
        )

    def _landmarks(self, seg: np.ndarray, length: np.ndarray, ang: np.ndarray, phi: float,
                   slope: float, c_left: float, c_right: float,
                   walls: dict[str, np.ndarray]) -> tuple[tuple, float]:
        o = self.options
        rules = o.landmark_rules
        c, s = math.cos(phi), math.sin(phi)
        u0 = seg[:, 0] * c + seg[:, 1] * s
        v0 = seg[:, 1] * c - seg[:, 0] * s
        u1 = seg[:, 2] * c + seg[:, 3] * s
        v1 = seg[:, 3] * c - seg[:, 2] * s
        ulo, uhi = np.minimum(u0, u1), np.maximum(u0, u1)
        vm = 0.5 * (v0 + v1) - slope * 0.5 * (u0 + u1)
        rel = (ang - phi + math.pi / 2.0) % math.pi - math.pi / 2.0
        parallel = np.abs(rel) <= o.parallel_rad
        across = np.abs(np.abs(rel) - math.pi / 2.0) <= math.radians(10.0)
        out = []
        width_v = c_left - c_right
        until = math.inf
        # Pieces of one wall across the corridor (noise splits it at long range) add up.
        cross = np.flatnonzero(across & (ulo > 0))
        u_mid = 0.5 * (u0 + u1)
        ends = [i for i in cross.tolist()
                if length[cross][np.abs(u_mid[cross] - u_mid[i]) <= 0.1].sum()
                >= o.end_min_cover * width_v]
        if ends:
            e = min(ends, key=lambda i: float(u_mid[i]))
            u_end = float(np.median(u_mid[cross][np.abs(u_mid[cross] - u_mid[e]) <= 0.1]))
            until = u_end
            out.append(landmark(LandmarkType.END_OF_CORRIDOR, u_end,
                                0.5 * (c_left + c_right) + slope * u_end, width_v, theta=phi,
                                side=None, depth_m=0.0))
        for side, c_wall, sign in (("left", c_left, 1.0), ("right", c_right, -1.0)):
            wall_ids = walls[side]
            dev = sign * (vm - c_wall)
            on_side = (vm > 0.5 * (c_left + c_right)) if side == "left" else (
                vm < 0.5 * (c_left + c_right))
            cand = np.flatnonzero(parallel & on_side & (np.abs(dev) >= rules.min_depth_m)
                                  & (dev >= -rules.max_bump_depth_m) & (uhi < until - 0.2))
            for i in cand.tolist():
                if dev[i] > 0:
                    before = uhi[wall_ids][(uhi[wall_ids] <= ulo[i] + 0.05)
                                           & (uhi[wall_ids] > ulo[i] - o.edge_gap_m)]
                    after = ulo[wall_ids][(ulo[wall_ids] >= uhi[i] - 0.05)
                                          & (ulo[wall_ids] < uhi[i] + o.edge_gap_m)]
                    if before.size == 0 or after.size == 0:
                        continue
                    start, end = float(before.max()), float(after.min())
                    kind = classify_recess(end - start, float(dev[i]), rules)
                else:
                    start, end = float(ulo[i]), float(uhi[i])
                    kind = classify_bump(end - start, float(-dev[i]), rules)
                if end - start < rules.min_extent_m:
                    continue
                centre = 0.5 * (start + end)
                out.append(landmark(kind, centre, c_wall + slope * centre, end - start,
                                    theta=phi, side=side, depth_m=float(abs(dev[i]))))
        return tuple(out), until


def _parallel_fit(
    u: np.ndarray, v: np.ndarray, seg: np.ndarray, walls: dict[str, np.ndarray],
    c: float, s: float, tol: float,
) -> tuple[float, float, float, float, float] | None:
    """Two parallel lines over the points near the wall lines: slope, offsets, u-span."""
    groups = []
    span_lo, span_hi = math.inf, -math.inf
    for side in ("left", "right"):
        sel = np.zeros(u.size, dtype=bool)
        for i in walls[side].tolist():
            x0, y0, x1, y1 = seg[i]
            a0, a1 = x0 * c + y0 * s, x1 * c + y1 * s
            b0, b1 = y0 * c - x0 * s, y1 * c - x1 * s
            lo, hi = min(a0, a1), max(a0, a1)
            span_lo, span_hi = min(span_lo, lo), max(span_hi, hi)
            k = (b1 - b0) / (a1 - a0) if abs(a1 - a0) > 1e-9 else 0.0
            sel |= (u >= lo - 0.02) & (u <= hi + 0.02) & (np.abs(v - (b0 + k * (u - a0))) < 2 * tol)
        if sel.sum() < 3:
            return None
        groups.append((u[sel], v[sel]))
    (ul, vl), (ur, vr) = groups
    dul, dur = ul - ul.mean(), ur - ur.mean()
    sxx = float(dul @ dul + dur @ dur)
    if sxx <= 1e-9:
        return None
    slope = float(dul @ (vl - vl.mean()) + dur @ (vr - vr.mean())) / sxx
    c_left = float(vl.mean() - slope * ul.mean())
    c_right = float(vr.mean() - slope * ur.mean())
    if not c_left > 0.0 > c_right:
        return None
    return slope, c_left, c_right, span_lo, span_hi


@hookimpl
def register_feature_extractors() -> list[type[FeatureExtractor]]:
    """The split-and-merge peer."""
    return [SplitMergeExtractor]

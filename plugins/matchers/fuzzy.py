"""The fuzzy matcher of layer III: observed corridor features against the expected ones.

:class:`FuzzyMatcher` (registered as ``fuzzy``) compares what layer II found in a scan (one
:class:`~executive.datatypes.Features` per scanner, front and rear, or the merged scan)
with what the virtual sensor expects at the estimated pose
(:class:`executive.localization.virtual_sensor.VirtualSensor`). Every observed landmark is
given a fuzzy membership to every expected one — position along the corridor (trapezoid:
full within ``position_full_m``, none beyond ``position_zero_m``), wall side (crisp),
extent along the wall and type (a compatibility table: a door frame seen as a niche is half a
door) — their minimum is the degree; a greedy one-to-one assignment keeps the best pairs.

The correction is in the *travel frame*: the corridor axis pointed in the robot's direction
of travel (within 90 degrees of its heading). ``d_along_m`` > 0 means the robot is further
along than estimated, ``d_across_m`` > 0 further to the left, ``d_yaw_rad`` the heading error
(add it to the estimate). Along comes from the weighted median of the matched landmarks'
offsets; across and heading from the wall distances and the wall orientation, fused over the
scanners by the median. Contradictions are observations the world model cannot explain: a
corridor width off by more than ``width_zero_m``, a clear landmark (depth at least
``strong_depth_m``) with nothing expected within ``contradiction_m`` on its wall, an end of
the corridor where none can be. Odometry is fused by the
:class:`~executive.localization.localizer.Localizer`, which applies a correction at most
once per driven metre and only without contradictions.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from executive.datatypes import Features, LandmarkType, Match, PoseCorrection
from executive.hookspecs import hookimpl
from executive.interfaces import Matcher

#: Landmark types in the order of :data:`COMPATIBILITY`'s rows and columns.
TYPES: tuple[LandmarkType, ...] = (
    LandmarkType.DOOR,
    LandmarkType.NICHE,
    LandmarkType.PROTRUSION,
    LandmarkType.FIRE_EXTINGUISHER,
    LandmarkType.BRANCH,
    LandmarkType.END_OF_CORRIDOR,
)
_CODE = {t: i for i, t in enumerate(TYPES)}

#: Type membership of an observed type (row) to an expected type (column): layer II confuses
#: recesses among themselves (a door frame and a niche differ only in extent) and bumps among
#: themselves (an extinguisher and a short pillar), never a recess with a bump.
COMPATIBILITY = np.array([
    # door niche protr. ext. branch end
    [1.0, 0.6, 0.0, 0.0, 0.4, 0.0],  # door
    [0.6, 1.0, 0.0, 0.0, 0.5, 0.0],  # niche
    [0.0, 0.0, 1.0, 0.7, 0.0, 0.0],  # protrusion
    [0.0, 0.0, 0.7, 1.0, 0.0, 0.0],  # fire extinguisher
    [0.4, 0.5, 0.0, 0.0, 1.0, 0.0],  # branch
    [0.0, 0.0, 0.0, 0.0, 0.0, 1.0],  # end of corridor
])
#: How much a match of a type tells about the position along, measured on simulated rides:
#: the end of the corridor is exact to about 2 cm, door frames to about 7 cm, niches and
#: bumps are cut by occlusion and only nudge; branches are wide and vague.
ALONG_WEIGHT = np.array([0.5, 0.15, 0.15, 0.15, 0.1, 1.0])


@dataclass(frozen=True)
class FuzzyOptions:
    """Membership functions and thresholds of the matcher (metres, radians)."""

    position_full_m: float = 0.15
    position_zero_m: float = 0.8
    extent_floor: float = 0.4
    min_degree: float = 0.3
    width_full_m: float = 0.12
    width_zero_m: float = 0.35
    contradiction_m: float = 1.0
    strong_depth_m: float = 0.08
    partial_margin_m: float = 0.75
    view_m: float = 6.0
    min_quality_m: float = 1.5


@dataclass(frozen=True)
class MatchResult:
    """The full result of one comparison: the correction and what each part rests on.

    ``along_confidence`` / ``across_confidence`` / ``heading_confidence`` are in [0, 1]
    (0: that part of the correction is undetermined and its value is 0); ``width_degree``
    is the membership of the observed corridor width to the expected one.
    """

    correction: PoseCorrection
    along_confidence: float = 0.0
    across_confidence: float = 0.0
    heading_confidence: float = 0.0
    width_degree: float = 0.0


def _trapezoid(distance: float, full: float, zero: float) -> float:
    """1 up to ``full``, falling linearly to 0 at ``zero``."""
    value = (zero - abs(distance)) / (zero - full)
    return 1.0 if value >= 1.0 else (value if value > 0.0 else 0.0)


_SIDE = {"left": 1, "right": -1, None: 0}
_END = _CODE[LandmarkType.END_OF_CORRIDOR]
_COMPAT: tuple[tuple[float, ...], ...] = tuple(tuple(row) for row in COMPATIBILITY.tolist())
_WEIGHT: tuple[float, ...] = tuple(ALONG_WEIGHT.tolist())


def _median(values: list[float]) -> float:
    """The median of a short list (the mean of the middle two for an even count)."""
    v = sorted(values)
    n = len(v)
    mid = n // 2
    return v[mid] if n % 2 else 0.5 * (v[mid - 1] + v[mid])


def _weighted_median(values: list[float], weights: list[float]) -> float:
    """The first value (in order) at which the cumulative weight reaches half the total."""
    pairs = sorted(zip(values, weights, strict=True))
    half = 0.5 * sum(weights)
    cum = 0.0
    for value, weight in pairs:
        cum += weight
        if cum >= half:
            return value
    return pairs[-1][0]


def wrap_half(angle_rad: float) -> float:
    """Wrap an axis direction to (-pi/2, pi/2]."""
    wrapped = math.remainder(angle_rad, math.pi)
    return math.pi / 2 if wrapped == -math.pi / 2 else wrapped


#: One landmark in the travel frame: index in its Features, along, side code, type code,
#: extent, depth.
_Row = tuple[int, float, int, int, float, float]


class FuzzyMatcher(Matcher):
    """Fuzzy matching of observed against expected corridor features, with a pose correction.

    A comparison sees a handful of landmarks per side (about 5 observed, 8 expected), so the
    memberships are computed on plain floats over the candidate pairs (same wall, within
    reach) rather than on numpy arrays, whose per-call overhead would dominate.
    """

    name: ClassVar[str] = "fuzzy"

    def __init__(self, *, options: FuzzyOptions | None = None) -> None:
        self.options = options or FuzzyOptions()

    def match(self, observed: Sequence[Features], expected: Features) -> PoseCorrection:
        """The matches, contradictions and the travel-frame pose correction (see module)."""
        return self.compare(observed, expected).correction

    # ----------------------------------------------------------------- core

    def _travel(self, features: Features, heading: float) -> list[_Row]:
        """The landmarks to match, in the travel frame (see :data:`_Row`).

        A landmark cut by the edge of a scanner's view (beside the robot) is partial and
        left out; so is one beyond ``view_m`` (30 m for an end of the corridor).
        """
        o = self.options
        c, s = math.cos(heading), math.sin(heading)
        margin, view = o.partial_margin_m, o.view_m
        rows: list[_Row] = []
        for i, lm in enumerate(features.landmarks):
            x = lm.x_m
            kind = _CODE.get(lm.type, 0)
            along = x * c - lm.y_m * s
            if kind == _END:
                if abs(along) > 30.0:
                    continue
            elif abs(x) - 0.5 * lm.extent_m < margin or abs(along) > view:
                continue
            rows.append((i, along, _SIDE.get(lm.side, 0), kind, lm.extent_m, lm.depth_m))
        return rows

    def compare(self, observed: Sequence[Features], expected: Features) -> MatchResult:
        """Compare each observed Features (one per scanner) with ``expected``; fuse them."""
        o = self.options
        if not expected.corridor:
            return MatchResult(PoseCorrection())
        exp_heading = -expected.wall_orientation_rad  # robot vs axis (mod pi)
        e_rows = self._travel(expected, exp_heading)
        full, zero = o.position_full_m, o.position_zero_m
        slope = 1.0 / (zero - full)
        near_m, strong_m, floor = o.contradiction_m, o.strong_depth_m, o.extent_floor
        min_degree = o.min_degree
        matches: list[Match] = []
        deltas: list[float] = []
        weights: list[float] = []
        yaws: list[float] = []
        acrosses: list[float] = []
        width_deg = 0.0
        contradictions = 0
        exp_across = 0.5 * (expected.right_wall_m - expected.left_wall_m)
        for f in observed:
            if not f.corridor or not math.isfinite(f.wall_orientation_rad):
                continue
            w_deg = float(_trapezoid(f.width_m - expected.width_m, o.width_full_m,
                                     o.width_zero_m))
            width_deg = max(width_deg, w_deg)
            if w_deg <= 0.0:
                contradictions += 1
                continue
            d_yaw = wrap_half(-(f.wall_orientation_rad - expected.wall_orientation_rad))
            if f.quality_m >= o.min_quality_m:
                yaws.append(d_yaw)
                if math.isfinite(f.right_wall_m) and math.isfinite(f.left_wall_m):
                    acrosses.append(0.5 * (f.right_wall_m - f.left_wall_m) - exp_across)
            if not f.landmarks:
                continue
            rows = self._travel(f, exp_heading + d_yaw)
            if not rows:
                continue
            if not e_rows:
                contradictions += sum(1 for r in rows if r[5] >= strong_m and abs(r[1]) <= 4.0)
                continue
            pairs: list[tuple[float, int, int, float]] = []
            for oi, (_i, along, side, kind, ext, depth) in enumerate(rows):
                is_end = kind == _END
                strong = (depth >= strong_m or is_end) and abs(along) <= 4.0
                near = False
                compat = _COMPAT[kind]
                for ej, (_j, e_along, e_side, e_kind, e_ext, _d) in enumerate(e_rows):
                    if e_side != side:
                        continue
                    da = e_along - along
                    dist = abs(da)
                    if dist <= near_m:
                        near = True
                    if dist >= zero:
                        continue
                    degree = 1.0 if dist <= full else (zero - dist) * slope
                    typ = compat[e_kind]
                    if typ < degree:
                        degree = typ
                    if not is_end:
                        extent = 1.0 - min(abs(ext - e_ext) / max(e_ext, 0.3), 1.0)
                        if extent < floor:
                            extent = floor
                        if extent < degree:
                            degree = extent
                    if degree >= min_degree:
                        pairs.append((degree, oi, ej, da))
                if strong and not near:
                    contradictions += 1
            # greedy one-to-one assignment, best degree first
            pairs.sort(reverse=True)
            used_o: set[int] = set()
            used_e: set[int] = set()
            for degree, oi, ej, da in pairs[: 4 * len(rows)]:
                if oi in used_o or ej in used_e:
                    continue
                used_o.add(oi)
                used_e.add(ej)
                e_row = e_rows[ej]
                matches.append(Match(f.landmarks[rows[oi][0]], expected.landmarks[e_row[0]],
                                     degree))
                deltas.append(da)
                weights.append(degree * _WEIGHT[e_row[3]])
        d_along = along_conf = 0.0
        if deltas:
            d_along = _weighted_median(deltas, weights)
            along_conf = min(1.0, sum(weights) / 2.0)
        d_yaw = _median(yaws) if yaws else 0.0
        d_across = _median(acrosses) if acrosses else 0.0
        across_conf = width_deg if acrosses else 0.0
        heading_conf = width_deg if yaws else 0.0
        confidence = width_deg * (0.5 + 0.5 * along_conf) if (yaws or deltas) else 0.0
        correction = PoseCorrection(
            matches=tuple(matches),
            contradictions=contradictions,
            d_along_m=d_along,
            d_across_m=d_across,
            d_yaw_rad=d_yaw,
            confidence=confidence,
        )
        return MatchResult(correction, along_conf, across_conf, heading_conf, width_deg)


@hookimpl
def register_matchers() -> list[type[Matcher]]:
    """The fuzzy matcher."""
    return [FuzzyMatcher]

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


def _trapezoid(distance: np.ndarray | float, full: float, zero: float) -> np.ndarray:
    """1 up to ``full``, falling linearly to 0 at ``zero``."""
    return np.clip((zero - np.abs(distance)) / (zero - full), 0.0, 1.0)


def _side_code(side: str | None) -> int:
    return 1 if side == "left" else (-1 if side == "right" else 0)


def _weighted_median(values: np.ndarray, weights: np.ndarray) -> float:
    order = np.argsort(values)
    v, w = values[order], weights[order]
    cum = np.cumsum(w)
    return float(v[np.searchsorted(cum, 0.5 * cum[-1])])


def wrap_half(angle_rad: float) -> float:
    """Wrap an axis direction to (-pi/2, pi/2]."""
    wrapped = math.remainder(angle_rad, math.pi)
    return math.pi / 2 if wrapped == -math.pi / 2 else wrapped


class FuzzyMatcher(Matcher):
    """Fuzzy matching of observed against expected corridor features, with a pose correction."""

    name: ClassVar[str] = "fuzzy"

    def __init__(self, *, options: FuzzyOptions | None = None) -> None:
        self.options = options or FuzzyOptions()

    def match(self, observed: Sequence[Features], expected: Features) -> PoseCorrection:
        """The matches, contradictions and the travel-frame pose correction (see module)."""
        return self.compare(observed, expected).correction

    # ----------------------------------------------------------------- core

    def _travel(self, features: Features, heading: float) -> tuple[np.ndarray, ...]:
        """Landmarks as arrays in the travel frame: along, side, type, extent, depth, keep."""
        lms = features.landmarks
        n = len(lms)
        x = np.fromiter((lm.x_m for lm in lms), np.float64, n)
        y = np.fromiter((lm.y_m for lm in lms), np.float64, n)
        ext = np.fromiter((lm.extent_m for lm in lms), np.float64, n)
        depth = np.fromiter((lm.depth_m for lm in lms), np.float64, n)
        side = np.fromiter((_side_code(lm.side) for lm in lms), np.int64, n)
        kind = np.fromiter((_CODE.get(lm.type, 0) for lm in lms), np.int64, n)
        c, s = math.cos(heading), math.sin(heading)
        along = x * c - y * s
        is_end = kind == _CODE[LandmarkType.END_OF_CORRIDOR]
        # A landmark cut by the edge of a scanner's view (beside the robot) is partial.
        keep = is_end | (np.abs(x) - 0.5 * ext >= self.options.partial_margin_m)
        keep &= np.abs(along) <= np.where(is_end, 30.0, self.options.view_m)
        return along, side, kind, ext, depth, keep

    def compare(self, observed: Sequence[Features], expected: Features) -> MatchResult:
        """Compare each observed Features (one per scanner) with ``expected``; fuse them."""
        o = self.options
        if not expected.corridor:
            return MatchResult(PoseCorrection())
        exp_heading = -expected.wall_orientation_rad  # robot vs axis (mod pi)
        e_along, e_side, e_kind, e_ext, _e_depth, e_keep = self._travel(expected, exp_heading)
        e_rows = np.flatnonzero(e_keep)
        matches: list[Match] = []
        deltas: list[float] = []
        weights: list[float] = []
        yaws: list[float] = []
        acrosses: list[float] = []
        width_deg = 0.0
        contradictions = 0
        for f in observed:
            if not f.corridor or not math.isfinite(f.wall_orientation_rad):
                continue
            w_deg = float(_trapezoid(f.width_m - expected.width_m, o.width_full_m, o.width_zero_m))
            width_deg = max(width_deg, w_deg)
            if w_deg <= 0.0:
                contradictions += 1
                continue
            d_yaw = wrap_half(-(f.wall_orientation_rad - expected.wall_orientation_rad))
            if f.quality_m >= o.min_quality_m:
                yaws.append(d_yaw)
                if math.isfinite(f.right_wall_m) and math.isfinite(f.left_wall_m):
                    acrosses.append(0.5 * (f.right_wall_m - f.left_wall_m)
                                    - 0.5 * (expected.right_wall_m - expected.left_wall_m))
            if not f.landmarks:
                continue
            along, side, kind, ext, depth, keep = self._travel(f, exp_heading + d_yaw)
            rows = np.flatnonzero(keep)
            if not len(rows):
                continue
            if not len(e_rows):
                contradictions += int(np.sum((depth[rows] >= o.strong_depth_m)
                                             & (np.abs(along[rows]) <= 4.0)))
                continue
            da = e_along[e_rows][None, :] - along[rows][:, None]
            same_side = side[rows][:, None] == e_side[e_rows][None, :]
            pos = _trapezoid(da, o.position_full_m, o.position_zero_m)
            typ = COMPATIBILITY[kind[rows][:, None], e_kind[e_rows][None, :]]
            ee = e_ext[e_rows][None, :]
            extent = 1.0 - np.minimum(np.abs(ext[rows][:, None] - ee) / np.maximum(ee, 0.3), 1.0)
            is_end = kind[rows][:, None] == _CODE[LandmarkType.END_OF_CORRIDOR]
            extent = np.where(is_end, 1.0, np.maximum(extent, o.extent_floor))
            degree = np.minimum(np.minimum(pos, typ), extent) * same_side
            # contradictions: a clear observation with nothing on its wall nearby
            near = (np.abs(da) <= o.contradiction_m) & same_side
            strong = ((depth[rows] >= o.strong_depth_m) | is_end[:, 0]) & (
                np.abs(along[rows]) <= 4.0)
            contradictions += int(np.sum(strong & ~near.any(axis=1)))
            # greedy one-to-one assignment, best degree first
            flat = np.argsort(degree, axis=None)[::-1]
            used_o: set[int] = set()
            used_e: set[int] = set()
            n_e = degree.shape[1]
            for idx in flat[: 4 * len(rows)].tolist():
                i, j = divmod(idx, n_e)
                d = float(degree[i, j])
                if d < o.min_degree:
                    break
                if i in used_o or j in used_e:
                    continue
                used_o.add(i)
                used_e.add(j)
                oi, ej = int(rows[i]), int(e_rows[j])
                matches.append(Match(f.landmarks[oi], expected.landmarks[ej], d))
                deltas.append(float(da[i, j]))
                weights.append(d * ALONG_WEIGHT[e_kind[ej]])
        d_along = along_conf = 0.0
        if deltas:
            d_along = _weighted_median(np.array(deltas), np.array(weights))
            along_conf = min(1.0, sum(weights) / 2.0)
        d_yaw = float(np.median(yaws)) if yaws else 0.0
        d_across = float(np.median(acrosses)) if acrosses else 0.0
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

"""ROCO (Rapid Orientation Calculation in Office environments), the paper's section 3.4.1.

Core, as the paper describes it (``RocoOptions(iterate=False, subbin=False, fit=False)``):

1. The points are rotated into the corridor frame of the current orientation estimate (the
   previous scan's wall orientation on a stream, else the robot heading): ``u`` along the
   corridor = the paper's y, ``v`` across it, positive left (the paper's x grows to the
   right, so its ``x_left``/``x_right`` are our left/right wall ``v`` with the sign flipped).
2. Two lists indexed by ``u`` (bins of ``bin_m``, default 10 cm) collect the largest ``v``
   (``wall_left``) and the smallest ``v`` (``wall_right``) per bin: one O(n) pass.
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
  (the matching bins), re-selected symmetrically around the first fit. Per side the wall
  offset that runs furthest along the corridor (votes weighted by the stretch each list
  entry stands for, at most ``side_vote_cap_m``) cross-checks Gb; with ``wall_check`` a
  parallel line ``min_depth`` to ``max_bump_depth`` behind or in front of a fitted wall that
  the side's points cover for longer (by ``wall_margin``, gaps counted up to
  ``wall_cover_cap_m``) replaces it (a niche close by outvotes far wall in the bin count).
  When the paired bins span less than ``min_span_m`` (a recess or bump beside the robot
  takes them; far ahead a bin holds one wall only), the span is where each list sits on its
  own wall's offset, over the stretch where both walls are seen.

Landmark points with no scan-order neighbour in the run are range noise and are dropped
before the edges are placed. Landmark safeguards (``landmark_occlusion``,
``bump_attach_gap_m``): a recess whose near edge
follows a point standing in the corridor (occluded), or whose back is all in its jamb's
shadow, and a bump whose front is not in sight, are not reported (they cannot be placed); a
bump whose face runs on, in scan order, into points deeper in the corridor is an object by
the wall, not a bump.

Implementation: the loops over the points run in numba kernels
(:mod:`plugins.features.roco_jit`, ``cache=True``): at 361 points numpy's per-call overhead,
not arithmetic, dominated (~900 calls per scan). One compiled call per scan does the seed,
the passes, the fit, the orientation checks, landmarks and obstacles in the robot frame;
one packed float64 vector comes back (:func:`~plugins.features.roco_jit.features_packed`,
all parameters in one vector); the result objects are built by
:func:`~plugins.features.roco_landmarks.builder`. :meth:`RocoExtractor.extract_batch` takes
``(M, N)`` arrays.

Angles: ``wall_orientation_rad`` is the direction of the walls in the robot frame, 0 =
parallel to the heading, positive = the walls run off to the left, in (-pi/2, pi/2].
Degenerate input never raises: it returns ``Features(corridor=False, reason=...)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
import structlog

from executive.datatypes import Features, ProcessedScan
from executive.errors import ConfigError
from executive.hookspecs import hookimpl
from executive.interfaces import FeatureExtractor
from plugins.features import roco_layout as layout
from plugins.features.corridor import LandmarkRules, ObstacleRules, no_corridor, with_overrides
from plugins.features.roco_landmarks import landmarks_from, new_features, obstacles_from
from plugins.features.roco_layout import REASONS

log = structlog.get_logger()

# The packed kernel result's layout, bound once (module attribute lookups cost per call).
_INF = math.inf
_H_WIDTH, _H_WALL, _H_NAV = layout.H_WIDTH, layout.H_WALL, layout.H_NAV
_H_QUALITY, _H_KEEP_X, _H_KEEP_Y = layout.H_QUALITY, layout.H_KEEP_X, layout.H_KEEP_Y
_H_RIGHT, _H_LEFT = layout.H_RIGHT, layout.H_LEFT
_H_N_LANDMARKS, _H_N_OBSTACLES = layout.H_N_LANDMARKS, layout.H_N_OBSTACLES
_N_HEAD, _LM_COLS = layout.N_HEAD, layout.LM_COLS


@dataclass(frozen=True)
class RocoOptions:
    """Every ROCO parameter (metres, radians); see the module docstring for the steps.

    Refinement switches: ``tangent_seed``, ``iterate``, ``subbin``, ``fit`` and, with
    ``fit``, ``wall_check``; landmark safeguards: ``landmark_occlusion`` and
    ``bump_attach_gap_m`` (0 disables).
    """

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
    side_vote_cap_m: float = 1.0
    wall_check: bool = True
    wall_cover_cap_m: float = 0.5
    wall_margin: float = 2.0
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
    bump_attach_gap_m: float = 0.15
    landmark_occlusion: bool = True
    landmark_rules: LandmarkRules = field(default_factory=LandmarkRules)
    obstacle_rules: ObstacleRules = field(default_factory=ObstacleRules)

    @classmethod
    def core(cls, **overrides: Any) -> RocoOptions:
        """The paper's algorithm alone: no iteration, bin centres, no least-squares fit."""
        return cls(iterate=False, subbin=False, fit=False, tangent_seed=False, **overrides)


class RocoExtractor(FeatureExtractor):
    """ROCO: corridor width, wall/robot/navigation orientation, landmarks and obstacles."""

    name: ClassVar[str] = "roco"

    def __init__(self, *, options: RocoOptions | None = None, **overrides: Any) -> None:
        self.options = with_overrides(options or RocoOptions(), overrides, extractor="roco")
        if self.options.keep_side not in ("right", "left"):
            raise ConfigError(
                f"roco keep_side must be 'right' or 'left', not {self.options.keep_side!r}"
            )
        if self.options.bin_m <= 0 or self.options.width_resolution_m <= 0:
            raise ConfigError("roco bin_m and width_resolution_m must be positive")
        self._prm, self._lprm, self._oprm = _parameters(self.options)
        self._want = int(self.options.landmarks or self.options.obstacles)
        # One vector for the compiled call: each array argument costs its unboxing.
        self._params = np.concatenate(
            [self._prm, self._lprm, self._oprm, np.array([float(self._want)])])
        # numba loads with the first extractor, not with the plugin list
        from plugins.features.roco_jit import features_packed

        self._features_packed = features_packed

    # ----------------------------------------------------------------- public

    def extract(self, scan: ProcessedScan, *, previous: Features | None = None) -> Features:
        """Features of ``scan``; ``previous`` (the last result on this stream) seeds the frame.

        The per-cycle path of layer II: the scan's points (1-D float64 arrays, checked by
        :class:`~executive.datatypes.ProcessedScan`) go straight to the compiled kernel.
        """
        return self._run(scan.x_m, scan.y_m, scan.scan.stamp_s, previous)

    def extract_xy(
        self, x_m: Any, y_m: Any, *, stamp_s: float = 0.0, previous: Features | None = None
    ) -> Features:
        """Features of robot-frame points ``x_m``/``y_m`` (``nan`` = invalid); never raises."""
        try:
            x = np.ascontiguousarray(x_m, dtype=np.float64).ravel()
            y = np.ascontiguousarray(y_m, dtype=np.float64).ravel()
        except (TypeError, ValueError):
            return no_corridor(stamp_s, self.name, "points are not numeric")
        if x.shape != y.shape:
            return no_corridor(stamp_s, self.name, "x and y differ in length")
        return self._run(x, y, stamp_s, previous)

    def extract_batch(
        self, x_m: Any, y_m: Any, *, stamps_s: Any = None, stream: bool = False,
        previous: Features | None = None,
    ) -> list[Features]:
        """Features of ``M`` scans given as ``(M, N)`` robot-frame arrays ``x_m``/``y_m``.

        Each row is one scan (``nan`` = invalid). With ``stream=True`` each result seeds the
        next row (``previous`` seeds the first), as on a replay; else every row is
        independent. ``stamps_s`` (length ``M``) defaults to the row numbers.
        """
        x = np.ascontiguousarray(x_m, dtype=np.float64)
        y = np.ascontiguousarray(y_m, dtype=np.float64)
        if x.ndim != 2 or x.shape != y.shape:
            raise ConfigError(f"extract_batch wants two (M, N) arrays, not {x.shape} and {y.shape}")
        stamps = (np.arange(x.shape[0], dtype=np.float64) if stamps_s is None
                  else np.asarray(stamps_s, dtype=np.float64)).tolist()
        out: list[Features] = []
        prev = previous
        run = self._run
        for i in range(x.shape[0]):
            f = run(x[i], y[i], stamps[i], prev if stream else None)
            out.append(f)
            prev = f
        return out

    # ----------------------------------------------------------------- the call

    def _run(
        self, x: np.ndarray, y: np.ndarray, stamp_s: float, previous: Features | None
    ) -> Features:
        """One compiled call on contiguous float64 points, then the result objects."""
        if x.size == 0:
            return no_corridor(stamp_s, self.name, "empty scan")
        theta0 = 0.0
        seeded = False
        if previous is not None and previous.corridor:
            theta0 = previous.wall_orientation_rad
            seeded = theta0 == theta0 and abs(theta0) != _INF  # finite
            if not seeded:
                theta0 = 0.0
        vals = self._features_packed(x, y, theta0, seeded, self._params).tolist()
        status = vals[0]
        if status != 0.0:
            return no_corridor(stamp_s, self.name, REASONS[int(status)].format(vals[1]))
        wall = vals[_H_WALL]
        n_lm = int(vals[_H_N_LANDMARKS])
        n_ob = int(vals[_H_N_OBSTACLES])
        return new_features({
            "stamp_s": stamp_s,
            "extractor": self.name,
            "corridor": True,
            "reason": None,
            "width_m": vals[_H_WIDTH],
            "wall_orientation_rad": wall,
            "robot_orientation_rad": -wall,
            "navigation_orientation_rad": vals[_H_NAV],
            "quality_m": vals[_H_QUALITY],
            "keep_right_target": (vals[_H_KEEP_X], vals[_H_KEEP_Y]),
            "right_wall_m": vals[_H_RIGHT],
            "left_wall_m": vals[_H_LEFT],
            "landmarks": landmarks_from(vals, _N_HEAD, n_lm) if n_lm else (),
            "obstacles": (obstacles_from(vals, _N_HEAD + _LM_COLS * n_lm, n_ob)
                          if n_ob else ()),
            "lines": (),
        })


def _parameters(o: RocoOptions) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The kernels' parameter vectors (see :mod:`plugins.features.roco_jit`)."""
    res = o.width_resolution_m
    prm = np.zeros(layout.N_PARAMS)
    prm[layout.P_BIN] = o.bin_m
    prm[layout.P_RES] = res
    prm[layout.P_TOL] = o.width_tolerance_m
    prm[layout.P_MIN_W] = o.min_width_m
    prm[layout.P_MAX_W] = o.max_width_m
    prm[layout.P_MAX_ALONG] = o.max_along_m
    prm[layout.P_MIN_POINTS] = o.min_points
    prm[layout.P_MIN_BINS] = o.min_bins
    prm[layout.P_MIN_SPAN] = o.min_span_m
    prm[layout.P_MIN_SUPPORT] = o.min_support
    prm[layout.P_MAX_ORIENT] = o.max_orientation_rad
    prm[layout.P_TANGENT] = float(o.tangent_seed)
    prm[layout.P_ITERATE] = float(o.iterate)
    prm[layout.P_MAX_ITER] = o.max_iterations
    prm[layout.P_CONVERGED] = o.converged_rad
    prm[layout.P_SUBBIN] = float(o.subbin)
    prm[layout.P_FIT] = float(o.fit)
    prm[layout.P_FIT_TOL] = o.fit_tolerance_m
    prm[layout.P_LO_Q] = int(o.min_width_m / res)
    prm[layout.P_HI_Q] = int(math.ceil(o.max_width_m / res))
    prm[layout.P_TOL_Q] = max(int(round(o.width_tolerance_m / res)), 0)
    prm[layout.P_TOL_Q1] = max(int(round(o.width_tolerance_m / res)), 1)
    prm[layout.P_SIDE_CAP] = o.side_vote_cap_m
    prm[layout.P_COVER_CAP] = o.wall_cover_cap_m
    prm[layout.P_WALL_MARGIN] = o.wall_margin if o.fit and o.wall_check else 0.0
    prm[layout.P_MAX_JUMP] = o.max_jump_rad
    prm[layout.P_KEEP_LEFT] = float(o.keep_side == "left")
    prm[layout.P_KEEP_DIST] = o.keep_distance_m
    r = o.landmark_rules
    lp = np.zeros(layout.N_LPARAMS)
    lp[layout.L_MIN_DEPTH] = r.min_depth_m
    lp[layout.L_DOOR_MIN] = r.door_min_m
    lp[layout.L_DOOR_MAX] = r.door_max_m
    lp[layout.L_BRANCH_DEPTH] = r.branch_min_depth_m
    lp[layout.L_BRANCH_MIN] = r.branch_min_m
    lp[layout.L_EXT_MAX] = r.extinguisher_max_m
    lp[layout.L_MAX_BUMP] = r.max_bump_depth_m
    lp[layout.L_MIN_EXTENT] = r.min_extent_m
    lp[layout.L_EDGE_GAP] = o.edge_gap_m
    lp[layout.L_MIN_POINTS] = o.landmark_min_points
    lp[layout.L_MAX_SPACING] = o.landmark_max_spacing_m
    lp[layout.L_MIN_SHARE] = o.landmark_min_share
    lp[layout.L_FLATNESS] = o.bump_flatness_m
    lp[layout.L_END_POINTS] = o.end_min_points
    lp[layout.L_END_COVER] = o.end_min_cover
    lp[layout.L_WANT] = float(o.landmarks)
    lp[layout.L_ATTACH_GAP] = o.bump_attach_gap_m
    lp[layout.L_OCCLUSION] = float(o.landmark_occlusion)
    q = o.obstacle_rules
    op = np.array([q.margin_m, q.gap_m, float(q.min_points), q.person_max_m, q.robot_max_m,
                   float(o.obstacles), q.protection_m, q.warning_m])
    return prm, lp, op


def gb_of(index: int, lo_q: int, res: float) -> float:
    """The width of histogram cell ``index`` (cells start at ``lo_q`` resolution steps)."""
    return (index + lo_q) * res


@hookimpl
def register_feature_extractors() -> list[type[FeatureExtractor]]:
    """ROCO."""
    return [RocoExtractor]

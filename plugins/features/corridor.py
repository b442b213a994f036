"""Helpers shared by the corridor feature extractors (ROCO and split-and-merge).

- :func:`processed_from_scan` turns a raw Scan into the layer I ``ProcessedScan`` (through
  :mod:`executive.datalayer` when it offers a processing function; else polar to x,y with the
  mounting pose and a zone verdict with no zones configured).
- :func:`classify_recess` / :func:`classify_bump` name a wall deviation (door, niche, branch,
  protrusion, fire extinguisher) from its depth and extent along the corridor.
- :func:`find_obstacles` clusters the points inside the corridor band into obstacles with a
  class hypothesis, the alternate orientation through the wider gap and the implied zone.

Frames: the robot frame is REP 103 (x forward, y left). The *corridor frame* used by the
extractors is the robot frame rotated by the wall orientation: ``u`` along the corridor (the
paper's y), ``v`` across it, positive to the left (the paper's x points to the right, so the
paper's ``x_left``/``x_right`` are our ``-v`` of the left/right wall).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, TypeVar

import numpy as np

from executive.datatypes import (
    Features,
    Landmark,
    LandmarkType,
    Obstacle,
    ObstacleClass,
    ProcessedScan,
    Scan,
    ZoneState,
    ZoneVerdict,
)
from executive.errors import ConfigError


@dataclass(frozen=True)
class LandmarkRules:
    """Thresholds that turn a wall deviation into a landmark type (metres).

    A recess (the wall steps back) at least ``min_depth_m`` deep is a door when its extent
    along the corridor lies in ``[door_min_m, door_max_m]``, a branch when it is at least
    ``branch_min_depth_m`` deep and ``branch_min_m`` long, else a niche. A bump into the
    corridor is a fire extinguisher when at most ``extinguisher_max_m`` long, else a
    protrusion; deeper than ``max_bump_depth_m`` it is an obstacle or an occlusion instead.
    """

    min_depth_m: float = 0.05
    door_min_m: float = 0.7
    door_max_m: float = 1.3
    branch_min_depth_m: float = 1.0
    branch_min_m: float = 1.4
    extinguisher_max_m: float = 0.42
    max_bump_depth_m: float = 0.45
    min_extent_m: float = 0.08


def classify_recess(extent_m: float, depth_m: float, rules: LandmarkRules) -> LandmarkType:
    """Type of a recess of ``extent_m`` along the wall and ``depth_m`` behind it."""
    if depth_m >= rules.branch_min_depth_m and extent_m >= rules.branch_min_m:
        return LandmarkType.BRANCH
    if rules.door_min_m <= extent_m <= rules.door_max_m:
        return LandmarkType.DOOR
    return LandmarkType.NICHE


def classify_bump(extent_m: float, depth_m: float, rules: LandmarkRules) -> LandmarkType:
    """Type of a bump of ``extent_m`` along the wall standing ``depth_m`` into the corridor."""
    del depth_m
    if extent_m <= rules.extinguisher_max_m:
        return LandmarkType.FIRE_EXTINGUISHER
    return LandmarkType.PROTRUSION


@dataclass(frozen=True)
class ObstacleRules:
    """Obstacle clustering and the size hypothesis (metres).

    Points inside the corridor band (``margin_m`` off both walls) are clustered in scan order
    with ``gap_m``; a cluster needs ``min_points``. Its size is the larger side of its
    bounding box in the corridor frame: up to ``person_max_m`` a person, up to
    ``robot_max_m`` a robot, beyond that unknown. The implied zone uses ``protection_m`` and
    ``warning_m`` (distance of the nearest cluster point from the robot).
    """

    margin_m: float = 0.12
    gap_m: float = 0.3
    min_points: int = 3
    person_max_m: float = 0.58
    robot_max_m: float = 1.4
    protection_m: float = 0.6
    warning_m: float = 1.5


def to_robot(u: np.ndarray | float, v: np.ndarray | float, theta: float) -> tuple[Any, Any]:
    """Corridor frame (rotated by wall orientation ``theta``) back to the robot frame."""
    c, s = math.cos(theta), math.sin(theta)
    return u * c - v * s, u * s + v * c


def wrap_half(angle_rad: float) -> float:
    """Wrap an undirected line angle to (-pi/2, pi/2]."""
    a = math.remainder(angle_rad, math.pi)
    return math.pi / 2.0 if a == -math.pi / 2.0 else a


def find_obstacles(
    u: np.ndarray,
    v: np.ndarray,
    *,
    theta: float,
    left_m: float,
    right_m: float,
    until_u_m: float,
    rules: ObstacleRules,
) -> tuple[Obstacle, ...]:
    """Obstacles from points (in scan order, corridor frame) between the walls.

    ``left_m``/``right_m`` are the wall offsets ``v`` (left > right); points beyond
    ``until_u_m`` (an end wall) are ignored. Vectorised: one pass to mask and split.
    """
    inside = (v < left_m - rules.margin_m) & (v > right_m + rules.margin_m)
    inside &= (u > 0.05) & (u < until_u_m)
    idx = np.flatnonzero(inside)
    if idx.size < rules.min_points:
        return ()
    pu, pv = u[idx], v[idx]
    jump = np.hypot(np.diff(pu), np.diff(pv)) > rules.gap_m
    starts = np.concatenate(([0], np.flatnonzero(jump) + 1))
    ends = np.concatenate((starts[1:], [idx.size]))
    keep = (ends - starts) >= rules.min_points
    if not keep.any():
        return ()
    starts, ends = starts[keep], ends[keep]
    umin = np.minimum.reduceat(pu, starts)
    umax = np.maximum.reduceat(pu, starts)
    vmin = np.minimum.reduceat(pv, starts)
    vmax = np.maximum.reduceat(pv, starts)
    dist = np.minimum.reduceat(np.hypot(pu, pv), starts)
    out = []
    for k in range(len(starts)):
        a, b = int(starts[k]), int(ends[k]) - 1
        size = max(float(umax[k] - umin[k]), float(vmax[k] - vmin[k]))
        if size <= rules.person_max_m:
            cls = ObstacleClass.PERSON
        elif size <= rules.robot_max_m:
            cls = ObstacleClass.ROBOT
        else:
            cls = ObstacleClass.UNKNOWN
        gap_left = left_m - float(vmax[k])
        gap_right = float(vmin[k]) - right_m
        target_v = (
            (left_m + float(vmax[k])) / 2.0 if gap_left >= gap_right
            else (right_m + float(vmin[k])) / 2.0
        )
        cu = float(np.mean(pu[a : b + 1]))
        cv = float(np.mean(pv[a : b + 1]))
        tx, ty = to_robot(float(umin[k]), target_v, theta)
        x, y = to_robot(cu, cv, theta)
        near = float(dist[k])
        zone = (
            ZoneState.PROTECTION if near <= rules.protection_m
            else ZoneState.WARNING if near <= rules.warning_m
            else ZoneState.FREE
        )
        out.append(
            Obstacle(
                x_m=float(x),
                y_m=float(y),
                extent_m=float(math.hypot(pu[b] - pu[a], pv[b] - pv[a])),
                cls=cls,
                alternate_orientation_rad=math.atan2(ty, tx),
                implied_zone=zone,
                right_gap_m=gap_right,
                left_gap_m=gap_left,
            )
        )
    return tuple(out)


# --------------------------------------------------------------------------- layer I glue


def processed_from_scan(scan: Scan) -> ProcessedScan:
    """Layer I processing of ``scan`` for the extractors.

    Uses :meth:`executive.datalayer.DataLayer.process` (default zones) when the data layer
    is installed; otherwise converts polar to x,y in the robot frame with
    the mounting pose (``nan`` for invalid or no-return beams) and gives a zone verdict for no
    zones configured (free, nearest return, no speed limit).
    """
    fn = _datalayer_function()
    if fn is not None:
        return fn(scan)
    r = np.asarray(scan.ranges_m, dtype=np.float64)
    ok = np.isfinite(r) & (r > 0.0)
    pose = scan.sensor_pose
    a = scan.angles_rad + pose.yaw_rad
    with np.errstate(invalid="ignore"):
        x = np.where(ok, pose.x_m + r * np.cos(a), np.nan)
        y = np.where(ok, pose.y_m + r * np.sin(a), np.nan)
    nearest = float(r[ok].min()) if ok.any() else math.inf
    verdict = ZoneVerdict(
        state=ZoneState.FREE,
        nearest_m=nearest,
        cluster_length_m=0.0,
        speed_limit_mps=math.inf,
        valid_beams=int(ok.sum()),
        zone=None,
        stamp_s=scan.stamp_s,
    )
    return ProcessedScan(scan=scan, x_m=x, y_m=y, verdict=verdict)


_DATA_LAYER: Any = None


def _datalayer_function() -> Any:
    """The data layer's single-scan processing (default zones), if the module is there."""
    global _DATA_LAYER
    if _DATA_LAYER is None:
        try:
            from executive.datalayer import DataLayer
        except ImportError:
            return None
        _DATA_LAYER = DataLayer()
    return _DATA_LAYER.process


# --------------------------------------------------------------------------- results


def no_corridor(stamp_s: float, extractor: str, reason: str, **extra: Any) -> Features:
    """``Features(corridor=False)`` with ``reason``."""
    return Features(stamp_s=stamp_s, extractor=extractor, corridor=False, reason=reason, **extra)


def landmark(
    kind: LandmarkType, u: float, v: float, extent_m: float, *, theta: float,
    side: str | None, depth_m: float,
) -> Landmark:
    """A landmark at corridor-frame ``(u, v)`` expressed in the robot frame."""
    x, y = to_robot(u, v, theta)
    return Landmark(
        type=kind, x_m=float(x), y_m=float(y), extent_m=float(extent_m), side=side,
        depth_m=float(depth_m),
    )


OptionsT = TypeVar("OptionsT")


def with_overrides(base: OptionsT, overrides: dict[str, Any], *, extractor: str) -> OptionsT:
    """``base`` (a frozen options dataclass) with ``overrides`` applied.

    An unknown option name is a ConfigError naming the extractor and the known options.
    """
    known = {f.name for f in dataclasses.fields(base)}  # type: ignore[arg-type]
    unknown = sorted(set(overrides) - known)
    if unknown:
        raise ConfigError(
            f"unknown {extractor} option {unknown[0]!r}; known: {', '.join(sorted(known))}"
        )
    return dataclasses.replace(base, **overrides)  # type: ignore[type-var]

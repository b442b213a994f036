"""Survey: a corridor's ``<RightWall>`` / ``<LeftWall>`` element lists from a recorded ride.

The paper: the wall part "can either be generated automatically from a floor plan or by a
ride of the robot in the corridor". :func:`survey_corridor` takes the scans of a ride with
the robot's pose at each (odometry or corrected), projects every valid return into the
frame of the corridor named (its ``<Corridor>`` line gives origin, heading and width), and
per wall builds a depth profile in bins of ``bin_m`` along the corridor: the median of how
far the returns lie behind (> 0) or in front of (< 0) the wall line. Runs of bins then become
elements: a recess 0.7–1.3 m long and less than 20 cm deep is a door (11), other recesses
niches (21); a bump (half ``min_depth_m`` out) deeper than 10 cm and at most 0.6 m long
a fire extinguisher (31), other bumps protrusions (16); a
stretch with no wall (nothing, or returns far behind the line) is left open (a branch); the
rest is plain wall (1). Elements shallower than ``min_depth_m`` (door signs) are wall.

Passage doors standing open across the corridor and door signs cannot be told from a ride
and are not produced. :func:`corridor_section` writes the surveyed corridor through the
spatial-database writer (``<Corridor>``, ``<Branch>``, the two walls; no offices, no codes).
:func:`record_ride` writes a simulated ride as a CARMEN log (``FLASER`` lines, front laser)
that ``ariadne building survey`` reads back through the ``carmen`` sensor plugin.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import replace
from pathlib import Path

import numpy as np

from executive.datatypes import Pose, Scan
from executive.spatialdb.model import Building, Corridor, WallElement, WallSide
from executive.spatialdb.writer import write_text

_WALL, _RECESS, _BUMP, _OPEN = 0, 1, 2, 3


def corridor_points(corridor: Corridor, rides: Iterable[tuple[Sequence[Scan], Pose]]
                    ) -> tuple[np.ndarray, np.ndarray]:
    """All valid returns of a ride in the corridor frame: ``(along, lateral)`` arrays."""
    c, s = math.cos(corridor.orientation_rad), math.sin(corridor.orientation_rad)
    ox, oy = corridor.origin_m[0], corridor.origin_m[1]
    alongs: list[np.ndarray] = []
    lats: list[np.ndarray] = []
    for scans, pose in rides:
        for scan in scans:
            sensor = pose.compose(scan.sensor_pose)
            ok = np.isfinite(scan.ranges_m)
            r = scan.ranges_m[ok]
            a = scan.angles_rad[ok] + sensor.yaw_rad
            gx = sensor.x_m + r * np.cos(a) - ox
            gy = sensor.y_m + r * np.sin(a) - oy
            alongs.append(gx * c + gy * s)
            lats.append(-gx * s + gy * c)
    if not alongs:
        return np.zeros(0), np.zeros(0)
    return np.concatenate(alongs), np.concatenate(lats)


def depth_profile(corridor: Corridor, along: np.ndarray, lateral: np.ndarray, side: str, *,
                  bin_m: float = 0.02, window_m: float = 0.6) -> np.ndarray:
    """Median depth per bin behind the ``side`` wall line (``nan``: no return in the bin).

    Only returns within ``window_m`` in front of the line or up to 1 m behind it count
    (people and the far wall stay out); a bin with returns further behind is ``inf`` (open).
    """
    half = corridor.width_m / 2.0
    depth = (-lateral if side == "R" else lateral) - half
    n = int(math.ceil(corridor.length_m / bin_m))
    idx = np.floor(along / bin_m).astype(np.int64)
    inside = (idx >= 0) & (idx < n) & (depth >= -window_m)
    near = inside & (depth <= 0.6)
    far = inside & (depth > 1.0)
    out = np.full(n, np.nan)
    if near.any():
        order = np.lexsort((depth[near], idx[near]))
        bins, dep = idx[near][order], depth[near][order]
        starts = np.searchsorted(bins, np.arange(n))
        ends = np.searchsorted(bins, np.arange(n), side="right")
        has = ends > starts
        mid = (starts + ends - 1) // 2
        out[has] = dep[mid[has]]
    far_count = np.bincount(idx[far], minlength=n)
    near_count = np.bincount(idx[near], minlength=n)
    out[(far_count > near_count) | np.isnan(out) & (far_count > 0)] = np.inf
    return out


def _runs(labels: np.ndarray) -> list[tuple[int, int, int]]:
    """``(label, start, end)`` runs of equal labels (end exclusive)."""
    if not len(labels):
        return []
    change = np.flatnonzero(np.diff(labels)) + 1
    starts = np.concatenate([[0], change])
    ends = np.concatenate([change, [len(labels)]])
    return [(int(labels[a]), int(a), int(b)) for a, b in zip(starts, ends, strict=True)]


def _smooth_labels(labels: np.ndarray, min_bins: int) -> np.ndarray:
    """Absorb runs shorter than ``min_bins`` into their left neighbour (noise, jambs)."""
    out = labels.copy()
    for label, a, b in _runs(out):
        if b - a < min_bins and a > 0 and label != _OPEN:
            out[a:b] = out[a - 1]
    return out


def wall_elements(profile: np.ndarray, *, bin_m: float = 0.02, min_depth_m: float = 0.05,
                  min_length_m: float = 0.1) -> tuple[WallElement, ...]:
    """Wall elements (SI, file order) from a depth profile (see the module docstring)."""
    n = len(profile)
    filled = profile.copy()
    # short gaps without returns inherit their neighbours (a beam gap, a person's shadow)
    finite_or_open = ~np.isnan(filled)
    if finite_or_open.any():
        idx = np.where(finite_or_open, np.arange(n), 0)
        np.maximum.accumulate(idx, out=idx)
        filled = np.where(np.isnan(filled), filled[idx], filled)
    labels = np.full(n, _WALL, dtype=np.int64)
    labels[np.isinf(filled) | np.isnan(filled)] = _OPEN
    fin = np.isfinite(filled)
    labels[fin & (filled >= min_depth_m)] = _RECESS
    labels[fin & (filled <= -min_depth_m / 2.0)] = _BUMP
    labels = _smooth_labels(labels, max(int(round(min_length_m / bin_m)), 1))
    out: list[WallElement] = []
    for label, a, b in _runs(labels):
        start, length = a * bin_m, (b - a) * bin_m
        if label == _OPEN:
            continue
        depth = float(np.median(filled[a:b])) if label != _WALL else 0.0
        out.append(_element(label, start, length, depth))
    return tuple(out)


def _element(label: int, start: float, length: float, depth: float) -> WallElement:
    start, length, depth = round(start, 2), round(length, 2), round(depth, 2)
    if label == _RECESS:
        if 0.7 <= length <= 1.3 and depth < 0.2:
            return WallElement(11, "8b4513", 0.05, start, length, depth, 3, 2.1, "0", 0.0, "0")
        return WallElement(21, "ffffff", 0.2, start, length, depth, 2, 2.2, "0", 0.0, "0")
    if label == _BUMP:
        if depth <= -0.1 and length <= 0.6:
            return WallElement(31, "ff0000", 0.16, start, length, depth, 3, 1.2, "0", 0.0, "0")
        return WallElement(16, "ffffff", 0.25, start, length, depth, 3, 2.0, "0", 0.0, "0")
    return WallElement(1, "ffffff", 0.2, start, length, 0.0, 0, 0.0, "0", 0.0, "0")


def survey_corridor(building: Building, number: int,
                    rides: Iterable[tuple[Sequence[Scan], Pose]], *,
                    bin_m: float = 0.02) -> Corridor:
    """Corridor ``number`` with both walls rebuilt from a ride (``(scans, pose)`` pairs)."""
    corridor = building.corridor(number)
    along, lateral = corridor_points(corridor, rides)
    walls = {}
    for side in ("R", "L"):
        profile = depth_profile(corridor, along, lateral, side, bin_m=bin_m)
        walls[side] = WallSide(wall_elements(profile, bin_m=bin_m))
    return replace(corridor, right_wall=walls["R"], left_wall=walls["L"], offices=(),
                   codes=(), elided=frozenset())


def corridor_section(corridor: Corridor) -> str:
    """The corridor's sections in the spatial-database format (via the writer)."""
    return write_text(Building(corridors=(corridor,)))


def _surveyable(e: WallElement) -> str | None:
    if e.is_door and not e.is_passage_door and abs(e.depth_m) >= 0.05:
        return "door"
    if e.is_niche:
        return "niche"
    if e.is_protrusion:
        return "protrusion"
    return None


def compare_walls(truth: Corridor, surveyed: Corridor, *, tolerance_m: float = 0.10,
                  search_m: float = 0.5) -> tuple[int, int, list[float]]:
    """How many doors, niches and protrusions of ``truth`` the survey found.

    Returns ``(found, total, errors)``: an element is found when the survey has one of the
    same kind on the same wall whose start and end both lie within ``tolerance_m``;
    ``errors`` holds the larger of the start and end errors of every element paired within
    ``search_m``.
    """
    found = total = 0
    errors: list[float] = []
    for side in ("R", "L"):
        got = [(e, _surveyable(e)) for e in surveyed.wall(side).elements]
        for e in truth.wall(side).elements:
            kind = _surveyable(e)
            if kind is None:
                continue
            total += 1
            best = math.inf
            for g, gk in got:
                if gk == kind:
                    best = min(best, max(abs(g.position_m - e.position_m), abs(g.end_m - e.end_m)))
            if best <= search_m:
                errors.append(best)
            if best <= tolerance_m:
                found += 1
    return found, total, errors


def record_ride(steps: Iterable[tuple[Scan, Pose]], path: str | Path) -> int:
    """Write a ride as a CARMEN log of ``FLASER`` lines (front laser, 181 beams); return
    the number of scans. ``steps`` yields ``(front scan, odometry pose)``."""
    lines = ["# ariadne simulated ride (record_ride)"]
    count = 0
    mount_x: float | None = None
    for scan, pose in steps:
        if mount_x is None:
            mount_x = scan.sensor_pose.x_m
            lines.append(f"PARAM robot_frontlaser_offset {mount_x:.3f} ariadne 0.0")
        laser = pose.compose(scan.sensor_pose)
        ranges = np.where(np.isfinite(scan.ranges_m), scan.ranges_m, 81.91)
        values = " ".join(f"{r:.3f}" for r in ranges)
        lines.append(
            f"FLASER {scan.beams} {values} {laser.x_m:.4f} {laser.y_m:.4f} {laser.yaw_rad:.6f} "
            f"{pose.x_m:.4f} {pose.y_m:.4f} {pose.yaw_rad:.6f} {scan.stamp_s:.4f} ariadne "
            f"{scan.stamp_s:.4f}")
        count += 1
    Path(path).write_text("\n".join(lines) + "\n", encoding="utf-8")
    return count

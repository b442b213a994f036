"""The virtual sensor of layer III: what the world model expects the robot to see.

From the spatial database and a pose, :class:`VirtualSensor` returns the corridor features
a scan taken there should show, in the same :class:`~executive.datatypes.Features` type that
layer II produces (robot frame, radians): corridor width, wall orientation, distances to the
right and left walls, and the landmarks in view — door frames, niches, protrusions, fire
extinguishers, branches (openings into linked corridors) and the ends of the corridor.

Each corridor's landmarks are tabulated once (:class:`CorridorMap`, cached per corridor:
numpy arrays of type, centre, extent, side, depth and face) so a query is a few vectorised
operations on a handful of rows. Ends of the corridor are *candidates*: the end walls, a
passage door's leaf (fire door, sliding door: closed it ends the view, open it does not) and
the far wall of a corridor met head-on at an open end; a matcher picks the candidate an
observed end fits.

Corridor-local frame as in :mod:`executive.spatialdb.model`: ``along`` from the corridor
start, ``lateral`` positive to the left; ``heading`` is the robot's yaw relative to the
corridor axis.
"""

from __future__ import annotations

import math
from bisect import bisect_left, bisect_right
from dataclasses import dataclass

import numpy as np

from executive.datatypes import Features, Landmark, LandmarkType, Pose, wrap_angle
from executive.spatialdb.locate import CorridorLocator
from executive.spatialdb.model import Building, Corridor, WallElement

#: Integer codes of the landmark types in the tables (index into :data:`TYPE_ORDER`).
TYPE_ORDER: tuple[LandmarkType, ...] = (
    LandmarkType.DOOR,
    LandmarkType.NICHE,
    LandmarkType.PROTRUSION,
    LandmarkType.FIRE_EXTINGUISHER,
    LandmarkType.BRANCH,
    LandmarkType.END_OF_CORRIDOR,
)
TYPE_CODE: dict[LandmarkType, int] = {t: i for i, t in enumerate(TYPE_ORDER)}

#: Elements shallower than this (door signs, skirting) are invisible to layer II.
MIN_DEPTH_M = 0.04
#: A gap between wall elements at least this long is an opening (a branch).
MIN_OPENING_M = 0.5
_NAME = "virtual"


def element_landmark(element: WallElement) -> LandmarkType | None:
    """The landmark type a wall element shows to a laser, ``None`` if it shows none.

    Doors in the wall (office and elevator doors) are door frames when recessed; a passage
    door (12, 13, 15) shows nothing on the wall (its leaf is an end-of-corridor candidate).
    """
    depth = element.depth_m
    if abs(depth) < MIN_DEPTH_M or element.is_door_sign or element.is_optical_line:
        return None
    if element.is_door:
        return None if element.is_passage_door else LandmarkType.DOOR
    if element.is_niche:
        return LandmarkType.NICHE
    if element.is_protrusion:
        return LandmarkType.PROTRUSION
    if element.is_fire_extinguisher:
        return LandmarkType.FIRE_EXTINGUISHER
    return LandmarkType.NICHE if depth > 0 else LandmarkType.PROTRUSION


@dataclass(frozen=True, eq=False)
class CorridorMap:
    """The landmark table of one corridor (corridor frame, read-only arrays).

    Row ``i``: ``types[i]`` (code into :data:`TYPE_ORDER`), ``centres_m[i]`` (along),
    ``extents_m[i]`` (along), ``sides[i]`` (``-1`` right, ``+1`` left, ``0`` across the
    corridor: an end), ``depths_m[i]`` (> 0 recessed, < 0 sticking out), ``faces_m[i]``
    (lateral of the face). ``ends_m`` are the along positions of end-of-corridor
    candidates, ``end_dirs`` ``+1`` for an end ahead when driving towards growing along.
    """

    number: int
    width_m: float
    length_m: float
    orientation_rad: float
    origin_m: tuple[float, float, float]
    types: np.ndarray
    centres_m: np.ndarray
    extents_m: np.ndarray
    sides: np.ndarray
    depths_m: np.ndarray
    faces_m: np.ndarray
    ends_m: np.ndarray
    end_dirs: np.ndarray

    def to_local(self, x_m: float, y_m: float) -> tuple[float, float]:
        """Corridor-local ``(along, lateral)`` of a global point."""
        c, s = math.cos(self.orientation_rad), math.sin(self.orientation_rad)
        dx, dy = x_m - self.origin_m[0], y_m - self.origin_m[1]
        return dx * c + dy * s, -dx * s + dy * c

    def to_global(self, along_m: float, lateral_m: float) -> tuple[float, float]:
        """Global ``(x, y)`` of a corridor-local point."""
        c, s = math.cos(self.orientation_rad), math.sin(self.orientation_rad)
        return (self.origin_m[0] + along_m * c - lateral_m * s,
                self.origin_m[1] + along_m * s + lateral_m * c)

    def landmark_rows(self, kinds: tuple[LandmarkType, ...] | None = None) -> np.ndarray:
        """Indices of the rows of the given kinds (all rows if ``None``)."""
        if kinds is None:
            return np.arange(len(self.types))
        return np.flatnonzero(np.isin(self.types, [TYPE_CODE[k] for k in kinds]))


def _ro(values: list[float] | list[int], dtype: type) -> np.ndarray:
    array = np.array(values, dtype=dtype)
    array.setflags(write=False)
    return array


def _openings(corridor: Corridor, side: str) -> list[tuple[float, float]]:
    """Gaps (start, end) along a wall not covered by any element."""
    spans = sorted((e.position_m, e.end_m) for e in corridor.wall(side).elements
                   if not e.is_optical_line)
    if not spans:
        return []
    out: list[tuple[float, float]] = []
    cursor = 0.0
    for a0, a1 in spans:
        if a0 - cursor >= MIN_OPENING_M:
            out.append((cursor, a0))
        cursor = max(cursor, a1)
    if corridor.length_m - cursor >= MIN_OPENING_M:
        out.append((cursor, corridor.length_m))
    return out


def _ray_hits(segments: np.ndarray, origin: tuple[float, float], direction: tuple[float, float],
              max_m: float) -> np.ndarray:
    """Distances along one ray to every segment it crosses (vectorised, sorted)."""
    if not len(segments):
        return np.zeros(0)
    ox, oy = origin
    dx, dy = direction
    x0, y0, x1, y1 = segments.T
    ex, ey = x1 - x0, y1 - y0
    denom = dx * ey - dy * ex
    ok = np.abs(denom) > 1e-12
    safe = np.where(ok, denom, 1.0)
    t = ((x0 - ox) * ey - (y0 - oy) * ex) / safe
    u = ((x0 - ox) * dy - (y0 - oy) * dx) / safe
    hit = ok & (t > 1e-6) & (t <= max_m) & (u >= -1e-9) & (u <= 1.0 + 1e-9)
    return np.sort(t[hit])


def build_corridor_map(building: Building, corridor: Corridor, *,
                       floor_segments: np.ndarray | None = None) -> CorridorMap:
    """Tabulate the landmarks and end candidates of ``corridor``.

    ``floor_segments`` (``(N, 4)`` global metres, doors closed) are the blocking segments of
    the corridor's level, used to find the far wall seen through an open end; without them
    only the end walls and passage doors are end candidates.
    """
    half = corridor.width_m / 2.0
    types: list[int] = []
    centres: list[float] = []
    extents: list[float] = []
    sides: list[int] = []
    depths: list[float] = []
    faces: list[float] = []
    ends: list[float] = []
    end_dirs: list[int] = []
    for side, sign in (("R", -1), ("L", 1)):
        for e in corridor.wall(side).elements:
            if e.is_passage_door:
                for d in (1, -1):
                    ends.append(e.centre_m)
                    end_dirs.append(d)
                continue
            kind = element_landmark(e)
            if kind is None:
                continue
            types.append(TYPE_CODE[kind])
            centres.append(e.centre_m)
            extents.append(e.length_m)
            sides.append(sign)
            depths.append(e.depth_m)
            faces.append(sign * (half + e.depth_m))
        for a0, a1 in _openings(corridor, side):
            types.append(TYPE_CODE[LandmarkType.BRANCH])
            centres.append(0.5 * (a0 + a1))
            extents.append(a1 - a0)
            sides.append(sign)
            depths.append(math.inf)
            faces.append(sign * math.inf)
    # Ends: the end walls, or what a ray down the centre line meets beyond an open end.
    c, s = math.cos(corridor.orientation_rad), math.sin(corridor.orientation_rad)
    mid = corridor.to_global(corridor.length_m / 2.0, 0.0)
    for direction, end in ((1, corridor.length_m), (-1, 0.0)):
        found = False
        if floor_segments is not None and len(floor_segments):
            hits = _ray_hits(floor_segments, mid, (direction * c, direction * s),
                             corridor.length_m / 2.0 + 30.0)
            hits = hits[hits >= corridor.length_m / 2.0 - 0.05]
            if len(hits):
                ends.append(corridor.length_m / 2.0 + direction * float(hits[0]))
                end_dirs.append(direction)
                found = True
        if not found:
            ends.append(end)
            end_dirs.append(direction)
    for e in ends:
        types.append(TYPE_CODE[LandmarkType.END_OF_CORRIDOR])
        centres.append(e)
        extents.append(corridor.width_m)
        sides.append(0)
        depths.append(0.0)
        faces.append(0.0)
    return CorridorMap(
        number=corridor.number,
        width_m=corridor.width_m,
        length_m=corridor.length_m,
        orientation_rad=corridor.orientation_rad,
        origin_m=corridor.origin_m,
        types=_ro(types, np.int64),
        centres_m=_ro(centres, np.float64),
        extents_m=_ro(extents, np.float64),
        sides=_ro(sides, np.int64),
        depths_m=_ro(depths, np.float64),
        faces_m=_ro(faces, np.float64),
        ends_m=_ro(ends, np.float64),
        end_dirs=_ro(end_dirs, np.int64),
    )


#: One row of a corridor as :meth:`VirtualSensor.expected` reads it: row index, type, centre
#: along, extent, side (-1 right, +1 left, 0 end), depth (absolute, 0 if unknown), lateral of
#: the face (the wall line for an opening).
_ViewRow = tuple[int, LandmarkType, float, float, int, float, float]


@dataclass(frozen=True, eq=False)
class _ViewTable:
    """A corridor's rows for the per-cycle query: wall rows sorted by centre, end rows with
    their direction (``+1``: seen when looking towards growing along)."""

    cmap: CorridorMap
    centres_m: list[float]
    walls: list[_ViewRow]
    ends: list[tuple[_ViewRow, int]]


class VirtualSensor:
    """Expected corridor features at a pose, from the spatial database (layer III).

    ``view_m`` is how far along the corridor, ahead and behind, landmarks count as in view
    (layer II reliably reports them within a few metres); ``rear`` says whether a rear
    scanner looks behind the robot (else only landmarks ahead are expected).
    Corridor tables are built on first use and cached.
    """

    def __init__(self, building: Building, *, view_m: float = 6.0, rear: bool = True) -> None:
        self.building = building
        self.view_m = float(view_m)
        self.rear = rear
        self._maps: dict[int, CorridorMap] = {}
        self._floor_segments: dict[int, np.ndarray] = {}
        self._locator: CorridorLocator | None = None
        self._tables: dict[int, _ViewTable] = {}

    # ----------------------------------------------------------------- tables

    def corridor_map(self, number: int) -> CorridorMap:
        """The (cached) landmark table of corridor ``number``."""
        found = self._maps.get(number)
        if found is None:
            corridor = self.building.corridor(number)
            level = self.building.level_of(corridor)
            found = build_corridor_map(self.building, corridor,
                                       floor_segments=self._segments(level))
            self._maps[number] = found
        return found

    def _segments(self, level: int) -> np.ndarray:
        seg = self._floor_segments.get(level)
        if seg is None:
            from executive.spatialdb.geometry import floor_geometry

            geometry = floor_geometry(self.building, level)
            seg = geometry.segments[geometry.obstacles()]
            self._floor_segments[level] = seg
        return seg

    # ----------------------------------------------------------------- locating

    def locate(self, pose: Pose, *, prefer: int | None = None) -> tuple[int, float, float] | None:
        """``(corridor, along_m, lateral_m)`` of a global pose, ``None`` outside all corridors.

        Where corridors overlap, ``prefer`` wins if the point lies in it, else the corridor
        whose centre line is nearest relative to its width; office corridors win over
        junctions and elevators when equally near.
        """
        if self._locator is None:
            self._locator = CorridorLocator(
                self.building, penalty=lambda c: 0.0 if c.type == 0 else 0.5
            )
        return self._locator.locate(pose, prefer=prefer)

    # ----------------------------------------------------------------- expectations

    def _view_table(self, number: int) -> _ViewTable:
        """The (cached) rows of corridor ``number`` as plain floats, for :meth:`expected`."""
        found = self._tables.get(number)
        if found is None:
            m = self.corridor_map(number)
            half = m.width_m / 2.0
            rows: list[_ViewRow] = []
            for i in range(len(m.types)):
                face, side, depth = float(m.faces_m[i]), int(m.sides[i]), float(m.depths_m[i])
                rows.append((i, TYPE_ORDER[int(m.types[i])], float(m.centres_m[i]),
                             float(m.extents_m[i]), side,
                             abs(depth) if math.isfinite(depth) else 0.0,
                             face if math.isfinite(face) else side * half))
            walls = sorted((r for r in rows if r[4] != 0), key=lambda r: r[2])
            n_end = len(m.ends_m)
            ends = [(r, int(m.end_dirs[k])) for k, r in enumerate(rows[len(rows) - n_end:])]
            found = _ViewTable(m, [r[2] for r in walls], walls, ends)
            self._tables[number] = found
        return found

    def expected(self, corridor: int, along_m: float, lateral_m: float, heading_rad: float,
                 *, stamp_s: float = 0.0) -> Features:
        """The features expected at ``along_m``/``lateral_m`` with ``heading_rad`` relative to
        the axis of ``corridor`` (robot frame, as layer II would report them).

        The wall landmarks in view come from a bisection of the corridor's rows sorted by
        centre; of the end candidates only the nearest in each direction can be seen.
        """
        table = self._view_table(corridor)
        m = table.cmap
        wall = wrap_half(-heading_rad)
        cos_h, sin_h = math.cos(heading_rad), math.sin(heading_rad)
        forward = 1 if cos_h >= 0.0 else -1
        view = self.view_m
        behind = view if self.rear else 0.0
        lo, hi = (along_m - behind, along_m + view) if forward > 0 else (along_m - view,
                                                                         along_m + behind)
        centres = table.centres_m
        chosen = table.walls[bisect_left(centres, lo):bisect_right(centres, hi)]
        nearest: dict[int, tuple[float, _ViewRow]] = {}
        for row, d in table.ends:
            ahead = d * (row[2] - along_m)
            if ahead > 0.0 and (d not in nearest or ahead < nearest[d][0]):
                nearest[d] = (ahead, row)
        for _ahead, row in nearest.values():
            rel = forward * (row[2] - along_m)
            if -behind <= rel <= 25.0:
                chosen.append(row)
        chosen.sort()
        landmarks = []
        for _i, kind, centre, extent, side, depth, face in chosen:
            d_along = centre - along_m
            d_lat = face - lateral_m
            sign = side * forward
            landmarks.append(Landmark(
                type=kind,
                x_m=d_along * cos_h + d_lat * sin_h,
                y_m=-d_along * sin_h + d_lat * cos_h,
                extent_m=extent,
                side="left" if sign > 0 else ("right" if sign < 0 else None),
                depth_m=depth,
            ))
        half = m.width_m / 2.0
        right = half + forward * lateral_m
        left = half - forward * lateral_m
        return Features(
            stamp_s=stamp_s,
            extractor=_NAME,
            corridor=True,
            width_m=m.width_m,
            wall_orientation_rad=wall,
            robot_orientation_rad=-wall,
            navigation_orientation_rad=wall,
            quality_m=2.0 * view,
            right_wall_m=right,
            left_wall_m=left,
            landmarks=tuple(landmarks),
        )

    def expected_at(self, pose: Pose, *, prefer: int | None = None,
                    stamp_s: float = 0.0) -> tuple[int, Features] | None:
        """The corridor a global ``pose`` is in and the features expected there."""
        found = self.locate(pose, prefer=prefer)
        if found is None:
            return None
        number, along, lateral = found
        heading = wrap_angle(pose.yaw_rad - self.corridor_map(number).orientation_rad)
        return number, self.expected(number, along, lateral, heading, stamp_s=stamp_s)


def _side_name(sign: int) -> str | None:
    """Robot-frame side of a corridor side (``sign`` already flipped when driving back)."""
    if sign > 0:
        return "left"
    if sign < 0:
        return "right"
    return None


def wrap_half(angle_rad: float) -> float:
    """Wrap an axis direction to (-pi/2, pi/2] (a corridor has no forward sense)."""
    wrapped = math.remainder(angle_rad, math.pi)
    return math.pi / 2 if wrapped == -math.pi / 2 else wrapped

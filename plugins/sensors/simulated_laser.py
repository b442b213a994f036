"""The simulated laser scanner: raycasts one floor of a building plus moving people and robots.

The core is :func:`raycast`, a pure vectorised function over plain segment arrays
(``(N, 4)``: ``x0, y0, x1, y1`` in metres, floor frame). Only nearby geometry is considered:
a :class:`SegmentGrid` (uniform grid, CSR buckets) returns the segments within the maximum
range of the sensor, and each candidate segment is then intersected only with the beams that
fall inside the angle it subtends, so the work per scan is proportional to the number of
(beam, nearby segment) pairs rather than beams x all segments.

:class:`SimulatedLaserSensor` (registered as ``simulated_laser``) wraps the core as a layer I
sensor: building geometry of one level (through :func:`executive.spatialdb.geometry.floor_geometry`)
or plain segments, door leaves open or closed, dynamic circles and boxes, Gaussian range
noise, dropouts (``nan``), spurious max-range returns (``inf``), a seeded RNG and a mounting
pose. The simulator drives it one scan at a time with :meth:`SimulatedLaserSensor.scan_at`;
:meth:`SimulatedLaserSensor.scans` streams scans for poses from a callable or an iterable.

Scan conventions: beams run counter-clockwise from ``-fov/2`` to ``+fov/2`` in the sensor
frame (REP 103), ``inf`` means nothing within the maximum range, ``nan`` an invalid beam.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar, cast

import numpy as np
import structlog

from executive.datatypes import Pose, Scan, SensorMetadata
from executive.errors import ConfigError
from executive.hookspecs import hookimpl
from executive.interfaces import Sensor

log = structlog.get_logger()

_EPS = 1e-12


# --------------------------------------------------------------------------- dynamic objects


@dataclass(frozen=True)
class Circle:
    """A round dynamic obstacle (a person) in the floor frame."""

    x_m: float
    y_m: float
    radius_m: float = 0.25


@dataclass(frozen=True)
class Box:
    """A rectangular dynamic obstacle (a robot, a trolley) in the floor frame.

    ``length_m`` runs along ``yaw_rad``, ``width_m`` across it; ``(x_m, y_m)`` is the centre.
    """

    x_m: float
    y_m: float
    length_m: float = 0.8
    width_m: float = 0.6
    yaw_rad: float = 0.0

    def segments(self) -> np.ndarray:
        """The four sides as a ``(4, 4)`` segment array."""
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        hl, hw = self.length_m / 2.0, self.width_m / 2.0
        local = np.array([[hl, hw], [-hl, hw], [-hl, -hw], [hl, -hw]])
        rot = np.array([[c, -s], [s, c]])
        corners = local @ rot.T + np.array([self.x_m, self.y_m])
        out = np.empty((4, 4))
        out[:, :2] = corners
        out[:, 2:] = corners[_NEXT_CORNER]  # each corner to the next one
        return out


_NEXT_CORNER = np.array([1, 2, 3, 0])


DynamicObject = Circle | Box


# --------------------------------------------------------------------------- spatial index


class SegmentGrid:
    """Uniform-grid index over segments: which segments come near a disk.

    Each segment is entered in every cell its bounding box touches (CSR layout:
    ``starts``/``items``). :meth:`near` returns the unique indices of the segments in the
    cells that overlap the square around a disk; callers still test the exact geometry.
    """

    def __init__(self, segments: np.ndarray, *, cell_m: float = 2.0) -> None:
        seg = np.asarray(segments, dtype=np.float64).reshape(-1, 4)
        self.segments = seg
        self.cell_m = float(cell_m)
        if len(seg) == 0:
            self.origin = np.zeros(2)
            self.shape = (1, 1)
            self.starts = np.zeros(2, dtype=np.int64)
            self.items = np.zeros(0, dtype=np.int64)
            return
        lo = np.minimum(seg[:, :2], seg[:, 2:]).min(axis=0)
        hi = np.maximum(seg[:, :2], seg[:, 2:]).max(axis=0)
        self.origin = lo
        nx, ny = (np.floor((hi - lo) / self.cell_m).astype(np.int64) + 1).tolist()
        self.shape = (nx, ny)
        c0 = np.floor((np.minimum(seg[:, :2], seg[:, 2:]) - lo) / self.cell_m).astype(np.int64)
        c1 = np.floor((np.maximum(seg[:, :2], seg[:, 2:]) - lo) / self.cell_m).astype(np.int64)
        spans = (c1 - c0 + 1)
        counts = spans[:, 0] * spans[:, 1]
        seg_ids = np.repeat(np.arange(len(seg)), counts)
        # Position of each (segment, cell) entry inside its segment's bounding box of cells.
        offsets = np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts)
        w = np.repeat(spans[:, 0], counts)
        cx = np.repeat(c0[:, 0], counts) + offsets % w
        cy = np.repeat(c0[:, 1], counts) + offsets // w
        cells = cx * ny + cy
        order = np.argsort(cells, kind="stable")
        self.items = seg_ids[order]
        self.starts = np.searchsorted(cells[order], np.arange(nx * ny + 1))

    def near(self, x_m: float, y_m: float, radius_m: float) -> np.ndarray:
        """Indices (sorted, unique) of segments in the cells within ``radius_m`` of a point."""
        nx, ny = self.shape
        lo = np.floor((np.array([x_m, y_m]) - radius_m - self.origin) / self.cell_m)
        hi = np.floor((np.array([x_m, y_m]) + radius_m - self.origin) / self.cell_m)
        ix0, iy0 = np.maximum(lo, 0).astype(np.int64)
        ix1, iy1 = np.minimum(hi, [nx - 1, ny - 1]).astype(np.int64)
        if ix1 < ix0 or iy1 < iy0:
            return np.zeros(0, dtype=np.int64)
        first = self.starts[np.arange(ix0, ix1 + 1) * ny + iy0]
        last = self.starts[np.arange(ix0, ix1 + 1) * ny + iy1 + 1]
        # Cells of one grid column (fixed x) are contiguous in CSR order: one slice per column.
        parts = [self.items[a:b] for a, b in zip(first.tolist(), last.tolist(), strict=True)]
        if not parts:
            return np.zeros(0, dtype=np.int64)
        marks = np.zeros(len(self.segments), dtype=bool)
        marks[np.concatenate(parts)] = True
        return np.flatnonzero(marks)


# --------------------------------------------------------------------------- raycasting


def beam_angles(beams: int = 361, fov_rad: float = math.pi) -> np.ndarray:
    """Beam directions in the sensor frame: ``beams`` evenly from ``-fov/2`` to ``+fov/2``.

    The array is read-only and shared by every caller with the same beams and field of
    view (sensors with equal angle sets are then recognised by identity).
    """
    if beams < 1:
        raise ValueError("a laser needs at least one beam")
    return _beam_angles(int(beams), float(fov_rad))


@functools.lru_cache(maxsize=64)
def _beam_angles(beams: int, fov_rad: float) -> np.ndarray:
    angles = np.zeros(1) if beams == 1 else np.linspace(-fov_rad / 2.0, fov_rad / 2.0, beams)
    angles.setflags(write=False)
    return angles


def raycast(
    origin_xy: tuple[float, float],
    yaw_rad: float,
    angles_rad: np.ndarray,
    segments: np.ndarray,
    *,
    max_range_m: float,
    candidates: np.ndarray | None = None,
    circles: np.ndarray | None = None,
    return_hits: bool = False,
) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
    """Cast beams from ``origin_xy`` heading ``yaw_rad`` against segments and circles.

    ``angles_rad`` are the beam directions relative to ``yaw_rad`` and must be evenly spaced
    and increasing (as :func:`beam_angles` makes them). ``segments`` is ``(N, 4)`` in the
    floor frame; ``candidates`` optionally restricts them to a subset (from
    :meth:`SegmentGrid.near`). ``circles`` is ``(M, 3)``: ``x, y, radius``. Returns the
    range per beam (``inf`` where nothing lies within ``max_range_m``) and, with
    ``return_hits``, the index of the segment hit per beam (``-1`` none, ``-2 - j`` circle
    ``j``). Pure: inputs are not modified.
    """
    angles = np.asarray(angles_rad, dtype=np.float64)
    n_beams = angles.shape[0]
    ox, oy = float(origin_xy[0]), float(origin_xy[1])
    ranges = np.full(n_beams, np.inf)
    hits = np.full(n_beams, -1, dtype=np.int64)
    seg = np.asarray(segments, dtype=np.float64).reshape(-1, 4)
    ids = np.arange(len(seg)) if candidates is None else np.asarray(candidates, dtype=np.int64)
    if n_beams and len(ids):
        s = seg[ids]
        px, py = s[:, 0] - ox, s[:, 1] - oy
        qx, qy = s[:, 2] - ox, s[:, 3] - oy
        a0 = np.arctan2(py, px) - yaw_rad
        sweep = np.arctan2(px * qy - py * qx, px * qx + py * qy)  # signed angle p -> q
        lo = np.where(sweep >= 0.0, a0, a0 + sweep)
        lo = (lo + math.pi) % math.tau - math.pi
        width = np.abs(sweep)
        first = angles[0]
        step = (angles[-1] - first) / (n_beams - 1) if n_beams > 1 else 1.0
        pairs_seg, pairs_beam = _beam_pairs(lo, width, first, step, n_beams)
        if pairs_seg.size:
            dirs_x = np.cos(angles + yaw_rad)
            dirs_y = np.sin(angles + yaw_rad)
            dx, dy = dirs_x[pairs_beam], dirs_y[pairs_beam]
            spx, spy = px[pairs_seg], py[pairs_seg]
            ex, ey = qx[pairs_seg] - spx, qy[pairs_seg] - spy
            denom = dx * ey - dy * ex
            with np.errstate(divide="ignore", invalid="ignore"):
                t = (spx * ey - spy * ex) / denom
                u = (spx * dy - spy * dx) / denom
            ok = (np.abs(denom) > _EPS) & (u >= -1e-9) & (u <= 1.0 + 1e-9) & (t > 1e-6)
            t = np.where(ok, t, np.inf)
            np.minimum.at(ranges, pairs_beam, t)
            if return_hits:
                won = ok & (t == ranges[pairs_beam])
                hits[pairs_beam[won]] = ids[pairs_seg[won]]
    if circles is not None and len(circles):
        circ = np.asarray(circles, dtype=np.float64).reshape(-1, 3)
        cos, sin = np.cos(angles + yaw_rad), np.sin(angles + yaw_rad)
        cx, cy, r = circ[:, 0] - ox, circ[:, 1] - oy, circ[:, 2]
        # (beams, circles): projection of the centre (elementwise, not a BLAS product, so
        # the compiled kernel computes the very same values)
        b = cos[:, None] * cx + sin[:, None] * cy
        disc = b * b - (cx * cx + cy * cy - r * r)
        with np.errstate(invalid="ignore"):
            t = b - np.sqrt(disc)
        t = np.where((disc >= 0.0) & (t > 1e-6), t, np.inf)
        j = np.argmin(t, axis=1)
        tc = t[np.arange(n_beams), j]
        closer = tc < ranges
        ranges = np.where(closer, tc, ranges)
        hits = np.where(closer, -2 - j, hits)
    far = ranges > max_range_m
    ranges[far] = np.inf
    hits[far] = -1
    if return_hits:
        return ranges, hits
    return ranges


def _beam_pairs(
    lo: np.ndarray, width: np.ndarray, first: float, step: float, n_beams: int
) -> tuple[np.ndarray, np.ndarray]:
    """(segment, beam) index pairs for beams inside each segment's angular interval.

    An interval that wraps past +pi is also tried shifted by one turn.
    """
    seg_parts = []
    beam_parts = []
    shifts = (0.0, -math.tau) if bool(np.any(lo + width > math.pi)) else (0.0,)
    for shift in shifts:
        start = lo + shift
        i0 = np.ceil((start - first) / step - 1e-9).astype(np.int64)
        i1 = np.floor((start + width - first) / step + 1e-9).astype(np.int64)
        i0 = np.maximum(i0, 0)
        i1 = np.minimum(i1, n_beams - 1)
        counts = np.maximum(i1 - i0 + 1, 0)
        total = int(counts.sum())
        if total == 0:
            continue
        seg_ids = np.repeat(np.arange(len(lo)), counts)
        offsets = np.arange(total) - np.repeat(np.cumsum(counts) - counts, counts)
        seg_parts.append(seg_ids)
        beam_parts.append(np.repeat(i0, counts) + offsets)
    if not seg_parts:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty
    return np.concatenate(seg_parts), np.concatenate(beam_parts)


# --------------------------------------------------------------------------- the sensor


PoseSource = Callable[[float], Pose] | Iterable[Pose] | Iterable[tuple[float, Pose]]


class SimulatedLaserSensor(Sensor):
    """Simulated 2-D laser scanner raycasting one floor of a building and dynamic objects.

    Geometry comes from ``building`` + ``level`` (through the spatial database's
    ``floor_geometry``), or from ``segments`` (``(N, 4)`` metres) with optional ``kinds`` and
    ``door_numbers`` arrays. ``open_doors`` lists door numbers whose leaves are open (their
    door segments are left out). ``pose_fn`` gives robot poses: a callable ``stamp_s -> Pose``
    (scans at ``rate_hz`` until ``count`` scans) or an iterable of ``Pose`` or
    ``(stamp_s, Pose)``. ``mount`` is the sensor's mounting pose in the robot frame.
    ``noise_std_m`` is Gaussian range noise, ``dropout_prob`` the chance of a ``nan`` beam,
    ``max_range_prob`` the chance of a spurious no-return (``inf``); the RNG is seeded.
    """

    name: ClassVar[str] = "simulated_laser"

    def __init__(
        self,
        *,
        building: Any = None,
        level: int = 0,
        segments: np.ndarray | Sequence[Sequence[float]] | None = None,
        kinds: np.ndarray | None = None,
        door_numbers: np.ndarray | None = None,
        pose_fn: PoseSource | None = None,
        count: int | None = None,
        beams: int = 361,
        fov_rad: float = math.pi,
        max_range_m: float = 30.0,
        rate_hz: float = 16.0,
        noise_std_m: float = 0.0,
        dropout_prob: float = 0.0,
        max_range_prob: float = 0.0,
        seed: int = 0,
        mount: Pose | None = None,
        open_doors: Iterable[int] = (),
        dynamic: Sequence[DynamicObject] = (),
        cell_m: float = 2.0,
        sensor: str = "laser",
    ) -> None:
        if beams < 2:
            raise ConfigError(f"simulated_laser needs at least 2 beams, got {beams}")
        if not 0.0 < fov_rad <= math.tau:
            raise ConfigError(f"simulated_laser field of view {fov_rad} rad is outside (0, 2pi]")
        if max_range_m <= 0.0:
            raise ConfigError(f"simulated_laser max range {max_range_m} m must be positive")
        for key, p in (("dropout_prob", dropout_prob), ("max_range_prob", max_range_prob)):
            if not 0.0 <= p <= 1.0:
                raise ConfigError(f"simulated_laser {key} {p} is outside [0, 1]")
        if building is not None and segments is None:
            segments, kinds, door_numbers = _building_segments(building, level)
        if segments is None:
            segments = np.zeros((0, 4))
        # (shaped arrays are kept as they are: sensors on one floor share them, see
        # _static_geometry)
        self.segments = _shaped(np.asarray(segments, dtype=np.float64), (-1, 4))
        n = len(self.segments)
        self.kinds = None if kinds is None else _shaped(np.asarray(kinds), (n,))
        self.door_numbers = (None if door_numbers is None
                             else _shaped(np.asarray(door_numbers), (n,)))
        self.level = level
        self.pose_fn = pose_fn
        self.count = count
        self.beams = beams
        self.fov_rad = fov_rad
        self.max_range_m = max_range_m
        self.rate_hz = rate_hz
        self.noise_std_m = noise_std_m
        self.dropout_prob = dropout_prob
        self.max_range_prob = max_range_prob
        self.mount = mount or Pose()
        self.dynamic = tuple(dynamic)
        self.sensor = sensor
        self.angles_rad = beam_angles(beams, fov_rad)
        self._first_rad = float(self.angles_rad[0])
        self._step_rad = float((self.angles_rad[-1] - self.angles_rad[0]) / (beams - 1))
        self._seed = seed
        self._rng = np.random.default_rng(seed)
        self._cell_m = cell_m
        self._open = False
        self.set_open_doors(open_doors)

    # ----------------------------------------------------------------- configuration

    def set_open_doors(self, open_doors: Iterable[int]) -> None:
        """Open exactly the door leaves numbered in ``open_doors`` (all others closed)."""
        self.open_doors = frozenset(int(d) for d in open_doors)
        static = _static_geometry(self.segments, self.kinds, self.door_numbers,
                                  self.open_doors, self._cell_m)
        self._static = static
        self.active = static.active
        self._active_ids = static.active_ids
        self._grid = static.grid

    @property
    def metadata(self) -> SensorMetadata:
        """361 beams over 180 degrees by default, metres."""
        return SensorMetadata(
            model="simulated",
            beams=self.beams,
            fov_rad=self.fov_rad,
            angular_resolution_rad=self.fov_rad / (self.beams - 1),
            max_range_m=self.max_range_m,
            rate_hz=self.rate_hz,
            units="m",
        )

    def open(self) -> None:
        """Reset the RNG to the seed (a reopened sensor repeats its scans)."""
        if not self._open:
            self._rng = np.random.default_rng(self._seed)
            self._open = True

    def close(self) -> None:
        """Nothing to release."""
        self._open = False

    # ----------------------------------------------------------------- scanning

    def ranges_at(
        self, pose: Pose, *, dynamic: Sequence[DynamicObject] | None = None,
        return_hits: bool = False,
    ) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
        """Noise-free ranges from robot ``pose`` (floor frame), optionally with hit indices.

        Hit indices refer to rows of :attr:`segments`; ``-1`` is no hit, ``-2 - j`` the
        ``j``-th dynamic circle, ``-1000 - k`` the ``k``-th side of the dynamic boxes.
        Computed by the compiled kernel; :func:`raycast` is the numpy reference.
        """
        objects = self.dynamic if dynamic is None else tuple(dynamic)
        circles, boxes = _dynamic_arrays(objects)
        ranges, hits = _cast_group([self], pose, circles, boxes)
        if return_hits:
            return ranges[0], self._static.map_hits(hits[0])
        return ranges[0]

    def scan_at(
        self, pose: Pose, stamp_s: float, *, dynamic: Sequence[DynamicObject] | None = None
    ) -> Scan:
        """One scan from robot ``pose`` at ``stamp_s``; ``dynamic`` overrides the objects.

        Noise, dropouts and spurious max-range returns are drawn from the sensor's RNG.
        ``reference_pose`` of the scan is the true pose (for evaluation).
        """
        ranges = self.ranges_at(pose, dynamic=dynamic)
        assert isinstance(ranges, np.ndarray)
        return self._scan(self._corrupt(ranges), pose, stamp_s)

    def _scan(self, ranges: np.ndarray, pose: Pose, stamp_s: float,
              odometry: Pose | None = None) -> Scan:
        return Scan(
            stamp_s=stamp_s,
            ranges_m=ranges,
            angles_rad=self.angles_rad,
            max_range_m=self.max_range_m,
            sensor=self.sensor,
            sensor_pose=self.mount,
            odometry=odometry,
            reference_pose=pose,
        )

    def _corrupt(self, ranges: np.ndarray) -> np.ndarray:
        out = ranges.copy()
        if self.noise_std_m > 0.0:
            finite = np.isfinite(out)
            noisy = out[finite]
            noisy += self._rng.normal(0.0, self.noise_std_m, noisy.shape[0])
            np.maximum(noisy, 0.0, out=noisy)
            out[finite] = noisy
        if self.max_range_prob > 0.0:
            out[self._rng.random(out.shape[0]) < self.max_range_prob] = np.inf
        if self.dropout_prob > 0.0:
            out[self._rng.random(out.shape[0]) < self.dropout_prob] = np.nan
        out.setflags(write=False)  # a fresh array: the scan keeps it without a copy
        return out

    def scans(self) -> Iterator[Scan]:
        """Yield one scan per pose of ``pose_fn`` (see the class docstring)."""
        self.open()
        source = self.pose_fn
        if source is None:
            return
        if callable(source):
            k = 0
            while self.count is None or k < self.count:
                stamp = k / self.rate_hz
                yield self.scan_at(source(stamp), stamp)
                k += 1
            return
        for k, item in enumerate(source):
            if self.count is not None and k >= self.count:
                return
            if isinstance(item, Pose):
                stamp, pose = k / self.rate_hz, item
            else:
                stamped = cast(tuple[float, Pose], item)
                stamp, pose = float(stamped[0]), stamped[1]
            yield self.scan_at(pose, stamp)


# --------------------------------------------------------------------------- shared geometry


class _StaticGeometry:
    """The beam-blocking static segments of one floor with one set of open doors.

    Shared by every sensor built on the same segment arrays with the same open doors (a
    robot's front and rear laser): the active rows, their grid and a cache of the grid's
    candidate lists per cell range (the list only changes when the sensor enters another
    cell, and it is exact: a segment outside it is beyond the maximum range).
    """

    def __init__(self, segments: np.ndarray, kinds: np.ndarray | None,
                 door_numbers: np.ndarray | None, open_doors: frozenset[int],
                 cell_m: float) -> None:
        self.segments = segments
        self.kinds = kinds
        self.door_numbers = door_numbers
        active = np.ones(len(segments), dtype=bool)
        if open_doors and door_numbers is not None:
            leaf = np.isin(door_numbers, list(open_doors))
            if kinds is not None:
                leaf &= np.isin(kinds, _door_kind_codes())
            active &= ~leaf
        self.active = active
        self.active_ids = np.flatnonzero(active)
        self.static = np.ascontiguousarray(segments[active], dtype=np.float64).reshape(-1, 4)
        self.grid = SegmentGrid(self.static, cell_m=cell_m)
        self._near: dict[tuple[int, int, int, int], np.ndarray] = {}
        self._stacked: dict[tuple[int, ...],
                            tuple[list[np.ndarray], np.ndarray, np.ndarray]] = {}

    def candidates(self, x_m: float, y_m: float, radius_m: float) -> np.ndarray:
        """:meth:`SegmentGrid.near`, cached per range of cells."""
        grid = self.grid
        ox, oy = float(grid.origin[0]), float(grid.origin[1])
        cell = grid.cell_m
        key = (math.floor((x_m - radius_m - ox) / cell), math.floor((y_m - radius_m - oy) / cell),
               math.floor((x_m + radius_m - ox) / cell), math.floor((y_m + radius_m - oy) / cell))
        found = self._near.get(key)
        if found is None:
            if len(self._near) >= 4096:
                self._near.clear()
            found = grid.near(x_m, y_m, radius_m)
            self._near[key] = found
        return found

    def stacked(self, parts: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """Candidate lists of several origins as one ``int64`` array and its starts
        (cached by the lists' identity: they only change when a sensor changes cells)."""
        key = tuple(id(p) for p in parts)
        found = self._stacked.get(key)
        if found is not None and all(a is b for a, b in zip(found[0], parts, strict=True)):
            return found[1], found[2]
        ids = np.concatenate(parts).astype(np.int64, copy=False)
        starts = np.zeros(len(parts) + 1, dtype=np.int64)
        np.cumsum([len(p) for p in parts], out=starts[1:])
        if len(self._stacked) >= 256:
            self._stacked.clear()
        self._stacked[key] = (list(parts), ids, starts)
        return ids, starts

    def map_hits(self, hits: np.ndarray) -> np.ndarray:
        """Kernel hit indices (active rows, then box sides) as :meth:`ranges_at` names them."""
        n_static = len(self.active_ids)
        static = (hits >= 0) & (hits < n_static)
        mapped = np.where(static, self.active_ids[np.clip(hits, 0, n_static - 1)], hits)
        return np.where(hits >= n_static, -1000 - (hits - n_static), mapped)


_STATIC_CACHE: dict[tuple[int, int, int, frozenset[int], float], _StaticGeometry] = {}


def _static_geometry(segments: np.ndarray, kinds: np.ndarray | None,
                     door_numbers: np.ndarray | None, open_doors: frozenset[int],
                     cell_m: float) -> _StaticGeometry:
    """The shared :class:`_StaticGeometry` of these arrays (by identity) and open doors."""
    key = (id(segments), id(kinds), id(door_numbers), open_doors, cell_m)
    found = _STATIC_CACHE.get(key)
    if (found is None or found.segments is not segments or found.kinds is not kinds
            or found.door_numbers is not door_numbers):
        if len(_STATIC_CACHE) >= 256:
            _STATIC_CACHE.pop(next(iter(_STATIC_CACHE)))
        found = _StaticGeometry(segments, kinds, door_numbers, open_doors, cell_m)
        _STATIC_CACHE[key] = found
    return found


def _shaped(array: np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
    """``array`` itself when it already has ``shape`` (-1 matches any length), else
    reshaped."""
    if array.ndim == len(shape) and all(
            want in (-1, have) for want, have in zip(shape, array.shape, strict=True)):
        return array
    return array.reshape(shape)


_NO_CIRCLES = np.zeros((0, 3))
_NO_BOXES = np.zeros((0, 4))


def _dynamic_arrays(objects: Sequence[DynamicObject]) -> tuple[np.ndarray, np.ndarray]:
    """``(M, 3)`` circles (x, y, radius) and ``(K, 4)`` box sides of dynamic objects."""
    circles = [(o.x_m, o.y_m, o.radius_m) for o in objects if isinstance(o, Circle)]
    boxes = [o.segments() for o in objects if isinstance(o, Box)]
    return (np.array(circles, dtype=np.float64) if circles else _NO_CIRCLES,
            np.vstack(boxes) if boxes else _NO_BOXES)


def _cast_group(sensors: Sequence[SimulatedLaserSensor], pose: Pose, circles: np.ndarray,
                boxes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Noise-free ``(S, B)`` ranges and kernel hits of sensors sharing geometry and beams."""
    first = sensors[0]
    static = first._static
    angles = first.angles_rad
    rows = []
    parts = []
    for sensor in sensors:
        at = pose.compose(sensor.mount)
        rows.append((at.x_m, at.y_m, at.yaw_rad))
        parts.append(static.candidates(at.x_m, at.y_m, first.max_range_m))
    origins = np.array(rows)
    ids, starts = static.stacked(parts)
    turned = angles + origins[:, 2:3]
    dirs_x = np.cos(turned)
    dirs_y = np.sin(turned)
    ranges = np.empty(turned.shape)
    hits = np.empty(turned.shape, dtype=np.int64)
    from plugins.sensors.simulated_laser_jit import cast_kernel  # numba: on the first cast

    cast_kernel(static.static, ids, starts, boxes, origins, dirs_x, dirs_y, first._first_rad,
                 first._step_rad, circles, float(first.max_range_m), ranges, hits)
    return ranges, hits


def scan_many(sensors: Sequence[SimulatedLaserSensor], pose: Pose, stamp_s: float, *,
              dynamic: Sequence[DynamicObject] | None = None,
              odometry: Pose | None = None) -> list[Scan]:
    """One scan of each sensor from robot ``pose`` (e.g. a robot's front and rear laser).

    The same scans as ``[s.scan_at(pose, stamp_s, dynamic=dynamic) for s in sensors]``
    (each sensor draws its noise from its own RNG, in this order; the same floats), but
    sensors on the same floor geometry with the same beams are cast in one kernel call and
    the dynamic objects are prepared once. ``dynamic=None`` uses each sensor's own objects;
    ``odometry`` is stamped on every scan (the robot's encoder pose).
    """
    if dynamic is None:
        scans = [s.scan_at(pose, stamp_s) for s in sensors]
        if odometry is None:
            return scans
        return [dataclasses.replace(scan, odometry=odometry) for scan in scans]
    circles, boxes = _dynamic_arrays(dynamic)
    lead = sensors[0]
    if all(s._static is lead._static and s.angles_rad is lead.angles_rad
           and s.max_range_m == lead.max_range_m for s in sensors):
        ranges, _hits = _cast_group(sensors, pose, circles, boxes)
        rows = list(ranges)
    else:
        rows = [_cast_group([s], pose, circles, boxes)[0][0] for s in sensors]
    return [sensor._scan(sensor._corrupt(row), pose, stamp_s, odometry)
            for sensor, row in zip(sensors, rows, strict=True)]



def warm_up() -> None:
    """Compile (or load from the cache) the cast kernel, outside any timed region."""
    room = np.array([[-5, -5, 5, -5], [5, -5, 5, 5], [5, 5, -5, 5], [-5, 5, -5, -5]],
                    dtype=np.float64)
    sensor = SimulatedLaserSensor(segments=room, beams=3)
    sensor.ranges_at(Pose(), dynamic=[Circle(1.0, 0.0), Box(-2.0, 0.0)], return_hits=True)


# --------------------------------------------------------------------------- buildings


def _door_kind_codes() -> list[int]:
    """Integer codes of the segment kinds that are door leaves."""
    try:
        from executive.spatialdb.geometry import SegmentKind
    except ImportError:
        return []
    return [int(SegmentKind.DOOR), int(SegmentKind.AUTOMATIC_DOOR), int(SegmentKind.ELEVATOR_DOOR)]


def _floor(building: Any, level: int) -> Any:
    from executive.spatialdb import floor_geometry, load_building

    if isinstance(building, str | Path):
        building = load_building(Path(building))
    return floor_geometry(building, level)


_FLOOR_CACHE: dict[tuple[int, int], tuple[Any, tuple[np.ndarray, Any, Any]]] = {}


def _building_segments(building: Any, level: int) -> tuple[np.ndarray, Any, Any]:
    """Beam-blocking segments, kinds and door numbers of ``level`` of ``building``.

    ``building`` is a Building or a path to one; floor lines (``SegmentKind.LINE``) are left
    out since a beam passes over them. For a Building object the (read-only) arrays are
    shared by every sensor built on the same level, so they share one
    :class:`_StaticGeometry` (one cast for a robot's two lasers).
    """
    if isinstance(building, str | Path):
        return _segments_of(_floor(building, level))
    key = (id(building), level)
    cached = _FLOOR_CACHE.get(key)
    if cached is not None and cached[0] is building:
        return cached[1]
    arrays = _segments_of(_floor(building, level))
    for array in arrays:
        array.setflags(write=False)
    if len(_FLOOR_CACHE) >= 64:
        _FLOOR_CACHE.pop(next(iter(_FLOOR_CACHE)))
    _FLOOR_CACHE[key] = (building, arrays)
    return arrays


def _segments_of(geo: Any) -> tuple[np.ndarray, Any, Any]:
    keep = np.asarray(geo.obstacles(), dtype=bool)
    return (
        np.asarray(geo.segments, dtype=np.float64)[keep],
        np.asarray(geo.kinds)[keep],
        np.asarray(geo.door_numbers)[keep],
    )


def benchmark_scans_per_s(
    *, building: Any = None, level: int = 0, scans: int = 2000, poses: Sequence[Pose] | None = None
) -> float:
    """Scans per second of 361 beams raycast in ``building`` (default: the shipped robobench).

    Poses default to points along the floor's corridors (from the geometry's corridor
    polygons when it has them, else segment midpoints nudged inwards). Used by the data-layer
    benchmark (``sim_laser_scans_per_s``).
    """
    if building is None:
        building = Path(__file__).resolve().parents[2] / "buildings" / "robobench" / "robobench.sdb"
    sensor = SimulatedLaserSensor(building=building, level=level, noise_std_m=0.01)
    pose_list = list(poses) if poses is not None else _sample_poses(sensor, building, level)
    if not pose_list:
        raise ValueError("no poses to time the simulated laser at")
    sensor.open()
    start = time.perf_counter()
    for k in range(scans):
        sensor.scan_at(pose_list[k % len(pose_list)], k / 16.0)
    elapsed = time.perf_counter() - start
    return scans / elapsed


def _sample_poses(sensor: SimulatedLaserSensor, building: Any, level: int) -> list[Pose]:
    """Poses inside the corridors of a floor (from their outlines), facing along them."""
    geo = _floor(building, level)
    rng = np.random.default_rng(1)
    out: list[Pose] = []
    for outline in geo.corridor_outlines:
        pts = np.asarray(outline, dtype=np.float64).reshape(-1, 2)
        edge = pts[1] - pts[0]
        other = pts[3] - pts[0] if len(pts) > 3 else pts[2] - pts[1]
        along, across = (edge, other) if np.hypot(*edge) >= np.hypot(*other) else (other, edge)
        yaw = math.atan2(along[1], along[0])
        for _ in range(8):
            t, w = rng.uniform(0.1, 0.9), rng.uniform(0.3, 0.7)
            p = pts[0] + t * along + w * across
            out.append(Pose(float(p[0]), float(p[1]), yaw + float(rng.uniform(-0.4, 0.4)), level))
    return out


@hookimpl
def register_sensors() -> list[type[Sensor]]:
    """The simulated laser."""
    return [SimulatedLaserSensor]


#: The simulator reaches the one-call cast through the sensor class it takes from the
#: catalog (the executive never imports a plugin by name).
SimulatedLaserSensor.scan_many = staticmethod(scan_many)  # type: ignore[attr-defined]

"""Warning and protection zones: the model, the YAML zones file and the O(n) checks.

A zone is a semicircle or an axis-aligned rectangle in the robot frame, of type warning or
protection, active in a speed range (so a longer protection field can take over at higher
speed) and carrying the speed limit that applies while it is violated. A scan violates a
zone when at least one of its valid points lies inside (boundary included).

Two check paths give the same answer:

- **points** (:meth:`ZoneSet.check_points`, ``check_points_batch``): direct geometry on
  robot-frame x/y, for any point set (merged front + rear scans);
- **beam thresholds** (:class:`CompiledZones`): the paper's "bit test". For a fixed angle
  set and mounting pose each convex zone cuts every beam in one range interval
  ``[t_in, t_out]``, precomputed once; a scan is then checked with two comparisons per
  beam and zone on its raw ranges. This is the hot path of the data layer.

The verdict is the most severe violated zone (protection before warning, then the lower
speed limit, then file order); ``speed_limit_mps`` is the lowest limit of all violated
active zones, or the set's ``free_speed_limit_mps`` when none is violated;
``cluster_length_m`` is the Euclidean distance between the first and the last point (in
scan order) inside the chosen zone.

Ranges are compared at the sensor's range resolution (``range_resolution_m``, default
1 mm, a zones-file key): the data layer rounds every range to the nearest multiple of it
(:meth:`ZoneSet.at_resolution`) before any check. So copies of one measurement in other
number formats (the float32 of a ROS bag, the decimal text of a CARMEN log) get the same
verdict, and a return less than half a step outside a boundary counts as on it (inside:
the safe side).
"""

from __future__ import annotations

import enum
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, cast

import numpy as np
import yaml

from executive.datalayer.points import BeamGeometry, compiled_kernels
from executive.datatypes import ZoneState, ZoneVerdict
from executive.errors import ConfigError, ConfigErrors
from executive.yamlfile import compose_yaml

DEFAULT_FREE_SPEED_MPS = 1.0
"""Speed limit when no zone is violated, unless a zones file says otherwise."""

DEFAULT_RANGE_RESOLUTION_M = 0.001
"""Range resolution zones compare at, unless a zones file says otherwise (SICK mm mode)."""

MAX_ZONE_EXTENT_M = 100.0
"""How far (m) from the robot a zone file may place a boundary (radius, centre, edges)."""

MAX_RANGE_RESOLUTION_M = 0.1
"""The coarsest range resolution a zones file may name."""

DEFAULT_WARNING_SPEED_MPS = 0.3
"""Speed limit of a warning zone that does not name one."""

STATE_CODES: tuple[ZoneState, ...] = (ZoneState.FREE, ZoneState.WARNING, ZoneState.PROTECTION)
"""Batch results encode the state as an index into this tuple (0 free, 1, 2)."""

_SEVERITY = {ZoneState.WARNING: 1, ZoneState.PROTECTION: 2}


class ZoneShape(enum.StrEnum):
    """The zone shapes a scanner's field set supports."""

    SEMICIRCLE = "semicircle"
    RECTANGLE = "rectangle"


@dataclass(frozen=True, kw_only=True)
class Zone:
    """One warning or protection field in the robot frame.

    A semicircle is the half of the disc of ``radius_m`` around ``(centre_x_m,
    centre_y_m)`` that lies in direction ``heading_rad`` (0 = ahead). A rectangle spans
    ``[x_min_m, x_max_m] x [y_min_m, y_max_m]``. The zone is active while the commanded
    speed is within ``[min_speed_mps, max_speed_mps]``.
    """

    name: str
    state: ZoneState
    shape: ZoneShape
    radius_m: float = 0.0
    centre_x_m: float = 0.0
    centre_y_m: float = 0.0
    heading_rad: float = 0.0
    x_min_m: float = 0.0
    x_max_m: float = 0.0
    y_min_m: float = 0.0
    y_max_m: float = 0.0
    min_speed_mps: float = -math.inf
    max_speed_mps: float = math.inf
    speed_limit_mps: float = 0.0

    def __post_init__(self) -> None:
        if self.state not in _SEVERITY:
            raise ValueError(f"zone {self.name!r}: state must be warning or protection")
        if self.shape is ZoneShape.SEMICIRCLE and not self.radius_m > 0.0:
            raise ValueError(f"zone {self.name!r}: radius must be positive")
        if self.shape is ZoneShape.RECTANGLE and not (
            self.x_min_m < self.x_max_m and self.y_min_m < self.y_max_m
        ):
            raise ValueError(f"zone {self.name!r}: rectangle needs min < max on both axes")
        if not self.min_speed_mps <= self.max_speed_mps:
            raise ValueError(f"zone {self.name!r}: min speed exceeds max speed")

    @property
    def severity(self) -> int:
        """1 for warning, 2 for protection."""
        return _SEVERITY[self.state]

    def active(self, speed_mps: float) -> bool:
        """True if the zone is switched on at ``speed_mps``."""
        return self.min_speed_mps <= speed_mps <= self.max_speed_mps

    def contains(self, x_m: np.ndarray, y_m: np.ndarray) -> np.ndarray:
        """Boolean mask of the points inside the zone (any shape; ``nan`` is outside)."""
        x = np.asarray(x_m, dtype=np.float64)
        y = np.asarray(y_m, dtype=np.float64)
        with np.errstate(invalid="ignore"):
            if self.shape is ZoneShape.RECTANGLE:
                return (
                    (x >= self.x_min_m) & (x <= self.x_max_m)
                    & (y >= self.y_min_m) & (y <= self.y_max_m)
                )
            dx = x - self.centre_x_m
            dy = y - self.centre_y_m
            front = dx * math.cos(self.heading_rad) + dy * math.sin(self.heading_rad)
            return (dx * dx + dy * dy <= self.radius_m**2) & (front >= 0.0)

    def beam_intervals(self, geometry: BeamGeometry) -> tuple[np.ndarray, np.ndarray]:
        """Per-beam range interval ``[t_in, t_out]`` inside the zone (empty: ``t_in > t_out``).

        Exact for convex zones: the ray from the sensor along a beam meets the zone in one
        segment, so a return at range r is inside iff ``t_in <= r <= t_out``.
        """
        c, s = geometry.cos, geometry.sin
        ox, oy = geometry.origin_x_m, geometry.origin_y_m
        lo = np.zeros(geometry.beams)
        hi = np.full(geometry.beams, np.inf)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            if self.shape is ZoneShape.RECTANGLE:
                for u, o, a, b in ((c, ox, self.x_min_m, self.x_max_m),
                                   (s, oy, self.y_min_m, self.y_max_m)):
                    lo, hi = _clip_slab(lo, hi, u, o, a, b)
            else:
                dx, dy = ox - self.centre_x_m, oy - self.centre_y_m
                half = c * dx + s * dy
                disc = half * half - (dx * dx + dy * dy - self.radius_m**2)
                root = np.sqrt(np.where(disc >= 0.0, disc, np.nan))
                lo = np.fmax(lo, -half - root)
                hi = np.fmin(hi, -half + root)
                miss = ~(disc >= 0.0)
                lo[miss], hi[miss] = np.inf, -np.inf
                hx, hy = math.cos(self.heading_rad), math.sin(self.heading_rad)
                uh = c * hx + s * hy
                dh = dx * hx + dy * hy
                bound = -dh / uh
                lo = np.where(uh > 0.0, np.fmax(lo, bound), lo)
                hi = np.where(uh < 0.0, np.fmin(hi, bound), hi)
                parallel_out = (uh == 0.0) & (dh < 0.0)
                lo[parallel_out], hi[parallel_out] = np.inf, -np.inf
        empty = ~(lo <= hi)
        lo[empty], hi[empty] = np.inf, -np.inf
        return lo, hi


def _clip_slab(
    lo: np.ndarray, hi: np.ndarray, u: np.ndarray, o: float, a: float, b: float
) -> tuple[np.ndarray, np.ndarray]:
    """Intersect ``[lo, hi]`` with the ray parameters where ``a <= o + t u <= b``."""
    t1 = (a - o) / u
    t2 = (b - o) / u
    near = np.fmin(t1, t2)
    far = np.fmax(t1, t2)
    parallel = u == 0.0
    inside = a <= o <= b
    near = np.where(parallel, -np.inf if inside else np.inf, near)
    far = np.where(parallel, np.inf if inside else -np.inf, far)
    return np.fmax(lo, near), np.fmin(hi, far)


@dataclass(frozen=True)
class ZoneBatch:
    """Zone results of M scans as arrays (the batch API).

    ``state`` indexes :data:`STATE_CODES`; ``zone_index`` is the chosen zone's index in
    ``zone_names`` or -1 when free. ``x_m``/``y_m`` are the ``(M, N)`` robot-frame points
    when the caller asked for them, else ``None``.
    """

    state: np.ndarray
    zone_index: np.ndarray
    nearest_m: np.ndarray
    cluster_length_m: np.ndarray
    speed_limit_mps: np.ndarray
    valid_beams: np.ndarray
    zone_names: tuple[str, ...]
    x_m: np.ndarray | None = None
    y_m: np.ndarray | None = None

    def __len__(self) -> int:
        return int(self.state.shape[0])

    def verdict(self, i: int, *, stamp_s: float = 0.0) -> ZoneVerdict:
        """The result of scan ``i`` as a :class:`ZoneVerdict`."""
        k = int(self.zone_index[i])
        return ZoneVerdict(
            state=STATE_CODES[int(self.state[i])],
            nearest_m=float(self.nearest_m[i]),
            cluster_length_m=float(self.cluster_length_m[i]),
            speed_limit_mps=float(self.speed_limit_mps[i]),
            valid_beams=int(self.valid_beams[i]),
            zone=self.zone_names[k] if k >= 0 else None,
            stamp_s=stamp_s,
        )


class ZoneSet:
    """The zones checked together, with the speed limit that applies when all are free.

    ``source`` names where the set came from (a file path or ``<default>``).
    """

    def __init__(
        self,
        zones: Sequence[Zone],
        *,
        free_speed_limit_mps: float = DEFAULT_FREE_SPEED_MPS,
        range_resolution_m: float = DEFAULT_RANGE_RESOLUTION_M,
        source: str = "<default>",
    ) -> None:
        names = [z.name for z in zones]
        if len(set(names)) != len(names):
            raise ValueError("zone names must be unique")
        if not 0.0 < range_resolution_m <= MAX_RANGE_RESOLUTION_M:
            raise ValueError(f"range resolution {range_resolution_m} m is outside "
                             f"(0, {MAX_RANGE_RESOLUTION_M}]")
        self.range_resolution_m = float(range_resolution_m)
        # whole steps per metre divide exactly: k / 1000 is the float nearest k mm, the
        # same float a decimal log's "0.k" parses to
        steps = 1.0 / self.range_resolution_m
        self._steps_per_m = float(round(steps)) if abs(steps - round(steps)) < 1e-9 else steps
        self.zones: tuple[Zone, ...] = tuple(zones)
        self.free_speed_limit_mps = float(free_speed_limit_mps)
        self.source = source
        self.names: tuple[str, ...] = tuple(names)
        self.severity = np.array([z.severity for z in self.zones], dtype=np.int8)
        self.limits = np.array([z.speed_limit_mps for z in self.zones], dtype=np.float64)
        self._min_speed = np.array([z.min_speed_mps for z in self.zones])
        self._max_speed = np.array([z.max_speed_mps for z in self.zones])
        # the chosen zone is the first violated one in this order
        self.priority = np.array(
            sorted(range(len(self.zones)),
                   key=lambda k: (-self.zones[k].severity, self.zones[k].speed_limit_mps, k)),
            dtype=np.intp,
        )
        self._priority_list: tuple[int, ...] = tuple(int(k) for k in self.priority)
        self._last_active: tuple[float, tuple[int, ...]] | None = None
        self._compiled: dict[tuple[int, float, float, Any], CompiledZones] = {}
        # the point path's compiled loop: shape code and parameters per zone
        kernels = compiled_kernels()
        self._shapes = np.array([kernels.SHAPE_RECTANGLE if z.shape is ZoneShape.RECTANGLE
                                 else kernels.SHAPE_SEMICIRCLE for z in self.zones],
                                dtype=np.int64)
        self._params = np.array(
            [(z.x_min_m, z.x_max_m, z.y_min_m, z.y_max_m, 0.0)
             if z.shape is ZoneShape.RECTANGLE else
             (z.centre_x_m, z.centre_y_m, math.cos(z.heading_rad), math.sin(z.heading_rad),
              z.radius_m**2) for z in self.zones], dtype=np.float64).reshape(-1, 5)
        self._active_arrays: dict[tuple[int, ...], np.ndarray] = {}

    def __len__(self) -> int:
        return len(self.zones)

    def __repr__(self) -> str:
        return f"ZoneSet({list(self.names)!r}, source={self.source!r})"

    def at_resolution(self, ranges_m: np.ndarray) -> np.ndarray:
        """``ranges_m`` rounded to the nearest multiple of :attr:`range_resolution_m` (a new
        read-only array; ``inf``, ``nan`` and the sign are kept)."""
        if type(ranges_m) is np.ndarray and ranges_m.ndim == 1 and ranges_m.dtype == np.float64:
            # one scan: the compiled loop
            out = compiled_kernels().round_kernel(ranges_m, self._steps_per_m)
        else:
            with np.errstate(over="ignore", invalid="ignore"):
                out = np.rint(np.multiply(ranges_m, self._steps_per_m, dtype=np.float64))
                out /= self._steps_per_m
        out.setflags(write=False)
        return out

    def active_indices(self, speed_mps: float) -> tuple[int, ...]:
        """Indices of the zones switched on at ``speed_mps``, in priority order."""
        last = self._last_active
        if last is not None and last[0] == speed_mps:
            return last[1]
        zones = self.zones
        ids = tuple(k for k in self._priority_list if zones[k].active(speed_mps))
        self._last_active = (speed_mps, ids)
        return ids

    def active_mask(self, speed_mps: np.ndarray | float) -> np.ndarray:
        """``(M, K)`` (or ``(K,)``) mask of active zones for each speed."""
        speed = np.asarray(speed_mps, dtype=np.float64)[..., None]
        return (speed >= self._min_speed) & (speed <= self._max_speed)

    # ------------------------------------------------------------------ point path

    def check_points(
        self,
        x_m: np.ndarray,
        y_m: np.ndarray,
        *,
        speed_mps: float = 0.0,
        stamp_s: float = 0.0,
    ) -> ZoneVerdict:
        """Check one scan's robot-frame points (``nan`` = no valid return) in O(n)."""
        x = np.asarray(x_m, dtype=np.float64)
        y = np.asarray(y_m, dtype=np.float64)
        if x.ndim == 1 and x.shape == y.shape:
            return self._check_points_1d(x, y, speed_mps=speed_mps, stamp_s=stamp_s)
        return self._check_points_numpy(x, y, speed_mps=speed_mps, stamp_s=stamp_s)

    def _check_points_numpy(self, x: np.ndarray, y: np.ndarray, *, speed_mps: float,
                            stamp_s: float) -> ZoneVerdict:
        """:meth:`check_points` in numpy (the reference of the compiled loop)."""
        valid = np.isfinite(x) & np.isfinite(y)
        valid_beams = int(np.count_nonzero(valid))
        nearest = float(np.sqrt(np.fmin.reduce(np.where(valid, x * x + y * y, np.inf),
                                               initial=np.inf)))
        chosen: int | None = None
        mask: np.ndarray | None = None
        limit = math.inf
        for k in self.active_indices(speed_mps):
            inside = self.zones[k].contains(x, y)
            if inside.any():
                limit = min(limit, self.zones[k].speed_limit_mps)
                if chosen is None:
                    chosen, mask = k, inside
        if chosen is None or mask is None:
            return ZoneVerdict(ZoneState.FREE, nearest, 0.0, self.free_speed_limit_mps,
                               valid_beams, None, stamp_s)
        idx = np.flatnonzero(mask)
        i, j = idx[0], idx[-1]
        length = math.hypot(float(x[j] - x[i]), float(y[j] - y[i]))
        zone = self.zones[chosen]
        return ZoneVerdict(zone.state, nearest, length, limit, valid_beams, zone.name, stamp_s)

    def _check_points_1d(self, x: np.ndarray, y: np.ndarray, *, speed_mps: float,
                         stamp_s: float) -> ZoneVerdict:
        """:meth:`check_points` of 1-D points through the compiled loop (the same floats)."""
        ids = self.active_indices(speed_mps)
        order = self._active_arrays.get(ids)
        if order is None:
            order = self._active_arrays[ids] = np.array(ids, dtype=np.int64)
        valid_beams, nearest2, first, last = compiled_kernels().check_points_kernel(
            x, y, self._shapes, self._params, order)
        nearest = math.sqrt(nearest2)
        chosen: int | None = None
        i = j = 0
        limit = math.inf
        for z, k in enumerate(ids):
            if first[z] >= 0:
                limit = min(limit, self.zones[k].speed_limit_mps)
                if chosen is None:
                    chosen, i, j = k, int(first[z]), int(last[z])
        if chosen is None:
            return ZoneVerdict(ZoneState.FREE, nearest, 0.0, self.free_speed_limit_mps,
                               int(valid_beams), None, stamp_s)
        length = math.hypot(float(x[j] - x[i]), float(y[j] - y[i]))
        zone = self.zones[chosen]
        return ZoneVerdict(zone.state, nearest, length, limit, int(valid_beams), zone.name,
                           stamp_s)

    def check_points_batch(
        self, x_m: np.ndarray, y_m: np.ndarray, *, speed_mps: np.ndarray | float = 0.0
    ) -> ZoneBatch:
        """Check ``(M, N)`` robot-frame points; ``speed_mps`` is a scalar or ``(M,)``."""
        x = np.asarray(x_m, dtype=np.float64)
        y = np.asarray(y_m, dtype=np.float64)
        if x.ndim != 2 or x.shape != y.shape:
            raise ValueError("batch x and y must be equal (M, N) arrays")
        inside = np.stack([z.contains(x, y) for z in self.zones], axis=1) if self.zones \
            else np.zeros((x.shape[0], 0, x.shape[1]), dtype=bool)
        valid = np.isfinite(x) & np.isfinite(y)
        d2 = np.where(valid, x * x + y * y, np.inf)
        nearest = np.sqrt(np.fmin.reduce(d2, axis=1, initial=np.inf))

        def point_at(rows: np.ndarray, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            return x[rows, idx], y[rows, idx]

        return self._finish_batch(inside, np.arange(len(self.zones)), speed_mps, nearest,
                                  np.count_nonzero(valid, axis=1), point_at)

    def _finish_batch(
        self,
        inside: np.ndarray,
        zone_ids: np.ndarray,
        speed_mps: np.ndarray | float,
        nearest: np.ndarray,
        valid_beams: np.ndarray,
        point_at: Any,
    ) -> ZoneBatch:
        """Turn an ``(M, K', N)`` inside mask over zones ``zone_ids`` into a ZoneBatch."""
        m = inside.shape[0]
        hit = inside.any(axis=2)  # (M, K')
        hit &= self.active_mask(speed_mps)[..., zone_ids]
        rank = np.argsort(self.priority)[zone_ids]  # priority position of each column
        order = np.argsort(rank)
        hit_sorted = hit[:, order]
        violated = hit_sorted.any(axis=1) if hit.shape[1] else np.zeros(m, dtype=bool)
        rows = np.arange(m)
        state = np.zeros(m, dtype=np.int8)
        zone_index = np.full(m, -1, dtype=np.intp)
        length = np.zeros(m)
        limit = np.full(m, self.free_speed_limit_mps)
        if violated.any():
            pos = np.argmax(hit_sorted, axis=1)
            column = order[pos]
            chosen = zone_ids[column]
            state = np.where(violated, self.severity[chosen], 0).astype(np.int8)
            zone_index = np.where(violated, chosen, -1)
            limits = np.where(hit, self.limits[zone_ids], np.inf).min(axis=1)
            limit = np.where(violated, limits, self.free_speed_limit_mps)
            mask = inside[rows, column]  # (M, N)
            n = mask.shape[1]
            first = np.argmax(mask, axis=1)
            last = n - 1 - np.argmax(mask[:, ::-1], axis=1)
            x0, y0 = point_at(rows, first)
            x1, y1 = point_at(rows, last)
            length = np.where(violated, np.hypot(x1 - x0, y1 - y0), 0.0)
        return ZoneBatch(state, zone_index, nearest, length, limit,
                         np.asarray(valid_beams, dtype=np.intp), self.names)

    # ------------------------------------------------------------------ beam path

    def compile(self, geometry: BeamGeometry) -> CompiledZones:
        """The per-beam thresholds of this set for ``geometry`` (cached per geometry)."""
        key = (geometry.beams, float(geometry.angles_rad[0]) if geometry.beams else 0.0,
               float(geometry.angles_rad[-1]) if geometry.beams else 0.0, geometry.pose)
        compiled = self._compiled.get(key)
        if compiled is None or not compiled.geometry.matches(geometry.angles_rad, geometry.pose):
            if len(self._compiled) >= 8:
                self._compiled.pop(next(iter(self._compiled)))
            compiled = CompiledZones(self, geometry)
            self._compiled[key] = compiled
        return compiled


@dataclass(frozen=True)
class _Active:
    """Threshold rows of one active-zone subset, in priority order."""

    ids: np.ndarray
    t_in: np.ndarray
    t_out: np.ndarray
    simple: bool
    zones: tuple[Zone, ...] = field(default=())


class CompiledZones:
    """A zone set turned into per-beam range thresholds for one angle set and pose."""

    def __init__(self, zone_set: ZoneSet, geometry: BeamGeometry) -> None:
        self.zone_set = zone_set
        self.geometry = geometry
        n = geometry.beams
        t_in = np.empty((len(zone_set), n))
        t_out = np.empty((len(zone_set), n))
        for k, zone in enumerate(zone_set.zones):
            t_in[k], t_out[k] = zone.beam_intervals(geometry)
        self.t_in = t_in
        self.t_out = t_out
        self._subsets: dict[tuple[int, ...], _Active] = {}
        self._p: np.ndarray | None = None
        if not geometry.centred:
            self._p = geometry.origin_x_m * geometry.cos + geometry.origin_y_m * geometry.sin
        self._o2 = geometry.origin_x_m**2 + geometry.origin_y_m**2

    def _subset(self, ids: tuple[int, ...]) -> _Active:
        subset = self._subsets.get(ids)
        if subset is None:
            index = np.array(ids, dtype=np.intp)
            t_in = np.ascontiguousarray(self.t_in[index])
            t_out = np.ascontiguousarray(self.t_out[index])
            # an empty interval is (inf, -inf): "r <= t_out" alone is then exact as long
            # as every non-empty interval starts at the sensor (ranges are >= 0)
            simple = bool(np.all((t_in <= 0.0) | (t_in == np.inf)))
            subset = _Active(index, t_in, t_out, simple,
                             tuple(self.zone_set.zones[k] for k in ids))
            self._subsets[ids] = subset
        return subset

    def check(
        self,
        ranges_m: np.ndarray,
        *,
        speed_mps: float = 0.0,
        stamp_s: float = 0.0,
        x_m: np.ndarray | None = None,
        y_m: np.ndarray | None = None,
    ) -> ZoneVerdict:
        """Check one scan's raw ranges; ``x_m``/``y_m`` (if given) are its projected points.

        Ranges must be over this geometry's angle set; ``inf``/``nan``/negative ranges are
        never inside a zone.
        """
        geometry = self.geometry
        zs = self.zone_set
        r = ranges_m
        if x_m is None or y_m is None:
            x_m, y_m = geometry.project(r)
        with np.errstate(invalid="ignore"):
            if geometry.centred:
                valid_r = np.where(np.isfinite(x_m), r, np.inf)
                nearest = float(valid_r.min()) if valid_r.size else math.inf
            else:
                d2 = x_m * x_m + y_m * y_m
                nearest = float(np.sqrt(np.fmin.reduce(d2, initial=np.inf)))
                valid_r = None
            valid_beams = int(np.count_nonzero(np.isfinite(x_m)))
            ids = zs.active_indices(speed_mps)
            if not ids:
                return ZoneVerdict(ZoneState.FREE, nearest, 0.0, zs.free_speed_limit_mps,
                                   valid_beams, None, stamp_s)
            sub = self._subset(ids)
            if sub.simple:
                rr = valid_r if valid_r is not None else np.where(np.isfinite(x_m), r, np.inf)
                inside = rr <= sub.t_out
            else:
                inside = (r >= sub.t_in) & (r <= sub.t_out)
        hit = inside.any(axis=1)
        if not hit.any():
            return ZoneVerdict(ZoneState.FREE, nearest, 0.0, zs.free_speed_limit_mps,
                               valid_beams, None, stamp_s)
        hits = cast("list[bool]", hit.tolist())
        pos = hits.index(True)
        zone = sub.zones[pos]
        limit = min(z.speed_limit_mps for z, h in zip(sub.zones, hits, strict=True) if h)
        idx = np.flatnonzero(inside[pos])
        i, j = idx[0], idx[-1]
        length = math.hypot(float(x_m[j] - x_m[i]), float(y_m[j] - y_m[i]))
        return ZoneVerdict(zone.state, nearest, length, limit, valid_beams, zone.name, stamp_s)

    def check_batch(
        self, ranges_m: np.ndarray, *, speed_mps: np.ndarray | float = 0.0
    ) -> ZoneBatch:
        """Check ``(M, N)`` raw ranges over this geometry; ``speed_mps`` scalar or ``(M,)``."""
        geometry = self.geometry
        zs = self.zone_set
        with np.errstate(invalid="ignore"):
            r = np.where(ranges_m >= 0.0, ranges_m, np.nan)
            finite = np.isfinite(r)
            valid_beams = np.count_nonzero(finite, axis=1)
            if geometry.centred:
                nearest = np.fmin.reduce(r, axis=1, initial=np.inf)
            else:
                p = self._p if self._p is not None else 0.0
                d2 = r * (r + 2.0 * p) + self._o2
                nearest = np.sqrt(np.fmin.reduce(np.where(finite, d2, np.inf), axis=1,
                                                 initial=np.inf))
            if np.ndim(speed_mps) == 0:
                ids = zs.active_indices(float(speed_mps))
            else:
                ids = tuple(int(k) for k in zs.priority)
            if not ids:
                m = r.shape[0]
                return ZoneBatch(np.zeros(m, np.int8), np.full(m, -1, np.intp), nearest,
                                 np.zeros(m), np.full(m, zs.free_speed_limit_mps),
                                 valid_beams, zs.names)
            sub = self._subset(ids)
            rr = r[:, None, :]
            inside = rr <= sub.t_out if sub.simple else (rr >= sub.t_in) & (rr <= sub.t_out)
        cos, sin = geometry.cos, geometry.sin
        ox, oy = geometry.origin_x_m, geometry.origin_y_m

        def point_at(rows: np.ndarray, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            ri = r[rows, idx]
            return ox + ri * cos[idx], oy + ri * sin[idx]

        return zs._finish_batch(inside, sub.ids, speed_mps, nearest, valid_beams, point_at)


# ---------------------------------------------------------------------- default zones


def default_zones() -> ZoneSet:
    """The zones used when no zones file is given (documented in docs/data-layer.md).

    - ``protection``: semicircle of 0.4 m ahead, below 0.5 m/s, limit 0;
    - ``protection_fast``: rectangle 0..1.0 m ahead, 0.35 m either side, from 0.5 m/s,
      limit 0 (the longer field at higher speed);
    - ``warning``: semicircle of 1.5 m ahead at every speed, limit 0.3 m/s.
    """
    return ZoneSet(
        [
            Zone(name="protection", state=ZoneState.PROTECTION, shape=ZoneShape.SEMICIRCLE,
                 radius_m=0.4, max_speed_mps=0.5, speed_limit_mps=0.0),
            Zone(name="protection_fast", state=ZoneState.PROTECTION,
                 shape=ZoneShape.RECTANGLE, x_min_m=0.0, x_max_m=1.0, y_min_m=-0.35,
                 y_max_m=0.35, min_speed_mps=0.5, speed_limit_mps=0.0),
            Zone(name="warning", state=ZoneState.WARNING, shape=ZoneShape.SEMICIRCLE,
                 radius_m=1.5, speed_limit_mps=DEFAULT_WARNING_SPEED_MPS),
        ],
        free_speed_limit_mps=DEFAULT_FREE_SPEED_MPS,
        source="<default>",
    )


# ---------------------------------------------------------------------- zones file

_TOP_KEYS = {"free_speed_limit_mps", "range_resolution_m", "zones"}
_COMMON_KEYS = {"name", "type", "shape", "min_speed_mps", "max_speed_mps", "speed_limit_mps"}
_SHAPE_KEYS = {
    ZoneShape.SEMICIRCLE: {"radius_m", "centre_m", "heading_deg"},
    ZoneShape.RECTANGLE: {"x_min_m", "x_max_m", "y_min_m", "y_max_m"},
}
_ALL_KEYS = _COMMON_KEYS | _SHAPE_KEYS[ZoneShape.SEMICIRCLE] | _SHAPE_KEYS[ZoneShape.RECTANGLE]


class _FileReader:
    """Walks a composed YAML node tree, collecting located errors."""

    def __init__(self, path: str) -> None:
        self.path = path
        self.errors: list[ConfigError] = []
        self._constructor = yaml.SafeLoader("")

    def error(self, node: yaml.Node, message: str) -> None:
        mark = node.start_mark
        self.errors.append(ConfigError(message, path=self.path, line=mark.line + 1,
                                       column=mark.column + 1))

    def scalar(self, node: yaml.Node) -> Any:
        if not isinstance(node, yaml.ScalarNode):
            return _NOT_SCALAR
        return self._constructor.construct_object(node, deep=True)

    def number(self, node: yaml.Node, key: str, *, positive: bool = False,
               bound: float | None = None) -> float | None:
        """The number at ``node``; with ``bound``, finite and within ``±bound``."""
        value = self.scalar(node)
        if isinstance(value, bool) or not isinstance(value, int | float):
            self.error(node, f"'{key}' must be a number")
            return None
        try:
            value = float(value)
        except OverflowError:  # an integer beyond any float
            value = math.inf if value > 0 else -math.inf
        if math.isnan(value):
            self.error(node, f"'{key}' must be a number, not nan")
            return None
        if bound is not None and not abs(value) <= bound:
            self.error(node, f"'{key}' must be a finite number within ±{bound:g}")
            return None
        if positive and not value > 0.0:
            self.error(node, f"'{key}' must be positive")
            return None
        return value

    def text(self, node: yaml.Node, key: str) -> str | None:
        value = self.scalar(node)
        if not isinstance(value, str) or not value:
            self.error(node, f"'{key}' must be a non-empty string")
            return None
        return value

    def mapping(self, node: yaml.Node, what: str) -> dict[str, tuple[yaml.Node, yaml.Node]]:
        if not isinstance(node, yaml.MappingNode):
            self.error(node, f"{what} must be a mapping")
            return {}
        out: dict[str, tuple[yaml.Node, yaml.Node]] = {}
        for key_node, value_node in node.value:
            key = self.scalar(key_node)
            if not isinstance(key, str):
                self.error(key_node, f"keys of {what} must be strings")
                continue
            if key in out:
                self.error(key_node, f"duplicate key '{key}' in {what}")
                continue
            out[key] = (key_node, value_node)
        return out


_NOT_SCALAR = object()


def parse_zones(text: str | bytes, *, path: str | Path = "<input>") -> ZoneSet:
    """Parse a zones file's text; raise ConfigError (or ConfigErrors) with locations.

    Unknown keys, keys of the other shape, wrong types, bad values and duplicate names are
    all reported at once, each as ``FILE:LINE:COL: message``.
    """
    source = str(path)
    root = compose_yaml(text, source=source, syntax_label="invalid YAML")
    if root is None:
        raise ConfigError("the zones file is empty", path=source, line=1, column=1)
    reader = _FileReader(source)
    top = reader.mapping(root, "the zones file")
    for key, (key_node, _) in top.items():
        if key not in _TOP_KEYS:
            reader.error(key_node, f"unknown key '{key}' (expected one of: "
                                   f"{', '.join(sorted(_TOP_KEYS))})")
    free = DEFAULT_FREE_SPEED_MPS
    if "free_speed_limit_mps" in top:
        value = reader.number(top["free_speed_limit_mps"][1], "free_speed_limit_mps")
        if value is not None:
            if value < 0.0:
                reader.error(top["free_speed_limit_mps"][1],
                             "'free_speed_limit_mps' must not be negative")
            free = value
    resolution = DEFAULT_RANGE_RESOLUTION_M
    if "range_resolution_m" in top:
        node = top["range_resolution_m"][1]
        value = reader.number(node, "range_resolution_m", positive=True)
        if value is not None:
            if value > MAX_RANGE_RESOLUTION_M or not math.isfinite(value):
                reader.error(node, f"'range_resolution_m' must be at most "
                                   f"{MAX_RANGE_RESOLUTION_M} m")
            else:
                resolution = value
    zones: list[Zone] = []
    if "zones" not in top:
        if isinstance(root, yaml.MappingNode):
            reader.error(root, "missing key 'zones'")
    else:
        seq = top["zones"][1]
        if not isinstance(seq, yaml.SequenceNode) or not seq.value:
            reader.error(seq, "'zones' must be a non-empty list of zones")
        else:
            seen: dict[str, yaml.Node] = {}
            for item in seq.value:
                zone = _parse_zone(reader, item, seen)
                if zone is not None:
                    zones.append(zone)
    if reader.errors:
        if len(reader.errors) == 1:
            raise reader.errors[0]
        raise ConfigErrors(reader.errors)
    return ZoneSet(zones, free_speed_limit_mps=free, range_resolution_m=resolution,
                   source=source)


def _parse_zone(reader: _FileReader, node: yaml.Node, seen: dict[str, yaml.Node]) -> Zone | None:
    fields = reader.mapping(node, "a zone")
    if not fields:
        if isinstance(node, yaml.MappingNode):
            reader.error(node, "a zone needs 'name', 'type' and 'shape'")
        return None
    before = len(reader.errors)
    for key, (key_node, _) in fields.items():
        if key not in _ALL_KEYS:
            reader.error(key_node, f"unknown zone key '{key}'")
    for key in ("name", "type", "shape"):
        if key not in fields:
            reader.error(node, f"zone is missing '{key}'")
    name = reader.text(fields["name"][1], "name") if "name" in fields else None
    if name is not None:
        if name in seen:
            reader.error(fields["name"][1], f"duplicate zone name '{name}' (first at line "
                                            f"{seen[name].start_mark.line + 1})")
        else:
            seen[name] = fields["name"][1]
    state: ZoneState | None = None
    if "type" in fields:
        value = reader.scalar(fields["type"][1])
        if value in ("warning", "protection"):
            state = ZoneState(value)
        else:
            reader.error(fields["type"][1], "'type' must be 'warning' or 'protection'")
    shape: ZoneShape | None = None
    if "shape" in fields:
        value = reader.scalar(fields["shape"][1])
        if value in ("semicircle", "rectangle"):
            shape = ZoneShape(value)
        else:
            reader.error(fields["shape"][1], "'shape' must be 'semicircle' or 'rectangle'")
    params: dict[str, float] = {}
    if shape is not None:
        other = _SHAPE_KEYS[ZoneShape.RECTANGLE if shape is ZoneShape.SEMICIRCLE
                            else ZoneShape.SEMICIRCLE]
        for key in sorted(other & fields.keys(), key=lambda k: fields[k][0].start_mark.line):
            reader.error(fields[key][0], f"'{key}' does not apply to a {shape} zone")
        if shape is ZoneShape.SEMICIRCLE:
            if "radius_m" not in fields:
                reader.error(node, "a semicircle zone needs 'radius_m'")
            else:
                radius = reader.number(fields["radius_m"][1], "radius_m", positive=True,
                                       bound=MAX_ZONE_EXTENT_M)
                if radius is not None:
                    params["radius_m"] = radius
            if "centre_m" in fields:
                centre = fields["centre_m"][1]
                if not isinstance(centre, yaml.SequenceNode) or len(centre.value) != 2:
                    reader.error(centre, "'centre_m' must be a list [x, y]")
                else:
                    cx = reader.number(centre.value[0], "centre_m", bound=MAX_ZONE_EXTENT_M)
                    cy = reader.number(centre.value[1], "centre_m", bound=MAX_ZONE_EXTENT_M)
                    if cx is not None and cy is not None:
                        params["centre_x_m"], params["centre_y_m"] = cx, cy
            if "heading_deg" in fields:
                heading = reader.number(fields["heading_deg"][1], "heading_deg", bound=360.0)
                if heading is not None:
                    params["heading_rad"] = math.radians(heading)
        else:
            for key in ("x_min_m", "x_max_m", "y_min_m", "y_max_m"):
                if key not in fields:
                    reader.error(node, f"a rectangle zone needs '{key}'")
                    continue
                value = reader.number(fields[key][1], key, bound=MAX_ZONE_EXTENT_M)
                if value is not None:
                    params[key] = value
            for axis in ("x", "y"):
                lo, hi = params.get(f"{axis}_min_m"), params.get(f"{axis}_max_m")
                if lo is not None and hi is not None and not lo < hi:
                    reader.error(fields[f"{axis}_max_m"][1],
                                 f"'{axis}_max_m' must be greater than '{axis}_min_m'")
    for key in ("min_speed_mps", "max_speed_mps", "speed_limit_mps"):
        if key in fields:
            value = reader.number(fields[key][1], key)
            if value is not None:
                params[key] = value
    if params.get("speed_limit_mps", 0.0) < 0.0:
        reader.error(fields["speed_limit_mps"][1], "'speed_limit_mps' must not be negative")
    lo_speed = params.get("min_speed_mps", -math.inf)
    hi_speed = params.get("max_speed_mps", math.inf)
    if not lo_speed <= hi_speed:
        reader.error(fields["max_speed_mps"][1], "'max_speed_mps' is below 'min_speed_mps'")
    if len(reader.errors) > before or name is None or state is None or shape is None:
        return None
    if "speed_limit_mps" not in params:
        params["speed_limit_mps"] = (DEFAULT_WARNING_SPEED_MPS if state is ZoneState.WARNING
                                     else 0.0)
    return Zone(name=name, state=state, shape=shape, **params)


def load_zones(path: str | Path) -> ZoneSet:
    """Read a YAML zones file; a missing file or any mistake raises ConfigError."""
    file = Path(path)
    try:
        data = file.read_bytes()
    except FileNotFoundError:
        raise ConfigError("zones file not found", path=file) from None
    except OSError as exc:
        raise ConfigError(f"cannot read zones file: {exc}", path=file) from None
    return parse_zones(data, path=file)


__all__ = [
    "DEFAULT_FREE_SPEED_MPS",
    "DEFAULT_WARNING_SPEED_MPS",
    "STATE_CODES",
    "CompiledZones",
    "Zone",
    "ZoneBatch",
    "ZoneSet",
    "ZoneShape",
    "default_zones",
    "load_zones",
    "parse_zones",
]

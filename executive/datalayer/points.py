"""Polar to Cartesian conversion, scanner merging and downsampling for layer I.

A scan's ranges are measured along its beam angles in the sensor frame; the data layer
works in the robot frame (REP 103: x forward, y left), so every conversion applies the
sensor's mounting pose. ``inf`` (no return) and ``nan`` (invalid beam) ranges both give
``nan`` points: a point exists only where the scanner saw something.

The trigonometry of an angle set is computed once per (angles, mounting pose) and cached in
a :class:`BeamGeometry`, so a stream of scans from one scanner pays only multiplications.
Everything here is pure and vectorised and never mutates its inputs; the ``*_batch``
variants take ``(M, N)`` arrays of M scans over one angle set.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from types import ModuleType

import numpy as np

from executive.datatypes import Pose, Scan, frozen_array


def compiled_kernels() -> ModuleType:
    """The numba loops of layer I (:mod:`executive.datalayer._kernels`).

    Imported on the first scan, not with this module: numba takes most of a second to
    import, which every command paid at start-up, scans or not.
    """
    from executive.datalayer import _kernels

    return _kernels


class BeamGeometry:
    """The precomputed directions of one angle set seen from one mounting pose.

    ``cos``/``sin`` are the beam directions in the robot frame (beam angle + mounting yaw),
    ``origin_x_m``/``origin_y_m`` the sensor position in the robot frame.
    """

    __slots__ = ("angles_rad", "pose", "cos", "sin", "origin_x_m", "origin_y_m", "centred",
                 "_bearings")

    def __init__(self, angles_rad: np.ndarray, pose: Pose | None = None) -> None:
        pose = pose or Pose()
        angles = frozen_array(angles_rad)
        self.angles_rad = angles
        self.pose = pose
        self.cos = np.cos(angles + pose.yaw_rad)
        self.sin = np.sin(angles + pose.yaw_rad)
        self.cos.setflags(write=False)
        self.sin.setflags(write=False)
        self.origin_x_m = float(pose.x_m)
        self.origin_y_m = float(pose.y_m)
        self.centred = self.origin_x_m == 0.0 and self.origin_y_m == 0.0
        self._bearings: np.ndarray | None = None

    @property
    def bearings(self) -> np.ndarray:
        """Each beam's direction as a bearing in the robot frame (``arctan2(sin, cos)``)."""
        if self._bearings is None:
            bearings = np.arctan2(self.sin, self.cos)
            bearings.setflags(write=False)
            self._bearings = bearings
        return self._bearings

    @property
    def beams(self) -> int:
        """Number of beams of the angle set."""
        return int(self.angles_rad.shape[0])

    def matches(self, angles_rad: np.ndarray, pose: Pose) -> bool:
        """True if this geometry was built for exactly ``angles_rad`` and ``pose``."""
        return (
            pose == self.pose
            and angles_rad.shape == self.angles_rad.shape
            and (angles_rad is self.angles_rad or np.array_equal(angles_rad, self.angles_rad))
        )

    def project(self, ranges_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return robot-frame ``(x, y)`` for ``ranges_m`` of shape ``(N,)`` or ``(M, N)``.

        Non-finite and negative ranges give ``nan`` points.
        """
        r = np.asarray(ranges_m, dtype=np.float64)
        if r.ndim == 1 and r.shape == self.cos.shape:  # one scan: the compiled loop
            return compiled_kernels().project_kernel(r, self.cos, self.sin, self.origin_x_m,
                                                     self.origin_y_m, self.centred)
        return self._project_numpy(r)

    def _project_numpy(self, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`project` in numpy (any shape; the reference of the compiled loop)."""
        with np.errstate(invalid="ignore"):
            r = np.where(np.isfinite(r) & (r >= 0.0), r, np.nan)
        x = r * self.cos
        y = r * self.sin
        if not self.centred:
            x += self.origin_x_m
            y += self.origin_y_m
        return x, y


class GeometryCache:
    """A small cache of :class:`BeamGeometry` keyed by beam count, end angles and pose.

    Real scanners repeat one angle set forever, so the cache usually holds one entry; it is
    bounded so a stream of changing angle sets cannot grow it without limit.
    """

    def __init__(self, *, size: int = 8) -> None:
        self._size = size
        self._entries: dict[tuple[int, float, float, Pose], BeamGeometry] = {}
        self._last: BeamGeometry | None = None
        #: The geometry of the very arrays and poses seen before (a robot's front and rear
        #: scanners alternate, each with its own shared angle array and mounting pose).
        self._by_identity: dict[tuple[int, int], tuple[np.ndarray, Pose, BeamGeometry]] = {}

    def get(self, angles_rad: np.ndarray, pose: Pose) -> BeamGeometry:
        """The geometry of ``angles_rad`` seen from ``pose``, computed on first use."""
        seen = self._by_identity.get((id(angles_rad), id(pose)))
        if (seen is not None and seen[0] is angles_rad and seen[1] is pose
                and not angles_rad.flags.writeable):
            return seen[2]
        last = self._last
        if last is not None and last.matches(angles_rad, pose):
            return last
        n = int(angles_rad.shape[0])
        key = (n, float(angles_rad[0]) if n else 0.0, float(angles_rad[-1]) if n else 0.0, pose)
        geometry = self._entries.get(key)
        if geometry is None or not geometry.matches(angles_rad, pose):
            if len(self._entries) >= self._size:
                self._entries.pop(next(iter(self._entries)))
            geometry = BeamGeometry(angles_rad, pose)
            self._entries[key] = geometry
        self._last = geometry
        if angles_rad.base is None and not angles_rad.flags.writeable:  # nobody can change it
            if len(self._by_identity) >= self._size:
                self._by_identity.pop(next(iter(self._by_identity)))
            self._by_identity[(id(angles_rad), id(pose))] = (angles_rad, pose, geometry)
        return geometry


def polar_to_xy(
    ranges_m: np.ndarray, angles_rad: np.ndarray, *, sensor_pose: Pose | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Convert one scan's ranges to robot-frame ``(x, y)``; ``nan`` where no valid return."""
    ranges = np.asarray(ranges_m, dtype=np.float64)
    if ranges.ndim != 1 or ranges.shape != np.shape(angles_rad):
        raise ValueError("ranges and angles must be equal 1-D arrays")
    return BeamGeometry(np.asarray(angles_rad), sensor_pose).project(ranges)


def polar_to_xy_batch(
    ranges_m: np.ndarray, angles_rad: np.ndarray, *, sensor_pose: Pose | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Convert ``(M, N)`` ranges over one ``(N,)`` angle set to ``(M, N)`` x and y."""
    ranges = np.asarray(ranges_m, dtype=np.float64)
    if ranges.ndim != 2 or ranges.shape[1] != np.shape(angles_rad)[0]:
        raise ValueError("batch ranges must be (M, N) with N the number of angles")
    return BeamGeometry(np.asarray(angles_rad), sensor_pose).project(ranges)


#: The geometries of the scanners :func:`merge_scans` has seen (a robot has one or two).
_MERGE_GEOMETRIES = GeometryCache(size=16)


def merge_scans(scans: Sequence[Scan], *, sensor: str = "merged") -> Scan:
    """Merge scans of several scanners (front and rear) into one robot-frame scan (see
    :func:`merge_scan_points`, which also returns the scan's robot-frame points)."""
    return merge_scan_points(scans, sensor=sensor)[0]


def merge_scan_points(scans: Sequence[Scan], *, sensor: str = "merged",
                      ranges_m: Sequence[np.ndarray] | None = None
                      ) -> tuple[Scan, np.ndarray, np.ndarray]:
    """Merge scans of several scanners (front and rear) into one robot-frame scan, with its
    beam end points ``(x, y)`` in the robot frame in the merged order (``nan`` for a beam
    without a valid return): the points the merge computed, not a second projection.

    Each beam end point is re-expressed as range and bearing from the robot origin and the
    beams of all scans are sorted counter-clockwise by bearing (from -pi), so "scan order"
    stays meaningful around the robot. Beams without a valid return keep their range
    (``inf``/``nan``) and the bearing of their direction. The merged scan's ``sensor_pose``
    is the identity, its stamp the latest input stamp, its ``max_range_m`` the largest;
    odometry and reference pose come from the first scan. ``ranges_m`` (one array per scan,
    each as long as its scan) replaces the scans' own ranges: the data layer passes them
    rounded to the zones' resolution without copying the scans.
    """
    if not scans:
        raise ValueError("merge_scans needs at least one scan")
    rows = [scan.ranges_m for scan in scans] if ranges_m is None else list(ranges_m)
    if len(rows) != len(scans) or any(r.shape != s.ranges_m.shape
                                      for r, s in zip(rows, scans, strict=True)):
        raise ValueError("merge_scan_points needs one range array per scan, of its length")
    geometries = [_MERGE_GEOMETRIES.get(scan.angles_rad, scan.sensor_pose) for scan in scans]
    if len(scans) == 1:
        x, y = geometries[0].project(rows[0])
        raw, fallback = rows[0], geometries[0].bearings
    else:  # one pass over all beams (elementwise: the same floats as scan by scan)
        points = [g.project(r) for g, r in zip(geometries, rows, strict=True)]
        x = np.concatenate([p[0] for p in points])
        y = np.concatenate([p[1] for p in points])
        raw = np.concatenate(rows)
        fallback = np.concatenate([g.bearings for g in geometries])
    valid = np.isfinite(x)
    bearings = np.where(valid, np.arctan2(y, x), fallback)
    ranges = np.where(valid, np.hypot(x, y), raw)
    order = np.argsort(bearings, kind="stable")
    first = scans[0]
    merged_ranges, merged_bearings = ranges[order], bearings[order]
    merged_ranges.setflags(write=False)  # fresh arrays: the scan keeps them without a copy
    merged_bearings.setflags(write=False)
    return (Scan(
        stamp_s=max(s.stamp_s for s in scans),
        ranges_m=merged_ranges,
        angles_rad=merged_bearings,
        max_range_m=max(s.max_range_m for s in scans),
        sensor=sensor,
        sensor_pose=Pose(floor=first.sensor_pose.floor),
        odometry=first.odometry,
        reference_pose=first.reference_pose,
    ), x[order], y[order])


@dataclass(frozen=True)
class Downsampler:
    """Reduces N beams to ``sectors`` values by keeping the closest return of each sector.

    Sector ``k`` covers beams ``starts[k]`` up to (excluding) ``starts[k + 1]``, as evenly
    as N allows (361 -> 126: sectors of 2 or 3 beams). The kept value is the smallest
    finite range of the sector with its beam's angle; a sector without a finite return
    keeps ``inf`` if any beam saw nothing within range, else ``nan``, at its middle beam.
    """

    beams: int
    sectors: int

    def __post_init__(self) -> None:
        if not 1 <= self.sectors <= self.beams:
            raise ValueError(f"cannot downsample {self.beams} beams to {self.sectors} sectors")

    @property
    def starts(self) -> np.ndarray:
        """First beam index of every sector."""
        return np.floor(np.arange(self.sectors) * (self.beams / self.sectors)).astype(np.intp)

    def _middles(self) -> np.ndarray:
        ends = np.append(self.starts[1:], self.beams)
        return (self.starts + ends - 1) // 2

    def reduce(
        self, ranges_m: np.ndarray, angles_rad: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Downsample ``(N,)`` or ``(M, N)`` ranges; return ``(ranges, angles)``.

        For a batch the angles are ``(M, sectors)``: the kept beam differs per scan.
        """
        ranges = np.asarray(ranges_m, dtype=np.float64)
        if ranges.shape[-1] != self.beams:
            raise ValueError(f"expected {self.beams} beams, got {ranges.shape[-1]}")
        angles = np.asarray(angles_rad, dtype=np.float64)
        starts = self.starts
        # fmin ignores nan; negative ranges are invalid and must not win
        with np.errstate(invalid="ignore"):
            clean = np.where(ranges >= 0.0, ranges, np.nan)
        nearest = np.fmin.reduceat(clean, starts, axis=-1)
        sector_of_beam = np.repeat(np.arange(self.sectors), np.diff(np.append(starts, self.beams)))
        index = np.broadcast_to(np.arange(self.beams), ranges.shape)
        hit = clean == np.take(nearest, sector_of_beam, axis=-1)
        first = np.minimum.reduceat(np.where(hit, index, self.beams), starts, axis=-1)
        first = np.where(first >= self.beams, self._middles(), first)
        return nearest, angles[first]


def downsample(
    ranges_m: np.ndarray, angles_rad: np.ndarray, *, sectors: int = 126
) -> tuple[np.ndarray, np.ndarray]:
    """Keep the closest return per sector: ``(N,)`` or ``(M, N)`` ranges to ``sectors``.

    See :class:`Downsampler`; the default is the paper's 126 values.
    """
    ranges = np.asarray(ranges_m)
    return Downsampler(int(ranges.shape[-1]), sectors).reduce(ranges, angles_rad)


def downsample_scan(scan: Scan, *, sectors: int = 126) -> Scan:
    """Return ``scan`` reduced to ``sectors`` beams (closest return per sector)."""
    ranges, angles = downsample(scan.ranges_m, scan.angles_rad, sectors=sectors)
    return Scan(
        stamp_s=scan.stamp_s,
        ranges_m=ranges,
        angles_rad=angles,
        max_range_m=scan.max_range_m,
        sensor=scan.sensor,
        sensor_pose=scan.sensor_pose,
        odometry=scan.odometry,
        reference_pose=scan.reference_pose,
    )


def bearing_span_rad(angles_rad: np.ndarray) -> float:
    """Field of view spanned by an angle set (first to last beam), in radians."""
    if len(angles_rad) < 2:
        return 0.0
    return float(abs(angles_rad[-1] - angles_rad[0]))


__all__ = [
    "BeamGeometry",
    "Downsampler",
    "GeometryCache",
    "bearing_span_rad",
    "downsample",
    "downsample_scan",
    "merge_scans",
    "polar_to_xy",
    "polar_to_xy_batch",
]

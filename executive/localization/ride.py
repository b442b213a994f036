"""Scripted simulated rides through a building: true poses, encoder odometry and scans.

A ride follows a tour of linked corridors (elevator rides included): per corridor the robot
drives along the centre line (plus ``lateral_m``) from the branch it entered by to the branch
it leaves by, turns in place towards the next waypoint and drives on; in an elevator it
drives into the cabin, turns round, rides (the floor changes, the encoders see nothing) and
drives out. Scans come from two 180-degree ``simulated_laser`` sensors (front and rear,
taken from the plugin catalog) at the true pose with all doors open; odometry from an
:class:`~executive.localization.odometry.EncoderModel`. :func:`evaluate` runs a
:class:`~executive.localization.localizer.Localizer` (or just dead reckoning) over a ride
and returns the pose and heading errors.

Used by the ``localization`` benchmark, the survey tests and ``record_ride``.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from executive.datatypes import Pose, Scan, wrap_angle
from executive.localization.odometry import EncoderModel
from executive.spatialdb.model import Building

FRONT_MOUNT = Pose(0.4, 0.0, 0.0)
REAR_MOUNT = Pose(-0.4, 0.0, math.pi)


@dataclass
class RideStep:
    """One cycle of a ride: time, true pose, odometry pose, the front and rear scans."""

    stamp_s: float
    truth: Pose
    odometry: Pose
    scans: list[Scan] = field(default_factory=list)


def _branch_along(building: Building, corridor: int, other: int) -> tuple[int, float]:
    c = building.corridor(corridor)
    for link in c.branches:
        if link.corridor == other:
            return link.branch, c.branch_points[link.branch][0]
    raise ValueError(f"corridor {corridor} has no branch to corridor {other}")


def tour_waypoints(building: Building, tour: Sequence[int], *, start_along_m: float | None = None,
                   end_along_m: float | None = None, lateral_m: float = 0.0
                   ) -> list[tuple[float, float, int]]:
    """Waypoints ``(x, y, floor)`` of a tour of linked corridors (see the module docstring).

    A floor change between two consecutive waypoints is an elevator ride. The first corridor
    starts at ``start_along_m`` (default: its start), the last ends at ``end_along_m``
    (default: its end, 1 m short).
    """
    points: list[tuple[float, float, int]] = []
    for k, number in enumerate(tour):
        c = building.corridor(number)
        prev = tour[k - 1] if k > 0 else None
        nxt = tour[k + 1] if k + 1 < len(tour) else None
        if c.is_elevator:
            assert prev is not None and nxt is not None, "a tour cannot start in an elevator"
            b_in, _ = _branch_along(building, number, prev)
            b_out, _ = _branch_along(building, number, nxt)
            stops = building.stop_levels(c)
            x, y = c.to_global(c.length_m / 2.0, 0.0)
            points.append((x, y, stops[b_in]))
            points.append((x, y, stops[b_out]))
            continue
        floor = building.level_of(c)
        a_in = (start_along_m if start_along_m is not None else 0.5) if prev is None \
            else _branch_along(building, number, prev)[1]
        a_out = (end_along_m if end_along_m is not None else c.length_m - 1.0) if nxt is None \
            else _branch_along(building, number, nxt)[1]
        if prev is not None and building.corridor(prev).is_elevator:
            # leave the cabin straight out into the corridor before turning
            b, _ = _branch_along(building, number, prev)
            along, lat, _z = c.branch_points[b]
            points.append((*c.to_global(along, 0.6 * lat), floor))
        points.append((*c.to_global(a_in, lateral_m), floor))
        points.append((*c.to_global(a_out, lateral_m), floor))
        if nxt is not None and building.corridor(nxt).is_elevator:
            b, _ = _branch_along(building, number, nxt)
            along, lat, _z = c.branch_points[b]
            points.append((*c.to_global(along, 0.6 * lat), floor))
    return points


def true_poses(waypoints: Sequence[tuple[float, float, int]], *, speed_mps: float = 0.8,
               omega_radps: float = 1.0, rate_hz: float = 16.0, wobble_rad: float = 0.01,
               start_yaw_rad: float | None = None, seed: int = 0
               ) -> Iterator[tuple[float, Pose, float, float]]:
    """``(stamp_s, pose, distance_m, dyaw_rad)`` per cycle along the waypoints.

    The robot turns in place, then drives straight with a slow heading wobble of
    ``wobble_rad`` amplitude (so the heading is never exactly the corridor's).
    """
    dt = 1.0 / rate_hz
    x, y, floor = waypoints[0]
    nx, ny, _ = waypoints[1] if len(waypoints) > 1 else waypoints[0]
    yaw = start_yaw_rad if start_yaw_rad is not None else math.atan2(ny - y, nx - x)
    t = 0.0
    phase = np.random.default_rng(seed).uniform(0, math.tau)
    pose = Pose(x, y, yaw, floor)
    yield t, pose, 0.0, 0.0
    for tx, ty, tfloor in waypoints[1:]:
        if tfloor != pose.floor and math.hypot(tx - pose.x_m, ty - pose.y_m) < 0.05:
            pose = Pose(pose.x_m, pose.y_m, pose.yaw_rad, tfloor)  # an elevator ride
            t += 20.0
            yield t, pose, 0.0, 0.0
            continue
        goal = math.atan2(ty - pose.y_m, tx - pose.x_m)
        while abs(wrap_angle(goal - pose.yaw_rad)) > 1e-6:
            turn = max(-omega_radps * dt, min(omega_radps * dt, wrap_angle(goal - pose.yaw_rad)))
            pose = Pose(pose.x_m, pose.y_m, wrap_angle(pose.yaw_rad + turn), pose.floor)
            t += dt
            yield t, pose, 0.0, turn
        length = math.hypot(tx - pose.x_m, ty - pose.y_m)
        ux, uy = math.cos(goal), math.sin(goal)
        sx, sy = pose.x_m, pose.y_m
        s = 0.0
        while s < length - 1e-9:
            d = min(speed_mps * dt, length - s)
            s += d
            wobble = wobble_rad * math.sin(0.7 * t + phase)
            new = Pose(sx + ux * s, sy + uy * s, wrap_angle(goal + wobble), pose.floor)
            dyaw = wrap_angle(new.yaw_rad - pose.yaw_rad)
            pose = new
            t += dt
            yield t, pose, d, dyaw
        pose = Pose(tx, ty, pose.yaw_rad, tfloor)


class RideSimulator:
    """Makes :class:`RideStep` s: two simulated lasers per floor and an encoder model.

    ``noise_std_m`` is the laser range noise (the benchmark draws it from 1–3 cm);
    ``encoders`` the odometry model (default: the paper's 5 cm / 30 m, seeded).
    """

    def __init__(self, building: Building, *, noise_std_m: float = 0.02, seed: int = 0,
                 beams: int = 181, encoders: EncoderModel | None = None,
                 catalog: Any = None) -> None:
        if catalog is None:
            from executive.pluginmanager import load_catalog

            catalog = load_catalog()
        self.building = building
        self.noise_std_m = noise_std_m
        self.seed = seed
        self.beams = beams
        self._laser_cls = catalog.get("sensor", "simulated_laser")
        self._lasers: dict[int, tuple[Any, Any]] = {}
        self.encoders = encoders or EncoderModel(rng=np.random.default_rng(seed))

    def lasers(self, floor: int) -> tuple[Any, Any]:
        """The front and rear laser of ``floor`` (built on first use, every door open)."""
        found = self._lasers.get(floor)
        if found is None:
            doors = {e.door_number for c in self.building.corridors for _, e in c.doors()
                     if e.door_number is not None}
            made = []
            for which, mount, k in (("front", FRONT_MOUNT, 1), ("rear", REAR_MOUNT, 2)):
                made.append(self._laser_cls(
                    building=self.building, level=floor, beams=self.beams,
                    noise_std_m=self.noise_std_m, seed=self.seed * 7 + k + 100 * floor,
                    mount=mount, sensor=which, open_doors=doors))
            found = (made[0], made[1])
            self._lasers[floor] = found
        return found

    def steps(self, poses: Iterator[tuple[float, Pose, float, float]], *,
              start_odometry: Pose | None = None, scans: bool = True) -> Iterator[RideStep]:
        """One :class:`RideStep` per true pose (odometry integrated by the encoders)."""
        enc = self.encoders
        started = False
        for stamp, pose, d, dyaw in poses:
            if not started:
                enc.pose = start_odometry or pose
                started = True
            elif d or dyaw:
                enc.drive(d, dyaw)
            if enc.pose.floor != pose.floor:
                enc.place(pose.floor)
            out: list[Scan] = []
            if scans:
                front, rear = self.lasers(pose.floor)
                out = [front.scan_at(pose, stamp), rear.scan_at(pose, stamp)]
                out = [Scan(stamp_s=s.stamp_s, ranges_m=s.ranges_m, angles_rad=s.angles_rad,
                            max_range_m=s.max_range_m, sensor=s.sensor,
                            sensor_pose=s.sensor_pose, odometry=enc.pose, reference_pose=pose)
                       for s in out]
            yield RideStep(stamp, pose, enc.pose, out)


@dataclass
class Errors:
    """Per-cycle errors of an estimate against the truth (metres, radians)."""

    position_m: list[float] = field(default_factory=list)
    heading_rad: list[float] = field(default_factory=list)

    def add(self, estimate: Pose, truth: Pose) -> None:
        """Record one cycle."""
        self.position_m.append(math.hypot(estimate.x_m - truth.x_m, estimate.y_m - truth.y_m))
        self.heading_rad.append(abs(wrap_angle(estimate.yaw_rad - truth.yaw_rad)))


def evaluate(steps: Iterator[RideStep], localizer: Any, *, extractor: Any,
             data_layer: Any = None, errors: Errors | None = None,
             timings_s: list[float] | None = None) -> Errors:
    """Run ``localizer`` over a ride (merged front+rear scan through layers I and II).

    ``timings_s`` collects the wall time of each matcher call when given.
    """
    import time

    from executive.datalayer import DataLayer

    layer = data_layer or DataLayer()
    errors = errors if errors is not None else Errors()
    previous = None
    first = True
    for step in steps:
        processed = layer.process_merged(step.scans, now_s=step.stamp_s)
        features = extractor.extract(processed, previous=previous)
        previous = features
        if first:
            localizer.reset(step.truth, odometry=step.odometry)
            first = False
        t0 = time.perf_counter()
        est = localizer.step([features], step.odometry, stamp_s=step.stamp_s)
        if timings_s is not None:
            timings_s.append(time.perf_counter() - t0)
        errors.add(est.pose, step.truth)
    return errors

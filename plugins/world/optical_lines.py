"""The optical lines on the floor (elevator entries, the dock) and the robot's line sensor.

The lines come from the building's wall elements of type 46 through the floor geometry
(segments of kind ``LINE``). :meth:`SimulatedOpticalLines.detect` is the robot's line
sensor: the signed lateral offset of the robot's centre from the nearest line under it
(within ``sensor_half_width_m``), or ``None``. The robots switch to line-tracking where it
answers (the paper: entering an elevator, docking).
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

import numpy as np

from executive.datatypes import Pose
from executive.hookspecs import hookimpl
from executive.interfaces import WorldComponent
from executive.spatialdb import SegmentKind, floor_geometry


class SimulatedOpticalLines(WorldComponent):
    """The building's optical guide lines with a downward-looking line sensor."""

    name: ClassVar[str] = "sim_optical_lines"

    def __init__(self, *, building: Any, sensor_half_width_m: float = 0.15) -> None:
        self.sensor_half_width_m = sensor_half_width_m
        self.lines: dict[int, np.ndarray] = {}
        for level in range(max(1, len(building.levels))):
            geo = floor_geometry(building, level)
            kinds = np.asarray(geo.kinds)
            self.lines[level] = np.asarray(geo.segments, dtype=np.float64)[
                kinds == int(SegmentKind.LINE)].reshape(-1, 4)

    def count(self) -> int:
        """Number of line segments in the building."""
        return int(sum(len(v) for v in self.lines.values()))

    def detect(self, pose: Pose) -> float | None:
        """Signed offset (m, left positive) of the robot from the line under it, or ``None``."""
        seg = self.lines.get(pose.floor)
        if seg is None or not len(seg):
            return None
        p = np.array([pose.x_m, pose.y_m])
        a, b = seg[:, :2], seg[:, 2:]
        ab = b - a
        length2 = np.maximum((ab * ab).sum(axis=1), 1e-12)
        t = np.clip(((p - a) * ab).sum(axis=1) / length2, 0.0, 1.0)
        nearest = a + t[:, None] * ab
        d = np.hypot(*(p - nearest).T)
        k = int(np.argmin(d))
        if d[k] > self.sensor_half_width_m:
            return None
        heading = np.array([math.cos(pose.yaw_rad), math.sin(pose.yaw_rad)])
        rel = nearest[k] - p
        return float(heading[0] * rel[1] - heading[1] * rel[0])

    def step(self, now_s: float, dt_s: float) -> None:
        """Lines do not move."""


@hookimpl
def register_world_components() -> list[type[WorldComponent]]:
    """The optical guide lines."""
    return [SimulatedOpticalLines]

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
        # the few segments of a floor as plain floats: detect runs every control cycle, and
        # numpy's per-call overhead on three segments costs more than the arithmetic
        w = sensor_half_width_m
        self._plain = {level: [(tuple(map(float, s)),
                                (min(s[0], s[2]) - w, max(s[0], s[2]) + w,
                                 min(s[1], s[3]) - w, max(s[1], s[3]) + w))
                               for s in seg] for level, seg in self.lines.items()}

    def count(self) -> int:
        """Number of line segments in the building."""
        return int(sum(len(v) for v in self.lines.values()))

    def detect(self, pose: Pose) -> float | None:
        """Signed offset (m, left positive) of the robot from the line under it, or ``None``."""
        x, y = pose.x_m, pose.y_m
        best: tuple[float, float, float] | None = None
        for (x0, y0, x1, y1), (lo_x, hi_x, lo_y, hi_y) in self._plain.get(pose.floor, ()):
            if not (lo_x <= x <= hi_x and lo_y <= y <= hi_y):
                continue  # too far from this segment for the sensor to see it
            dx, dy = x1 - x0, y1 - y0
            t = min(max(((x - x0) * dx + (y - y0) * dy) / max(dx * dx + dy * dy, 1e-12), 0.0),
                    1.0)
            nx, ny = x0 + t * dx, y0 + t * dy
            d = math.hypot(x - nx, y - ny)
            if best is None or d < best[0]:
                best = (d, nx, ny)
        if best is None or best[0] > self.sensor_half_width_m:
            return None
        _, nx, ny = best
        c, s = math.cos(pose.yaw_rad), math.sin(pose.yaw_rad)
        return float(c * (ny - y) - s * (nx - x))

    def step(self, now_s: float, dt_s: float) -> None:
        """Lines do not move."""


@hookimpl
def register_world_components() -> list[type[WorldComponent]]:
    """The optical guide lines."""
    return [SimulatedOpticalLines]

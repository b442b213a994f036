"""Which corridor a point of a floor lies in, and where along it (vectorised).

Used by the simulator (the corridor frame of a robot's pose) and by layer III (locating
the dead-reckoned pose). Corridors overlap at junctions; the caller decides who wins a tie
with a per-corridor ``penalty`` added to the score (the distance from the centre line
relative to the width), and a ``prefer``-ed corridor always wins where the point is in it.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from executive.datatypes import Pose
from executive.spatialdb.model import Building, Corridor

_MARGIN_M = 0.05


class CorridorLocator:
    """Finds the corridor a pose is in: ``locate(pose) -> (corridor, along_m, lateral_m)``."""

    def __init__(self, building: Building, *, penalty: Callable[[Corridor], float]) -> None:
        self.building = building
        rows = []
        for c in building.corridors:
            levels = building.stop_levels(c) if c.is_elevator else (building.level_of(c),)
            for level in set(levels):
                rows.append((level, c.number, c.origin_m[0], c.origin_m[1],
                             math.cos(c.orientation_rad), math.sin(c.orientation_rad),
                             c.length_m, c.width_m, penalty(c)))
        self._table = np.array(rows, dtype=np.float64).reshape(-1, 9)
        # one table per floor, split once: locate runs several times per control cycle
        self._floors = {int(level): self._table[self._table[:, 0] == level]
                        for level in np.unique(self._table[:, 0])}

    def locate(self, pose: Pose, *, prefer: int | None = None
               ) -> tuple[int, float, float] | None:
        """``(corridor, along_m, lateral_m)`` of the pose, ``None`` outside every corridor."""
        on = self._floors.get(pose.floor)
        if on is None:
            return None
        dx, dy = pose.x_m - on[:, 2], pose.y_m - on[:, 3]
        along = dx * on[:, 4] + dy * on[:, 5]
        lateral = -dx * on[:, 5] + dy * on[:, 4]
        inside = ((along >= -_MARGIN_M) & (along <= on[:, 6] + _MARGIN_M)
                  & (np.abs(lateral) <= on[:, 7] / 2.0 + _MARGIN_M))
        if not inside.any():
            return None
        score = np.where(inside, np.abs(lateral) / on[:, 7] + on[:, 8], np.inf)
        if prefer is not None:
            score = np.where(inside & (on[:, 1] == prefer), -1.0, score)
        k = int(np.argmin(score))
        return int(on[k, 1]), float(along[k]), float(lateral[k])

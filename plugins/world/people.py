"""Simulated people: walking along corridors and standing at office doors, and blockers.

People live in the office and junction corridors of every level. Each walks along its
corridor at a pedestrian speed, keeping to the right, turns at the ends, and now and then
stops at an office door for a while. All state is in numpy arrays and stepped at once.
Blockers (a fault: a person standing in the middle of a corridor, a parked trolley) stand
still until their time is up. The simulated lasers see people as circles and trolleys as
boxes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from executive.hookspecs import hookimpl
from executive.interfaces import WorldComponent
from plugins.sensors.simulated_laser import Box, Circle


@dataclass
class Blocker:
    """Something standing in a corridor until ``until_s``: a ``person`` or a ``trolley``."""

    kind: str
    corridor: int
    along_m: float
    floor: int
    x_m: float
    y_m: float
    yaw_rad: float
    width_m: float
    until_s: float

    def shape(self) -> Circle | Box:
        """The blocker as the lasers see it."""
        if self.kind == "person":
            return Circle(self.x_m, self.y_m, 0.3)
        return Box(self.x_m, self.y_m, length_m=1.0, width_m=self.width_m, yaw_rad=self.yaw_rad)


class SimulatedPeople(WorldComponent):
    """People walking in the corridors of a building; ``rng`` makes them reproducible."""

    name: ClassVar[str] = "sim_people"

    def __init__(
        self,
        *,
        building: Any,
        per_floor: int = 4,
        rng: np.random.Generator | None = None,
        speed_mps: tuple[float, float] = (0.9, 1.4),
        stand_s: tuple[float, float] = (20.0, 120.0),
        stop_prob_per_s: float = 0.01,
    ) -> None:
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self.stand_s = stand_s
        self.stop_prob_per_s = stop_prob_per_s
        corridors = [c for c in building.corridors if not c.is_elevator and c.length_m > 2.0]
        self.corridors = corridors
        levels = np.array([building.level_of(c) for c in corridors], dtype=np.int64)
        self._c_len = np.array([c.length_m for c in corridors])
        self._c_width = np.array([c.width_m for c in corridors])
        self._c_x0 = np.array([c.origin_m[0] for c in corridors])
        self._c_y0 = np.array([c.origin_m[1] for c in corridors])
        self._c_cos = np.cos([c.orientation_rad for c in corridors])
        self._c_sin = np.sin([c.orientation_rad for c in corridors])
        self._c_level = levels
        chosen: list[int] = []
        for level in sorted(set(levels.tolist())):
            ids = np.flatnonzero(levels == level)
            chosen.extend(self.rng.choice(ids, size=per_floor, replace=True).tolist())
        n = len(chosen)
        self.corridor_index = np.array(chosen, dtype=np.int64)
        self.along_m = self.rng.uniform(0.5, 1.0, n) * self._c_len[self.corridor_index]
        self.direction = self.rng.choice([-1.0, 1.0], n)
        self.speed_mps = self.rng.uniform(*speed_mps, n)
        self.standing_until_s = np.zeros(n)
        self.blockers: list[Blocker] = []
        self._update_xy()

    @property
    def count(self) -> int:
        """Number of walking people."""
        return int(self.corridor_index.shape[0])

    def _update_xy(self) -> None:
        c = self.corridor_index
        standing = self.standing_until_s > 0
        # Walkers keep right (0.45 m from the centre line); standers wait beside a door.
        half = self._c_width[c] / 2.0
        lateral = np.where(standing, half - 0.35, 0.45) * -self.direction
        a = self.along_m
        self.x_m = self._c_x0[c] + a * self._c_cos[c] - lateral * self._c_sin[c]
        self.y_m = self._c_y0[c] + a * self._c_sin[c] + lateral * self._c_cos[c]
        self.level = self._c_level[c]

    def step(self, now_s: float, dt_s: float) -> None:
        """Walk, turn at the corridor ends, stop at and leave office doors."""
        n = self.count
        if n:
            standing = self.standing_until_s > now_s
            done = (self.standing_until_s > 0) & ~standing
            self.standing_until_s[done] = 0.0
            walking = ~standing
            self.along_m = self.along_m + np.where(walking, self.direction * self.speed_mps * dt_s,
                                                   0.0)
            length = self._c_len[self.corridor_index]
            low, high = self.along_m < 0.3, self.along_m > length - 0.3
            self.direction = np.where(low, 1.0, np.where(high, -1.0, self.direction))
            self.along_m = np.clip(self.along_m, 0.3, length - 0.3)
            draws = self.rng.random(n)
            stop = walking & (draws < self.stop_prob_per_s * dt_s)
            if stop.any():
                self.standing_until_s[stop] = now_s + self.rng.uniform(*self.stand_s,
                                                                        int(stop.sum()))
            self._update_xy()
        self.blockers = [b for b in self.blockers if b.until_s > now_s]

    # ----------------------------------------------------------------- blockers

    def block(
        self, *, building: Any, corridor: int, along_m: float, kind: str, until_s: float
    ) -> Blocker:
        """Put a ``person`` or a ``trolley`` in ``corridor`` at ``along_m`` until ``until_s``."""
        c = building.corridor(corridor)
        x, y = c.to_global(along_m, 0.0)
        width = 0.6 if kind == "person" else max(0.6, c.width_m - 0.3)
        blocker = Blocker(kind, corridor, along_m, building.level_of(c), x, y,
                          c.orientation_rad + math.pi / 2.0, width, until_s)
        self.blockers.append(blocker)
        return blocker

    def blocked_corridors(self, now_s: float) -> set[int]:
        """Corridors a robot cannot pass now (trolleys; a standing person leaves a gap)."""
        return {b.corridor for b in self.blockers if b.until_s > now_s and b.kind == "trolley"}

    def shapes_on(self, level: int) -> list[Circle | Box]:
        """People and blockers on ``level`` as laser obstacles."""
        out: list[Circle | Box] = [
            Circle(float(x), float(y), 0.25)
            for x, y in zip(self.x_m[self.level == level].tolist(),
                            self.y_m[self.level == level].tolist(), strict=True)
        ]
        out.extend(b.shape() for b in self.blockers if b.floor == level)
        return out


@hookimpl
def register_world_components() -> list[type[WorldComponent]]:
    """Simulated people."""
    return [SimulatedPeople]

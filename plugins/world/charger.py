"""The simulated charging station: one robot docks at a time and is charged at a rate.

The station sits at the building's charger element (wall element 41); a robot docked on it
(after line-tracking the last metre, see :mod:`plugins.world.optical_lines`) receives
``rate_per_s`` of battery fraction per second. Robots waiting for it queue first come, first
served. It can be taken out of service (a fault): a docked robot stops charging.
"""

from __future__ import annotations

from collections import deque
from typing import ClassVar

import structlog

from executive.hookspecs import hookimpl
from executive.interfaces import Device

log = structlog.get_logger()


class SimulatedCharger(Device):
    """A simulated automatic charging station with a queue."""

    name: ClassVar[str] = "sim_charger"
    kind: ClassVar[str] = "charger"

    def __init__(
        self,
        *,
        corridor: int,
        along_m: float,
        floor: int,
        x_m: float = 0.0,
        y_m: float = 0.0,
        rate_per_s: float = 1.0 / 7200.0,
    ) -> None:
        self.corridor = corridor
        self.along_m = along_m
        self.floor = floor
        self.x_m = x_m
        self.y_m = y_m
        self.rate_per_s = rate_per_s
        self.docked: str | None = None
        self.queue: deque[str] = deque()
        self.in_service = True
        self.charges = 0

    def request(self, robot: str) -> None:
        """Put ``robot`` in line for the station (idempotent)."""
        if robot != self.docked and robot not in self.queue:
            self.queue.append(robot)

    def may_dock(self, robot: str) -> bool:
        """The station is free and ``robot`` is first in line (or no one waits)."""
        return (self.docked is None and self.in_service
                and (not self.queue or self.queue[0] == robot))

    def dock(self, robot: str, now_s: float) -> bool:
        """``robot`` connects to the station."""
        if not self.may_dock(robot):
            return False
        if self.queue and self.queue[0] == robot:
            self.queue.popleft()
        self.docked = robot
        self.charges += 1
        log.info("charger_docked", layer="simulation", robot=robot)
        return True

    def undock(self, robot: str, now_s: float) -> None:
        """``robot`` leaves the station."""
        if self.docked == robot:
            self.docked = None
            log.info("charger_undocked", layer="simulation", robot=robot)
        self.queue = deque(r for r in self.queue if r != robot)

    def charge_rate(self, robot: str) -> float:
        """Battery fraction per second ``robot`` receives now (0 if not docked)."""
        return self.rate_per_s if self.in_service and self.docked == robot else 0.0

    def bus_state(self) -> str:
        """``free``, ``occupied`` or ``out_of_service``."""
        if not self.in_service:
            return "out_of_service"
        return "free" if self.docked is None else "occupied"

    def step(self, now_s: float, dt_s: float) -> None:
        """Nothing moves by itself in a charger."""


@hookimpl
def register_devices() -> list[type[Device]]:
    """The simulated charging station."""
    return [SimulatedCharger]

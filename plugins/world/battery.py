"""The simulated battery: about 8 hours of work on one charge, charged at the dock.

The charge is a fraction in [0, 1]. Driving (or riding, serving) drains ``work_drain_per_s``
(8 h from full to empty by default), standing idle a fraction of it; the charging station
adds its rate. A fault can drain it early (:meth:`SimulatedBattery.drain`), and a faulty
cell can multiply the drain (``drain_factor``).
"""

from __future__ import annotations

from typing import ClassVar

from executive.hookspecs import hookimpl
from executive.interfaces import WorldComponent

WORK_HOURS = 8.0


class SimulatedBattery(WorldComponent):
    """A robot battery: drains while working, charges when docked."""

    name: ClassVar[str] = "sim_battery"

    def __init__(
        self,
        *,
        charge: float = 1.0,
        work_drain_per_s: float = 1.0 / (WORK_HOURS * 3600.0),
        idle_factor: float = 0.25,
    ) -> None:
        if not 0.0 <= charge <= 1.0:
            raise ValueError(f"battery charge {charge} is outside [0, 1]")
        self.charge = float(charge)
        self.work_drain_per_s = work_drain_per_s
        self.idle_factor = idle_factor
        self.drain_factor = 1.0
        self.working = False
        self.charge_rate_per_s = 0.0

    @property
    def empty(self) -> bool:
        """No charge left: the robot stops."""
        return self.charge <= 0.0

    def drain(self, fraction: float) -> None:
        """Lose ``fraction`` of the full charge at once (a fault)."""
        self.charge = max(0.0, self.charge - fraction)

    def step(self, now_s: float, dt_s: float) -> None:
        """Drain (working or idle) and charge over ``dt_s``."""
        drain = self.work_drain_per_s * (1.0 if self.working else self.idle_factor)
        delta = (self.charge_rate_per_s - drain * self.drain_factor) * dt_s
        self.charge = min(1.0, max(0.0, self.charge + delta))


@hookimpl
def register_world_components() -> list[type[WorldComponent]]:
    """The simulated battery."""
    return [SimulatedBattery]

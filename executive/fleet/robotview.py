"""What the mission server knows of one robot: :class:`RobotView`.

Everything here comes from the robot's VDA 5050 messages: ``connection``, ``factsheet``
(whether it runs missions) and ``state`` (position, battery, loads, errors, action states,
information), plus what the server itself assigned to it (the run, the job, the order id).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from executive.fleet import vda5050
from executive.missions.library import MissionRun


@dataclass
class Assignment:
    """What the server gave a robot: an order id and either a mission run or a plain
    order for a job. ``purpose`` is ``job`` (a pickup-and-delivery job), ``mission`` (a
    mission request), ``charge``, ``park`` or ``relocalize``."""

    order_id: str
    purpose: str
    job: str | None = None
    run: MissionRun | None = None
    started_s: float = 0.0
    pickup: str | None = None  # the place the run first loads at (pickup-place traffic)
    picked: bool = False
    cleared: bool = False  # picked up and away from the pickup place


@dataclass
class RobotView:
    """What the server knows of one robot (see the module docstring)."""

    serial: str
    manufacturer: str
    connection: str = "ONLINE"
    state: vda5050.RobotState | None = None
    last_seen_s: float = 0.0
    runs_missions: bool = False
    assignment: Assignment | None = None
    route: list[tuple[int, float, float]] = field(default_factory=list)
    #: The information and incident sequence numbers already recorded.
    seen_info: set[str] = field(default_factory=set)
    #: The orders this server sent the robot or took up after a restart: an order still
    #: in the robot's state after it ended is never taken up (again).
    known_orders: dict[str, None] = field(default_factory=dict)
    seen_incidents: set[str] = field(default_factory=set)
    lost_since_s: float | None = None
    out_of_service: bool = False
    #: The last position the robot reported as known (a lost robot reports none).
    last_position: tuple[float, float, int] | None = None

    def know_order(self, order_id: str) -> None:
        """Remember ``order_id`` (the latest thousand are kept)."""
        self.known_orders[order_id] = None
        if len(self.known_orders) > 1000:
            del self.known_orders[next(iter(self.known_orders))]

    @property
    def job(self) -> str | None:
        """The job (or mission request) the robot works on."""
        return self.assignment.job if self.assignment is not None else None

    @property
    def order_id(self) -> str | None:
        """The id of the order the robot runs for the server."""
        return self.assignment.order_id if self.assignment is not None else None

    @property
    def charging(self) -> bool:
        """The robot reports charging."""
        return bool(self.state and self.state.charging)

    @property
    def fatal(self) -> bool:
        """The robot reports a FATAL error."""
        return bool(self.state and self.state.fatal)

    @property
    def battery(self) -> float:
        """The reported battery charge as a fraction (0..1)."""
        return max(0.0, min(1.0, (self.state.battery_charge if self.state else 0.0) / 100.0))

    @property
    def loads(self) -> tuple[str, ...]:
        """The ids of the loads on board (``()`` when empty or unknown)."""
        loads = self.state.loads if self.state is not None else None
        return tuple(load_id for load_id, _ in loads or ())

    @property
    def position(self) -> tuple[float, float, int] | None:
        """``(x, y, floor)`` the robot reports (its own estimate), ``None`` without one."""
        s = self.state
        if s is None or s.x_m is None or s.y_m is None:
            return None
        return (s.x_m, s.y_m, s.floor or 0)

    def as_json(self) -> dict[str, Any]:
        """The robot as the API and the tracking view show it."""
        s = self.state
        a = self.assignment
        return {
            "serial": self.serial, "manufacturer": self.manufacturer,
            "connection": self.connection, "job": self.job, "order": self.order_id,
            "purpose": a.purpose if a else None,
            "mission": a.run.mission if a and a.run else None,
            "run": a.run.run_id if a and a.run else None,
            "runs_missions": self.runs_missions, "out_of_service": self.out_of_service,
            "x_m": s.x_m if s else None, "y_m": s.y_m if s else None,
            "yaw_rad": s.yaw_rad if s else None, "floor": s.floor if s else None,
            "localized": s.position_initialized if s else False,
            "battery": s.battery_charge if s else None,
            "charging": s.charging if s else False, "driving": s.driving if s else False,
            "loads": [{"id": i, "type": t} for i, t in (s.loads or ())] if s else [],
            "errors": [{"type": t, "level": lv} for t, lv, _ in (s.errors if s else ())],
            "header_id": s.header_id if s else None, "timestamp": s.timestamp if s else None,
            "route": [[f, x, y] for f, x, y in self.route],
        }

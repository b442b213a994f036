"""A scripted stand-in for a robot's brain, for testing the mission server tick by tick.

Not an executive: it plans the route with the catalog's planners, checks the route's doors
and elevators against the simulated devices at the start of each leg of work, then, after
the planned travel time, puts the robot at its goal. Tests use it to drive the server,
faults and report through whole scenarios in well under a second per simulated hour.
"""

from __future__ import annotations

import math
from typing import Any

from executive.errors import PlanningError
from executive.simulation.agents import AgentEvent, Task, route_planner_for
from executive.simulation.world import place_pose
from executive.spatialdb import Topology
from executive.spatialdb.model import Place


class ScriptedAgent:
    """Moves a simulated robot by the planner's estimates; fails on faults it meets."""

    def __init__(self, *, name: str, world: Any, clock: Any, catalog: Any,
                 blockages: Any = None, fail_jobs: dict[str, int] | None = None) -> None:
        self.name = name
        self.world = world
        self.clock = clock
        self.robot = world.robots[name]
        self.topology = getattr(world, "topology", None) or Topology.from_building(world.building)
        world.topology = self.topology
        self._plan = route_planner_for(catalog, blockages)
        self.task: Task | None = None
        self.fail_jobs = fail_jobs if fail_jobs is not None else {}  # shared by the fleet
        self._events: list[AgentEvent] = []
        self._phase: list[tuple[str, float, Place | None]] = []
        self._dead = False
        # The server's watchdog sees a message on the display as "waiting, not stuck":
        # this stand-in jumps to its goal at the end of the planned travel time.
        self.context = type("Ctx", (), {"display": "travelling"})()

    alive = property(lambda self: self.robot.alive and not self.robot.battery.empty)
    busy = property(lambda self: self.task is not None)
    battery = property(lambda self: float(self.robot.battery.charge))

    @property
    def picked(self) -> bool:
        """The task's item is on board (its pickup phase is over)."""
        return self.task is not None and not (self._phase and self._phase[0][0] == "pickup")

    def start(self, task: Task, now_s: float) -> None:
        self.task = task
        if task.kind == "charge":
            self._phase = [("charge", now_s + 1800.0, None)]
            return
        self._phase = []
        if task.kind == "job":
            self._phase.append(("pickup", math.nan, task.pickup))
        self._phase.append(("deliver", math.nan, task.delivery))

    def abort(self, reason: str, now_s: float) -> None:
        self._finish("failed", now_s, reason)

    def drain(self) -> list[AgentEvent]:
        out, self._events = self._events, []
        return out

    def _finish(self, kind: str, now_s: float, reason: str | None = None) -> None:
        task = self.task
        assert task is not None
        self._events.append(AgentEvent(kind, self.name, task.job, reason, now_s))
        self.task = None
        self._phase = []

    def _route(self, place: Place, now_s: float) -> Any:
        here = self.robot.place
        state = type("S", (), {"corridor": here[0], "along_m": here[1],
                               "floor": self.robot.pose.floor})()
        context = type("C", (), {"state": state, "topology": self.topology,
                                 "building": self.world.building, "now_s": lambda s: now_s})()
        return self._plan(context, place)

    def step(self, now_s: float, dt_s: float) -> list[AgentEvent]:
        if not self.alive:
            if not self._dead:
                self._dead = True
                self._events.append(AgentEvent("dead", self.name, None, "robot dead", now_s))
                self.task = None
            return self.drain()
        if self.task is None:
            return self.drain()
        kind, due, place = self._phase[0]
        if kind == "charge":
            self.robot.docked = True
            if now_s >= due:
                self.robot.battery.charge = 1.0
                self.robot.docked = False
                self._finish("charged", now_s)
            return self.drain()
        if self.robot.laser_silent["front"] and self.robot.laser_silent["rear"]:
            self._finish("failed", now_s, "no scans: stopped")
            return self.drain()
        if math.isnan(due):
            assert place is not None
            job = self.task.job or ""
            if self.fail_jobs.get(job, 0) > 0 and kind == "pickup":
                self.fail_jobs[job] -= 1
                self._finish("failed", now_s, "to pickup: go_to_failed")
                return self.drain()
            try:
                route = self._route(place, now_s)
            except PlanningError as error:
                self._finish("failed", now_s, f"route_failed: {error}")
                return self.drain()
            for door in route.doors:
                if door in self.world.doors and self.world.doors[door].state == "jammed":
                    self._events.append(AgentEvent("incident", self.name, job, "door jammed",
                                                   now_s, {"door": door}))
                    self._finish("failed", now_s, f"door {door} jammed")
                    return self.drain()
            for c in route.corridors:
                car = self.world.elevators.get(c)
                if car is not None and not car.working:
                    self._events.append(AgentEvent("incident", self.name, job,
                                                   "elevator ride failed", now_s,
                                                   {"elevator": c}))
                    self._finish("failed", now_s, f"elevator {c} not working")
                    return self.drain()
            blocked = self.world.people.blocked_corridors(now_s)
            if blocked & set(route.corridors):
                self._finish("failed", now_s, "corridor blocked")
                return self.drain()
            self._phase[0] = (kind, now_s + route.estimated_s + 20.0, place)
            self._length = route.length_m
            return self.drain()
        if now_s >= due:
            assert place is not None
            self.robot.drive.place(place_pose(self.world.building, place), reset_odometry=True)
            self.robot.drive.distance_m += self._length
            self.robot.place = self.world.locator.locate(self.robot.pose)
            self.robot.path.append((self.robot.pose.floor, self.robot.pose.x_m,
                                    self.robot.pose.y_m))
            self.robot.battery.drain(self._length / 0.6 / 28800.0)
            self._phase.pop(0)
            if kind == "pickup":
                self._events.append(AgentEvent("picked_up", self.name, self.task.job, None,
                                               now_s))
            if not self._phase:
                visit = self.task.kind == "visit"
                self._finish("visited" if visit else "delivered", now_s)
        return self.drain()

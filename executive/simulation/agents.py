"""The robots' brains in a simulation: one :class:`~executive.cycle.Executive` per robot.

:class:`ExecutiveAgent` runs one executive cycle per scan period: the scans of the robot's
two simulated lasers at its *true* pose go through all five layers
(:meth:`executive.cycle.Executive.step`), the motion command goes to the simulated drive,
which integrates the true pose and the noisy encoders. The robot's own idea of where it is
(:class:`~executive.context.RobotState`) is layer III's: the ``fuzzy`` matcher's localizer
(when installed) from the features and the encoders, else the dead-reckoned encoder pose
located in the corridor frame; the world never tells it the truth (only the start pose,
known at the dock, and the floor, known from the elevator ride).

A task from the mission server becomes a small mission tree built from the registered
behaviour types (``go_to``, ``pickup``, ``go_to``, ``deliver`` for a job; ``go_to`` and
``report`` for a patrol checkpoint; ``dock``, ``charge``, ``undock`` to recharge). The
people at the pickup and delivery places are simulated too: standing at the place with the
"please load" (or "please take") message on its display, the robot is loaded (unloaded)
after ``service_s``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import py_trees
import structlog
from py_trees.common import Status

from executive.datatypes import MotionCommand, Pose, wrap_angle
from executive.spatialdb.model import Place

log = structlog.get_logger()

SERVICE_S = 20.0
#: While a robot stands docked and charging nothing moves: its executive cycles at 1 Hz.
DOCKED_CYCLE_S = 1.0


@dataclass
class Task:
    """What the mission server asks a robot to do.

    ``kind`` is ``job`` (pick up at ``pickup``, deliver at ``delivery``), ``deliver`` (the
    item is already on board: only the delivery), ``visit`` (a patrol checkpoint at
    ``delivery``), ``charge``, or ``park`` (out of the way at the spot ``delivery``, standing
    ``lateral_m`` off the centre line, while there is nothing to do).
    """

    kind: str
    job: str | None = None
    pickup: Place | None = None
    delivery: Place | None = None
    started_s: float = 0.0
    lateral_m: float | None = None


@dataclass
class AgentEvent:
    """What a robot tells the mission server: ``picked_up``, ``delivered``, ``visited``,
    ``failed`` (with ``reason``), ``charged``, ``parked``, ``incident`` (with ``reason``),
    ``dead``."""

    kind: str
    robot: str
    job: str | None = None
    reason: str | None = None
    at_s: float = 0.0
    data: dict[str, Any] = field(default_factory=dict)


def body_zones() -> Any:
    """The warning and protection fields of the simulated 0.8 x 0.6 m robot (robot frame,
    origin at its centre, the front laser at the front edge, 0.4 m ahead):

    - ``protection``: 0.25 m ahead of the front edge, as wide as the body (beside the body
      is the bumper's business), below 0.5 m/s; ``protection_fast``: 0.6 m ahead from
      0.5 m/s (the stopping distance);
    - ``warning``: 1.5 m ahead of the front edge, 0.5 m either side of the centre line,
      speed limit 0.3 m/s.
    """
    from executive.datalayer.zones import Zone, ZoneSet, ZoneShape
    from executive.datatypes import ZoneState

    front, side = 0.4, 0.29
    return ZoneSet([
        Zone(name="protection", state=ZoneState.PROTECTION, shape=ZoneShape.RECTANGLE,
             x_min_m=front - 0.05, x_max_m=front + 0.25, y_min_m=-side, y_max_m=side,
             max_speed_mps=0.5, speed_limit_mps=0.0),
        Zone(name="protection_fast", state=ZoneState.PROTECTION, shape=ZoneShape.RECTANGLE,
             x_min_m=front - 0.05, x_max_m=front + 0.6, y_min_m=-side, y_max_m=side,
             min_speed_mps=0.5, speed_limit_mps=0.0),
        Zone(name="warning", state=ZoneState.WARNING, shape=ZoneShape.RECTANGLE,
             x_min_m=front - 0.05, x_max_m=front + 1.5, y_min_m=-0.5, y_max_m=0.5,
             speed_limit_mps=0.3),
    ], source="<simulated robot body>")


def failure_reason(tree: py_trees.behaviour.Behaviour) -> str:
    """The deepest failed node of a tree with its feedback, e.g. ``to pickup: go_to_failed``.

    ``iterate()`` walks children before their parents, so the first failed node met is the
    deepest; one that says why (its feedback message) is preferred.
    """
    failed = [n for n in tree.iterate() if n.status == Status.FAILURE]
    for node in failed:
        if node.feedback_message:
            return f"{node.name}: {node.feedback_message}"
    return failed[0].name if failed else tree.name


class ExecutiveAgent:
    """A simulated robot driven by its own :class:`~executive.cycle.Executive`."""

    def __init__(self, *, name: str, world: Any, clock: Any, catalog: Any,
                 blockages: Blockages | None = None, extractor: str = "roco",
                 matcher: str | None = None) -> None:
        from executive.context import RobotContext
        from executive.cycle import Executive
        from executive.datalayer import DataLayer
        from executive.simulation.world import SimDeviceBus
        from executive.spatialdb import Topology

        self.name = name
        self.world = world
        self.clock = clock
        self.catalog = catalog
        self.robot = world.robots[name]
        self.namespace = f"/{name}"
        self.topology = getattr(world, "topology", None) or Topology.from_building(world.building)
        world.topology = self.topology
        self.bus = SimDeviceBus(world, name, clock)
        self.context = RobotContext(clock=clock, devices=self.bus, building=world.building,
                                    topology=self.topology,
                                    plan_route=route_planner_for(catalog, blockages),
                                    robot=name)
        self.context.events.listeners.append(self._on_event)
        idle = py_trees.behaviours.Success(name="idle")
        if matcher is None:  # layer III: the fuzzy matcher with its localizer when installed
            matcher = "fuzzy" if "fuzzy" in catalog.registry("matcher") else "dead_reckoning"
        self.executive = Executive(context=self.context, tree=idle,
                                   data_layer=DataLayer(zones=body_zones()),
                                   extractor=extractor, matcher=matcher,
                                   namespace=self.namespace, catalog=catalog)
        self._localized = getattr(self.executive, "localizer", None) is not None
        #: Distance between the estimated and the true position after each localized cycle
        #: (metres; cycles while layer III is lost or on another floor are left out).
        self.pose_errors_m: list[float] = []
        #: The heading error (radians, wrapped) of the same cycles.
        self.heading_errors_rad: list[float] = []
        #: ``(floor, x_m, y_m)`` of the estimated pose every half metre (for the plots).
        self.estimated_path: list[tuple[int, float, float]] = []
        self.task: Task | None = None
        self.tree: py_trees.behaviour.Behaviour | None = None
        self._events: list[AgentEvent] = []
        self._service_since_s: float | None = None
        self._picked = False
        self._dead_reported = False
        self._next_cycle_s = -math.inf
        self._update_state()

    # ----------------------------------------------------------------- server API

    @property
    def alive(self) -> bool:
        """The robot still works (not dead, battery not empty)."""
        return self.robot.alive and not self.robot.battery.empty

    @property
    def busy(self) -> bool:
        """A task is running."""
        return self.task is not None

    @property
    def battery(self) -> float:
        """The battery charge as the robot reads it."""
        return float(self.robot.battery.charge)

    @property
    def cycles(self) -> int:
        """Executive cycles run so far."""
        return int(self.executive.cycles)

    @property
    def picked(self) -> bool:
        """The current task's item is on board (picked up, or a delivery task)."""
        return self._picked

    @property
    def carrying(self) -> str | None:
        """The job whose item is on board."""
        return self.context.state.payload

    def start(self, task: Task, now_s: float) -> None:
        """Start ``task`` (the previous one, if any, is abandoned)."""
        self.task = task
        task.started_s = now_s
        self._picked = task.kind == "deliver"
        # The item of a "deliver" task is on board; an item left from a job that failed
        # for good was unloaded where it failed.
        self.context.state.payload = task.job if task.kind == "deliver" else None
        self.tree = self._tree(task)
        self.tree.setup_with_descendants()
        self.executive.tree = self.tree
        log.info("task_started", layer="simulation", robot=self.name, kind=task.kind,
                 job=task.job)

    def abort(self, reason: str, now_s: float) -> None:
        """Give up the task (the server's watchdog); reports ``failed``."""
        if self.task is None:
            return
        if self.tree is not None:
            self.tree.stop(Status.INVALID)
        self.context.hold()
        self._finish("failed", now_s, reason=reason)

    def step(self, now_s: float, dt_s: float) -> list[AgentEvent]:
        """One executive cycle (when busy); returns what happened."""
        if not self.alive:
            if not self._dead_reported:
                self._dead_reported = True
                self.robot.drive.send(MotionCommand(0.0, 0.0))
                why = "battery empty" if self.robot.battery.empty else "robot dead"
                job = self.task.job if self.task is not None else None
                self._events.append(AgentEvent("dead", self.name, job, why, now_s))
                self.task = None
            return self.drain()
        if self.task is not None:
            if now_s < self._next_cycle_s:
                return self.drain()
            robot = self.robot
            charging = robot.docked and robot.charging and self.task.kind == "charge"
            self._next_cycle_s = now_s + DOCKED_CYCLE_S - 1e-9 if charging else -math.inf
            self._update_state()
            self._staff(now_s)
            scans = self.world.scans(self.name, now_s)
            command = self.executive.step(scans, now_s)
            self._record_pose_error()
            self.robot.drive.send(command)
            assert self.tree is not None
            status = self.tree.status
            if status == Status.SUCCESS:
                self._succeeded(now_s)
            elif status == Status.FAILURE:
                self._finish("failed", now_s, reason=failure_reason(self.tree))
        else:
            self.robot.drive.send(MotionCommand(0.0, 0.0))
        return self.drain()

    # ----------------------------------------------------------------- internals

    def drain(self) -> list[AgentEvent]:
        """The events not yet handed to the server (e.g. after :meth:`abort`)."""
        out, self._events = self._events, []
        return out

    def _tree(self, task: Task) -> py_trees.behaviour.Behaviour:
        b = self._leaf
        children: list[py_trees.behaviour.Behaviour]
        if task.kind == "job":
            assert task.pickup is not None and task.delivery is not None
            children = [b("go_to", "to pickup", place=task.pickup.name),
                        b("pickup", "pickup", item=str(task.job)),
                        b("go_to", "to delivery", place=task.delivery.name),
                        b("deliver", "deliver", recipient=task.delivery.name)]
        elif task.kind == "deliver":
            assert task.delivery is not None
            children = [b("go_to", "to delivery", place=task.delivery.name),
                        b("deliver", "deliver", recipient=task.delivery.name)]
        elif task.kind == "visit":
            assert task.delivery is not None
            children = [b("go_to", "to checkpoint", place=task.delivery.name),
                        b("report", "checkpoint", message="checkpoint visited")]
        elif task.kind == "park":
            assert task.delivery is not None
            spot = task.delivery
            children = [b("go_to", "to parking", place=spot.name, corridor=spot.corridor,
                          along_m=spot.along_m, lateral_m=task.lateral_m, timeout_s=300.0)]
        elif task.kind == "charge":
            children = [b("dock", "dock", timeout_s=300.0), b("charge", "charge"),
                        b("undock", "undock")]
        else:
            raise ValueError(f"unknown task kind {task.kind!r}")
        return py_trees.composites.Sequence(name=f"{task.kind} {task.job or ''}".strip(),
                                            memory=True, children=children)

    def _leaf(self, kind: str, name: str, **params: Any) -> py_trees.behaviour.Behaviour:
        cls = self.catalog.get("behaviour", kind)
        return cls().build(cls.parameters(**params), name=name, namespace=self.namespace)

    def _update_state(self) -> None:
        """What the robot's own sensors tell its state before a cycle.

        The floor is known from the elevator ride, the battery from its gauge, the line from
        the line sensor. The pose: with a layer III localizer the executive estimates it from
        the features and the encoders (started here from the known start pose); without one
        it is the dead-reckoned encoder pose located in the corridor frame.
        """
        state = self.context.state
        state.floor = self.robot.pose.floor
        state.battery_fraction = float(self.robot.battery.charge)
        state.line_seen = self.world.lines.detect(self.robot.pose) is not None
        state.bumper = self.robot.in_contact
        if self._localized and self.executive.cycles > 0:
            return
        odometry = self.robot.drive.odometry
        pose = Pose(odometry.x_m, odometry.y_m, odometry.yaw_rad, state.floor)
        state.pose = pose
        target = self.context.target.corridor if self.context.target.active else None
        found = self.world.locator.locate(pose, prefer=target)
        if found is not None:
            state.corridor, state.along_m, state.lateral_m = found

    def _record_pose_error(self) -> None:
        """Keep how far the executive's estimated position is from the truth."""
        if not self._localized:
            return
        state, truth = self.context.state, self.robot.pose
        if state.lost or state.pose is None or state.floor != truth.floor:
            return
        error = math.hypot(state.pose.x_m - truth.x_m, state.pose.y_m - truth.y_m)
        self.pose_errors_m.append(error)
        self.heading_errors_rad.append(wrap_angle(state.pose.yaw_rad - truth.yaw_rad))
        last = self.estimated_path[-1] if self.estimated_path else None
        if (last is None or last[0] != state.floor
                or math.hypot(state.pose.x_m - last[1], state.pose.y_m - last[2]) >= 0.5):
            self.estimated_path.append((state.floor, round(state.pose.x_m, 3),
                                        round(state.pose.y_m, 3)))

    def _staff(self, now_s: float) -> None:
        """The people who load and unload the robot at the pickup and delivery places."""
        task, state = self.task, self.context.state
        display = self.context.display
        loading = "load" in display and state.payload is None
        unloading = "take" in display and state.payload is not None
        if not (loading or unloading) or task is None:
            self._service_since_s = None
            return
        place = task.pickup if loading else task.delivery
        if place is None or not self._near(place):
            self._service_since_s = None
            return
        if self._service_since_s is None:
            self._service_since_s = now_s
        elif now_s - self._service_since_s >= SERVICE_S:
            self._service_since_s = None
            state.payload = str(task.job) if loading else None

    def _near(self, place: Place) -> bool:
        found = self.robot.place
        return (found is not None and found[0] == place.corridor
                and abs(found[1] - place.along_m) <= 1.5)

    def _on_event(self, event: Any) -> None:
        task = self.task
        if event.kind == "pickup" and task is not None and not self._picked:
            self._picked = True
            self._events.append(AgentEvent("picked_up", self.name, task.job, None,
                                           event.stamp_s))
        elif event.kind == "incident":
            self._events.append(AgentEvent("incident", self.name, task.job if task else None,
                                           event.message, event.stamp_s, dict(event.data)))

    def _succeeded(self, now_s: float) -> None:
        task = self.task
        assert task is not None
        kind = {"job": "delivered", "deliver": "delivered", "visit": "visited",
                "charge": "charged", "park": "parked"}[task.kind]
        self._finish(kind, now_s)

    def _finish(self, kind: str, now_s: float, *, reason: str | None = None) -> None:
        task = self.task
        assert task is not None
        self._events.append(AgentEvent(kind, self.name, task.job, reason, now_s,
                                       {"task": task.kind, "picked": self._picked}))
        log.info("task_finished", layer="simulation", robot=self.name, kind=task.kind,
                 job=task.job, outcome=kind, reason=reason)
        self.task = None
        self.tree = None
        self.executive.tree = py_trees.behaviours.Success(name="idle")
        self.context.hold()
        self.robot.drive.send(MotionCommand(0.0, 0.0))


class Blockages:
    """Corridors and doors known to be impassable, each until a time (fleet knowledge the
    mission server shares: a jammed door, a stuck elevator, a blocked corridor)."""

    def __init__(self) -> None:
        self.corridors: dict[int, float] = {}
        self.doors: dict[int, float] = {}

    def block_corridor(self, corridor: int, until_s: float) -> None:
        """Avoid ``corridor`` until ``until_s``."""
        self.corridors[corridor] = max(self.corridors.get(corridor, 0.0), until_s)

    def block_door(self, door: int, until_s: float) -> None:
        """Avoid door ``door`` until ``until_s``."""
        self.doors[door] = max(self.doors.get(door, 0.0), until_s)

    def now(self, now_s: float) -> tuple[frozenset[int], frozenset[int]]:
        """The blocked corridors and doors at ``now_s``."""
        return (frozenset(c for c, t in self.corridors.items() if t > now_s),
                frozenset(d for d, t in self.doors.items() if t > now_s))


def route_planner_for(catalog: Any, blockages: Blockages | None = None, *,
                   route_planner: str = "time-weighted", local_planner: str = "corridor") -> Any:
    """The context's ``plan_route`` from the catalog's route and local planners.

    The start is the robot's estimated corridor position; known blockages are avoided.
    """
    route = catalog.get("route_planner", route_planner)()
    local = catalog.get("local_planner", local_planner)()

    def plan(context: Any, place: Place) -> Any:
        state = context.state
        if state.corridor is None:
            from executive.errors import PlanningError

            raise PlanningError("the robot does not know which corridor it is in")
        start = Place(name="<robot>", corridor=state.corridor, along_m=state.along_m,
                      floor=state.floor)
        corridors, doors = blockages.now(context.now_s()) if blockages else ((), ())
        found = route.plan(context.topology, start, place, blocked_corridors=corridors,
                           blocked_doors=doors)
        return local.actions(context.building, found)

    return plan

"""The mission server's fleet: robot states from the bus, dispatch, orders, hand-over.

:class:`FleetDispatcher` listens on the bus for every robot's VDA 5050 ``state``,
``connection`` and ``visualization``; keeps a :class:`RobotView` per robot; hands queued
jobs to idle robots through the scheduler plugin (by name from the catalog); sends each job
as one ``order`` (drive to the pickup, ``pick``, drive to the delivery, ``drop``) with the
routes of the route and local planners, door and elevator codes inside the actions; and
follows the order's ``pick``/``drop`` action states to move the job on in the
:class:`~executive.fleet.jobstore.JobStore`.

Hand-over: a robot that goes to charge, reports a FATAL error, loses its connection (the
``connection`` topic, its last will CONNECTIONBROKEN) or stays silent for
``robot_timeout_s`` gives its job back: a job not yet picked up is queued again, a picked-up
job goes back to ``assigned`` without a robot, to be picked up by another robot at the
place nearest to where the first one stopped (its hand-over place).

Order ids are ``<job id>.<attempt>`` and the pick/drop action ids ``<order id>-pick`` /
``-drop``, so a restarted server recognises the orders its robots are still running.

Listeners (the SSE streams) receive ``(kind, data)`` events: ``"robot"`` with a robot's
view, ``"job"`` with a job; codes never appear in them.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import structlog

from executive.datatypes import Job, JobState, Route
from executive.errors import PlanningError
from executive.fleet import vda5050
from executive.fleet.bus import MessageBus
from executive.fleet.jobstore import JobStore, job_json
from executive.jobs import PlanningContext, RobotSpec
from executive.spatialdb import Building, Topology
from executive.traveltime import TravelGraph

log = structlog.get_logger()

Listener = Callable[[str, dict[str, Any]], None]


@dataclass
class RobotView:
    """What the server knows of one robot."""

    serial: str
    manufacturer: str
    connection: str = "ONLINE"
    state: vda5050.RobotState | None = None
    last_seen_s: float = 0.0
    job: str | None = None
    order_id: str | None = None
    route: list[tuple[int, float, float]] = field(default_factory=list)
    attempts: int = 0

    @property
    def charging(self) -> bool:
        """The robot reports charging."""
        return bool(self.state and self.state.charging)

    @property
    def fatal(self) -> bool:
        """The robot reports a FATAL error."""
        return bool(self.state and self.state.fatal)

    def as_json(self) -> dict[str, Any]:
        """The robot as the API and the tracking view show it."""
        s = self.state
        return {
            "serial": self.serial, "manufacturer": self.manufacturer,
            "connection": self.connection, "job": self.job, "order": self.order_id,
            "x_m": s.x_m if s else None, "y_m": s.y_m if s else None,
            "yaw_rad": s.yaw_rad if s else None, "floor": s.floor if s else None,
            "battery": s.battery_charge if s else None,
            "charging": s.charging if s else False, "driving": s.driving if s else False,
            "errors": [{"type": t, "level": lv} for t, lv, _ in (s.errors if s else ())],
            "header_id": s.header_id if s else None, "timestamp": s.timestamp if s else None,
            "route": [[f, x, y] for f, x, y in self.route],
        }


class FleetDispatcher:
    """Robot states in, orders out, jobs moved on; see the module docstring."""

    def __init__(
        self,
        *,
        store: JobStore,
        bus: MessageBus,
        building: Building,
        catalog: Any,
        scheduler: str = "shortest-remain",
        route_planner: str = "time-weighted",
        local_planner: str = "corridor",
        manufacturer: str = vda5050.DEFAULT_MANUFACTURER,
        robot_timeout_s: float = 30.0,
        min_battery: float = 20.0,
        clock: Callable[[], float] = time.time,
    ) -> None:
        self.store = store
        self.bus = bus
        self.building = building
        self.catalog = catalog
        self.scheduler_name = scheduler
        self._scheduler = catalog.get("job_scheduler", scheduler)()
        self._route = catalog.get("route_planner", route_planner)()
        self._local = catalog.get("local_planner", local_planner)()
        self.topology = Topology(building)
        self.graph = TravelGraph(self.topology)
        self.context = PlanningContext(building, self.graph)
        self.header = vda5050.HeaderFactory(manufacturer="ariadne-server", serial="server")
        self.robot_timeout_s = robot_timeout_s
        self.min_battery = min_battery
        self._clock = clock
        self.robots: dict[str, RobotView] = {}
        self.listeners: list[Listener] = []
        self._lock = threading.RLock()
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._places = self._place_table()

    # ----------------------------------------------------------------- places

    def _place_table(self) -> tuple[list[str], np.ndarray]:
        names: list[str] = []
        rows: list[tuple[float, float, float]] = []
        for designator in sorted(self.building.offices_by_designator):
            try:
                place = self.building.find_place(designator)
            except PlanningError:
                continue
            x, y = self.building.corridor(place.corridor).to_global(place.along_m, 0.0)
            names.append(designator)
            rows.append((place.floor, x, y))
        return names, np.array(rows, dtype=np.float64).reshape(-1, 3)

    def nearest_place(self, x_m: float, y_m: float, floor: int | None) -> str | None:
        """The room designator whose door is nearest to ``(x, y)`` on ``floor``."""
        names, table = self._places
        if not names:
            return None
        d = np.hypot(table[:, 1] - x_m, table[:, 2] - y_m)
        if floor is not None:
            d = np.where(table[:, 0] == floor, d, np.inf)
        k = int(np.argmin(d))
        return names[k] if math.isfinite(d[k]) else None

    def place_xy(self, name: str) -> tuple[float, float, int]:
        """Global ``(x, y, floor)`` of a place's door; PlanningError if unknown."""
        place = self.building.find_place(name)
        x, y = self.building.corridor(place.corridor).to_global(place.along_m, 0.0)
        return x, y, place.floor

    # ----------------------------------------------------------------- lifecycle

    def start(self) -> None:
        """Subscribe to the robots' topics and start the dispatch thread."""
        self.bus.subscribe(vda5050.topic_pattern("state"), self._on_state)
        self.bus.subscribe(vda5050.topic_pattern("connection"), self._on_connection)
        self.bus.subscribe(vda5050.topic_pattern("visualization"), self._on_visualization)
        self._thread = threading.Thread(target=self._loop, name="dispatcher", daemon=True)
        self._thread.start()
        self.poke()

    def stop(self) -> None:
        """Stop the dispatch thread."""
        self._stop.set()
        self._wake.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)

    def poke(self) -> None:
        """Ask the dispatch thread to run soon (coalesced)."""
        self._wake.set()

    def _loop(self) -> None:
        while not self._stop.is_set():
            self._wake.wait(timeout=1.0)
            self._wake.clear()
            if self._stop.is_set():
                return
            try:
                self.check_timeouts()
                self.dispatch()
            except Exception as error:  # keep the server dispatching
                log.error("dispatch_failed", layer="fleet", error=type(error).__name__,
                          detail=str(error)[:200])

    def _emit(self, kind: str, data: dict[str, Any]) -> None:
        for listener in list(self.listeners):
            try:
                listener(kind, data)
            except Exception as error:
                log.error("listener_failed", layer="fleet", error=type(error).__name__)

    def emit_job(self, job: Job) -> None:
        """Tell the listeners about ``job``'s new state."""
        self._emit("job", job_json(job))

    # ----------------------------------------------------------------- bus callbacks

    def _robot(self, serial: str, manufacturer: str) -> RobotView:
        view = self.robots.get(serial)
        if view is None:
            view = self.robots[serial] = RobotView(serial, manufacturer)
            log.info("robot_seen", layer="fleet", robot=serial)
        return view

    def _on_state(self, topic: str, payload: dict[str, Any]) -> None:
        try:
            vda5050.parse_topic(topic)
            state = vda5050.parse_state(payload)
        except vda5050.MessageError as error:
            log.warning("message_dropped", layer="fleet", topic=topic, reason=str(error))
            return
        with self._lock:
            view = self._robot(state.serial, state.manufacturer)
            was_idle = self._available(view)
            view.state = state
            view.last_seen_s = self._clock()
            if view.connection != "ONLINE":
                view.connection = "ONLINE"
            self._adopt(view)
            self._progress(view)
            if view.job is not None and (view.charging or view.fatal):
                self._hand_over(view, "charging" if view.charging else "fault")
            data = view.as_json()
            wake = self._available(view) and not was_idle
        self._emit("robot", data)
        if wake:
            self.poke()

    def _on_visualization(self, topic: str, payload: dict[str, Any]) -> None:
        try:
            vda5050.validate("visualization", payload)
        except vda5050.MessageError as error:
            log.warning("message_dropped", layer="fleet", topic=topic, reason=str(error))

    def _on_connection(self, topic: str, payload: dict[str, Any]) -> None:
        try:
            vda5050.parse_topic(topic)
            serial, state = vda5050.parse_connection(payload)
        except vda5050.MessageError as error:
            log.warning("message_dropped", layer="fleet", topic=topic, reason=str(error))
            return
        with self._lock:
            view = self._robot(serial, payload["manufacturer"])
            view.connection = state
            view.last_seen_s = self._clock()
            log.info("robot_connection", layer="fleet", robot=serial, connection=state)
            if state != "ONLINE" and view.job is not None:
                self._hand_over(view, f"connection {state.lower()}")
            data = view.as_json()
        self._emit("robot", data)
        self.poke()

    # ----------------------------------------------------------------- order progress

    def _adopt(self, view: RobotView) -> None:
        """After a server restart: take up the job of an order the robot still runs."""
        state = view.state
        if view.job is not None or state is None or "." not in state.order_id:
            return
        job_id = state.order_id.rsplit(".", 1)[0]
        try:
            job = self.store.get(job_id)
        except KeyError:
            return
        if job.robot == view.serial and job.state in (JobState.ASSIGNED, JobState.PICKED_UP):
            view.job, view.order_id = job_id, state.order_id
            log.info("order_adopted", layer="fleet", robot=view.serial, job=job_id)

    def _progress(self, view: RobotView) -> None:
        state = view.state
        if view.job is None or state is None or state.order_id != view.order_id:
            return
        statuses = {aid: status for aid, _, status in state.action_states}
        job = self.store.get(view.job)
        pick = statuses.get(f"{view.order_id}-pick")
        drop = statuses.get(f"{view.order_id}-drop")
        if job.state is JobState.ASSIGNED and pick == "FINISHED":
            job = self.store.transition(job.id, JobState.PICKED_UP, robot=view.serial)
            self.emit_job(job)
        if job.state is JobState.PICKED_UP and drop == "FINISHED":
            job = self.store.transition(job.id, JobState.DELIVERED, robot=view.serial)
            self.emit_job(job)
            self._free(view)
        elif "FAILED" in (pick, drop):
            failed = "pick" if pick == "FAILED" else "drop"
            self._hand_over(view, f"{failed} failed")

    def _free(self, view: RobotView) -> None:
        view.job = view.order_id = None
        view.route = []
        self.poke()

    def _hand_over(self, view: RobotView, why: str) -> None:
        """Give ``view``'s job back (see the module docstring)."""
        job_id = view.job
        if job_id is None:
            return
        job = self.store.get(job_id)
        reason = f"robot {view.serial}: {why}"
        if job.state is JobState.ASSIGNED:
            job = self.store.transition(job_id, JobState.QUEUED, reason=reason)
        elif job.state is JobState.PICKED_UP:
            s = view.state
            place = (self.nearest_place(s.x_m, s.y_m, s.floor)
                     if s is not None and s.x_m is not None and s.y_m is not None else None)
            place = place or job.pickup
            job = self.store.transition(job_id, JobState.ASSIGNED, robot=None,
                                        reason=f"{reason}; handed over at {place}",
                                        handover_place=place)
        log.info("job_handed_over", layer="fleet", job=job_id, robot=view.serial, why=why)
        self.emit_job(job)
        self._free(view)

    def check_timeouts(self) -> None:
        """Hand over the jobs of robots silent for ``robot_timeout_s``; re-home orphans."""
        now = self._clock()
        with self._lock:
            for view in self.robots.values():
                if (view.job is not None and view.connection == "ONLINE"
                        and now - view.last_seen_s > self.robot_timeout_s):
                    view.connection = "CONNECTIONBROKEN"
                    self._hand_over(view, "silent")

    # ----------------------------------------------------------------- dispatch

    def _available(self, view: RobotView) -> bool:
        s = view.state
        return (view.connection == "ONLINE" and view.job is None and s is not None
                and not s.charging and not s.fatal and s.battery_charge >= self.min_battery
                and s.x_m is not None)

    def _orphans(self) -> list[Job]:
        """Jobs waiting for a robot: queued, or assigned to none (handed over)."""
        busy = {v.job for v in self.robots.values() if v.job is not None}
        out = self.store.jobs(JobState.QUEUED)
        for job in self.store.jobs(JobState.ASSIGNED):
            if job.id in busy:
                continue
            if job.robot is None:
                out.append(job)
            else:
                holder = self.robots.get(job.robot)
                if holder is not None and holder.job is None and holder.connection != "ONLINE":
                    out.append(job)
        return out

    def dispatch(self) -> int:
        """Assign waiting jobs to idle robots and send their orders; the number sent."""
        with self._lock:
            idle = [v for v in self.robots.values() if self._available(v)]
            if not idle:
                return 0
            waiting = self._orphans()
            if not waiting:
                return 0
            planning = []
            for job in waiting:
                pickup = self.store.handover_place(job.id) or job.pickup
                planning.append(replace(job, pickup=pickup, state=JobState.QUEUED))
            specs = []
            for v in idle:
                s = v.state
                assert s is not None and s.x_m is not None and s.y_m is not None
                specs.append(RobotSpec(name=v.serial, start=self.nearest_place(
                    s.x_m, s.y_m, s.floor), battery=max(0.0, min(1.0, s.battery_charge / 100))))
            problem = self.context.problem(planning, specs)
            for job_id, reason in problem.refused:
                job = self.store.get(job_id)
                if job.state is JobState.QUEUED:
                    self.emit_job(self.store.transition(job_id, JobState.FAILED, reason=reason))
            if not problem.jobs:
                return 0
            schedule = self._scheduler.schedule(problem.jobs, specs, context=problem)
            by_id = {j.id: j for j in planning}
            sent = 0
            for robot, ids in schedule.assignments.items():
                view = self.robots.get(robot)
                if not ids or view is None or view.job is not None:
                    continue
                job = by_id.get(ids[0])
                if job is None:
                    continue
                if self._send_order(view, job):
                    sent += 1
            return sent

    def _send_order(self, view: RobotView, job: Job) -> bool:
        state = view.state
        assert state is not None and state.x_m is not None and state.y_m is not None
        view.attempts += 1
        order_id = f"{job.id}.{view.attempts}"
        start = self.nearest_place(state.x_m, state.y_m, state.floor)
        try:
            px, py, pf = self.place_xy(job.pickup)
            dx, dy, df = self.place_xy(job.delivery)
            to_pickup = self._plan(start, job.pickup) if start else None
            to_delivery = self._plan(job.pickup, job.delivery)
        except PlanningError as error:
            current = self.store.get(job.id)
            if current.state in (JobState.QUEUED, JobState.ASSIGNED):
                self.emit_job(self.store.transition(job.id, JobState.FAILED, reason=str(error)))
            return False
        segments = [
            (to_pickup, vda5050.OrderStop("pick", job.pickup, job.id, px, py, pf,
                                          action_id=f"{order_id}-pick")),
            (to_delivery, vda5050.OrderStop("drop", job.delivery, job.id, dx, dy, df,
                                            action_id=f"{order_id}-drop")),
        ]
        order = vda5050.build_order(
            self.header, order_id=order_id, segments=segments, position_of=self._position_of,
            start=(state.x_m, state.y_m, state.floor or 0))
        current = self.store.get(job.id)
        updated = self.store.transition(job.id, JobState.ASSIGNED, robot=view.serial,
                                        reason=current.reason if current.robot is None
                                        and current.state is JobState.ASSIGNED else None)
        view.job, view.order_id = job.id, order_id
        view.route = [(vda5050.floor_of_map(n["nodePosition"]["mapId"]) or 0,
                       n["nodePosition"]["x"], n["nodePosition"]["y"]) for n in order["nodes"]]
        self.bus.publish(vda5050.topic_for(view.serial, "order",
                                           manufacturer=view.manufacturer), order)
        log.info("order_sent", layer="fleet", robot=view.serial, job=job.id, order=order_id,
                 nodes=len(order["nodes"]))
        self.emit_job(updated)
        self._emit("robot", view.as_json())
        return True

    def _plan(self, start: str, goal: str) -> Route:
        route = self._route.plan(self.topology, start, goal)
        goal_place = self.building.find_place(goal)
        try:
            return self._local.actions(self.building, route, goal=goal_place)
        except TypeError:  # a local planner without the ``goal`` keyword
            return self._local.actions(self.building, route)

    def _position_of(self, corridor: int, along_m: float) -> tuple[float, float]:
        return self.building.corridor(corridor).to_global(along_m, 0.0)

    # ----------------------------------------------------------------- jobs

    def cancel(self, job_id: str) -> Job:
        """Cancel a job; a robot running it gets ``cancelOrder``. PlanningError if too late."""
        with self._lock:
            job = self.store.get(job_id)
            holder = next((v for v in self.robots.values() if v.job == job_id), None)
            updated = self.store.transition(job_id, JobState.CANCELLED, reason="cancelled")
            if holder is not None:
                message = vda5050.build_instant_actions(
                    self.header, [("cancelOrder", f"cancel-{holder.order_id}")])
                self.bus.publish(vda5050.topic_for(holder.serial, "instantActions",
                                                   manufacturer=holder.manufacturer), message)
                self._free(holder)
            log.info("job_cancelled", layer="fleet", job=job_id, was=str(job.state))
        self.emit_job(updated)
        return updated

    def robot_list(self) -> list[dict[str, Any]]:
        """Every known robot as JSON."""
        with self._lock:
            return [v.as_json() for v in sorted(self.robots.values(), key=lambda v: v.serial)]

"""The mission server: the one that ``ariadne simulate`` and ``ariadne server`` both run.

:class:`MissionServer` owns the job book (a :class:`~executive.fleet.jobstore.JobStore`:
SQLite, in memory for a simulation, a file for the server), and talks to the robots only in
VDA 5050 on a :class:`~executive.fleet.bus.MessageBus` (the in-process bus in a simulation,
MQTT in the fleet) with time from an injected clock (the simulated clock, or the wall
clock). It

* takes work: pickup-and-delivery jobs (web form, HTTP API, ``JOBS.yaml``) and mission
  requests (a mission file plus parameters: schedules, on-demand requests, a scenario's
  ``missions:``). A job runs the delivery mission (``deliver.yaml`` by default); a request
  runs its own mission. What the scheduler needs from a mission comes from its
  ``dispatch:`` declaration (:mod:`executive.missions.dispatch`);
* dispatches through the scheduler plugin (``shortest-remain`` by default): the robots'
  reported positions and batteries are its input, the first stop it plans for a free
  robot is started as a mission run (``runMission`` for a robot whose factsheet declares
  it, a plain order of nodes, edges, ``pick`` and ``drop`` for a vehicle that does not);
  one robot at a time is sent to a pickup place (the next once the first has its item on
  board and is :attr:`ServerPolicy.pickup_clear_m` away); a job refused only for its
  window is scheduled anyway with the window opened up (late, not lost);
* retries a failed run up to ``max_attempts`` times with growing pauses: on another robot
  while one that has not failed it is alive, on the same robot if it holds the item;
* hands work over: a robot whose battery falls below ``hand_over_below`` before it has the
  item on board gives its job back and charges; a robot that stops for good (FATAL error,
  connection broken, silent for ``robot_timeout_s``) gives its job back, and an item on
  board waits at the room nearest to where it stopped for the next robot (custody);
* sends robots below ``charge_below`` to charge (the recharge mission), idle robots to
  a parking spot (the park mission), and an idle robot that reports its pose lost to find
  it again (the relocalize mission; it is out of service after ``lost_s`` lost and back
  once its position is initialized);
* turns incidents that the building's devices confirm into fleet knowledge (a jammed door,
  a stuck car: avoided by every robot for ``block_s``: ``avoid`` instant actions and the
  route of every later run);
* records every run (``runs`` of the store: mission, parameters, robot, start, end, status,
  the failed node and why, the node results), the incidents, the patrol's visits and its
  findings.

Listeners receive ``(kind, data)`` events: ``robot``, ``job`` and ``run`` with their JSON,
and ``job_failed``, ``job_retry``, ``handover``, ``incident``, ``finding``, ``job_done``
with the robot, the reason and where it stood. Codes never appear in them.
"""

from __future__ import annotations

import contextlib
import math
import threading
from collections import Counter
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import structlog

from executive.datatypes import Job, JobState, Route
from executive.errors import ConfigError, ConfigErrors, PlanningError, UserError
from executive.fleet import orders, vda5050, vdamission
from executive.fleet.bus import MessageBus
from executive.fleet.jobstore import JobStore, job_json
from executive.fleet.parking import ParkingSpot, parking_spots
from executive.fleet.robotview import Assignment, RobotView
from executive.jobs import PlanningContext, RobotSpec, format_time
from executive.missions.build import bind_parameters, bound_value_errors
from executive.missions.dispatch import CHARGER_NAMES, DispatchPlan, plan_of
from executive.missions.library import MissionLibrary, MissionRun
from executive.spatialdb import Building, Topology
from executive.spatialdb.locate import CorridorLocator, charger_place_of
from executive.spatialdb.model import Place
from executive.traveltime import TravelGraph, TravelModel

log = structlog.get_logger()

Listener = Callable[[str, dict[str, Any]], None]
ACTIVE = (JobState.QUEUED, JobState.ASSIGNED, JobState.PICKED_UP)


@dataclass(frozen=True)
class ServerPolicy:
    """The mission server's rules (see the module docstring); times in seconds, charges
    as fractions."""

    delivery_mission: str = "deliver.yaml"
    recharge_mission: str = "recharge.yaml"
    park_mission: str = "park.yaml"
    relocalize_mission: str = "relocalize.yaml"
    max_attempts: int = 4
    retry_delay_s: float = 120.0
    charge_below: float = 0.3
    hand_over_below: float = 0.15
    block_s: float = 900.0
    pickup_clear_m: float = 5.0
    lost_s: float = 60.0
    robot_timeout_s: float = 30.0
    park: bool = True
    charge: bool = True
    #: An idle robot that reports its pose lost is sent the relocalize mission (up to
    #: ``max_attempts`` runs in a row, ``retry_delay_s`` apart).
    relocalize: bool = True
    capacity_kg: float = 200.0
    #: How often (s of the server's clock) the timers are checked without a new message.
    check_every_s: float = 1.0
    #: A robot is sent to a pickup at most this long before its window opens (it waits
    #: there for the window; the hard window is kept by the mission's ``wait_until``).
    early_s: float = 120.0
    #: The robots the server may send orders to, as (manufacturer, serial); ``None``: every
    #: robot it sees. Others are listed (``admitted: false``) until :meth:`admit`.
    admit: frozenset[tuple[str, str]] | None = None


class MissionServer:
    """See the module docstring. Thread-safe: bus callbacks, :meth:`tick` and the API calls
    share one lock."""

    def __init__(
        self,
        *,
        store: JobStore,
        bus: MessageBus,
        building: Building,
        catalog: Any,
        clock: Any,
        library: MissionLibrary | None = None,
        scheduler: str = "shortest-remain",
        policy: ServerPolicy | None = None,
        route_planner: str = "time-weighted",
        local_planner: str = "corridor",
        device_status: Callable[[str, int], bool] | None = None,
        header_clock: Callable[[], Any] | None = None,
    ) -> None:
        self.store = store
        self.bus = bus
        self.building = building
        self.catalog = catalog
        self.clock = clock
        self.policy = policy or ServerPolicy()
        self.library = library or MissionLibrary()
        if scheduler not in catalog.registry("job_scheduler"):
            known = ", ".join(catalog.registry("job_scheduler").names()) or "none"
            raise UserError(f"unknown scheduler {scheduler!r}; known: {known}")
        self.scheduler_name = scheduler
        self._scheduler = catalog.get("job_scheduler", scheduler)()
        self._route = catalog.get("route_planner", route_planner)()
        self._local = catalog.get("local_planner", local_planner)()
        self.topology = Topology.from_building(building)
        self.graph = TravelGraph(self.topology, TravelModel(speed_mps=0.6))
        self.context = PlanningContext(building, self.graph)
        self.locator = CorridorLocator(building, penalty=lambda c: 0.0 if c.is_elevator else 1.0)
        self._header_clock = header_clock
        #: Robots' messages dropped as not standard or spoofed (see :meth:`_drop`).
        self.dropped_messages = 0
        self.admitted: set[tuple[str, str]] | None = (
            None if self.policy.admit is None else set(self.policy.admit))
        #: Per robot: the header of what the server sends it (VDA 5050 2.1, 6.4: the
        #: header names the vehicle a message is for; ``headerId`` counts per topic).
        self._headers: dict[tuple[str, str], vda5050.HeaderFactory] = {}
        self.device_status = device_status
        self.charger = charger_place_of(building) if self.policy.charge else None
        self.parking: list[ParkingSpot] = parking_spots(building) if self.policy.park else []
        self.robots: dict[str, RobotView] = {}
        self.listeners: list[Listener] = []
        self._lock = threading.RLock()
        self._due = True
        self._next_check_s = -math.inf
        self._places = self._place_table()
        self._place_cache: dict[str, Place | None] = {}
        self._plans: dict[str, DispatchPlan] = {}
        self.failed_on: dict[str, set[str]] = {}
        self.retry_at: dict[str, float] = {}
        self.custody: dict[str, str] = {}  # job -> robot holding its item
        self.charge_tries: Counter[str] = Counter()
        self.charge_retry_at: dict[str, float] = {}
        self.relocalize_tries: Counter[str] = Counter()
        self.relocalize_retry_at: dict[str, float] = {}
        self.parked: dict[str, str] = {}
        self.blocked_doors: dict[int, float] = {}
        self.blocked_corridors: dict[int, float] = {}
        self.incidents: list[dict[str, Any]] = []
        self.findings: list[dict[str, Any]] = []
        self.visits: dict[str, list[float]] = {}
        self.handovers = 0
        self._orders = 0
        #: job -> when its start was put off to (its pickup window opens later)
        self._wake: dict[str, float] = {}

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
        place = orders.place_of(self.building, name)
        x, y = self.building.corridor(place.corridor).to_global(place.along_m, 0.0)
        return x, y, place.floor

    def place(self, name: str) -> Place | None:
        """A place by name (``charger`` is the charging station; ``None`` if unknown)."""
        if name not in self._place_cache:
            try:
                self._place_cache[name] = orders.place_of(self.building, name)
            except PlanningError:
                self._place_cache[name] = None
        return self._place_cache[name]

    def where(self, view: RobotView) -> dict[str, Any]:
        """Where a robot reports it is: level, x, y and its corridor position."""
        pos = view.position
        if pos is None:
            return {}
        x, y, floor = pos
        out: dict[str, Any] = {"level": floor, "x_m": round(x, 3), "y_m": round(y, 3)}
        from executive.datatypes import Pose

        found = self.locator.locate(Pose(x, y, 0.0, floor))
        if found is not None:
            out["corridor"], out["along_m"] = found[0], round(found[1], 2)
        return out

    def robot_place(self, view: RobotView) -> str:
        """A robot's reported position as a place the planners know (``<charger>`` near
        the dock)."""
        pos = view.position
        assert pos is not None
        x, y, floor = pos
        if self.charger is not None:
            cx, cy = self.building.corridor(self.charger.corridor).to_global(
                self.charger.along_m, 0.0)
            if floor == self.charger.floor and math.hypot(x - cx, y - cy) < 2.0:
                return "<charger>"
        return self.nearest_place(x, y, floor) or "<charger>"

    # ----------------------------------------------------------------- lifecycle

    def start(self) -> None:
        """Subscribe to every robot's ``state``, ``connection`` and ``factsheet``."""
        self.bus.subscribe(vda5050.topic_pattern("factsheet"), self._on_factsheet)
        self.bus.subscribe(vda5050.topic_pattern("connection"), self._on_connection)
        self.bus.subscribe(vda5050.topic_pattern("state"), self._on_state)

    def poke(self) -> None:
        """Ask for a dispatch at the next :meth:`tick`."""
        self._due = True

    def _emit(self, kind: str, data: dict[str, Any]) -> None:
        for listener in list(self.listeners):
            try:
                listener(kind, data)
            except Exception as error:  # a listener's bug must not stop the server
                log.error("listener_failed", layer="fleet", error=type(error).__name__)

    def emit_job(self, job: Job) -> None:
        """Tell the listeners about ``job``'s new state."""
        self._emit("job", job_json(job))

    def now_s(self) -> float:
        """The server's clock."""
        return float(self.clock.now_s())

    # ----------------------------------------------------------------- work in

    def submit_job(self, *, pickup: str, delivery: str,
                   pickup_window_s: tuple[float, float] = (0.0, math.inf),
                   delivery_window_s: tuple[float, float] = (0.0, math.inf),
                   priority: int = 0, payload_kg: float = 0.0, source: str = "api",
                   idempotency_key: str | None = None, job_id: str | None = None
                   ) -> tuple[Job, bool]:
        """A pickup-and-delivery job (a run of the delivery mission): the places are
        checked (:class:`UserError` naming the unknown one), the job stored."""
        for what, name in (("pickup", pickup), ("delivery", delivery)):
            try:
                self.building.find_place(name)
            except PlanningError as error:
                raise UserError(f"{what}: {error}") from None
        with self._lock:
            job, created = self.store.submit(
                pickup=pickup, delivery=delivery, pickup_window_s=pickup_window_s,
                delivery_window_s=delivery_window_s, priority=priority,
                payload_kg=payload_kg, source=source, idempotency_key=idempotency_key,
                job_id=job_id)
            if created:
                self.emit_job(job)
                self._due = True
        return job, created

    def submit_mission(self, mission: str, parameters: dict[str, Any] | None = None, *,
                       source: str = "api", priority: int = 0,
                       idempotency_key: str | None = None, job_id: str | None = None
                       ) -> tuple[Job, bool]:
        """A mission request: ``mission`` (a library name) run with ``parameters``.

        The mission is loaded, its parameters bound and checked against the building
        (:func:`executive.missions.building_check.check_against_building` when present);
        every problem is a :class:`~executive.errors.ConfigErrors` / :class:`UserError`.
        The request's first and last declared stops and their windows are what the
        scheduler sees.
        """
        name = self.library.name_of(self.library.resolve(mission))
        run = self.library.run("check", name, parameters or {})
        loaded = self.library.load(name)
        bound = _bound(loaded, run.parameters)
        self._check_mission(loaded, bound)
        plan = plan_of(loaded.dispatch, bound, path=loaded.path)
        first, last = plan.first, plan.last
        with self._lock:
            job, created = self.store.submit(
                pickup=_scheduler_place(first.place) if first else "",
                delivery=_scheduler_place(last.place) if last else "",
                pickup_window_s=plan.window(first), delivery_window_s=plan.window(last),
                priority=priority, payload_kg=plan.payload_kg, source=source,
                idempotency_key=idempotency_key, job_id=job_id, kind="mission",
                mission=name, parameters=dict(run.parameters))
            if created:
                self._plans[job.id] = plan
                self.emit_job(job)
                self._due = True
        return job, created

    def _check_mission(self, mission: Any, parameters: dict[str, Any]) -> None:
        try:
            from executive.missions.building_check import check_against_building
        except ImportError:  # the building check is optional
            return
        errors = check_against_building(mission, self.building, parameters=parameters,
                                        registry=self.library.registry)
        if errors:
            raise ConfigErrors(errors)

    def plan_of_job(self, job: Job) -> DispatchPlan:
        """The dispatch plan of a job or mission request."""
        plan = self._plans.get(job.id)
        if plan is not None:
            return plan
        kind, mission, parameters = self.store.kind_of(job.id)
        if kind == "mission" and mission:
            try:
                loaded = self.library.load(mission)
                plan = plan_of(loaded.dispatch, _bound(loaded, parameters or {}),
                               path=loaded.path)
            except (ConfigError, ConfigErrors, UserError):
                plan = DispatchPlan()
        else:
            mission_file = self.library.load(self.policy.delivery_mission)
            plan = plan_of(mission_file.dispatch, _bound(mission_file, orders.
                                                          delivery_parameters(mission_file,
                                                                              job)),
                           path=mission_file.path)
        self._plans[job.id] = plan
        return plan

    def cancel(self, job_id: str) -> Job:
        """Cancel a job; a robot running it gets ``cancelOrder``. PlanningError if too late
        (picked up) or over."""
        with self._lock:
            job = self.store.get(job_id)
            holder = next((v for v in self.robots.values() if v.job == job_id), None)
            updated = self.store.transition(job_id, JobState.CANCELLED, reason="cancelled")
            if holder is not None:
                self._cancel_order(holder, "cancelled")
            log.info("job_cancelled", layer="fleet", job=job_id, was=str(job.state))
            self.emit_job(updated)
        return updated

    # ----------------------------------------------------------------- bus callbacks

    def _robot(self, serial: str, manufacturer: str) -> RobotView:
        view = self.robots.get(serial)
        if view is None:
            view = self.robots[serial] = RobotView(serial, manufacturer)
            log.info("robot_seen", layer="fleet", robot=serial)
        return view

    def _drop(self, topic: str, error: Exception) -> None:
        """A robot's message that breaks the standard: logged, counted, dropped."""
        self.dropped_messages += 1
        log.warning("message_dropped", layer="fleet", topic=topic, reason=str(error))

    @staticmethod
    def _addressed(topic: str, payload: Mapping[str, Any]) -> None:
        """MessageError unless the header names the robot the topic does (a message on
        ``…/ariadne/r1/state`` saying it is ``evil`` is spoofed)."""
        address = vda5050.parse_topic(topic)
        if (payload.get("manufacturer"), payload.get("serialNumber")) != (
                address.manufacturer, address.serial):
            raise vda5050.MessageError("manufacturer / serialNumber: not the topic's")

    def _on_factsheet(self, topic: str, payload: dict[str, Any]) -> None:
        try:
            vda5050.validate("factsheet", payload)
            self._addressed(topic, payload)
        except vda5050.MessageError as error:
            self._drop(topic, error)
            return
        with self._lock:
            view = self._robot(payload["serialNumber"], payload["manufacturer"])
            view.runs_missions = vdamission.runs_missions(payload)
            self._due = True

    def _on_connection(self, topic: str, payload: dict[str, Any]) -> None:
        try:
            serial, state = vda5050.parse_connection(payload)
            self._addressed(topic, payload)
        except vda5050.MessageError as error:
            self._drop(topic, error)
            return
        with self._lock:
            view = self._robot(serial, payload["manufacturer"])
            view.connection = state
            view.last_seen_s = self.now_s()
            log.info("robot_connection", layer="fleet", robot=serial, connection=state)
            if state != "ONLINE":
                self._robot_lost(view, f"connection {state.lower()}")
            data = view.as_json()
            self._due = True
        self._emit("robot", data)

    def _on_state(self, topic: str, payload: dict[str, Any]) -> None:
        try:
            state = vda5050.parse_state(payload)
            self._addressed(topic, payload)
        except vda5050.MessageError as error:
            self._drop(topic, error)
            return
        with self._lock:
            view = self._robot(state.serial, state.manufacturer)
            was = self._available(view)
            view.state = state
            if view.position is not None:
                view.last_position = view.position
            view.last_seen_s = self.now_s()
            if view.connection != "ONLINE":
                view.connection = "ONLINE"
            self._adopt(view)
            self._record_information(view)
            self._record_incidents(view)
            if view.fatal and view.assignment is not None:
                # the robot needs a person: its work is handed over, not failed
                self._robot_lost(view, "fault")
            self._progress(view)
            if self._available(view) != was:
                self._due = True
            data = view.as_json()
        self._emit("robot", data)

    # ----------------------------------------------------------------- what robots report

    def _adopt(self, view: RobotView) -> None:
        """After a server restart: take up the job of an order the robot still runs."""
        state = view.state
        if view.assignment is not None or state is None or "." not in state.order_id:
            return
        if state.order_id in view.known_orders:
            return  # taken up once already: its end (if it ended) was handled then
        job_id = state.order_id.rsplit(".", 1)[0]
        try:
            job = self.store.get(job_id)
        except KeyError:
            return
        if job.robot == view.serial and job.state in (JobState.ASSIGNED, JobState.PICKED_UP):
            kind = self.store.kind_of(job_id)[0]
            run = MissionRun(state.order_id, "", {}, job_id) if view.runs_missions else None
            view.assignment = Assignment(state.order_id, "job" if kind == "delivery"
                                         else "mission", job_id, run, self.now_s(),
                                         picked=job.state is JobState.PICKED_UP)
            if job.state is JobState.PICKED_UP:
                self.custody[job_id] = view.serial
            view.know_order(state.order_id)
            log.info("order_adopted", layer="fleet", robot=view.serial, job=job_id)

    def _record_information(self, view: RobotView) -> None:
        """Node results and mission events, once each, into the run's record (and the
        visits and findings of the patrol audit). Never used to decide anything."""
        state = view.state
        assert state is not None
        fresh: dict[str, list[dict[str, Any]]] = {}
        for info_type, description, refs in state.information:
            seq = refs.get("seq")
            if seq is None or info_type not in ("missionNode", "missionEvent"):
                continue
            key = f"{refs.get('run')}:{seq}"
            if key in view.seen_info:
                continue
            view.seen_info.add(key)
            entry = {"type": info_type, "text": description, **_timed(refs),
                     "server_t_s": round(self.now_s(), 3)}
            fresh.setdefault(str(refs.get("run")), []).append(entry)
            if info_type == "missionEvent" and refs.get("kind") == "visit" and refs.get(
                    "waypoint"):
                self.visits.setdefault(refs["waypoint"], []).append(self.now_s())
            elif info_type == "missionEvent" and refs.get("kind") == "finding":
                finding = {"time": orders.clock_text(self.now_s()),
                           "t_s": round(self.now_s(), 3),
                           "robot": view.serial, "what": description,
                           "waypoint": refs.get("waypoint"), "check": refs.get("check")}
                self.findings.append(finding)
                log.info("patrol_finding", layer="fleet", robot=view.serial,
                         waypoint=refs.get("waypoint"), what=description)
                self._emit("finding", finding)
        for run, entries in fresh.items():
            self.store.add_run_events(run, entries)
        if len(view.seen_info) > 5000:  # forget the oldest half (they left the state)
            view.seen_info = set(sorted(view.seen_info)[-2500:])

    def _record_incidents(self, view: RobotView) -> None:
        """Incidents (``missionIncident`` warnings), once each: the record, and fleet
        knowledge when the building's devices confirm them."""
        state = view.state
        assert state is not None
        now = self.now_s()
        for (kind, _level, description), refs in zip(state.errors, state.error_references,
                                                     strict=False):
            if kind != "missionIncident" or "incident" not in refs:
                continue
            key = f"{refs.get('run')}:{refs['incident']}"
            if key in view.seen_incidents:
                continue
            view.seen_incidents.add(key)
            record = dict(self.where(view), time=orders.clock_text(now), t_s=round(now, 3),
                          robot=view.serial, what=description or "incident")
            for device in ("door", "elevator"):
                if refs.get(device, "").isdigit():
                    number = int(refs[device])
                    record[device] = number
                    self._confirm(device, number, now)
            self.incidents.append(record)
            log.info("incident_reported", layer="fleet", robot=view.serial, what=record["what"],
                     door=record.get("door"), elevator=record.get("elevator"))
            self._emit("incident", record)

    def _confirm(self, device: str, number: int, now_s: float) -> None:
        """Block a door or an elevator for ``block_s`` when the building's devices report it
        out of order (every robot is told with ``avoid``). Without a device status to ask,
        a robot's word alone blocks nothing (a refused code is not a broken door)."""
        if self.device_status is None or not self.device_status(device, number):
            return
        until = now_s + self.policy.block_s
        if device == "door":
            self.blocked_doors[number] = max(self.blocked_doors.get(number, 0.0), until)
        else:
            self.blocked_corridors[number] = max(self.blocked_corridors.get(number, 0.0), until)
        log.info("blocked", layer="fleet", device=device, number=number,
                 until=format_time(until))
        action = vdamission.avoid_action(
            f"avoid-{device}-{number}-{int(now_s)}",
            corridors=[number] if device == "elevator" else [],
            doors=[number] if device == "door" else [], for_s=self.policy.block_s)
        for view in sorted(self.robots.values(), key=lambda v: v.serial):
            if view.runs_missions and view.connection == "ONLINE":
                self._instant(view, [action])

    def _progress(self, view: RobotView) -> None:
        """Move the robot's job on from its state: loads (picked up), the run's or the
        plain order's action states (done, failed)."""
        a, state = view.assignment, view.state
        if a is None or state is None or state.order_id != a.order_id:
            return
        now = self.now_s()
        statuses = {aid: status for aid, _, status in state.action_states}
        if a.job is not None and not a.picked and (
                a.job in view.loads or statuses.get(f"{a.order_id}-pick") == "FINISHED"):
            self._picked(view, a)
        if (a.picked and not a.cleared and a.pickup is not None
                and not self._near(view, a.pickup, self.policy.pickup_clear_m)):
            a.cleared = True
            self._due = True  # the next robot may go to that pickup place now
        if a.run is not None:
            status = statuses.get(f"{a.order_id}-run")
            if status == "FINISHED":
                self._finished(view, a, now)
            elif status == "FAILED":
                reason = state.action_results.get(f"{a.order_id}-run") or _order_failed(state)
                self._failed(view, a, reason or "mission failed", now)
            return
        pick, drop = statuses.get(f"{a.order_id}-pick"), statuses.get(f"{a.order_id}-drop")
        if drop == "FINISHED" or (a.purpose == "charge" and drop == "FINISHED"):
            self._finished(view, a, now)
        elif "FAILED" in (pick, drop):
            self._failed(view, a, _order_failed(state) or
                         f"{'pick' if pick == 'FAILED' else 'drop'} failed", now)

    def _picked(self, view: RobotView, a: Assignment) -> None:
        assert a.job is not None
        a.picked = True
        job = self.store.get(a.job)
        if job.state is JobState.ASSIGNED:
            job = self.store.transition(a.job, JobState.PICKED_UP, robot=view.serial)
            self.emit_job(job)
        self.custody[a.job] = view.serial
        self._due = True  # the next robot may go to this pickup place once clear

    def _finished(self, view: RobotView, a: Assignment, now_s: float) -> None:
        view.assignment = None
        view.route = []
        if a.run is not None:
            self.store.end_run(a.run.run_id, status="succeeded", at_s=self.now_s())
        if a.purpose == "charge":
            self.charge_tries[view.serial] = 0
        elif a.purpose == "relocalize":
            self.relocalize_tries[view.serial] = 0
        elif a.job is not None:
            job = self.store.get(a.job)
            if job.state in (JobState.ASSIGNED, JobState.PICKED_UP):
                job = self.store.transition(a.job, JobState.DELIVERED, robot=view.serial)
                self.emit_job(job)
            self.custody.pop(a.job, None)
            log.info("job_done", layer="fleet", job=a.job, robot=view.serial)
            self._emit("job_done", {"job": a.job, "robot": view.serial,
                                    "where": self.where(view), "t_s": now_s})
        self._emit_run(a)
        self._due = True

    def _failed(self, view: RobotView, a: Assignment, reason: str, now_s: float) -> None:
        view.assignment = None
        view.route = []
        node = reason.split(":", 1)[0] if ":" in reason else None
        if a.run is not None:
            self.store.end_run(a.run.run_id, status="failed", failed_node=node, reason=reason,
                               at_s=self.now_s())
        self._emit_run(a)
        self._due = True
        if a.purpose == "park":
            return
        if a.purpose == "charge":
            self.charge_tries[view.serial] += 1
            self.charge_retry_at[view.serial] = now_s + self.policy.retry_delay_s
            return
        if a.purpose == "relocalize":
            self.relocalize_tries[view.serial] += 1
            self.relocalize_retry_at[view.serial] = now_s + self.policy.retry_delay_s
            return
        if a.job is not None:
            self._job_failed(a.job, view, reason, now_s)

    def _emit_run(self, a: Assignment) -> None:
        if a.run is None:
            return
        runs = self.store.runs(job_id=a.job) if a.job is not None else []
        record = next((r for r in runs if r["run"] == a.run.run_id), None)
        if record is not None:
            self._emit("run", record)

    # ----------------------------------------------------------------- failures

    def _attempts(self, job_id: str) -> int:
        return sum(1 for r in self.store.runs(job_id=job_id) if r["status"] == "failed")

    def _orders_sent(self, job_id: str) -> int:
        """Plain orders sent for ``job_id`` so far (its store history's assignments to a
        robot): the attempt count of robots without ``runMission``, kept across restarts."""
        return sum(1 for _, dest, robot, _ in self.store.history(job_id)
                   if dest == JobState.ASSIGNED.value and robot)

    def _job_failed(self, job_id: str, view: RobotView, reason: str, now_s: float) -> None:
        """A run of ``job_id`` failed on ``view``'s robot: retry it or fail it for good."""
        job = self.store.get(job_id)
        self.failed_on.setdefault(job_id, set()).add(view.serial)
        if job.state not in ACTIVE:
            return
        attempts = (self._attempts(job_id) if view.runs_missions
                    else max(self._orders_sent(job_id), 1))
        carrying = self.custody.get(job_id) == view.serial and job_id in view.loads
        event = {"job": job_id, "robot": view.serial, "reason": reason, "attempts": attempts,
                 "where": self.where(view), "t_s": now_s}
        if attempts >= self.policy.max_attempts:
            self.custody.pop(job_id, None)
            text = f"job {job_id}: {reason} after {attempts} attempts"
            failed = self.store.transition(job_id, JobState.FAILED, reason=text)
            log.warning("job_failed", layer="fleet", job=job_id, reason=text)
            self.emit_job(failed)
            self._emit("job_failed", {**event, "reason": text})
            return
        self._emit("job_retry", event)
        delay = self.policy.retry_delay_s * attempts
        self.retry_at[job_id] = now_s + delay
        if carrying:
            return  # the robot keeps the item and tries the delivery again later
        if not carrying and self.custody.get(job_id) == view.serial:
            self.custody.pop(job_id, None)  # it no longer holds the item
        self._requeue(job_id, f"retry after: {reason}")

    def _requeue(self, job_id: str, why: str, *, place: str | None = None) -> None:
        job = self.store.get(job_id)
        if job.state is JobState.PICKED_UP:
            job = self.store.transition(job_id, JobState.ASSIGNED, robot=None, reason=why,
                                        handover_place=place)
        if place is None and job.state is JobState.ASSIGNED:
            job = self.store.transition(job_id, JobState.QUEUED, reason=why)
        self.emit_job(job)

    def _robot_lost(self, view: RobotView, why: str) -> None:
        """``view``'s robot stopped (fault, connection, silence): its work is handed over;
        an item on board waits at the room nearest to where it stopped."""
        a = view.assignment
        view.assignment = None
        view.route = []
        self.parked.pop(view.serial, None)
        if a is None:
            return
        if a.run is not None:
            status, reason = "handed_over", why
            state = view.state
            if state is not None and state.order_id == a.order_id:
                run_action = f"{a.order_id}-run"
                if any(aid == run_action and st == "FAILED"
                       for aid, _, st in state.action_states):
                    # the robot's own account of its run comes first in the record
                    status = "failed"
                    reason = state.action_results.get(run_action) or why
            self.store.end_run(a.run.run_id, status=status, reason=reason, at_s=self.now_s())
        if a.job is None:
            return
        job = self.store.get(a.job)
        if job.state not in ACTIVE:
            return
        reason = f"robot {view.serial}: {why}"
        if self.custody.get(a.job) == view.serial:
            pos = view.position
            place = (self.nearest_place(pos[0], pos[1], pos[2]) if pos else None) or job.pickup
            self.custody.pop(a.job, None)
            updated = self.store.transition(a.job, JobState.ASSIGNED, robot=None,
                                            reason=f"{reason}; handed over at {place}",
                                            handover_place=place)
            self.emit_job(updated)
        else:
            self._requeue(a.job, f"handed over: {reason}")
        self.handovers += 1
        log.info("job_handed_over", layer="fleet", job=a.job, robot=view.serial, why=why)
        self._emit("handover", {"job": a.job, "robot": view.serial, "why": why,
                                "where": self.where(view), "t_s": self.now_s()})
        self._due = True

    def _cancel_order(self, view: RobotView, why: str) -> None:
        """Stop ``view``'s order (``cancelOrder``) and forget the assignment."""
        a = view.assignment
        if a is not None and a.run is not None:
            self.store.end_run(a.run.run_id, status="cancelled", reason=why, at_s=self.now_s())
        self._instant(view, [vda5050.vda_action("cancelOrder",
                                                f"cancel-{a.order_id if a else 'none'}",
                                                blocking="HARD")])
        view.assignment = None
        view.route = []
        self._due = True

    def header_for(self, view: RobotView) -> vda5050.HeaderFactory:
        """The header factory of messages to ``view``'s robot (its manufacturer and serial)."""
        key = (view.manufacturer, view.serial)
        header = self._headers.get(key)
        if header is None:
            header = self._headers[key] = vda5050.HeaderFactory(
                manufacturer=view.manufacturer, serial=view.serial, clock=self._header_clock)
        return header

    def _instant(self, view: RobotView, actions: list[dict[str, Any]]) -> None:
        self.bus.publish(vda5050.topic_for(view.serial, "instantActions",
                                           manufacturer=view.manufacturer),
                         vdamission.build_instant(self.header_for(view), actions))

    # ----------------------------------------------------------------- the clock

    def tick(self) -> int:
        """Check the timers and dispatch when due; the number of orders sent."""
        with self._lock:
            now = self.now_s()
            if now >= self._next_check_s:
                self._next_check_s = now + self.policy.check_every_s
                self._check(now)
            if not self._due_at(now):
                return 0
            self._due = False
            self.retry_at = {j: t for j, t in self.retry_at.items() if t > now}
            self.charge_retry_at = {r: t for r, t in self.charge_retry_at.items() if t > now}
            self.relocalize_retry_at = {r: t for r, t in self.relocalize_retry_at.items()
                                        if t > now}
            self._wake = {j: t for j, t in self._wake.items() if t > now}
            try:
                return self.dispatch(now)
            except PlanningError as error:
                log.warning("dispatch_failed", layer="fleet", reason=str(error)[:200])
                return 0

    def _due_at(self, now: float) -> bool:
        return (self._due or any(t <= now for t in self.retry_at.values())
                or any(t <= now for t in self.charge_retry_at.values())
                or any(t <= now for t in self.relocalize_retry_at.values())
                or any(t <= now for t in self._wake.values()))

    @property
    def due(self) -> bool:
        """A dispatch is due at the next :meth:`tick`."""
        with self._lock:
            return self._due_at(self.now_s())

    def wake_at_s(self) -> float:
        """The earliest time a put-off start falls due (``inf``: none)."""
        with self._lock:
            return min(self._wake.values(), default=math.inf)

    def check_request(self, mission: str, parameters: dict[str, Any] | None = None) -> None:
        """Check a mission request without storing it: the mission loads, its parameters
        bind, it fits the building. ConfigErrors / UserError naming every problem."""
        name = self.library.name_of(self.library.resolve(mission))
        run = self.library.run("check", name, parameters or {})
        loaded = self.library.load(name)
        bound = _bound(loaded, run.parameters)
        refused = bound_value_errors(self.library.registry, loaded, bound)
        if refused:  # e.g. rounds: -1 for a patrol: refused as the same literal would be
            raise ConfigErrors(refused)
        self._check_mission(loaded, bound)
        plan_of(loaded.dispatch, bound, path=loaded.path)

    def _check(self, now_s: float) -> None:
        """Silent robots, lost robots, batteries too weak for the job they go to."""
        for view in sorted(self.robots.values(), key=lambda v: v.serial):
            if (view.assignment is not None and view.connection == "ONLINE"
                    and now_s - view.last_seen_s > self.policy.robot_timeout_s):
                view.connection = "CONNECTIONBROKEN"
                self._robot_lost(view, "silent")
                continue
            state = view.state
            if state is None or view.connection != "ONLINE":
                continue
            if not state.position_initialized and state.position_reported:
                if view.lost_since_s is None:
                    view.lost_since_s = now_s
                elif now_s - view.lost_since_s >= self.policy.lost_s and not view.out_of_service:
                    view.out_of_service = True
                    log.warning("robot_out_of_service", layer="fleet", robot=view.serial,
                                why="localization lost")
                    record = dict(self.where(view), time=orders.clock_text(now_s),
                                  t_s=round(now_s, 3), robot=view.serial,
                                  what="pose lost: out of service")
                    self.incidents.append(record)
                    self._emit("incident", record)
            else:
                view.lost_since_s = None
                self.relocalize_tries.pop(view.serial, None)  # lost again: tries anew
                if view.out_of_service:
                    view.out_of_service = False
                    log.info("robot_back_in_service", layer="fleet", robot=view.serial)
                    self._due = True
            a = view.assignment
            if (a is not None and a.purpose in ("job", "mission") and not a.picked
                    and self.charger is not None
                    and view.battery < self.policy.hand_over_below):
                assert a.job is not None
                job_id = a.job
                self._cancel_order(view, "battery low")
                self._requeue(job_id, f"handed over: {view.serial} must charge")
                self.handovers += 1
                log.info("job_handed_over", layer="fleet", job=job_id, robot=view.serial,
                         why="must charge")
                self._emit("handover", {"job": job_id, "robot": view.serial,
                                        "why": "must charge", "where": self.where(view),
                                        "t_s": now_s})

    # ----------------------------------------------------------------- dispatch

    def is_admitted(self, view: RobotView) -> bool:
        """Whether orders may go to ``view``'s robot (see ``ServerPolicy.admit``)."""
        return self.admitted is None or (view.manufacturer, view.serial) in self.admitted

    def admit(self, manufacturer: str, serial: str) -> None:
        """Let orders go to the robot ``manufacturer`` / ``serial`` from now on."""
        with self._lock:
            if self.admitted is not None:
                self.admitted.add((manufacturer, serial))
            self._due = True
        log.info("robot_admitted", layer="fleet", robot=serial, manufacturer=manufacturer)

    def _available(self, view: RobotView) -> bool:
        s = view.state
        return (self.is_admitted(view) and view.connection == "ONLINE" and s is not None
                and s.x_m is not None
                and s.position_initialized and not s.fatal and not view.out_of_service
                and (view.assignment is None or view.assignment.purpose == "park"))

    def _waiting(self) -> list[Job]:
        """Jobs waiting for a robot: queued, or handed over (assigned to nobody)."""
        busy = {v.job for v in self.robots.values() if v.job is not None}
        out = self.store.jobs(JobState.QUEUED)
        for job in self.store.jobs(JobState.ASSIGNED):
            if job.id in busy:
                continue
            if job.robot is None:
                out.append(job)
            else:
                holder = self.robots.get(job.robot)
                if holder is None or (holder.assignment is None
                                      and holder.connection != "ONLINE"):
                    out.append(job)
        return out

    def dispatch(self, now_s: float | None = None) -> int:
        """Start runs on the free robots; the number of orders sent. Robots left with
        nothing to do go to a parking spot; idle robots that lost their pose go to find it."""
        with self._lock:
            now = self.now_s() if now_s is None else now_s
            sent = self._dispatch(now)
            self._park_idle(now)
            sent += self._relocalize_lost(now)
            return sent

    def _dispatch(self, now: float) -> int:
        sent = 0
        # The robots that could take a job now or once free: a lost one (its pose not
        # initialised) does not count, or a job that failed elsewhere waits for it all day.
        fleet = {v.serial for v in self.robots.values()
                 if self.is_admitted(v) and v.connection == "ONLINE" and v.state is not None
                 and not v.fatal
                 and not v.out_of_service and v.state.position_initialized}
        free = sorted((v for v in self.robots.values() if self._available(v)),
                      key=lambda v: v.serial)
        # A robot holding an item delivers it first (custody stays with it).
        for view in list(free):
            carried = sorted(j for j, r in self.custody.items() if r == view.serial)
            if not carried:
                continue
            free.remove(view)
            if self.retry_at.get(carried[0], 0.0) > now:
                continue  # it waits with the item until its retry time
            job = self.store.get(carried[0])
            if job.state in ACTIVE and self._start(view, job, now):
                sent += 1
        policy = self.policy
        for view in list(free):
            if (self.charger is not None and view.battery < policy.charge_below
                    and self.charge_retry_at.get(view.serial, 0.0) <= now
                    and self.charge_tries[view.serial] < policy.max_attempts):
                free.remove(view)
                if self._start_charge(view, now):
                    sent += 1
        if self.charger is not None:  # too weak to take a job: it waits for its charge
            free = [v for v in free if v.battery >= policy.hand_over_below]
        waiting = [j for j in self._waiting() if self.retry_at.get(j.id, 0.0) <= now]
        if not free or not waiting:
            return sent
        free_names = {v.serial for v in free}

        def may_take(job_id: str, robot: str) -> bool:
            tried = self.failed_on.get(job_id)
            return not tried or robot not in tried or not (fleet - tried)

        # A job that failed on a robot waits for another one while another is alive (the
        # failure may be that robot's: a stuck base, a lost pose).
        waiting = [j for j in waiting if not self.failed_on.get(j.id)
                   or free_names - self.failed_on[j.id] or not (fleet - self.failed_on[j.id])]
        kinds = {j.id: self.store.kind_of(j.id)[0] for j in waiting}
        placeless = [j for j in waiting if not j.pickup or not j.delivery]
        planned = [j for j in waiting if j.pickup and j.delivery]
        taken: set[str] = set()
        pickups = self._busy_pickups()
        by_name = {v.serial: v for v in free}
        if planned:
            specs = {v.serial: RobotSpec(name=v.serial, start=self.robot_place(v),
                                         available_from_s=now, battery=v.battery,
                                         drain_per_s=1.0 / 28800.0,
                                         capacity_kg=policy.capacity_kg, slots=1)
                     for v in free}
            scheduled = self._for_scheduler(planned)
            try:
                schedule, refused = self._schedule(scheduled, list(specs.values()))
            except PlanningError as error:
                log.warning("dispatch_failed", layer="fleet", reason=str(error)[:200])
                schedule, refused = None, []
            for job_id, reason in refused:
                job = self.store.get(job_id)
                if job.state is JobState.QUEUED:
                    failed = self.store.transition(job_id, JobState.FAILED, reason=reason)
                    self.emit_job(failed)
                    self._emit("job_failed", {"job": job_id, "robot": None, "reason": reason,
                                              "where": {}, "t_s": now})
            if schedule is not None:
                for robot, stops in sorted(schedule.stops.items()):
                    view = by_name.get(robot)
                    if view is not None and self._start_first(view, stops, taken, pickups,
                                                              may_take, kinds, now):
                        del by_name[robot]
                        sent += 1
            # A robot left without a job (its first one had failed on it): schedule it
            # alone on the jobs it may take.
            for name, view in sorted(by_name.items()):
                mine = [j for j in scheduled if j.id not in taken and may_take(j.id, name)]
                if not mine:
                    continue
                try:
                    alone, _ = self._schedule(mine, [specs[name]])
                except PlanningError:
                    continue
                if self._start_first(view, alone.stops.get(name, []), taken, pickups,
                                     may_take, kinds, now):
                    del by_name[name]
                    sent += 1
        for job in placeless:  # no declared stops: any free robot that runs missions
            for name, view in sorted(by_name.items()):
                if view.runs_missions and may_take(job.id, name) and self._start(view, job, now):
                    del by_name[name]
                    taken.add(job.id)
                    sent += 1
                    break
        return sent

    def _for_scheduler(self, jobs: Sequence[Job]) -> list[Job]:
        """The jobs as the scheduler sees them: a handed-over item is picked up where it
        was left; the charging station by the planners' name."""
        out = []
        for job in jobs:
            pickup = self.store.handover_place(job.id) or job.pickup
            out.append(replace(job, pickup=pickup, state=JobState.QUEUED))
        return out

    def _schedule(self, queued: list[Job], robots: list[RobotSpec]
                  ) -> tuple[Any, list[tuple[str, str]]]:
        """Schedule ``queued``; jobs refused only for their windows are retried with the
        windows opened up (they will be late, not lost)."""
        problem = self.context.problem(queued, robots)
        windowed = {j for j, why in problem.refused if "window" in why}
        refused = [(j, why) for j, why in problem.refused if j not in windowed]
        if windowed:
            relaxed = [replace(j, pickup_window_s=(j.pickup_window_s[0], math.inf),
                               delivery_window_s=(j.delivery_window_s[0], math.inf))
                       if j.id in windowed else j for j in queued]
            problem = self.context.problem(relaxed, robots)
            refused += [(j, why) for j, why in problem.refused
                        if j in windowed and (j, why) not in refused]
            queued = relaxed
        schedule = self._scheduler.schedule(queued, robots, context=problem)
        return schedule, refused

    def _busy_pickups(self) -> set[str]:
        """Pickup places a robot is on its way to, or still within ``pickup_clear_m`` of
        with its item (one robot at a time: a robot turning round after its pickup in a
        narrow corridor blocks it for everyone)."""
        out: set[str] = set()
        for view in self.robots.values():
            a = view.assignment
            if a is None or a.pickup is None or a.purpose not in ("job", "mission"):
                continue
            if not a.picked or self._near(view, a.pickup, self.policy.pickup_clear_m):
                out.add(a.pickup)
        return out

    def _near(self, view: RobotView, name: str, distance_m: float) -> bool:
        place = self.place(name)
        pos = view.position
        if place is None or pos is None or pos[2] != place.floor:
            return False
        x, y = self.building.corridor(place.corridor).to_global(place.along_m, 0.0)
        return math.hypot(pos[0] - x, pos[1] - y) < distance_m

    def _start_first(self, view: RobotView, stops: Sequence[Any], taken: set[str],
                     pickups: set[str], may_take: Callable[[str, str], bool],
                     kinds: dict[str, str], now: float) -> bool:
        """Start the first pickup of ``stops`` that ``view``'s robot may take."""
        for stop in stops:
            if stop.job is None or stop.kind != "pickup" or stop.job in taken:
                continue
            if not may_take(stop.job, view.serial):
                continue
            if kinds.get(stop.job) == "mission" and not view.runs_missions:
                continue
            job = self.store.get(stop.job)
            pickup = self.store.handover_place(job.id) or job.pickup
            first = self.plan_of_job(job).first
            loads = first is not None and first.load is not None
            if loads and pickup in pickups:
                continue
            opens = job.pickup_window_s[0]
            arrive = now + self._travel_s(view, pickup) if opens > now else now
            if opens - arrive > self.policy.early_s:
                # it would stand at the pickup waiting for the window: go later
                self._wake[job.id] = now + (opens - arrive) - self.policy.early_s
                continue
            if job.state not in (JobState.QUEUED, JobState.ASSIGNED):
                return False
            if self._start(view, job, now):
                taken.add(job.id)
                if loads:
                    pickups.add(pickup)
                return True
            return False
        return False

    def _travel_s(self, view: RobotView, place: str) -> float:
        """The planners' estimate of the drive from where the robot stands to ``place``."""
        start = self._start_place(view)
        goal = self.place(place)
        if start is None or goal is None:
            return 0.0
        try:
            return float(self._route.plan(self.topology, start, goal).estimated_s)
        except PlanningError:
            return 0.0

    # ----------------------------------------------------------------- starting runs

    def _start(self, view: RobotView, job: Job, now: float) -> bool:
        """Send ``view``'s robot the run (or plain order) of ``job``; False if it cannot
        be planned (the job then failed with the reason)."""
        kind, mission, parameters = self.store.kind_of(job.id)
        if kind == "mission" and not view.runs_missions:
            return False
        self._end_park(view)
        handover = self.store.handover_place(job.id)
        # order ids are per job attempt: <job>.<n> (docs/fleet.md, "VDA 5050")
        attempt = (len(self.store.runs(job_id=job.id)) if view.runs_missions
                   else self._orders_sent(job.id)) + 1
        order_id = f"{job.id}.{attempt}"
        plan = self.plan_of_job(job)
        first = plan.first
        pickup = (handover or (first.place if first is not None and first.load else None))
        try:
            if view.runs_missions:
                if kind == "delivery":
                    delivery = self.library.load(self.policy.delivery_mission)
                    name = self.policy.delivery_mission
                    params = orders.delivery_parameters(delivery, job, pickup=handover)
                else:
                    name, params = str(mission), dict(parameters or {})
                run = self.library.run(order_id, name, params, job=job.id)
                order = self._run_order(view, run, plan)
            else:
                run = None
                order = self._job_order(view, job, order_id, handover or job.pickup)
        except (PlanningError, ConfigError, ConfigErrors, UserError) as error:
            text = str(error).splitlines()[0]
            current = self.store.get(job.id)
            if current.state in (JobState.QUEUED, JobState.ASSIGNED):
                failed = self.store.transition(job.id, JobState.FAILED,
                                               reason=f"job {job.id}: {text}")
                self.emit_job(failed)
                self._emit("job_failed", {"job": job.id, "robot": view.serial,
                                          "reason": text, "where": self.where(view),
                                          "t_s": now})
            return False
        current = self.store.get(job.id)
        keep = current.reason if current.robot is None and current.state is JobState.ASSIGNED \
            else None
        updated = self.store.transition(job.id, JobState.ASSIGNED, robot=view.serial,
                                        reason=keep)
        picked = self.custody.get(job.id) == view.serial and job.id in view.loads
        view.assignment = Assignment(order_id, "job" if kind == "delivery" else "mission",
                                     job.id, run, now, pickup=pickup, picked=picked)
        if run is not None:
            self.store.start_run(run_id=run.run_id, job_id=job.id, robot=view.serial,
                                 mission=run.mission, parameters=dict(run.parameters),
                                 at_s=now)
        self._send(view, order)
        self.emit_job(updated)
        return True

    def _start_charge(self, view: RobotView, now: float) -> bool:
        self._end_park(view)
        order_id = f"charge-{view.serial}-{int(now)}"
        if view.runs_missions:
            run = self.library.run(order_id, self.policy.recharge_mission,
                                   {"min_fraction": 1.0})
            order = self._run_order(view, run, DispatchPlan(), goal=self.charger)
            self.store.start_run(run_id=run.run_id, job_id=None, robot=view.serial,
                                 mission=run.mission, parameters=dict(run.parameters),
                                 at_s=now)
        else:
            run = None
            assert self.charger is not None
            x, y = self.building.corridor(self.charger.corridor).to_global(
                self.charger.along_m, 0.0)
            order = vda5050.build_order(
                self.header_for(view), order_id=order_id,
                segments=[(None, vda5050.OrderStop("startCharging", "<charger>", None, x, y,
                                                   self.charger.floor,
                                                   action_id=f"{order_id}-drop"))])
        view.assignment = Assignment(order_id, "charge", None, run, now)
        log.info("robot_unavailable", layer="fleet", robot=view.serial, why="charging",
                 battery=round(view.battery, 3))
        self._send(view, order)
        return True

    def _park_idle(self, now: float) -> None:
        """Send every idle robot standing in the way to the nearest free parking spot of
        its floor (a robot at the charger stays there)."""
        if not self.parking:
            return
        taken = set(self.parked.values())
        for view in sorted(self.robots.values(), key=lambda v: v.serial):
            if (not self._available(view) or view.assignment is not None
                    or view.serial in self.parked or not view.runs_missions
                    or view.serial in self.custody.values()):
                continue
            pos = view.position
            if pos is None or self.robot_place(view) == "<charger>":
                continue
            free = [p for p in self.parking if p.floor == pos[2] and p.name not in taken]
            if not free:
                continue
            spot = min(free, key=lambda p: math.hypot(p.x_m - pos[0], p.y_m - pos[1]))
            self.parked[view.serial] = spot.name
            taken.add(spot.name)
            if math.hypot(spot.x_m - pos[0], spot.y_m - pos[1]) < 0.5:
                continue  # already there
            order_id = f"park-{view.serial}-{int(now)}"
            run = self.library.run(order_id, self.policy.park_mission,
                                   {"spot": spot.name, "corridor": spot.corridor,
                                    "along_m": spot.along_m, "lateral_m": spot.lateral_m})
            view.assignment = Assignment(order_id, "park", None, run, now)
            self.store.start_run(run_id=run.run_id, job_id=None, robot=view.serial,
                                 mission=run.mission, parameters=dict(run.parameters),
                                 at_s=now)
            goal = Place(name=spot.name, corridor=spot.corridor, along_m=spot.along_m,
                         floor=spot.floor)
            self._send(view, self._run_order(view, run, DispatchPlan(), goal=goal))
            log.info("robot_parking", layer="fleet", robot=view.serial, spot=spot.name)

    def _relocalize_lost(self, now: float) -> int:
        """Send the relocalize mission to every idle robot that reports its position as
        not initialized (layer III lost it): standing still, it never finds it again, and
        stays out of service. The number of orders sent."""
        if not self.policy.relocalize:
            return 0
        sent = 0
        for view in sorted(self.robots.values(), key=lambda v: v.serial):
            state = view.state
            if (not self.is_admitted(view) or view.connection != "ONLINE" or state is None
                    or view.fatal or not view.runs_missions or view.assignment is not None
                    or state.position_initialized or not state.position_reported
                    or view.last_position is None
                    or self.relocalize_retry_at.get(view.serial, 0.0) > now
                    or self.relocalize_tries[view.serial] >= self.policy.max_attempts):
                continue
            self.parked.pop(view.serial, None)
            order_id = f"relocalize-{view.serial}-{int(now)}"
            run = self.library.run(order_id, self.policy.relocalize_mission, {})
            view.assignment = Assignment(order_id, "relocalize", None, run, now)
            self.store.start_run(run_id=run.run_id, job_id=None, robot=view.serial,
                                 mission=run.mission, parameters=dict(run.parameters),
                                 at_s=now)
            self._send(view, self._run_order(view, run, DispatchPlan()))
            sent += 1
            log.info("robot_relocalizing", layer="fleet", robot=view.serial,
                     attempt=self.relocalize_tries[view.serial] + 1)
        return sent

    def _end_park(self, view: RobotView) -> None:
        """A parked (or parking) robot gets work: its spot is free again."""
        self.parked.pop(view.serial, None)
        a = view.assignment
        if a is not None and a.purpose == "park":
            if a.run is not None:
                self.store.end_run(a.run.run_id, status="cancelled", reason="got work",
                                   at_s=self.now_s())
            view.assignment = None

    def _run_order(self, view: RobotView, run: MissionRun, plan: DispatchPlan, *,
                   goal: Place | None = None) -> dict[str, Any]:
        """The ``runMission`` order of ``run`` (with the codes it may need: on the way
        through the plan's stops, or to ``goal`` for a run without stops); a lost robot's
        order starts where it was last known."""
        pos = view.position or view.last_position
        assert pos is not None
        start = self._start_place(view)
        codes = orders.run_codes(self.building, self._plan, start, plan,
                                 self.library.load(run.mission), goal=goal)
        action = vdamission.run_action(f"{run.run_id}-run", mission=run.mission,
                                       parameters=run.parameters, run=run.run_id, job=run.job,
                                       digest=run.digest, codes=codes)
        return vdamission.build_run_order(self.header_for(view), order_id=run.run_id, at=pos,
                                          action=action)

    def _start_place(self, view: RobotView) -> Place | None:
        pos = view.position
        if pos is None:
            return None
        from executive.datatypes import Pose

        found = self.locator.locate(Pose(pos[0], pos[1], 0.0, pos[2]))
        if found is None:
            return None
        return Place(name="<robot>", corridor=found[0], along_m=found[1], floor=pos[2])

    def _plan(self, start: Place | str, goal: Place | str, *,
              avoid: frozenset[int] = frozenset()) -> Route:
        now = self.now_s()
        corridors = {c for c, t in self.blocked_corridors.items() if t > now} | set(avoid)
        doors = {d for d, t in self.blocked_doors.items() if t > now}
        route = self._route.plan(self.topology, start, goal, blocked_corridors=corridors,
                                 blocked_doors=doors)
        goal_place = goal if isinstance(goal, Place) else self.building.find_place(goal)
        return self._local.actions(self.building, route, goal=goal_place)

    def _job_order(self, view: RobotView, job: Job, order_id: str, pickup: str
                   ) -> dict[str, Any]:
        pos = view.position
        assert pos is not None
        start = self.nearest_place(pos[0], pos[1], pos[2])
        return orders.job_order(self.header_for(view), order_id=order_id, job=job, pickup=pickup,
                                start=start, at=pos, plan=self._plan, building=self.building)

    def _send(self, view: RobotView, order: dict[str, Any]) -> None:
        view.route = orders.route_nodes(order)
        self._orders += 1
        self.bus.publish(vda5050.topic_for(view.serial, "order",
                                           manufacturer=view.manufacturer), order)
        view.know_order(order["orderId"])
        a = view.assignment
        log.info("order_sent", layer="fleet", robot=view.serial, order=order["orderId"],
                 job=a.job if a else None, purpose=a.purpose if a else None,
                 mission=a.run.mission if a and a.run else None, nodes=len(order["nodes"]))
        self._emit("robot", view.as_json())

    # ----------------------------------------------------------------- reading

    def robot_list(self) -> list[dict[str, Any]]:
        """Every known robot as JSON."""
        with self._lock:
            return [{**v.as_json(), "admitted": self.is_admitted(v)}
                    for v in sorted(self.robots.values(), key=lambda v: v.serial)]

    def counts(self, kind: str = "delivery") -> dict[str, int]:
        """``submitted``, ``delivered``, ``late``, ``failed``, ``pending`` of the jobs of
        ``kind`` (``delivery``: pickup-and-delivery jobs; ``mission``: requests)."""
        jobs = [j for j in self.store.jobs() if self.store.kind_of(j.id)[0] == kind]
        delivered = [j for j in jobs if j.state is JobState.DELIVERED]
        late = 0
        for job in delivered:
            done = [at for at, to in self.store.history_times(job.id) if to == "delivered"]
            if done and done[-1] > job.delivery_window_s[1] + 1e-6:
                late += 1
        return {"submitted": len(jobs), "delivered": len(delivered), "late": late,
                "failed": sum(1 for j in jobs if j.state is JobState.FAILED),
                "pending": sum(1 for j in jobs if j.state in ACTIVE)}


def _bound(mission: Any, parameters: dict[str, Any]) -> dict[str, Any]:
    values = bind_parameters(mission, parameters)
    return {k: list(v) if isinstance(v, tuple) else v for k, v in values.items()}


def _timed(refs: dict[str, str]) -> dict[str, Any]:
    """``refs`` with the times (``*_s``; VDA 5050 references carry strings) as numbers."""
    out: dict[str, Any] = dict(refs)
    for key, value in refs.items():
        if key.endswith("_s"):
            with contextlib.suppress(ValueError):
                out[key] = float(value)
    return out


def _scheduler_place(name: str) -> str:
    return "<charger>" if name in CHARGER_NAMES else name


def _order_failed(state: vda5050.RobotState) -> str:
    for (kind, _level, description) in state.errors:
        if kind == "orderFailed":
            return description
    return ""

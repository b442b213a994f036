"""The simulation run: the in-process mission server and the loop over the clock.

:class:`MissionServer` holds the job book (:class:`~executive.jobs.JobBook`: no job is ever
dropped), takes the scheduled and on-demand jobs as they are released, dispatches them
through the scheduler plugin of the scenario (``shortest-remain`` by default: the robots'
reported positions and batteries are its input, the first stop it plans for a free robot is
started as a mission), sends robots to charge when their battery runs low, and hands jobs
over when a robot charges, fails or dies (the paper: "a mission server will be informed ...
and another robot takes over"). A failed job is retried (by the same robot if it carries
the item, else by whoever is free) up to ``max_attempts`` times, then fails with its reason,
blaming the faults active around it.

:class:`Simulation` builds the world, the agents (one :class:`~executive.cycle.Executive`
per robot, see :mod:`executive.simulation.agents`), the fault injector and the server from
a :class:`~executive.simulation.scenario.Scenario` and runs them on a
:class:`~executive.simclock.SimClock` in steps of one scan period (1/16 s): faults, job
releases, dispatch, one cycle per busy robot, then the world. When no robot has anything to
do the clock jumps to the next release or fault. :func:`run_simulation` writes the run
folder (report.json, events.jsonl, plots).
"""

from __future__ import annotations

import math
import time
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import structlog

from executive.datatypes import Job, JobState
from executive.errors import ConfigError, ConfigErrors, NotBuiltError, PlanningError
from executive.jobs import (
    JobBook,
    PlanningContext,
    RobotSpec,
    charger_place_of,
    format_time,
    load_jobs,
)
from executive.simclock import SimClock
from executive.simulation.agents import AgentEvent, Blockages, Task
from executive.simulation.faults import FaultBook, FaultInjector
from executive.simulation.scenario import Scenario
from executive.simulation.world import World, component_rng, robot_poses
from executive.spatialdb import Building, Topology, load_building
from executive.spatialdb.model import CorridorType, Place, PlaceError
from executive.traveltime import TravelGraph, TravelModel

log = structlog.get_logger()

CHARGE_BELOW = 0.3
#: Below this charge a robot hands a job it has not picked up yet over and goes to charge.
HAND_OVER_BELOW = 0.15
STUCK_S = 120.0
#: A robot whose layer III has been lost this long is taken out of service (s).
LOST_S = 60.0
#: The next robot is sent to a pickup place once the one before has its item on board and
#: is this far from the place (m).
PICKUP_CLEAR_M = 5.0
#: The label suffix of a robot's estimated path on the plots.
ESTIMATED = "(estimated)"
RETRY_DELAY_S = 120.0
BLOCK_S = 900.0
CAPACITY_KG = 200.0


@dataclass
class Release:
    """A job and the time the mission server learns of it."""

    at_s: float
    job: Job
    kind: str = "job"  # "job" or "visit" (a patrol checkpoint)


@dataclass
class Progress:
    """What the progress bar shows."""

    now_s: float
    start_s: float
    end_s: float
    done: int
    submitted: int
    robots: dict[str, str] = field(default_factory=dict)


# --------------------------------------------------------------------------- the jobs


def scenario_releases(
    scenario: Scenario, building: Building, *, catalog: Any = None
) -> list[Release]:
    """Every job of the scenario with its release time: JOBS.yaml files (known an hour
    before their pickup window opens), on-demand streams (Poisson arrivals from the seed),
    the schedule's missions (see :func:`schedule_releases`) and patrol rounds (one visit
    per checkpoint per round)."""
    out: list[Release] = []
    errors: list[ConfigError] = []
    for path in scenario.jobs:
        try:
            jobs = load_jobs(path)
        except (ConfigError, ConfigErrors) as error:
            errors.extend(error.errors if isinstance(error, ConfigErrors) else [error])
            continue
        for job in jobs:
            at = max(scenario.start_s, job.pickup_window_s[0] - 3600.0)
            out.append(Release(at, replace(job, source=job.source or "schedule")))
    if errors:
        raise ConfigErrors(errors)
    for stream in scenario.on_demand:
        rng = component_rng(scenario.seed, f"on_demand:{stream.name}")
        t = stream.from_s
        k = 0
        while True:
            t += float(rng.exponential(stream.every_s))
            if t >= stream.until_s:
                break
            k += 1
            to = stream.deliver_to[int(rng.integers(len(stream.deliver_to)))]
            job = Job(id=f"{stream.name}-{k}", pickup=stream.pickup, delivery=to,
                      pickup_window_s=(t, t + stream.window_s),
                      delivery_window_s=(t, t + stream.window_s), priority=stream.priority,
                      payload_kg=stream.payload_kg, source="web")
            out.append(Release(t, job))
    if scenario.schedule is not None:
        out.extend(schedule_releases(scenario, catalog=catalog))
    patrol = scenario.patrol
    if patrol is not None:
        first = patrol.start_s if patrol.start_s is not None else scenario.start_s
        for r in range(patrol.rounds):
            begin = first + r * patrol.every_s
            for k, checkpoint in enumerate(patrol.checkpoints):
                job = Job(id=f"patrol-{r + 1}-{k + 1}", pickup=checkpoint, delivery=checkpoint,
                          pickup_window_s=(begin, begin + patrol.every_s),
                          delivery_window_s=(begin, begin + patrol.every_s),
                          source="schedule")
                out.append(Release(begin, job, "visit"))
    ids = Counter(r.job.id for r in out)
    doubles = sorted(j for j, n in ids.items() if n > 1)
    if doubles:
        raise ConfigError(f"job ids used twice across the scenario's jobs: {', '.join(doubles)}",
                          path=scenario.path)
    out.sort(key=lambda r: (r.at_s, r.job.id))
    return out


def schedule_releases(scenario: Scenario, *, catalog: Any = None) -> list[Release]:
    """The jobs of a mission schedule (``missions/schedules/*.yaml``) on the simulated day.

    The simulated day is a Monday. An entry firing (``at``) between the scenario's start
    and end becomes, at each firing time ``t``:

    - for a mission with a ``place`` parameter and a ``list[place]`` parameter (the mail
      round: ``post_room`` and ``recipients``): one job per listed place, picked up at the
      first, pickup window ``[t, t + 1 h]``, delivery window ``[t, t + 2 h]``;
    - for a mission with only a ``list[place]`` parameter (the night patrol's
      ``waypoints``, with ``rounds``): one checkpoint visit per waypoint and round.

    On-demand entries come from the scenario's ``on_demand`` streams; other missions (the
    recharge) are left to the server's battery policy.
    """
    from executive.missions.loader import load_mission
    from executive.missions.registry import BehaviourRegistry
    from executive.missions.schedules import load_schedule

    assert scenario.schedule is not None
    registry = BehaviourRegistry.from_catalog(catalog) if catalog is not None else None
    schedule = load_schedule(scenario.schedule, registry=registry)
    out: list[Release] = []
    for entry in schedule.entries:
        if entry.on_demand or entry.at is None or 1 not in entry.at.weekdays:
            continue
        mission = load_mission(Path(scenario.schedule).parent / entry.mission,
                               registry=registry)
        values = {**mission.defaults(), **entry.parameters}
        places = [n for n, p in mission.parameters.items() if p.type == "place"]
        lists = [n for n, p in mission.parameters.items() if p.type == "list[place]"]
        for t in entry.at.times_of_day_s():
            if not scenario.start_s <= t < scenario.end_s or not lists:
                continue
            stamp = format_time(t)[:5].replace(":", "")
            targets = [str(x) for x in values.get(lists[0]) or []]
            if places:
                pickup = str(values[places[0]])
                for k, target in enumerate(targets):
                    job = Job(id=f"{mission.name}-{stamp}-{k + 1}", pickup=pickup,
                              delivery=target, pickup_window_s=(t, t + 3600.0),
                              delivery_window_s=(t, t + 7200.0), source="schedule")
                    out.append(Release(max(scenario.start_s, t - 3600.0), job))
            else:
                rounds = int(values.get("rounds") or 1)
                for r in range(rounds):
                    for k, target in enumerate(targets):
                        job = Job(id=f"{mission.name}-{stamp}-{r + 1}-{k + 1}", pickup=target,
                                  delivery=target, pickup_window_s=(t, t + 3600.0),
                                  delivery_window_s=(t, t + 3600.0), source="schedule")
                        out.append(Release(t, job, "visit"))
    return out


# --------------------------------------------------------------------------- the server


class MissionServer:
    """Dispatches jobs to robots through a scheduler plugin; never loses a job."""

    def __init__(
        self,
        *,
        building: Building,
        scheduler: Any,
        faults: FaultBook,
        blockages: Blockages,
        robot_places: Callable[[str], str],
        max_attempts: int = 4,
        charger: bool = True,
        out_of_order: Callable[[str, int], bool] | None = None,
        park: bool = True,
        robot_pose: Callable[[str], Any] | None = None,
    ) -> None:
        self.building = building
        self.robot_pose = robot_pose
        self.scheduler = scheduler
        self.faults = faults
        self.blockages = blockages
        self.robot_places = robot_places
        self.max_attempts = max_attempts
        self.charger = charger
        self.out_of_order = out_of_order
        self.book = JobBook()
        model = TravelModel(speed_mps=0.6)
        self.context = PlanningContext(building, TravelGraph(Topology.from_building(building),
                                                             model))
        self.kinds: dict[str, str] = {}
        self.attempts: Counter[str] = Counter()
        #: The robots a job has failed on: it goes to another robot while there is one.
        self.failed_on: dict[str, set[str]] = {}
        #: The robots alive at the latest dispatch.
        self.fleet: set[str] = set()
        self.retry_at: dict[str, float] = {}
        self.custody: dict[str, str] = {}  # job -> robot carrying its item
        self.delivered_at: dict[str, float] = {}
        self.visits: dict[str, list[float]] = {}
        self.incidents: list[dict[str, Any]] = []
        self.markers: list[dict[str, Any]] = []
        self.handovers = 0
        self.charge_tries: Counter[str] = Counter()
        self.charge_retry_at: dict[str, float] = {}
        self._places: dict[str, Place | None] = {}
        self._pickups: set[str] = set()
        #: Where idle robots wait (see :func:`parking_spots`) and who is parked where.
        self.parking = parking_spots(building) if park else []
        self.parked: dict[str, str] = {}
        #: Robots that must not get work (lost their pose); the simulation keeps it.
        self.out_of_service: set[str] = set()

    # ----------------------------------------------------------------- jobs

    def submit(self, release: Release, now_s: float) -> None:
        """Put a released job in the book (queued)."""
        self.book.submit(release.job, at_s=now_s)
        self.kinds[release.job.id] = release.kind

    def place(self, name: str) -> Place | None:
        """A place by name (cached; ``None`` if unknown)."""
        if name not in self._places:
            try:
                self._places[name] = self.building.find_place(name)
            except PlaceError:
                self._places[name] = None
        return self._places[name]

    def fail(self, job_id: str, reason: str, now_s: float, *, robot: str | None = None,
             near: tuple[int, float, float] | None = None) -> None:
        """Fail a job with ``reason``, blaming the faults around ``robot`` (at ``near``)."""
        blamed = self.faults.blame(robot, now_s, near=near, text=reason) if robot else []
        if blamed:
            reason = f"{reason} (faults: {', '.join(r.id for r in blamed)})"
        self.book.transition(job_id, JobState.FAILED, at_s=now_s, reason=reason)
        for record in blamed:
            self.faults.fail_job(record, job_id, reason)
        log.warning("job_failed", layer="simulation", job=job_id, reason=reason)

    def _requeue(self, job_id: str, now_s: float, why: str, *, delay_s: float = 0.0) -> None:
        """Put a job back in the queue; it may be dispatched again after ``delay_s``."""
        job = self.book.get(job_id)
        if job.state is JobState.PICKED_UP:
            self.book.transition(job_id, JobState.ASSIGNED, at_s=now_s, reason=why)
        if self.book.get(job_id).state is JobState.ASSIGNED:
            self.book.transition(job_id, JobState.QUEUED, at_s=now_s, reason=why)
        if delay_s > 0:
            self.retry_at[job_id] = now_s + delay_s

    # ----------------------------------------------------------------- dispatch

    def dispatch(self, now_s: float, agents: Sequence[Any]) -> int:
        """Start tasks on the free robots; return how many were started. Robots left with
        nothing to do go to a parking spot out of the way."""
        started = self._dispatch(now_s, agents)
        self._park_idle(now_s, agents)
        return started

    def _park_idle(self, now_s: float, agents: Sequence[Any]) -> None:
        """Send every idle robot standing in the way to the nearest free parking spot of its
        floor (a robot at the charger stays there)."""
        for agent in agents:
            task = agent.task if agent.busy else None
            if task is not None and task.kind != "park":
                self.parked.pop(agent.name, None)
        if not self.parking:
            return
        taken = set(self.parked.values())
        for agent in agents:
            if (not agent.alive or agent.busy or agent.name in self.parked
                    or agent.name in self.out_of_service):
                continue
            pose = self.robot_pose(agent.name) if self.robot_pose is not None else None
            if pose is None or self.robot_places(agent.name) == "<charger>":
                continue
            free = [p for p in self.parking if p.floor == pose.floor and p.name not in taken]
            if not free:
                continue
            spot = min(free, key=lambda p: math.hypot(p.x_m - pose.x_m, p.y_m - pose.y_m))
            self.parked[agent.name] = spot.name
            taken.add(spot.name)
            if math.hypot(spot.x_m - pose.x_m, spot.y_m - pose.y_m) < 0.5:
                continue  # already there
            place = Place(name=spot.name, corridor=spot.corridor, along_m=spot.along_m,
                          floor=spot.floor)
            agent.start(Task("park", None, None, place, lateral_m=spot.lateral_m), now_s)
            log.info("robot_parking", layer="simulation", robot=agent.name, spot=spot.name)

    def _dispatch(self, now_s: float, agents: Sequence[Any]) -> int:
        started = 0
        self.fleet = {a.name for a in agents if a.alive and a.name not in self.out_of_service}
        # a robot on its way to a parking spot is free for work
        free = [a for a in agents if a.alive and a.name not in self.out_of_service and (
            not a.busy or (a.task is not None and a.task.kind == "park"))]
        # A robot carrying an item delivers it first (custody stays with it).
        for agent in list(free):
            carried = [j for j, r in self.custody.items() if r == agent.name]
            if carried and self.retry_at.get(carried[0], 0.0) > now_s:
                free.remove(agent)  # it waits with the item until its retry time
                continue
            if carried:
                job = self.book.get(carried[0])
                agent.start(Task("deliver", job.id, None, self.place(job.delivery)), now_s)
                free.remove(agent)
                started += 1
        for agent in list(free):
            if (self.charger and agent.battery < CHARGE_BELOW
                    and self.charge_retry_at.get(agent.name, 0.0) <= now_s
                    and self.charge_tries[agent.name] < self.max_attempts):
                agent.start(Task("charge"), now_s)
                log.info("robot_unavailable", layer="simulation", robot=agent.name,
                         why="charging", battery=round(agent.battery, 3))
                free.remove(agent)
                started += 1
        if self.charger:  # too weak to take a job: it waits for its next charge attempt
            free = [a for a in free if a.battery >= HAND_OVER_BELOW]
        queued = [j for j in self.book.jobs(JobState.QUEUED)
                  if self.retry_at.get(j.id, 0.0) <= now_s]
        if not free or not queued:
            return started
        free_names = {a.name for a in free}
        # A job that failed on a robot waits for another one while another is alive (the
        # failure may be that robot's: a stuck base, a lost pose).
        queued = [j for j in queued
                  if not self.failed_on.get(j.id)
                  or free_names - self.failed_on[j.id]
                  or not (self.fleet - self.failed_on[j.id])]
        if not queued:
            return started
        robots = [RobotSpec(name=a.name, start=self.robot_places(a.name),
                            available_from_s=now_s, battery=max(a.battery, 0.0),
                            drain_per_s=1.0 / 28800.0, capacity_kg=CAPACITY_KG, slots=1)
                  for a in free]
        try:
            schedule, refused = self._schedule(queued, robots, now_s)
        except PlanningError as error:
            log.warning("dispatch_failed", layer="simulation", reason=str(error))
            return started
        for job_id, reason in refused:
            self.fail(job_id, reason, now_s)
        by_name = {a.name: a for a in free}
        taken: set[str] = set()
        # One robot at a time on its way to a pickup place (the post room, the kitchen):
        # the next one is sent when the item is on board and the robot has driven
        # PICKUP_CLEAR_M away, so they do not queue in the corridor in front of the door,
        # blocking each other (a robot turning round there after the pickup among them).
        self._pickups = {self.book.get(a.task.job).pickup for a in agents
                         if a.busy and a.task is not None and a.task.kind == "job"
                         and a.task.job is not None
                         and (not a.picked or self._near(a, a.task.pickup, PICKUP_CLEAR_M))}
        for robot, stops in sorted(schedule.stops.items()):
            agent = by_name.get(robot)
            if agent is not None and self._start_first(agent, stops, taken, now_s):
                del by_name[robot]
                started += 1
        # A robot left without a job (its first one had failed on it): schedule it alone
        # on the jobs it may take.
        for name, agent in sorted(by_name.items()):
            mine = [j for j in queued if j.id not in taken and self._may_take(j.id, name)]
            if not mine:
                continue
            spec = [r for r in robots if r.name == name]
            try:
                alone, _ = self._schedule(mine, spec, now_s)
            except PlanningError:
                continue
            if self._start_first(agent, alone.stops.get(name, []), taken, now_s):
                started += 1
        return started

    def _start_first(self, agent: Any, stops: Sequence[Any], taken: set[str],
                     now_s: float) -> bool:
        """Start the first pickup of ``stops`` that ``agent`` may take; True if one."""
        first = next((s for s in stops if s.job is not None and s.kind == "pickup"
                      and s.job not in taken and self._may_take(s.job, agent.name)
                      and self.book.get(s.job).pickup not in self._pickups), None)
        if first is None:
            return False
        job = self.book.get(first.job)
        if job.state is not JobState.QUEUED:
            return False
        taken.add(job.id)
        self.parked.pop(agent.name, None)
        if self.kinds.get(job.id, "job") != "visit":
            self._pickups.add(job.pickup)
        self.book.transition(job.id, JobState.ASSIGNED, at_s=now_s, robot=agent.name)
        kind = self.kinds.get(job.id, "job")
        if kind == "visit":
            agent.start(Task("visit", job.id, None, self.place(job.delivery)), now_s)
        else:
            agent.start(Task("job", job.id, self.place(job.pickup),
                             self.place(job.delivery)), now_s)
        return True

    def _near(self, agent: Any, place: Place | None, distance_m: float) -> bool:
        """``agent`` is within ``distance_m`` of ``place`` by its own pose estimate (what a
        fleet server hears from a robot; an agent without one: its simulated pose)."""
        if place is None or not self.building.has_corridor(place.corridor):
            return False
        state = getattr(agent.context, "state", None)
        pose = state.pose if state is not None else agent.robot.pose
        floor = state.floor if state is not None else agent.robot.pose.floor
        corridor = self.building.corridor(place.corridor)
        if pose is None or floor != self.building.level_of(corridor):
            return False
        x, y = corridor.to_global(place.along_m, 0.0)
        return math.hypot(pose.x_m - x, pose.y_m - y) < distance_m

    def _may_take(self, job_id: str, robot: str) -> bool:
        """Whether ``robot`` may take ``job_id``: not after failing it while another robot
        of the fleet has not."""
        tried = self.failed_on.get(job_id)
        return not tried or robot not in tried or not (self.fleet - tried)

    def _schedule(self, queued: list[Job], robots: list[RobotSpec], now_s: float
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
        schedule = self.scheduler.schedule(queued, robots, context=problem)
        return schedule, refused

    # ----------------------------------------------------------------- events

    def handle(self, event: AgentEvent, agent: Any, now_s: float, where: dict[str, Any]) -> None:
        """Apply what a robot reported."""
        job_id = event.job
        if event.kind == "picked_up" and job_id is not None:
            self.book.transition(job_id, JobState.PICKED_UP, at_s=now_s, robot=event.robot)
            self.custody[job_id] = event.robot
            self.markers.append(dict(where, label=job_id, kind="pickup"))
        elif event.kind in ("delivered", "visited") and job_id is not None:
            job = self.book.get(job_id)
            if job.state is not JobState.PICKED_UP:
                self.book.transition(job_id, JobState.PICKED_UP, at_s=now_s, robot=event.robot)
            self.book.transition(job_id, JobState.DELIVERED, at_s=now_s, robot=event.robot)
            self.custody.pop(job_id, None)
            self.delivered_at[job_id] = now_s
            if event.kind == "visited":
                self.visits.setdefault(job.delivery, []).append(now_s)
            self.markers.append(dict(where, label=job_id, kind="delivery"))
            self._recovered_by(event.robot, now_s)
        elif event.kind == "charged":
            self.charge_tries[event.robot] = 0
        elif event.kind == "incident":
            self._incident(event, where, now_s)
        elif event.kind == "failed":
            self._failed(event, now_s, _near(where))
        elif event.kind == "dead":
            self.robot_lost(event.robot, event.reason or "robot dead", now_s, near=_near(where))

    def _incident(self, event: AgentEvent, where: dict[str, Any], now_s: float) -> None:
        record = dict(where, time=format_time(now_s), t_s=round(now_s, 3), robot=event.robot,
                      what=event.reason or "incident")
        data = event.data or {}
        if "door" in data and data["door"] is not None:
            door = int(data["door"])
            record["door"] = door
            if self.out_of_order is None or self.out_of_order("door", door):
                self.blockages.block_door(door, now_s + BLOCK_S)
            for fault in self.faults.active(now_s):
                if fault.target == f"door {door}":
                    self.faults.note(fault, f"robots rerouted around door {door}")
        if "elevator" in data and data["elevator"] is not None:
            elevator = int(data["elevator"])
            record["elevator"] = elevator
            if self.out_of_order is None or self.out_of_order("elevator", elevator):
                self.blockages.block_corridor(elevator, now_s + BLOCK_S)
            for fault in self.faults.active(now_s):
                if fault.target == f"elevator {elevator}":
                    self.faults.note(fault, "robots took another elevator")
        self.incidents.append(record)
        self.markers.append({k: where[k] for k in ("level", "x_m", "y_m")}
                            | {"label": record["what"], "kind": "incident"})

    def _recovered_by(self, robot: str, now_s: float) -> None:
        """A job finished while faults touched its robot: they were worked around."""
        for fault in self.faults.blame(robot, now_s):
            if fault.kind in ("scanner_silent", "scanner_noisy", "battery_drained"):
                self.faults.note(fault, f"{robot} carried on")

    def _failed(self, event: AgentEvent, now_s: float,
                near: tuple[int, float, float] | None = None) -> None:
        job_id, robot = event.job, event.robot
        reason = event.reason or "mission failed"
        if (event.data or {}).get("task") == "park":
            return  # it waits where it is; the next dispatch may send it again
        if job_id is None:  # a charge task
            self.charge_tries[robot] += 1
            self.charge_retry_at[robot] = now_s + RETRY_DELAY_S
            return
        self.attempts[job_id] += 1
        self.failed_on.setdefault(job_id, set()).add(robot)
        job = self.book.get(job_id)
        if job.state in (JobState.DELIVERED, JobState.FAILED):
            return
        carrying = self.custody.get(job_id) == robot
        for fault in self.faults.blame(robot, now_s, near=near, text=reason):
            self.faults.note(fault, "retried" if self.attempts[job_id] < self.max_attempts
                             else "gave up")
        if self.attempts[job_id] >= self.max_attempts:
            self.custody.pop(job_id, None)
            self.fail(job_id, f"job {job_id}: {reason} after {self.attempts[job_id]} attempts",
                      now_s, robot=robot, near=near)
            return
        if carrying:  # the robot keeps the item and tries the delivery again later
            self.retry_at[job_id] = now_s + RETRY_DELAY_S * self.attempts[job_id]
            return
        self._requeue(job_id, now_s, f"retry after: {reason}",
                      delay_s=RETRY_DELAY_S * self.attempts[job_id])

    def hand_over(self, job_id: str, robot: str, why: str, now_s: float) -> None:
        """``robot`` gives a job it has not picked up back (it must charge): another robot
        takes it; this is not a failed attempt."""
        self._requeue(job_id, now_s, f"handed over: {robot} {why}")
        self.handovers += 1
        log.info("job_handed_over", layer="simulation", job=job_id, robot=robot, why=why)
        for fault in self.faults.blame(robot, now_s):
            if fault.kind in ("battery_drained", "scanner_silent", "scanner_noisy"):
                self.faults.note(fault, f"hand-over: {robot}'s job went to another robot")

    def robot_lost(self, robot: str, why: str, now_s: float, *,
                   near: tuple[int, float, float] | None = None) -> None:
        """``robot`` stopped for good: hand its jobs over, fail what it carries."""
        for job in self.book.jobs():
            if job.robot != robot or job.state not in (JobState.ASSIGNED, JobState.PICKED_UP):
                continue
            if self.custody.get(job.id) == robot:
                self.custody.pop(job.id)
                self.fail(job.id, f"job {job.id}: {robot} stopped ({why}) at "
                          f"{format_time(now_s)} with the item on board", now_s, robot=robot,
                          near=near)
            else:
                self._requeue(job.id, now_s, f"handed over: {robot} stopped ({why})")
                self.handovers += 1
                for fault in self.faults.blame(robot, now_s, near=near):
                    if fault.kind in ("robot_dies", "battery_drained"):
                        self.faults.note(fault, f"hand-over: {robot}'s jobs went to the others")
        for fault in self.faults.blame(robot, now_s, near=near):
            if fault.kind in ("robot_dies", "battery_drained"):
                self.faults.note(fault, "another robot took over")

    # ----------------------------------------------------------------- accounting

    def counts(self) -> dict[str, int]:
        """The report's ``jobs`` block."""
        jobs = self.book.jobs()
        delivered = [j for j in jobs if j.state is JobState.DELIVERED]
        late = sum(1 for j in delivered if self.delivered_at.get(j.id, 0.0)
                   > j.delivery_window_s[1] + 1e-6)
        failed = sum(1 for j in jobs if j.state is JobState.FAILED)
        pending = sum(1 for j in jobs if j.state in (JobState.QUEUED, JobState.ASSIGNED,
                                                     JobState.PICKED_UP))
        return {"submitted": len(jobs), "delivered": len(delivered), "late": late,
                "failed": failed, "pending": pending}


# --------------------------------------------------------------------------- the run


AgentFactory = Callable[..., Any]


def executive_agent_factory() -> AgentFactory:
    """The default agent: :class:`~executive.simulation.agents.ExecutiveAgent`."""
    try:
        import executive.cycle  # noqa: F401
    except ImportError as error:
        raise NotBuiltError(f"the executive cycle is not built yet ({error})") from None
    from executive.simulation.agents import ExecutiveAgent

    return ExecutiveAgent


class Simulation:
    """One run of a scenario (see the module docstring)."""

    def __init__(
        self,
        scenario: Scenario,
        *,
        catalog: Any = None,
        agent_factory: AgentFactory | None = None,
        speed: float | None = None,
        beams: int = 181,
        clock: SimClock | None = None,
    ) -> None:
        if catalog is None:
            from executive.pluginmanager import load_catalog

            catalog = load_catalog()
        self.scenario = scenario
        self.catalog = catalog
        self.building = load_building(scenario.building)
        check_targets(scenario, self.building)
        self.releases = scenario_releases(scenario, self.building, catalog=catalog)
        self.clock = clock or SimClock(start_s=scenario.start_s, speed=speed)
        spec = scenario.robots
        try:
            poses = robot_poses(self.building, spec.names, spec.starts)
        except (PlaceError, ValueError) as error:
            raise ConfigError(f"robot start: {error}", **scenario.where("robots")) from None
        self.world = World(
            building=self.building,
            robots={n: (poses[n], b) for n, b in zip(spec.names, spec.batteries, strict=True)},
            seed=scenario.seed, catalog=catalog, people_per_floor=scenario.people_per_floor,
            beams=beams)
        self.faults = FaultBook()
        self.injector = FaultInjector(scenario.faults, self.world, self.faults)
        self.blockages = Blockages()
        if scenario.scheduler not in catalog.registry("job_scheduler"):
            known = ", ".join(catalog.registry("job_scheduler").names()) or "none"
            raise ConfigError(f"unknown scheduler {scenario.scheduler!r}; known: {known}",
                              **scenario.where("scheduler"))
        scheduler = catalog.get("job_scheduler", scenario.scheduler)()
        self.server = MissionServer(building=self.building, scheduler=scheduler,
                                    faults=self.faults, blockages=self.blockages,
                                    robot_places=self._robot_place,
                                    charger=self.world.charger is not None,
                                    out_of_order=self._out_of_order,
                                    robot_pose=lambda name: self.world.robots[name].pose)
        factory = agent_factory or executive_agent_factory()
        self.agents = [factory(name=n, world=self.world, clock=self.clock, catalog=catalog,
                               blockages=self.blockages) for n in spec.names]
        self.dt_s = 1.0 / scenario.scan_rate_hz
        self._office_doors = _office_doors(self.building)
        self._progress_at: dict[str, tuple[float, float, float]] = {}
        self._lost_since: dict[str, float] = {}
        self.wall_seconds = 0.0

    # ----------------------------------------------------------------- helpers

    def _robot_place(self, name: str) -> str:
        """Where a robot reports it is, as a place name the planners know."""
        robot = self.world.robots[name]
        pose = robot.pose
        charger = self.world.charger
        if charger is not None and pose.floor == charger.floor and math.hypot(
                pose.x_m - charger.x_m, pose.y_m - charger.y_m) < 2.0:
            return "<charger>"
        entry = self._office_doors.get(pose.floor)
        if entry is None or not entry[1]:
            return "<charger>"
        _, names, xy = entry
        d = np.hypot(xy[:, 0] - pose.x_m, xy[:, 1] - pose.y_m)
        return str(names[int(np.argmin(d))])

    def _out_of_order(self, kind: str, number: int) -> bool:
        """What the building's device network reports: a jammed door, a broken car."""
        if kind == "door":
            door = self.world.doors.get(number)
            return door is not None and door.bus_state() == "jammed"
        car = self.world.elevators.get(number)
        return car is not None and not car.working

    def _where(self, name: str) -> dict[str, Any]:
        pose = self.world.robots[name].pose
        place = self.world.robots[name].place
        out: dict[str, Any] = {"level": pose.floor, "x_m": round(pose.x_m, 3),
                               "y_m": round(pose.y_m, 3)}
        if place is not None:
            out["corridor"] = place[0]
            out["along_m"] = round(place[1], 2)
        return out

    def progress(self) -> Progress:
        """The state of the run for a progress bar."""
        counts = self.server.counts()
        states = {}
        for a in self.agents:
            if not a.alive:
                states[a.name] = "down"
            elif a.busy:
                states[a.name] = a.task.kind if a.task else "busy"
            else:
                states[a.name] = "idle"
        return Progress(self.clock.now_s(), self.scenario.start_s, self.scenario.end_s,
                        counts["delivered"] + counts["failed"], counts["submitted"], states)

    def _watchdog(self, now_s: float) -> bool:
        """Every 10 s: hand over jobs of robots running out of power, abort missions that
        make no progress. True if a robot was stopped (the server should dispatch)."""
        stopped = False
        for agent in self.agents:
            state = getattr(getattr(agent, "context", None), "state", None)
            lost = bool(getattr(state, "lost", False)) and agent.alive
            since = self._lost_since.setdefault(agent.name, now_s) if lost else None
            if not lost:
                self._lost_since.pop(agent.name, None)
                if agent.name in self.server.out_of_service:
                    self.server.out_of_service.discard(agent.name)
                    log.info("robot_back_in_service", layer="simulation", robot=agent.name)
            elif (since is not None and now_s - since >= LOST_S
                  and agent.name not in self.server.out_of_service):
                # a robot that does not know where it is must not carry jobs around: it
                # stops and waits for help (or for its localizer to find the pose again)
                self.server.out_of_service.add(agent.name)
                log.warning("robot_out_of_service", layer="simulation", robot=agent.name,
                            why="localization lost")
                self.server.incidents.append(dict(self._where(agent.name),
                                                  time=format_time(now_s), t_s=round(now_s, 3),
                                                  robot=agent.name,
                                                  what="pose lost: out of service"))
                if agent.busy:
                    agent.abort("localization lost", now_s)
                    for event in agent.drain():
                        self.server.handle(event, agent, now_s, self._where(agent.name))
                stopped = True
                continue
            if not agent.busy or not agent.alive:
                self._progress_at.pop(agent.name, None)
                continue
            task = agent.task
            if (task is not None and task.kind == "job" and not getattr(agent, "picked", True)
                    and agent.battery < HAND_OVER_BELOW and self.world.charger is not None):
                agent.abort("battery low", now_s)
                for event in agent.drain():
                    if event.kind == "failed" and event.job is not None:
                        self.server.hand_over(event.job, agent.name, "must charge", now_s)
                    else:
                        self.server.handle(event, agent, now_s, self._where(agent.name))
                self._progress_at.pop(agent.name, None)
                stopped = True
                continue
            robot = self.world.robots[agent.name]
            pose = robot.pose
            mark = self._progress_at.get(agent.name)
            waiting = robot.riding is not None or robot.docked or bool(
                getattr(getattr(agent, "context", None), "display", ""))
            if mark is None or waiting or math.hypot(pose.x_m - mark[1], pose.y_m - mark[2]) > 0.5:
                self._progress_at[agent.name] = (now_s, pose.x_m, pose.y_m)
            elif now_s - mark[0] >= STUCK_S:
                where = robot.place
                spot = f"corridor {where[0]} at {where[1]:.1f} m" if where else "outside corridors"
                agent.abort(f"no progress for {STUCK_S:.0f} s ({spot})", now_s)
                self._progress_at.pop(agent.name, None)
                stopped = True
                for event in agent.drain():
                    self.server.handle(event, agent, now_s, self._where(agent.name))
        return stopped

    # ----------------------------------------------------------------- the loop

    def run(self, *, progress: Callable[[Progress], None] | None = None,
            progress_every_s: float = 60.0) -> dict[str, Any]:
        """Run to the scenario's end; return the report (without ``wall_seconds`` files)."""
        wall_start = time.perf_counter()
        clock, world, server = self.clock, self.world, self.server
        end = self.scenario.end_s
        pending = list(self.releases)
        next_progress = clock.now_s()
        next_watch = clock.now_s() + 10.0
        log.info("simulation_started", layer="simulation", scenario=self.scenario.name,
                 seed=self.scenario.seed, robots=len(self.agents), jobs=len(pending),
                 faults=len(self.scenario.faults))
        dispatch_due = True
        while clock.now_s() < end - 1e-9:
            now = clock.now_s()
            if self.injector.next_time_s() <= now:
                for record in self.injector.step(now):
                    if record.kind == "robot_dies":
                        dispatch_due = True
                dispatch_due = True
            while pending and pending[0].at_s <= now:
                server.submit(pending.pop(0), now)
                dispatch_due = True
            if (dispatch_due or any(t <= now for t in server.retry_at.values())
                    or any(t <= now for t in server.charge_retry_at.values())):
                server.dispatch(now, self.agents)
                server.retry_at = {j: t for j, t in server.retry_at.items() if t > now}
                server.charge_retry_at = {r: t for r, t in server.charge_retry_at.items()
                                          if t > now}
                dispatch_due = False
            for agent in self.agents:
                if agent.busy or not agent.alive:
                    events = agent.step(now, self.dt_s)
                    for event in events:
                        server.handle(event, agent, now, self._where(agent.name))
                        dispatch_due = True
            if now >= next_watch:
                dispatch_due = self._watchdog(now) or dispatch_due
                next_watch = now + 10.0
            if progress is not None and now >= next_progress:
                progress(self.progress())
                next_progress = now + progress_every_s
            if not dispatch_due and not any(a.busy for a in self.agents):
                target = min([end, self.injector.next_time_s(),
                              pending[0].at_s if pending else math.inf,
                              *server.retry_at.values(),
                              *server.charge_retry_at.values()])
                target = max(target, now + self.dt_s)
                self._jump(now, min(target, end))
                continue
            world.step(now + self.dt_s, self.dt_s)
            clock.advance(self.dt_s)
        self.faults.finish(clock.now_s())
        self.wall_seconds = time.perf_counter() - wall_start
        if progress is not None:
            progress(self.progress())
        log.info("simulation_finished", layer="simulation", scenario=self.scenario.name,
                 **server.counts())
        return self.report()

    def _jump(self, now_s: float, to_s: float) -> None:
        """Nobody has anything to do: let the world run on in coarse steps to ``to_s``."""
        t = now_s
        while t < to_s - 1e-9:
            dt = min(30.0, to_s - t)
            self.world.step(t + dt, dt)
            self.clock.advance(dt)
            t += dt

    # ----------------------------------------------------------------- the report

    def markers(self) -> list[dict[str, Any]]:
        """Plot markers: pickups, deliveries, incidents and collisions."""
        out = list(self.server.markers)
        for _t, _robot, floor, x, y, _place in self.world.collision_log:
            out.append({"level": floor, "x_m": x, "y_m": y, "label": "collision",
                        "kind": "incident"})
        return out

    def report(self) -> dict[str, Any]:
        """The report (see :mod:`executive.simulation.report`)."""
        server, world = self.server, self.world
        failed = [{"job": j.id, "reason": j.reason or "failed"}
                  for j in server.book.jobs(JobState.FAILED)]
        pending = [{"job": j.id, "state": str(j.state), "robot": j.robot}
                   for j in server.book.jobs()
                   if j.state in (JobState.QUEUED, JobState.ASSIGNED, JobState.PICKED_UP)]
        faults = self.faults.counts()
        collisions = sum(r.collisions for r in world.robots.values())
        incidents = list(server.incidents)
        for t, robot, floor, x, y, place in world.collision_log:
            record = {"level": floor, "x_m": round(x, 3), "y_m": round(y, 3),
                      "time": format_time(t), "t_s": round(t, 3), "robot": robot,
                      "what": "collision with a wall"}
            if place is not None:
                record["corridor"], record["along_m"] = place[0], round(place[1], 2)
            incidents.append(record)
        incidents.sort(key=lambda i: (i["t_s"], i["robot"]))
        sim_s = self.clock.now_s() - self.scenario.start_s
        report: dict[str, Any] = {
            "scenario": self.scenario.name,
            "seed": self.scenario.seed,
            "building": world.building.name or self.scenario.building.name,
            "start": format_time(self.scenario.start_s),
            "end": format_time(self.clock.now_s()),
            "jobs": server.counts(),
            "failed_reasons": failed,
            "pending_jobs": pending,
            "faults": {"injected": faults["injected"], "recovered": faults["recovered"],
                       "failed": faults["failed"]},
            "fault_records": [r.to_json() for r in self.faults.records],
            "distance_m": round(world.distance_m(), 2),
            "elevator_rides": world.elevator_rides(),
            "door_passages": world.door_passages,
            "charges": world.charger.charges if world.charger is not None else 0,
            "handovers": server.handovers,
            "collisions": collisions,
            "incidents": len(incidents),
            "incident_list": incidents,
            "robots": {
                r.name: {"distance_m": round(r.drive.distance_m, 2),
                         "battery": round(float(r.battery.charge), 3),
                         "alive": bool(r.alive), "collisions": r.collisions}
                for r in world.robots.values()
            },
            "cycles": int(sum(getattr(a, "cycles", 0) for a in self.agents)),
            **pose_error_figures(self.agents),
            "sim_seconds": round(sim_s, 3),
            "wall_seconds": round(self.wall_seconds, 3),
            "realtime_factor": round(sim_s / self.wall_seconds, 1) if self.wall_seconds else None,
        }
        visits = [r.job.delivery for r in self.releases if r.kind == "visit"]
        if visits:
            report["patrol"] = patrol_audit(self.scenario, server, incidents,
                                            checkpoints=list(dict.fromkeys(visits)))
        return report


@dataclass(frozen=True)
class ParkingSpot:
    """Where an idle robot waits out of the way: in a hall, beside its wall."""

    name: str
    corridor: int
    along_m: float
    lateral_m: float
    floor: int
    x_m: float
    y_m: float


#: A parking spot keeps this far (m) from the hall's ends (where corridors open into it: a
#: robot turning in or out needs the room) and its side wall (the robot's centre).
PARK_END_M = 1.5
PARK_WALL_M = 0.55
#: ... and this far along from any branch opening in that wall (an elevator, a corridor),
#: and from the charger.
PARK_CLEAR_M = 1.4


def parking_spots(building: Building) -> list[ParkingSpot]:
    """The parking spots of a building: in every hall or junction at least 3 m wide, one at
    each end beside each side wall, unless a branch (an elevator door, a corridor) opens in
    that wall or the charger stands within :data:`PARK_CLEAR_M` of it."""
    spots = []
    for c in building.corridors:
        if c.is_elevator or c.type == CorridorType.OFFICE or c.width_m < 3.0:
            continue
        level = building.level_of(c)
        lateral = c.width_m / 2.0 - PARK_WALL_M
        chargers = [e.centre_m for _side, e in c.elements() if e.is_charger]
        end_m = min(PARK_END_M, c.length_m / 4.0)
        for end, along in enumerate((end_m, c.length_m - end_m)):
            for sign, side in ((-1.0, "R"), (1.0, "L")):
                if any(abs(b[0] - along) < PARK_CLEAR_M and b[1] * sign > 0.5
                       for b in c.branch_points):
                    continue
                if sign < 0 and any(abs(a - along) < PARK_CLEAR_M for a in chargers):
                    continue
                x, y = c.to_global(along, sign * lateral)
                spots.append(ParkingSpot(f"parking {c.number}{side}{end}",
                                         c.number, along, sign * lateral, level, x, y))
    return spots


def pose_error_figures(agents: Any) -> dict[str, float | None]:
    """``pose_err_p95_m`` / ``pose_err_max_m`` and ``heading_err_p95_deg`` /
    ``heading_err_max_deg`` over every localized cycle of every robot.

    ``None`` when no robot ran with a layer III localizer (the dead-reckoning matcher).
    """
    errors = [e for a in agents for e in getattr(a, "pose_errors_m", ())]
    headings = np.degrees(np.abs([e for a in agents for e in getattr(a, "heading_errors_rad",
                                                                        ())]))
    if not errors:
        return {"pose_err_p95_m": None, "pose_err_max_m": None, "heading_err_p95_deg": None,
                "heading_err_max_deg": None}
    return {
        "pose_err_p95_m": round(float(np.percentile(errors, 95)), 4),
        "pose_err_max_m": round(float(max(errors)), 4),
        "heading_err_p95_deg": round(float(np.percentile(headings, 95)), 3)
        if len(headings) else None,
        "heading_err_max_deg": round(float(headings.max()), 3) if len(headings) else None,
    }


def _near(where: dict[str, Any]) -> tuple[int, float, float] | None:
    """``(floor, x_m, y_m)`` of a robot position record."""
    if "level" not in where:
        return None
    return (int(where["level"]), float(where["x_m"]), float(where["y_m"]))


def patrol_audit(scenario: Scenario, server: MissionServer, incidents: list[dict[str, Any]],
                 *, checkpoints: Sequence[str]) -> dict[str, Any]:
    """Every checkpoint with its visit times and longest gap; every incident's place and time.

    The longest gap counts from the patrol's start to the first visit, between visits, and
    from the last visit to the end of the run (a checkpoint never visited has the whole
    run as its gap).
    """
    patrol = scenario.patrol
    start = patrol.start_s if patrol is not None and patrol.start_s is not None \
        else scenario.start_s
    end = scenario.end_s
    rows = []
    for name in checkpoints:
        visits = sorted(server.visits.get(name, []))
        marks = [start, *visits, end]
        gap = max(b - a for a, b in zip(marks, marks[1:], strict=False))
        rows.append({"checkpoint": name, "visits": [format_time(t) for t in visits],
                     "visit_count": len(visits), "longest_gap_s": round(gap, 1),
                     "longest_gap": format_time(gap)})
    return {"checkpoints": rows,
            "incidents": [{"time": i["time"], "robot": i["robot"], "what": i["what"],
                           "level": i["level"], "x_m": i["x_m"], "y_m": i["y_m"],
                           **({"corridor": i["corridor"]} if "corridor" in i else {})}
                          for i in incidents]}


def _office_doors(building: Building) -> dict[int, tuple[int, list[str], np.ndarray]]:
    """Per level: the room designators and the global positions of their doors."""
    rows: dict[int, list[tuple[str, float, float]]] = {}
    for designator, (corridor, office) in building.offices_by_designator.items():
        place = building.place_of_office(corridor, office, name=designator)
        x, y = corridor.to_global(place.along_m, 0.0)
        rows.setdefault(place.floor, []).append((designator, x, y))
    return {level: (level, [r[0] for r in items], np.array([(r[1], r[2]) for r in items]))
            for level, items in rows.items()}


def check_targets(scenario: Scenario, building: Building) -> None:
    """Faults must name elevators, doors and corridors of the building (FILE:LINE errors)."""
    errors = []
    doors = {e.door_number for c in building.corridors for _, e in c.elements()
             if e.is_automatic_door and not e.is_elevator_door and e.door_number is not None}
    elevators = {c.number for c in building.elevators}
    for fault in scenario.faults:
        p = fault.params
        problem = None
        if "elevator" in p and p["elevator"] not in elevators:
            problem = (f"fault {fault.kind}: no elevator {p['elevator']} in the building "
                       f"(elevators: {', '.join(map(str, sorted(elevators))) or 'none'})")
        elif "door" in p and p["door"] not in doors:
            problem = f"fault {fault.kind}: no automatic door {p['door']} in the building"
        elif "corridor" in p and not building.has_corridor(p["corridor"]):
            problem = f"fault {fault.kind}: no corridor {p['corridor']} in the building"
        if problem:
            errors.append(ConfigError(problem, path=scenario.path, line=fault.line, column=3))
    if charger_place_of(building) is None and "charger" in scenario.robots.starts:
        errors.append(ConfigError("robots start at the charger but the building has none",
                                  **scenario.where("robots")))
    if errors:
        raise ConfigErrors(errors)


def run_simulation(
    scenario: Scenario,
    *,
    out_dir: str | Path,
    seed: int | None = None,
    speed: float | None = None,
    catalog: Any = None,
    agent_factory: AgentFactory | None = None,
    progress: Callable[[Progress], None] | None = None,
    plots: bool = True,
) -> tuple[dict[str, Any], Path]:
    """Run ``scenario`` (with ``seed`` if given) and write the run folder ``out_dir``.

    Writes ``events.jsonl`` (every structlog event of the run, stamped with simulated
    time), the plots (``plots/``, ``gnuplot/``, ``vrml/``) and ``report.json``; returns
    the report and the report's path.
    """
    from executive.simulation.report import EventLog, write_plots, write_report

    if seed is not None:
        scenario = scenario.with_seed(seed)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    clock = SimClock(start_s=scenario.start_s, speed=speed)
    with EventLog(out / "events.jsonl", clock):
        sim = Simulation(scenario, catalog=catalog, agent_factory=agent_factory, speed=speed,
                         clock=clock)
        report = sim.run(progress=progress)
    files = ["events.jsonl"]
    if plots:
        paths = {n: r.path for n, r in sim.world.robots.items()}
        for agent in sim.agents:  # layer III's idea of the way, beside the truth
            estimated = getattr(agent, "estimated_path", None)
            if estimated:
                paths[f"{agent.name} {ESTIMATED}"] = estimated
        written = write_plots(sim.building, out, paths=paths,
                              markers=sim.markers(), catalog=sim.catalog)
        files += [str(p.relative_to(out)) for p in written]
    report["files"] = ["report.json", *files]
    path = write_report(out / "report.json", report)
    return report, path

"""``shortest-remain``: the paper's O(n log n) approximation of the PDPTW over several robots.

n = 2 x jobs events (a pickup and a delivery each). Jobs enter, in order of their pickup
window (a sorted release list, O(n log n)), per-place heaps ordered by delivery deadline;
robots wait in a heap ordered by the time they are free. The robot free first decides its
next stop: among the head job of every pickup place (one vectorised step over the places,
a building constant) and, when it carries items, their deliveries, it takes the one with
the *shortest remain*: the time until that job would be finished (drive, wait for the
window, hand over), plus a penalty for lateness, a bonus for priority and urgency. Each
decision costs O(log n) heap work, so the whole schedule is O(n log n).

- *Non-preemptive*: a robot delivers the job it carries before it picks up the next.
- *Preemptive* (``preemptive=True``, multi-item): a robot carries up to ``slots`` items
  and ``capacity_kg``. With items on board it takes the nearest feasible next event (the
  shortest remaining travel): a delivery of an item on board, or the head pickup of a
  place whose window opens within ``max_wait_s`` and whose detour keeps every on-board
  delivery that can still be on time on time (score: travel to it plus ``batch_weight``
  x the travel its delivery adds from the nearest delivery already planned). An empty
  robot sleeps until a waiting job falls due (its latest start less ``margin_s`` and the
  building's span, plus the robot's own distance to it, so the nearest free robot wakes
  first); meanwhile jobs gather and are then served in one tour. Per decision: a few
  vector operations over the places (a building constant) and O(log n) heap work.

*Local search* (``local_search``; on by default for the multi-item variant, off for the
non-preemptive one the fleet dispatches with): after the greedy pass, pickup-delivery pairs
are relocated between and within the robots' stop lists, then rounds of ruin and recreate
(a few related jobs out, each back where it adds the least travel) and relocation again
(:mod:`plugins.planners.sr_local_search`), keeping every window, slot, payload and battery
forecast and never making a stop later than the greedy pass had it. The work is bounded by
a step budget linear in n (``SEARCH_BASE_STEPS`` + ``SEARCH_STEPS_PER_JOB`` per job, or
``search_steps``) and a seeded generator: deterministic, independent of the machine.
Robots with charging, hand-over or unavailable stops keep their greedy plan.

The run disables the cyclic garbage collector (it allocates two stops per job and no
cycles; collections of the growing heap made the 100k run super-linear).

Availability: a robot takes no stop its battery forecast (to the stop, on to the delivery,
then to the charger, above ``reserve``) does not allow; then it drives to the charger,
hands over what it cannot finish there and charges. Planned unavailable periods are
respected; faults are noticed at the next stop, where the robot hands its items over
(custody moves to the place) and the others continue them. :meth:`replan` re-plans for a
robot that becomes unavailable. Every assignment can explain itself: the cost terms of the
chosen robot and of the next best.
"""

from __future__ import annotations

import gc
import heapq
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any, ClassVar

import numpy as np
import structlog

from executive.datatypes import Job
from executive.hookspecs import hookimpl
from executive.interfaces import JobScheduler
from executive.jobs import (
    Custody,
    DispatchProblem,
    RobotSpec,
    Schedule,
    Stop,
    as_problem,
    format_time,
    schedule_from_stops,
)
from plugins.planners.sr_local_search import PairRelocation, SearchResult, SearchRoute

log = structlog.get_logger()
INF = math.inf
SEARCH_BASE_STEPS = 40_000
"""Local-search steps every run may spend (small batches get a thorough search)."""
SEARCH_STEPS_PER_JOB = 8
"""Local-search steps per job on top (keeps large runs linear)."""


@dataclass
class _Robot:
    index: int
    spec: RobotSpec
    t: float
    pos: int
    battery: float
    onboard: list[int] = field(default_factory=list)
    load_kg: float = 0.0
    stops: list[Stop] = field(default_factory=list)
    travel_s: float = 0.0
    periods: list[tuple[float, float, str]] = field(default_factory=list)
    faults: list[tuple[float, float, str]] = field(default_factory=list)
    dead: bool = False


class ShortestRemainScheduler(JobScheduler):
    """The paper's "shortest remain" dispatcher: O(n log n), preemptive or not.

    ``margin_s``, ``batch_weight`` and ``max_wait_s`` tune the multi-item (preemptive)
    variant: the safety margin before a job's latest start, the weight of the travel a
    pickup's delivery adds, and the longest wait for a pickup window while carrying.
    ``local_search`` (``None``: as ``preemptive``) runs the bounded local search after the
    greedy pass: ``search_steps`` overrides its step budget (:meth:`search_budget`),
    ``search_reach_s`` is how long before a pickup window its insertion positions start,
    ``search_rounds`` (per job, at least ``search_min_rounds``) and ``search_ruin`` the
    ruin-and-recreate rounds and the jobs each takes out.
    """

    name: ClassVar[str] = "shortest-remain"

    def __init__(
        self,
        *,
        preemptive: bool = False,
        explain: bool = False,
        lateness_weight: float = 10.0,
        priority_s: float = 300.0,
        urgency_s: float = 600.0,
        lookahead_s: float | None = None,
        wait_weight: float = 0.1,
        margin_s: float = 600.0,
        batch_weight: float = 0.5,
        max_wait_s: float = 120.0,
        local_search: bool | None = None,
        search_steps: int | None = None,
        search_reach_s: float = 3600.0,
        search_rounds: float = 0.5,
        search_min_rounds: int = 60,
        search_ruin: int = 6,
    ) -> None:
        self.preemptive = preemptive
        self.explain = explain
        self.lateness_weight = lateness_weight
        self.priority_s = priority_s
        self.urgency_s = urgency_s
        self.lookahead_s = lookahead_s
        self.wait_weight = wait_weight
        self.margin_s = margin_s
        self.batch_weight = batch_weight
        self.max_wait_s = max_wait_s
        self.local_search = preemptive if local_search is None else local_search
        self.search_steps = search_steps
        self.search_reach_s = search_reach_s
        self.search_rounds = search_rounds
        self.search_min_rounds = search_min_rounds
        self.search_ruin = search_ruin

    def search_budget(self, jobs: int) -> int:
        """Steps the local search may spend on ``jobs`` jobs: ``search_steps`` if given,
        else ``SEARCH_BASE_STEPS + SEARCH_STEPS_PER_JOB * jobs`` (linear in n)."""
        if self.search_steps is not None:
            return self.search_steps
        return SEARCH_BASE_STEPS + SEARCH_STEPS_PER_JOB * jobs

    # ------------------------------------------------------------------ API

    def schedule(
        self, jobs: Sequence[Job], robots: Sequence[RobotSpec], *, context: Any
    ) -> Schedule:
        """Schedule ``jobs`` on ``robots``; ``context`` is a PlanningContext or a
        DispatchProblem (see :func:`executive.jobs.as_problem`)."""
        return self.solve(as_problem(jobs, robots, context))

    def replan(
        self,
        problem: DispatchProblem,
        *,
        robot: str,
        at_s: float,
        until_s: float = INF,
        reason: str = "fault",
    ) -> Schedule:
        """Re-plan after ``robot`` becomes unavailable at ``at_s`` (until ``until_s``).

        Everything before ``at_s`` stays as planned; the robot hands what it carries over
        at its next stop and its remaining jobs go to the others.
        """
        names = [r.name for r in problem.robots]
        if robot not in names:
            raise KeyError(f"no robot {robot!r}; robots: {', '.join(names)}")
        robots = [replace(r, faults=r.faults + ((at_s, until_s, reason),))
                  if r.name == robot else r for r in problem.robots]
        return self.solve(replace(problem, robots=robots))

    def solve(self, problem: DispatchProblem) -> Schedule:
        """Schedule a prepared problem."""
        started = time.perf_counter()
        # The run allocates two stops per job and frees nothing cyclic: the cyclic
        # collector would rescan the growing heap again and again (super-linear time).
        collecting = gc.isenabled()
        gc.disable()
        try:
            run = _Run(self, problem)
            run.execute()
            if self.local_search and run.n:
                run.improve(self.search_budget(run.n))
        finally:
            if collecting:
                gc.enable()
        compute = time.perf_counter() - started
        schedule = schedule_from_stops(
            problem,
            {r.spec.name: r.stops for r in run.robots},
            scheduler=self.name,
            travel_s=sum(r.travel_s for r in run.robots),
            compute_s=compute,
            unassigned=run.leftover(),
            explain=run.explanations if self.explain else None,
            custody=run.custody,
        )
        log.info("jobs_scheduled", layer="IV", scheduler=self.name, jobs=problem.submitted,
                 assigned=len(schedule.assigned_ids()), unassigned=len(schedule.unassigned),
                 late=len(schedule.late), compute_s=round(compute, 4))
        return schedule


class _Run:
    """One scheduling run (the state of the event loop)."""

    def __init__(self, sr: ShortestRemainScheduler, problem: DispatchProblem) -> None:
        self.sr = sr
        self.problem = problem
        table = problem.table
        self.T = table.travel_s
        self.E = table.elevator_s
        self.D = table.door_s
        self.labels = table.labels
        self.s = problem.service_s
        jobs = problem.jobs
        n = len(jobs)
        self.n = n
        self.ids = [j.id for j in jobs]
        self.pw0 = np.array([j.pickup_window_s[0] for j in jobs], dtype=float)
        self.pw1 = np.array([j.pickup_window_s[1] for j in jobs], dtype=float)
        self.dw0 = np.array([j.delivery_window_s[0] for j in jobs], dtype=float)
        self.dw1 = np.array([j.delivery_window_s[1] for j in jobs], dtype=float)
        self.prio = np.array([j.priority for j in jobs], dtype=float)
        self.pay = np.array([j.payload_kg for j in jobs], dtype=float)
        self.pick = problem.pickup.astype(np.int64).copy()
        self.dele = problem.delivery.astype(np.int64)
        self.pw0_l = self.pw0.tolist()
        self.pw1_l = self.pw1.tolist()
        self.dw0_l = self.dw0.tolist()
        self.dw1_l = self.dw1.tolist()
        self.pick_l = self.pick.tolist()
        self.del_l = self.dele.tolist()
        self.pay_l = self.pay.tolist()
        self.order = np.argsort(self.pw0, kind="stable").tolist()
        self.ptr = 0
        finite = self.T[np.isfinite(self.T)]
        span = float(finite.max()) if finite.size else 0.0
        self.lookahead = sr.lookahead_s if sr.lookahead_s is not None else span + 2 * self.s
        p = table.size
        self.P = p
        self.buckets: list[list[tuple[float, int, int]]] = [[] for _ in range(p)]
        self.seq = 0
        # Head job of each pickup place, as arrays over places (inf where no job waits).
        self.hps = np.full(p, INF)
        self.hpe = np.full(p, INF)
        self.hds = np.zeros(p)
        self.hde = np.full(p, INF)
        self.hbase = np.zeros(p)
        self.hch = np.zeros(p)
        self.hprio = np.zeros(p)
        self.hpay = np.zeros(p)
        self.hjob = [-1] * p
        self.hdel = np.arange(p)  # delivery place of each head job (itself where none)
        self.hdue = np.full(p, INF)  # when the head job falls due, less the robot's leg
        self.TT = np.ascontiguousarray(self.T.T)
        self.worst_leg_s = 3 * span + 2 * self.s
        self.span = span
        self.multi = sr.preemptive
        # Multi-item mode: robots with nothing on board and nothing due sleep until the
        # first job is due (index -> the time they became free); releases are an event.
        self.sleeping: dict[int, float] = {}
        self.charger = problem.charger
        self.to_charger = (self.T[:, self.charger] if self.charger >= 0 else np.zeros(p))
        self.to_charger_l = self.to_charger.tolist()
        self.robots: list[_Robot] = []
        for i, spec in enumerate(problem.robots):
            self.robots.append(_Robot(
                index=i, spec=spec, t=spec.available_from_s,
                pos=int(problem.robot_start[i]), battery=spec.battery,
                periods=sorted(spec.unavailable), faults=sorted(spec.faults)))
        self.heap: list[tuple[float, int]] = [(r.t, r.index) for r in self.robots]
        if self.multi and n:
            self.heap.append((self.pw0_l[self.order[0]] - self.lookahead, -1))
        heapq.heapify(self.heap)
        self.idle: list[int] = []
        self.holders: dict[int, list[list[Any]]] = {}
        self.waiting = 0
        self.max_pay = float(self.pay.max()) if n else 0.0
        self.explanations: dict[str, dict[str, Any]] = {}
        self.stranded: dict[int, str] = {}
        self.cur_pw1 = self.pw1_l[:]  # a hand-over reopens the pickup window

    # ------------------------------------------------------------------ buckets

    def _push_job(self, j: int) -> None:
        q = self.pick_l[j]
        key = self.dw1_l[j] - self.sr.priority_s * float(self.prio[j])
        self.seq += 1
        heapq.heappush(self.buckets[q], (key, self.seq, j))
        self.waiting += 1
        if self.buckets[q][0][2] == j:
            self._refresh(q)
        self.stranded.pop(j, None)
        if self.sleeping:
            self._nudge(j)

    def _due(self, j: int) -> float:
        """Latest time a robot beside job ``j``'s pickup should set off for it."""
        q = self.pick_l[j]
        latest = min(self.cur_pw1[j], self.dw1_l[j] - self.s - float(self.T[q, self.del_l[j]]))
        if not math.isfinite(latest):  # no deadline: due once its window opens
            return self.pw0_l[j] - self.span
        return latest - self.sr.margin_s - self.span - self.sr.priority_s * float(self.prio[j])

    def _nudge(self, j: int) -> None:
        """Wake sleeping robots earlier if the new job ``j`` falls due before them."""
        due = self._due(j)
        q = self.pick_l[j]
        for r, since in list(self.sleeping.items()):
            robot = self.robots[r]
            wake = max(since, due + float(self.T[robot.pos, q]))
            if wake < robot.t:
                robot.t = wake
                heapq.heappush(self.heap, (wake, r))

    def _refresh(self, q: int) -> None:
        bucket = self.buckets[q]
        if not bucket:
            self.hps[q] = self.hpe[q] = self.hde[q] = INF
            self.hds[q] = self.hprio[q] = self.hpay[q] = 0.0
            self.hjob[q] = -1
            self.hdel[q] = q
            self.hdue[q] = INF
            return
        j = bucket[0][2]
        d = self.del_l[j]
        self.hjob[q] = j
        self.hdel[q] = d
        self.hdue[q] = self._due(j)
        self.hps[q] = self.pw0_l[j]
        self.hpe[q] = self.cur_pw1[j]
        self.hds[q] = self.dw0_l[j]
        self.hde[q] = self.dw1_l[j]
        self.hbase[q] = self.s + self.T[q, d]
        self.hch[q] = self.to_charger_l[d]
        self.hprio[q] = self.prio[j]
        self.hpay[q] = self.pay_l[j]

    def _pop_head(self, q: int) -> int:
        _, _, j = heapq.heappop(self.buckets[q])
        self.waiting -= 1
        self._refresh(q)
        return j

    def _release(self, until: float) -> None:
        order, pw0 = self.order, self.pw0_l
        released = False
        while self.ptr < self.n and pw0[order[self.ptr]] <= until:
            self._push_job(order[self.ptr])
            self.ptr += 1
            released = True
        if released:
            self._wake(until - self.lookahead)

    def _wake(self, at: float) -> None:
        for r in self.idle:
            robot = self.robots[r]
            robot.t = max(robot.t, at)
            heapq.heappush(self.heap, (robot.t, r))
        self.idle.clear()

    # ------------------------------------------------------------------ custody

    def _hold(self, j: int, holder: str, at: float) -> None:
        records = self.holders.get(j)
        if records is None:
            self.holders[j] = [[holder, at, None]]
            return
        records[-1][2] = at
        records.append([holder, at, None])

    @property
    def custody(self) -> dict[str, list[Custody]]:
        """Who held each job's item when."""
        return {self.ids[j]: [Custody(h, a, u) for h, a, u in records]
                for j, records in self.holders.items()}

    def _hand_over(self, robot: _Robot, at: float, why: str) -> None:
        """Leave every item ``robot`` carries at its position for another robot."""
        place = self.labels[robot.pos]
        for j in robot.onboard:
            robot.stops.append(Stop("handover", self.ids[j], place, at, at))
            self._hold(j, place, at)
            self.pick_l[j] = robot.pos
            self.cur_pw1[j] = INF
            self.pw0_l[j] = at
            self._push_job(j)
            self.stranded[j] = (f"job {self.ids[j]}: item left at {place} at {format_time(at)} "
                                f"by {robot.spec.name} ({why}); no robot continued")
            log.info("job_handed_over", layer="IV", job=self.ids[j], robot=robot.spec.name,
                     place=place, reason=why)
        robot.onboard.clear()
        robot.load_kg = 0.0
        if self.idle:
            self._wake(at)
        for r, since in list(self.sleeping.items()):
            other = self.robots[r]
            if other.t > at:
                other.t = max(at, since)
                heapq.heappush(self.heap, (other.t, r))

    # ------------------------------------------------------------------ the loop

    def execute(self) -> None:
        """Run until every robot is idle with nothing left to release."""
        with np.errstate(invalid="ignore"):
            self._loop()

    def _loop(self) -> None:
        guard = 20 * (self.n + 1) * (len(self.robots) + 1) + 1000
        while self.heap and guard > 0:
            guard -= 1
            t, r = heapq.heappop(self.heap)
            if r < 0:  # multi-item mode: the next jobs are released
                self._release(t + self.lookahead)
                if self.ptr < self.n:
                    heapq.heappush(self.heap, (max(t, self.pw0_l[self.order[self.ptr]]
                                                   - self.lookahead), -1))
                continue
            robot = self.robots[r]
            if robot.dead or t != robot.t:
                continue
            self.sleeping.pop(r, None)
            if not self.multi:  # multi-item mode releases by its own event
                self._release(t + self.lookahead)
            if self._unavailable(robot):
                continue
            if not self._step(robot):
                if self.multi:
                    self.idle.append(r)
                elif self.ptr < self.n:
                    robot.t = max(robot.t, self.pw0_l[self.order[self.ptr]] - self.lookahead)
                    heapq.heappush(self.heap, (robot.t, r))
                else:
                    self.idle.append(r)
                continue
            heapq.heappush(self.heap, (robot.t, r))

    def leftover(self) -> list[tuple[str, str]]:
        """Jobs still waiting or stranded at the end, with their reasons."""
        out: list[tuple[str, str]] = []
        waiting = {j for bucket in self.buckets for _, _, j in bucket}
        waiting |= {j for r in self.robots for j in r.onboard}
        waiting |= set(self.order[self.ptr:])
        dead = [r.spec.name for r in self.robots if r.dead]
        for j in sorted(waiting):
            if j in self.stranded:
                out.append((self.ids[j], self.stranded[j]))
            else:
                extra = f" (out of service: {', '.join(dead)})" if dead else ""
                out.append((self.ids[j], f"job {self.ids[j]}: no robot available to serve "
                                         f"it{extra}"))
        return out

    def _unavailable(self, robot: _Robot) -> bool:
        """Apply a fault or a planned period due now; True if the robot was rescheduled."""
        t = robot.t
        if robot.faults and robot.faults[0][0] <= t:
            at, until, why = robot.faults.pop(0)
            if robot.onboard:
                self._hand_over(robot, t, why)
            robot.stops.append(Stop("unavailable", None, self.labels[robot.pos], t, until))
            log.info("robot_unavailable", layer="IV", robot=robot.spec.name, reason=why)
            return self._resume(robot, until)
        while robot.periods and robot.periods[0][1] <= t:
            robot.periods.pop(0)
        if robot.periods and robot.periods[0][0] <= t:
            start, until, why = robot.periods.pop(0)
            charger = self.charger
            if "charg" in why and charger >= 0 and math.isfinite(self.T[robot.pos, charger]):
                self._drive(robot, self.charger, "charge", None, t)
                robot.battery = 1.0
            if robot.onboard:
                self._hand_over(robot, robot.t, why)
            robot.stops.append(Stop("unavailable", None, self.labels[robot.pos], robot.t,
                                    max(until, robot.t)))
            return self._resume(robot, max(until, robot.t))
        return False

    def _resume(self, robot: _Robot, until: float) -> bool:
        if not math.isfinite(until):
            robot.dead = True
            return True
        robot.t = until
        heapq.heappush(self.heap, (robot.t, robot.index))
        return True

    def _drive(self, robot: _Robot, q: int, kind: str, j: int | None, t: float) -> float:
        """Drive to ``q``; returns the arrival time; books travel and battery."""
        leg = float(self.T[robot.pos, q])
        robot.travel_s += leg
        robot.battery -= robot.spec.drain_per_s * leg
        arrive = t + leg
        if kind == "charge":
            charge = max(0.0, 1.0 - robot.battery) * robot.spec.charge_s
            robot.stops.append(Stop("charge", None, self.labels[q], arrive, arrive + charge))
            robot.battery = 1.0
            arrive += charge
        robot.pos = q
        robot.t = arrive
        return arrive

    def _step(self, robot: _Robot) -> bool:
        """Decide and commit one stop; False if the robot has nothing to do."""
        if self.multi:
            return self._step_multi(robot)
        sr, s, spec = self.sr, self.s, robot.spec
        t, pos = robot.t, robot.pos
        row = self.T[pos]
        limit = robot.periods[0][0] if robot.periods else INF
        drain = spec.drain_per_s
        use_battery = self.charger >= 0
        budget = robot.battery - spec.reserve
        W = sr.lateness_weight
        best_score, best = INF, None
        battery_blocked = False
        for j in robot.onboard:
            d = self.del_l[j]
            arrive = max(t + row[d], self.dw0_l[j])
            dep = arrive + s
            if dep > limit:
                continue
            if use_battery and drain * (row[d] + s + self.to_charger_l[d]) > budget:
                battery_blocked = True
                continue
            late = max(0.0, arrive - self.dw1_l[j])
            if sr.preemptive:
                # Remaining driving, waiting at a discount: batching several items pays.
                wait = arrive - t - row[d]
                score = row[d] + sr.wait_weight * wait + W * late \
                    - sr.priority_s * float(self.prio[j]) \
                    - max(sr.urgency_s - (self.dw1_l[j] - dep), 0.0)
            else:
                score = dep - t + W * late - sr.priority_s * float(self.prio[j])
            if score < best_score:
                best_score, best = score, ("delivery", j, d, arrive, late)
        if (not robot.onboard or (sr.preemptive and len(robot.onboard) < spec.slots)) \
                and self._any_waiting():
            arrive = np.maximum(t + row, self.hps)
            fin = np.maximum(arrive + self.hbase, self.hds) + s
            # fmax: a place with no job waiting gives inf - inf = nan, read as "no lateness";
            # its score stays inf through ``fin``.
            late = np.fmax(arrive - self.hpe, 0.0) + np.fmax(fin - s - self.hde, 0.0)
            if sr.preemptive:
                score = row + sr.wait_weight * (arrive - t - row) + self.hbase - s \
                    + W * late - sr.priority_s * self.hprio
            else:
                score = (fin - t) + W * late - sr.priority_s * self.hprio \
                    - np.fmax(sr.urgency_s - (self.hde - fin), 0.0)
            free = spec.capacity_kg - robot.load_kg
            if free < self.max_pay:
                score = np.where(self.hpay > free, INF, score)
            if limit < INF:
                score = np.where(fin > limit, INF, score)
            if use_battery:
                need = drain * (row + self.hbase + s + self.hch)
                over = need > budget
                if over.any():
                    if np.isfinite(np.where(over, score, INF)).any():
                        battery_blocked = True
                    score = np.where(over, INF, score)
            if robot.onboard:
                score = score + self._detour_penalty(robot, fin)
            q = int(np.argmin(score))
            if score[q] < best_score:
                best_score = float(score[q])
                best = ("pickup", self.hjob[q], q, float(arrive[q]),
                        max(0.0, float(arrive[q]) - float(self.hpe[q])))
        if best is None:
            if battery_blocked and self.charger >= 0 and (
                    robot.pos != self.charger or robot.battery < 1.0 - 1e-9):
                self._go_charge(robot)
                return True
            if robot.onboard and limit < INF:
                robot.t = max(t, limit)  # wait for the period, then hand over
                return True
            if robot.onboard:
                self._hand_over(robot, t, "cannot deliver")
            return False
        kind, j, q, arrive, late = best
        if kind == "pickup" and sr.explain:
            self._explain(robot, j, q)
        leg = float(row[q])
        robot.travel_s += leg
        dep = arrive + s
        robot.battery -= drain * (leg + s)
        robot.stops.append(Stop(kind, self.ids[j], self.labels[q], arrive, dep, late))
        robot.pos = q
        robot.t = dep
        if kind == "pickup":
            self._pop_head(q)
            robot.onboard.append(j)
            robot.load_kg += self.pay_l[j]
            self._hold(j, spec.name, arrive)
        else:
            robot.onboard.remove(j)
            robot.load_kg -= self.pay_l[j]
            self._hold(j, self.labels[q], arrive)
        return True

    def _step_multi(self, robot: _Robot) -> bool:
        """Multi-item shortest remain: the nearest feasible next event, or sleep till due.

        On board: the candidates are the deliveries of what it carries and the head job
        of every pickup place that fits (slots, payload), whose window opens within
        ``max_wait_s`` and whose pickup keeps every on-board delivery in its window; the
        score is the travel to the event plus ``batch_weight`` x the travel its delivery
        adds (from the nearest delivery already planned), plus the lateness penalty.
        Empty: the robot sets off only when a job falls due (its latest start, less
        ``margin_s`` and the building's span, plus the robot's own distance, so the
        nearest free robot wakes first); until then it sleeps and more jobs gather.
        """
        sr, s, spec = self.sr, self.s, robot.spec
        t, pos = robot.t, robot.pos
        row = self.T[pos]
        limit = robot.periods[0][0] if robot.periods else INF
        drain = spec.drain_per_s
        budget = robot.battery - spec.reserve
        # Skip the battery forecast when no stop of the building could break it.
        use_battery = self.charger >= 0 and drain * self.worst_leg_s > budget
        W = sr.lateness_weight
        best_score, best = INF, None
        battery_blocked = False
        onboard = robot.onboard
        for j in onboard:
            d = self.del_l[j]
            arrive = max(t + row[d], self.dw0_l[j])
            dep = arrive + s
            if dep > limit:
                continue
            if use_battery and drain * (row[d] + s + self.to_charger_l[d]) > budget:
                battery_blocked = True
                continue
            late = max(0.0, arrive - self.dw1_l[j])
            score = float(row[d]) + W * late
            if score < best_score:
                best_score, best = score, ("delivery", j, d, arrive, late)
        if len(onboard) < spec.slots and self.waiting > 0:
            free = spec.capacity_kg - robot.load_kg
            if onboard:
                go = t + row
                arrive = np.maximum(go, self.hps)
                fin = None
                ok = arrive - go <= sr.max_wait_s  # also False where no job waits
                dks = [self.del_l[k] for k in onboard]
                # Keep every on-board delivery that can still be on time, on time.
                for k, dk in zip(onboard, dks, strict=True):
                    closes = self.dw1_l[k] - s
                    if t + row[dk] <= closes + s:
                        ok &= arrive + self.TT[dk] <= closes
                extra = self.hbase - s
                for dk in dks:
                    extra = np.minimum(extra, self.T[dk].take(self.hdel))
                score = row + sr.batch_weight * extra
            else:
                score = self.hdue + row  # when each head job falls due for this robot
                ok = np.isfinite(score)
                arrive = fin = None
            if free < self.max_pay:
                ok &= self.hpay <= free
            if limit < INF or use_battery:
                if arrive is None:
                    arrive = np.maximum(t + row, self.hps)
                if fin is None:
                    fin = np.maximum(arrive + self.hbase, self.hds)
                if limit < INF:
                    ok &= fin + s <= limit
                if use_battery:
                    over = drain * (row + self.hbase + s + self.hch) > budget
                    if (over & ok).any():
                        battery_blocked = True
                    ok &= ~over
            score = np.where(ok, score, INF)
            q = int(np.argmin(score))
            value = float(score[q])
            if math.isfinite(value):
                at = max(t + float(row[q]), float(self.hps[q]))
                pick = ("pickup", self.hjob[q], q, at, max(0.0, at - float(self.hpe[q])))
                if onboard:
                    if value < best_score:
                        best_score, best = value, pick
                elif value > t:  # nothing due yet: sleep, more jobs gather
                    self.sleeping[robot.index] = t
                    robot.t = value
                    return True
                else:
                    best = pick
        if best is None:
            if battery_blocked and self.charger >= 0 and (
                    robot.pos != self.charger or robot.battery < 1.0 - 1e-9):
                self._go_charge(robot)
                return True
            if limit < INF and (onboard or self.waiting > 0):
                robot.t = max(t, limit)  # wait for the period, then hand over
                return True
            if onboard:
                self._hand_over(robot, t, "cannot deliver")
            return False
        return self._commit(robot, best)

    def _commit(self, robot: _Robot, best: tuple[str, int, int, float, float]) -> bool:
        """Drive to the chosen stop and book it."""
        kind, j, q, arrive, late = best
        spec, s = robot.spec, self.s
        if kind == "pickup" and self.sr.explain:
            self._explain(robot, j, q)
        leg = float(self.T[robot.pos, q])
        robot.travel_s += leg
        dep = arrive + s
        robot.battery -= spec.drain_per_s * (leg + s)
        robot.stops.append(Stop(kind, self.ids[j], self.labels[q], arrive, dep, late))
        robot.pos = q
        robot.t = dep
        if kind == "pickup":
            self._pop_head(q)
            robot.onboard.append(j)
            robot.load_kg += self.pay_l[j]
            self._hold(j, spec.name, arrive)
        else:
            robot.onboard.remove(j)
            robot.load_kg -= self.pay_l[j]
            self._hold(j, self.labels[q], arrive)
        return True

    def _any_waiting(self) -> bool:
        return self.waiting > 0

    def _detour_penalty(self, robot: _Robot, fin: np.ndarray) -> np.ndarray:
        """Extra lateness a detour for each place's head job causes to what is on board."""
        W = self.sr.lateness_weight
        penalty = np.zeros(self.P)
        heads = np.array([d if j < 0 else self.del_l[j] for d, j in enumerate(self.hjob)])
        for k in robot.onboard:
            dk = self.del_l[k]
            now = max(0.0, robot.t + float(self.T[robot.pos, dk]) - self.dw1_l[k])
            after = np.maximum(fin + self.T[heads, dk] - self.dw1_l[k], 0.0)
            penalty += W * np.maximum(after - now, 0.0)
        return penalty

    def _go_charge(self, robot: _Robot) -> None:
        t = robot.t
        if robot.pos != self.charger:
            leg = float(self.T[robot.pos, self.charger])
            robot.travel_s += leg
            robot.battery -= robot.spec.drain_per_s * leg
            t += leg
            robot.pos = self.charger
        if robot.onboard:
            self._hand_over(robot, t, "battery low")
        charge = max(0.0, 1.0 - robot.battery) * robot.spec.charge_s
        robot.stops.append(Stop("charge", None, self.labels[self.charger], t, t + charge))
        log.info("robot_charging", layer="IV", robot=robot.spec.name, until_s=round(t + charge))
        robot.battery = 1.0
        robot.t = t + charge

    # ------------------------------------------------------------------ local search

    def improve(self, budget: int) -> SearchResult | None:
        """Relocate pickup-delivery pairs between and within the robots' stop lists
        (:mod:`plugins.planners.sr_local_search`) within ``budget`` steps.

        Robots with planned or faulty periods, charging or hand-over stops keep their
        greedy plan (their stops are tied to those events); the others exchange jobs.
        Routes that change are re-timed as early as the windows allow.
        """
        handed = {s.job for r in self.robots for s in r.stops if s.kind == "handover"}
        index = {job_id: j for j, job_id in enumerate(self.ids)}
        free: list[_Robot] = []
        for robot in self.robots:
            if robot.dead or robot.onboard or robot.spec.unavailable or robot.spec.faults:
                continue
            if any(s.kind not in ("pickup", "delivery") or s.job in handed
                   for s in robot.stops):
                continue
            free.append(robot)
        if not free:
            return None
        n = self.n
        place = [0] * (2 * n)
        place[0::2] = self.pick.tolist()
        place[1::2] = self.del_l
        opens = [0.0] * (2 * n)
        opens[0::2] = self.pw0.tolist()
        opens[1::2] = self.dw0_l
        closes = [0.0] * (2 * n)
        closes[0::2] = self.pw1.tolist()
        closes[1::2] = self.dw1_l
        deadline = closes[:]
        kg = [0.0] * (2 * n)
        kg[0::2] = self.pay_l
        kg[1::2] = self.pay_l
        routes: list[SearchRoute] = []
        jobs: list[int] = []
        for robot in free:
            nodes = []
            for stop in robot.stops:
                j = index[stop.job]
                node = 2 * j + (stop.kind == "delivery")
                nodes.append(node)
                deadline[node] = max(deadline[node], stop.arrive_s)  # never later than now
                if stop.kind == "pickup":
                    jobs.append(j)
            spec = robot.spec
            routes.append(SearchRoute(
                nodes=nodes, start_place=int(self.problem.robot_start[robot.index]),
                start_s=spec.available_from_s, capacity_kg=spec.capacity_kg,
                slots=spec.slots if self.multi else 1, battery=spec.battery,
                reserve=spec.reserve, drain_per_s=spec.drain_per_s))
        search = PairRelocation(
            travel_s=self.T, service_s=self.s, place=place, opens=opens, closes=deadline,
            kg=kg, routes=routes, reach_s=self.sr.search_reach_s,
            to_charger_s=self.to_charger_l if self.charger >= 0 else None)
        jobs.sort(key=lambda j: (self.pw0_l[j], j))
        rounds = max(self.sr.search_min_rounds, int(self.sr.search_rounds * len(jobs)))
        result = search.improve(budget=budget, rounds=rounds, size=self.sr.search_ruin,
                                jobs=jobs)
        s = self.s
        pickup_at: dict[int, float] = {}
        for r in result.touched:
            robot, route = free[r], routes[r]
            stops = []
            for node, arrive in zip(route.nodes, route.arr, strict=True):
                j, kind = divmod(node, 2)
                q = place[node]
                stops.append(Stop("delivery" if kind else "pickup", self.ids[j],
                                  self.labels[q], arrive, arrive + s,
                                  max(0.0, arrive - closes[node])))
                if kind:
                    self.holders[j] = [[robot.spec.name, pickup_at[j], arrive],
                                       [self.labels[q], arrive, None]]
                else:
                    pickup_at[j] = arrive
            robot.stops = stops
            legs = [int(self.problem.robot_start[robot.index])] + [place[k] for k in route.nodes]
            robot.travel_s = float(self.T[legs[:-1], legs[1:]].sum())
        for j, (a, b) in result.moved.items():
            entry = self.explanations.get(self.ids[j])
            if entry is not None:
                entry["local_search"] = {"from": free[a].spec.name, "to": free[b].spec.name}
                entry["why"] = (entry.get("why", "") + f"; local search then moved it from "
                                f"{free[a].spec.name} to {free[b].spec.name} (less travel "
                                f"overall)").lstrip("; ")
                entry["robot"] = free[b].spec.name
        log.info("local_search_done", layer="IV", moves=result.moves, moved=len(result.moved),
                 saved_s=round(result.saved_s, 1), steps=result.steps, passes=result.passes)
        return result

    # ------------------------------------------------------------------ explain

    def _terms(self, robot: _Robot, j: int, q: int) -> dict[str, Any]:
        s = self.s
        d = self.del_l[j]
        t = robot.t
        to_pick = float(self.T[robot.pos, q])
        arrive = max(t + to_pick, self.pw0_l[j])
        fin = max(arrive + s + float(self.T[q, d]), self.dw0_l[j]) + s
        late = max(0.0, arrive - self.cur_pw1[j]) + max(0.0, fin - s - self.dw1_l[j])
        travel = to_pick + float(self.T[q, d])
        battery = robot.battery - robot.spec.drain_per_s * (travel + 2 * s)
        return {
            "travel_s": round(travel, 1),
            "elevator_s": round(float(self.E[robot.pos, q] + self.E[q, d]), 1),
            "door_s": round(float(self.D[robot.pos, q] + self.D[q, d]), 1),
            "wait_s": round(max(0.0, arrive - t - to_pick), 1),
            "lateness_s": round(late, 1),
            "battery_after": round(battery, 3),
            "finish": format_time(fin),
            "cost": round(fin + self.sr.lateness_weight * late, 1),
        }

    def _explain(self, robot: _Robot, j: int, q: int) -> None:
        chosen = self._terms(robot, j, q)
        others = [(self._terms(o, j, q), o.spec.name) for o in self.robots
                  if o is not robot and not o.dead]
        others = [(terms, name) for terms, name in others if math.isfinite(terms["cost"])]
        others.sort(key=lambda x: x[0]["cost"])
        entry: dict[str, Any] = {"robot": robot.spec.name, "terms": chosen, "next_best": None}
        if self.multi:
            entry["rule"] = ("multi-item: the nearest feasible next event while carrying; "
                             "an empty robot sets off when a job falls due, nearest first")
        if others:
            terms, name = others[0]
            entry["next_best"] = {"robot": name, "terms": terms}
            entry["why"] = (f"{robot.spec.name} finishes at {chosen['finish']} "
                            f"(cost {chosen['cost']}), {name} at {terms['finish']} "
                            f"(cost {terms['cost']})")
        key = self.ids[j]
        if key in self.explanations:
            self.explanations[key].setdefault("handover", []).append(entry)
        else:
            self.explanations[key] = entry


@hookimpl
def register_job_schedulers() -> list[type[JobScheduler]]:
    """The shortest-remain scheduler."""
    return [ShortestRemainScheduler]

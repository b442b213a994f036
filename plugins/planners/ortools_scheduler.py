"""``ortools``: Google OR-Tools vehicle routing with pickup-and-delivery pairs (optional).

Install with ``pip install ariadne-executive[ortools]``. The model: one vehicle per robot,
starting at its start place at its ``available_from_s`` and ending anywhere (open routes);
a pickup and a delivery node per job, joined as a pickup-and-delivery pair on one vehicle,
pickup first; a time dimension (travel + service, waiting allowed) with hard windows (a job
whose windows cannot be met is dropped and reported unassigned) or, with
``soft_windows=True``, soft window closings (lateness costs ``lateness_weight`` per second;
in our runs guided local search rarely repairs a late first solution, so hard windows are
the default); capacity dimensions for ``capacity_kg`` and ``slots`` (``single_item``: one
item on board at a time). The objective is the total travel time plus the
lateness penalty. Search: ``first_solution`` (a ``FirstSolutionStrategy`` name, default
parallel cheapest insertion), then guided local search for ``time_limit_s`` per call. The
travel, time, payload and slot figures go to the solver as matrices and vectors, not
Python callbacks, so the search runs inside the solver (with callbacks, 200 jobs did not
even get a complete first solution within 10 s).

Battery, charging and faults are *not* modelled here (shortest-remain handles them);
planned ``unavailable`` periods are not either. A job the solver cannot insert at all is
reported unassigned with a reason.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np
import structlog

from executive.datatypes import Job
from executive.errors import PlanningError
from executive.hookspecs import hookimpl
from executive.interfaces import JobScheduler
from executive.jobs import (
    DispatchProblem,
    RobotSpec,
    Schedule,
    Stop,
    as_problem,
    format_time,
    schedule_from_stops,
)

log = structlog.get_logger()

MISSING = ("the ortools scheduler needs OR-Tools: pip install 'ariadne-executive[ortools]' "
           "(or pip install 'ortools>=9.8')")
_BIG = 10_000_000  # seconds: stands for "unreachable" inside the solver


def _import_ortools() -> tuple[Any, Any]:
    try:
        from ortools.constraint_solver import pywrapcp, routing_enums_pb2
    except ImportError:
        raise PlanningError(MISSING) from None
    return pywrapcp, routing_enums_pb2


class OrToolsScheduler(JobScheduler):
    """OR-Tools routing for pickup and delivery with time windows and capacities."""

    name: ClassVar[str] = "ortools"

    def __init__(
        self,
        *,
        time_limit_s: float = 5.0,
        lateness_weight: int = 10,
        explain: bool = False,
        single_item: bool = False,
        soft_windows: bool = False,
        first_solution: str = "PARALLEL_CHEAPEST_INSERTION",
    ) -> None:
        self.time_limit_s = time_limit_s
        self.lateness_weight = lateness_weight
        self.explain = explain
        self.single_item = single_item
        self.soft_windows = soft_windows
        self.first_solution = first_solution

    def schedule(
        self, jobs: Sequence[Job], robots: Sequence[RobotSpec], *, context: Any
    ) -> Schedule:
        """Schedule ``jobs`` on ``robots``; ``context`` as for shortest-remain."""
        return self.solve(as_problem(jobs, robots, context))

    def solve(self, problem: DispatchProblem) -> Schedule:
        """Solve a prepared problem within ``time_limit_s``."""
        pywrapcp, enums = _import_ortools()
        started = time.perf_counter()
        R = len(problem.robots)
        n = len(problem.jobs)
        table = problem.table
        T = table.travel_s
        service = int(round(problem.service_s))
        # Node layout: starts 0..R-1, ends R..2R-1, then pickup/delivery per job.
        place = [int(problem.robot_start[r]) for r in range(R)] + [-1] * R
        for i in range(n):
            place += [int(problem.pickup[i]), int(problem.delivery[i])]
        nodes = len(place)

        def travel(a: int, b: int) -> int:
            if place[b] < 0 or place[a] < 0:
                return 0
            value = T[place[a], place[b]]
            return int(round(value)) if math.isfinite(value) else _BIG

        matrix = [[travel(a, b) for b in range(nodes)] for a in range(nodes)]
        is_job = [a >= 2 * R for a in range(nodes)]
        manager = pywrapcp.RoutingIndexManager(nodes, R, list(range(R)), list(range(R, 2 * R)))
        routing = pywrapcp.RoutingModel(manager)

        # Matrices and vectors (not Python callbacks) keep every evaluation inside the
        # solver: several times more local search in the same time limit.
        timing = [[m + (service if is_job[a] else 0) for m in row]
                  for a, row in enumerate(matrix)]
        arc_cb = routing.RegisterTransitMatrix(matrix)
        time_cb = routing.RegisterTransitMatrix(timing)
        routing.SetArcCostEvaluatorOfAllVehicles(arc_cb)
        windows = [w for j in problem.jobs for w in (j.pickup_window_s, j.delivery_window_s)]
        latest = max([r.available_from_s for r in problem.robots]
                     + [w[0] for w in windows if math.isfinite(w[0])] + [0.0])
        finite = T[np.isfinite(T)]
        span = float(finite.max()) if finite.size else 0.0
        horizon = int(latest + 2 * n * (span + 2 * service) + 2 * 86400)
        routing.AddDimension(time_cb, horizon, horizon, False, "time")
        tdim = routing.GetDimensionOrDie("time")
        weight = int(self.lateness_weight)
        for r, robot in enumerate(problem.robots):
            tdim.CumulVar(routing.Start(r)).SetRange(int(robot.available_from_s), horizon)
        for i, job in enumerate(problem.jobs):
            for k, window in enumerate((job.pickup_window_s, job.delivery_window_s)):
                index = manager.NodeToIndex(2 * R + 2 * i + k)
                tdim.CumulVar(index).SetMin(int(math.ceil(window[0])))
                if math.isfinite(window[1]) and window[1] < horizon:
                    if self.soft_windows:
                        tdim.SetCumulVarSoftUpperBound(index, int(window[1]), weight)
                    else:
                        tdim.CumulVar(index).SetMax(max(int(math.ceil(window[0])),
                                                        int(window[1])))
        grams = [0] * nodes
        count = [0] * nodes
        for i, job in enumerate(problem.jobs):
            g = int(round(job.payload_kg * 1000))
            grams[2 * R + 2 * i], grams[2 * R + 2 * i + 1] = g, -g
            count[2 * R + 2 * i], count[2 * R + 2 * i + 1] = 1, -1
        load_cb = routing.RegisterUnaryTransitVector(grams)
        routing.AddDimensionWithVehicleCapacity(
            load_cb, 0, [int(round(r.capacity_kg * 1000)) for r in problem.robots], True, "kg")
        slot_cb = routing.RegisterUnaryTransitVector(count)
        routing.AddDimensionWithVehicleCapacity(
            slot_cb, 0, [1 if self.single_item else max(1, min(r.slots, n or 1))
                         for r in problem.robots], True, "slots")
        drop_penalty = 100 * _BIG
        for i in range(n):
            p = manager.NodeToIndex(2 * R + 2 * i)
            d = manager.NodeToIndex(2 * R + 2 * i + 1)
            routing.AddPickupAndDelivery(p, d)
            routing.solver().Add(routing.VehicleVar(p) == routing.VehicleVar(d))
            routing.solver().Add(tdim.CumulVar(p) <= tdim.CumulVar(d))
            routing.AddDisjunction([p, d], drop_penalty, 2)
        for r in range(R):
            routing.AddVariableMinimizedByFinalizer(tdim.CumulVar(routing.End(r)))
        params = pywrapcp.DefaultRoutingSearchParameters()
        params.first_solution_strategy = getattr(enums.FirstSolutionStrategy,
                                                 self.first_solution)
        params.local_search_metaheuristic = enums.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH
        params.time_limit.FromMilliseconds(max(1, int(self.time_limit_s * 1000)))
        solution = routing.SolveWithParameters(params) if n else None
        stops: dict[str, list[Stop]] = {r.name: [] for r in problem.robots}
        travel_s = 0.0
        unassigned: list[tuple[str, str]] = []
        explain: dict[str, dict[str, Any]] = {}
        if n and solution is None:
            unassigned = [(j.id, f"job {j.id}: ortools found no solution within "
                                 f"{self.time_limit_s:g} s") for j in problem.jobs]
        elif n:
            for r, robot in enumerate(problem.robots):
                index = routing.Start(r)
                prev = manager.IndexToNode(index)
                while not routing.IsEnd(index):
                    index = solution.Value(routing.NextVar(index))
                    node = manager.IndexToNode(index)
                    if routing.IsEnd(index):
                        break
                    leg = float(T[place[prev], place[node]])
                    travel_s += leg
                    i, k = divmod(node - 2 * R, 2)
                    job = problem.jobs[i]
                    window = job.delivery_window_s if k else job.pickup_window_s
                    arrive = float(solution.Min(tdim.CumulVar(index)))
                    stops[robot.name].append(Stop(
                        "delivery" if k else "pickup", job.id, table.labels[place[node]],
                        arrive, arrive + service, max(0.0, arrive - window[1])))
                    if not k and self.explain:
                        explain[job.id] = {
                            "robot": robot.name,
                            "terms": {"travel_s": round(leg, 1),
                                      "elevator_s": round(float(
                                          table.elevator_s[place[prev], place[node]]), 1),
                                      "door_s": round(float(
                                          table.door_s[place[prev], place[node]]), 1),
                                      "lateness_s": round(max(0.0, arrive - window[1]), 1),
                                      "pickup": format_time(arrive)},
                            "next_best": None,
                            "why": "ortools optimises the whole batch at once; there is no "
                                   "per-job runner-up",
                        }
                    prev = node
            served = {s.job for ss in stops.values() for s in ss}
            unassigned = [(j.id, f"job {j.id}: dropped by ortools (no feasible insertion "
                                 f"with windows and capacities)")
                          for j in problem.jobs if j.id not in served]
        compute = time.perf_counter() - started
        schedule = schedule_from_stops(problem, stops, scheduler=self.name, travel_s=travel_s,
                                       compute_s=compute, unassigned=unassigned,
                                       explain=explain if self.explain else None)
        log.info("jobs_scheduled", layer="IV", scheduler=self.name, jobs=problem.submitted,
                 assigned=len(schedule.assigned_ids()), unassigned=len(schedule.unassigned),
                 late=len(schedule.late), compute_s=round(compute, 3))
        return schedule


@hookimpl
def register_job_schedulers() -> list[type[JobScheduler]]:
    """The OR-Tools scheduler (registered even without OR-Tools; it says so when used)."""
    return [OrToolsScheduler]

"""The ``planners`` benchmark: layer IV dispatch and route figures.

Figures (``ariadne bench planners --json``):

- ``shortest_remain_1k_s``, ``shortest_remain_10k_s``, ``shortest_remain_100k_s``: time of
  one shortest-remain schedule (the multi-item variant, ``preemptive=True``, the one compared
  with OR-Tools) of 1k / 10k / 100k generated robobench jobs over 10 robots (1,000 jobs per
  9-hour day), the travel table prepared beforehand (``prepare_table_s``); ``*_cpu_s``
  is the process CPU time of the same run (the machine may be shared),
  ``shortest_remain_growth_10x`` the 100k / 10k time ratio (n log n: about 12.3) and
  ``shortest_remain_np_*`` the non-preemptive (one item at a time) variant;
- ``route_10k_corridors_ms``: median time-weighted route query between random offices of a
  generated 10,000-corridor, 3-level building (landmarks precomputed once:
  ``route_10k_prepare_s``; breadth-first: ``route_10k_corridors_bfs_ms``);
- ``route_robobench_ms``: the same on robobench (``route_robobench_bfs_ms``);
- ``sr_vs_ortools_travel_ratio`` and ``sr_vs_ortools_compute_ratio``: summed travel time
  (over the instances where OR-Tools served every job) and compute time of shortest-remain
  (multi-item, ``preemptive=True``, default settings: same capacity and slots as OR-Tools)
  over OR-Tools (hard windows, ``ORTOOLS_LIMIT_S`` per instance) on the same generated
  robobench instances of 20-200 jobs with 3 robots and the same travel table;
  ``sr_np_vs_ortools_travel_ratio`` is the non-preemptive variant's ratio;
  ``ortools_unassigned`` counts the jobs OR-Tools dropped (those instances are left out
  of the travel ratios). The per-instance table goes to stderr.
- ``sr_vs_ortools_travel_ratio_heldout``: the same summed ratio on ``HELDOUT`` (ten
  instances of 20-200 jobs from seeds the schedulers were never tuned on), with
  ``sr_vs_ortools_compute_ratio_heldout``; ``sr_vs_ortools_travel_ratio_worst`` is the
  largest single-instance ratio over both sets; ``ortools_limit_s`` the OR-Tools time
  limit per instance; ``sr_lateness_s`` / ``ortools_lateness_s`` and
  ``sr_within_windows`` / ``ortools_within_windows`` sum over both sets;
  ``sr_vs_ortools_compute_cpu_ratio`` compares process CPU time (the wall-clock ratio
  grows when other work shares the machine: OR-Tools always runs to its limit).
"""

from __future__ import annotations

import random
import statistics
import sys
import time
from typing import Any, ClassVar

from executive.hookspecs import hookimpl
from executive.interfaces import Benchmark
from executive.jobs import PlanningContext, default_robots
from executive.spatialdb import Topology, generate_building, load_building
from executive.traveltime import TravelGraph
from plugins.planners.graph_route import BreadthFirstRoutePlanner, TimeWeightedRoutePlanner
from plugins.planners.lilim import generate_jobs
from plugins.planners.shortest_remain import ShortestRemainScheduler

ORTOOLS_LIMIT_S = 10.0
"""OR-Tools' time limit per instance (it runs to it: guided local search)."""
SIZES = (20, 50, 100, 200)
"""The benchmark instances: robobench jobs with seed 100 + size, 3 robots."""
HELDOUT = tuple(zip((20, 30, 50, 80, 100, 120, 150, 200, 40, 60), range(9001, 9011),
                    strict=True))
"""Held-out instances ``(jobs, seed)``: never used to tune shortest-remain."""
_ROOT = __import__("pathlib").Path(__file__).resolve().parents[2]


def _robobench() -> Any:
    return load_building(_ROOT / "buildings" / "robobench", check=False)


def _route_ms(planner: Any, topology: Topology, pairs: list[Any]) -> float:
    times = []
    for s, g in pairs:
        t0 = time.perf_counter()
        planner.plan(topology, s, g)
        times.append(time.perf_counter() - t0)
    return statistics.median(times) * 1000.0


def _pairs(building: Any, count: int, seed: int) -> list[Any]:
    rng = random.Random(seed)
    rooms = sorted(building.offices_by_designator)
    return [(building.find_place(rng.choice(rooms)), building.find_place(rng.choice(rooms)))
            for _ in range(count)]


class PlannersBenchmark(Benchmark):
    """Shortest-remain scaling, route query times, shortest-remain vs OR-Tools."""

    name: ClassVar[str] = "planners"

    def run(self, *, quick: bool = False) -> dict[str, float]:
        """Measure; print the comparison table to stderr; return the figures."""
        figures: dict[str, float] = {}
        building = _robobench()
        t0 = time.perf_counter()
        context = PlanningContext(building, TravelGraph(Topology.from_building(building)))
        sizes = {"1k": 1000, "10k": 10000, "100k": 100000}
        if quick:
            sizes = {"1k": 200, "10k": 500, "100k": 1000}
        first = True
        times: dict[str, float] = {}
        for key, n in sizes.items():
            # One 9-hour working day per 1,000 jobs keeps 10 robots busy, not swamped.
            days = max(1.0, n / 1000.0)
            jobs = generate_jobs(building, count=n, seed=7, day_end_s=8 * 3600 + days * 32400)
            problem = context.problem(jobs, default_robots(10))
            if first:
                figures["prepare_table_s"] = round(time.perf_counter() - t0, 4)
                first = False
            cpu0 = time.process_time()
            schedule = ShortestRemainScheduler(preemptive=True).solve(problem)
            figures[f"shortest_remain_{key}_cpu_s"] = round(time.process_time() - cpu0, 4)
            figures[f"shortest_remain_{key}_s"] = round(schedule.compute_s, 4)
            figures[f"shortest_remain_{key}_late_share"] = round(len(schedule.late) / n, 4)
            times[key] = schedule.compute_s
            single = ShortestRemainScheduler().solve(problem)
            figures[f"shortest_remain_np_{key}_s"] = round(single.compute_s, 4)
            figures[f"shortest_remain_np_{key}_late_share"] = round(len(single.late) / n, 4)
        figures["shortest_remain_growth_10x"] = round(times["100k"] / times["10k"], 2)

        corridors = 1000 if quick else 10000
        big = generate_building(corridors=corridors, wall_elements=8 * corridors, levels=3)
        topology = Topology.from_building(big)
        timed = TimeWeightedRoutePlanner()
        t0 = time.perf_counter()
        timed.graph(topology)
        figures["route_10k_prepare_s"] = round(time.perf_counter() - t0, 3)
        pairs = _pairs(big, 50 if quick else 200, seed=3)
        figures["route_10k_corridors_ms"] = round(_route_ms(timed, topology, pairs), 4)
        figures["route_10k_corridors_bfs_ms"] = round(
            _route_ms(BreadthFirstRoutePlanner(), topology, pairs[:50]), 4)
        topo_rb = context.graph.topology
        pairs_rb = _pairs(building, 200 if quick else 2000, seed=4)
        tw = TimeWeightedRoutePlanner()
        tw.graph(topo_rb)
        figures["route_robobench_ms"] = round(_route_ms(tw, topo_rb, pairs_rb), 4)
        bfs = BreadthFirstRoutePlanner()
        bfs.graph(topo_rb)
        figures["route_robobench_bfs_ms"] = round(_route_ms(bfs, topo_rb, pairs_rb), 4)

        figures.update(self._compare(context, quick=quick))
        return figures

    def _compare(self, context: PlanningContext, *, quick: bool) -> dict[str, float]:
        try:
            from plugins.planners.ortools_scheduler import OrToolsScheduler, _import_ortools

            _import_ortools()
        except Exception as error:  # noqa: BLE001 - reported, the other figures stand
            print(f"planners: OR-Tools comparison skipped: {error}", file=sys.stderr)
            return {}
        limit = 1.0 if quick else ORTOOLS_LIMIT_S
        sizes = (20, 50) if quick else SIZES
        heldout = HELDOUT[:2] if quick else HELDOUT
        main = self._runs(context, [(n, 100 + n) for n in sizes], limit, OrToolsScheduler)
        held = self._runs(context, list(heldout), limit, OrToolsScheduler)
        self._table("benchmark instances", main, limit)
        self._table("held-out instances", held, limit)
        main_t, held_t = _totals(main), _totals(held)
        both = main + held
        served = [r for r in both if not r[4].unassigned]
        out = {
            "sr_vs_ortools_travel_ratio": _ratio(main_t["sr_travel"], main_t["or_travel"]),
            "sr_np_vs_ortools_travel_ratio": _ratio(main_t["srn_travel"], main_t["or_travel"]),
            "sr_vs_ortools_compute_ratio": _ratio(main_t["sr_compute"], main_t["or_compute"],
                                                  6),
            "ortools_unassigned": float(sum(len(r[4].unassigned) for r in main)),
            "sr_vs_ortools_travel_ratio_heldout": _ratio(held_t["sr_travel"],
                                                         held_t["or_travel"]),
            "sr_vs_ortools_compute_ratio_heldout": _ratio(held_t["sr_compute"],
                                                          held_t["or_compute"], 6),
            "sr_vs_ortools_travel_ratio_worst": round(max(
                (r[2].travel_s / r[4].travel_s for r in served if r[4].travel_s > 0),
                default=float("nan")), 4),
            "sr_vs_ortools_compute_cpu_ratio": _ratio(
                sum(r[5] for r in both), sum(r[6] for r in both), 6),
            "ortools_unassigned_heldout": float(sum(len(r[4].unassigned) for r in held)),
            "ortools_limit_s": limit,
            "sr_lateness_s": round(sum(r[2].lateness_s for r in both), 1),
            "ortools_lateness_s": round(sum(r[4].lateness_s for r in both), 1),
            "sr_within_windows": float(sum(r[2].within_windows for r in both)),
            "ortools_within_windows": float(sum(r[4].within_windows for r in both)),
            "comparison_jobs": float(sum(r[0] for r in both)),
        }
        return out

    def _runs(self, context: PlanningContext, cases: list[tuple[int, int]], limit: float,
              ortools: Any) -> list[tuple[Any, ...]]:
        """Shortest-remain (both variants) and OR-Tools on each ``(jobs, seed)`` case."""
        rows = []
        for n, seed in cases:
            jobs = generate_jobs(context.building, count=n, seed=seed)
            problem = context.problem(jobs, default_robots(3))
            cpu0 = time.process_time()
            sr = ShortestRemainScheduler(preemptive=True).solve(problem)
            sr_cpu = time.process_time() - cpu0
            srn = ShortestRemainScheduler().solve(problem)
            cpu0 = time.process_time()
            ort = ortools(time_limit_s=limit).solve(problem)
            or_cpu = time.process_time() - cpu0
            rows.append((n, seed, sr, srn, ort, sr_cpu, or_cpu))
        return rows

    def _table(self, title: str, rows: list[tuple[Any, ...]], limit: float) -> None:
        lines = [f"planners: {title}: shortest-remain (SR multi-item/preemptive with local "
                 f"search; SRn non-preemptive) vs OR-Tools (hard windows, {limit:g} s time "
                 f"limit per instance, same travel table), robobench, 3 robots",
                 f"{'jobs':>5} {'seed':>5} | {'in windows SR/SRn/OR':>21} | "
                 f"{'lateness s SR/SRn/OR':>22} | {'travel s SR/SRn/OR':>22} | "
                 f"{'SR/OR':>5} | {'unassigned SR/OR':>16} | {'compute s SR/OR':>18}"]
        for n, seed, sr, srn, ort, _, _ in rows:
            ratio = f"{sr.travel_s / ort.travel_s:5.3f}" if ort.travel_s else "  nan"
            lines.append(
                f"{n:>5} {seed:>5} | {sr.within_windows:>6}/{srn.within_windows:>6}/"
                f"{ort.within_windows:>6}  | {sr.lateness_s:>7.0f}/{srn.lateness_s:>6.0f}/"
                f"{ort.lateness_s:>7.0f} | {sr.travel_s:>7.0f}/{srn.travel_s:>6.0f}/"
                f"{ort.travel_s:>7.0f} | {ratio} | {len(sr.unassigned):>7}/"
                f"{len(ort.unassigned):>8} | {sr.compute_s:>8.4f}/{ort.compute_s:>8.2f}")
        print("\n".join(lines), file=sys.stderr)


def _totals(rows: list[tuple[Any, ...]]) -> dict[str, float]:
    """Summed travel (where OR-Tools served every job) and compute time of a set of runs."""
    totals = {"sr_travel": 0.0, "or_travel": 0.0, "sr_compute": 0.0, "or_compute": 0.0,
              "srn_travel": 0.0}
    for _, _, sr, srn, ort, _, _ in rows:
        totals["sr_compute"] += sr.compute_s
        totals["or_compute"] += ort.compute_s
        if not ort.unassigned:  # travel compares only where OR-Tools served every job
            totals["sr_travel"] += sr.travel_s
            totals["srn_travel"] += srn.travel_s
            totals["or_travel"] += ort.travel_s
    return totals


def _ratio(a: float, b: float, digits: int = 4) -> float:
    return round(a / b, digits) if b else float("nan")


@hookimpl
def register_benchmarks() -> list[type[Benchmark]]:
    """The planners benchmark."""
    return [PlannersBenchmark]

"""The ``simulation`` benchmark: how much faster than real time the simulation runs.

All five layers run at 16 Hz per robot, on the real code path: each cycle the robot's two
simulated 181-beam lasers raycast the robobench floor with its people, the executive runs
layer I (data layer), II (ROCO), III (the fuzzy matcher and its localizer), IV (the mission
tree with the route and local planners) and the navigator, and the world integrates the
drive, batteries, doors, elevators and people. Figures:

- ``realtime_factor_1_robot`` / ``realtime_factor_3_robots``: simulated seconds per wall
  second with one (three) robots busy on delivery jobs (targets: >= 100 and >= 30);
- ``default_scenario_wall_s``: wall time of the default scenario
  (``missions/scenarios/working_day.yaml``, target < 120 s);
- ``peak_rss_mb``: the peak resident set size of the process (VmHWM).

``quick`` times 20 simulated seconds instead of 120 and runs the first simulated hour of
the default scenario only.
"""

from __future__ import annotations

import resource
import tempfile
import time
from dataclasses import replace
from pathlib import Path
from typing import ClassVar

import structlog

from executive.hookspecs import hookimpl
from executive.interfaces import Benchmark

log = structlog.get_logger()

ROOT = Path(__file__).resolve().parents[2]
JOBS = (("C2-T12", "C3-T35"), ("post", "C2-T24"), ("kitchen", "C1-T26"))


def busy_realtime_factor(robots: int, sim_s: float) -> float:
    """Simulated / wall seconds of ``robots`` robots busy on jobs for ``sim_s`` seconds."""
    from executive.pluginmanager import load_catalog
    from executive.simclock import SimClock
    from executive.simulation.agents import Blockages, ExecutiveAgent, Task
    from executive.simulation.report import EventLog
    from executive.simulation.world import World, robot_poses
    from executive.spatialdb import load_building

    catalog = load_catalog()
    building = load_building(ROOT / "buildings" / "robobench")
    names = [f"r{i + 1}" for i in range(robots)]
    starts = [JOBS[i % len(JOBS)][0] for i in range(robots)]
    poses = robot_poses(building, names, starts)
    world = World(building=building, robots={n: (poses[n], 1.0) for n in names}, seed=1,
                  catalog=catalog, people_per_floor=3)
    clock = SimClock(start_s=9 * 3600.0)
    blockages = Blockages()
    agents = [ExecutiveAgent(name=n, world=world, clock=clock, catalog=catalog,
                             blockages=blockages) for n in names]
    dt = 1.0 / 16.0
    with tempfile.TemporaryDirectory(prefix="ariadne-bench-") as folder, EventLog(
            Path(folder) / "events.jsonl", clock):
        for k, agent in enumerate(agents):
            pickup, delivery = JOBS[k % len(JOBS)]
            agent.start(Task("job", f"bench-{k}", building.find_place(pickup),
                             building.find_place(delivery)), clock.now_s())
        start = time.perf_counter()
        steps = int(sim_s / dt)
        for _ in range(steps):
            now = clock.now_s()
            for k, agent in enumerate(agents):
                agent.step(now, dt)
                if not agent.busy:  # keep it busy: the next job
                    pickup, delivery = JOBS[(k + 1) % len(JOBS)]
                    agent.start(Task("job", f"bench-{k}", building.find_place(pickup),
                                     building.find_place(delivery)), now)
            world.step(now + dt, dt)
            clock.advance(dt)
        wall = time.perf_counter() - start
    return steps * dt / wall


def default_scenario_wall_s(*, hours: float | None = None) -> float:
    """Wall seconds of the default scenario (optionally cut to its first ``hours``)."""
    from executive.simulation.run import run_simulation
    from executive.simulation.scenario import default_scenario_path, load_scenario

    scenario = load_scenario(default_scenario_path())
    if hours is not None:
        scenario = replace(scenario, duration_s=min(scenario.duration_s, hours * 3600.0))
    with tempfile.TemporaryDirectory(prefix="ariadne-bench-") as folder:
        start = time.perf_counter()
        run_simulation(scenario, out_dir=folder, plots=False)
        return time.perf_counter() - start


def peak_rss_mb() -> float:
    """The process's peak resident set size in MB (VmHWM, else ru_maxrss)."""
    try:
        with open("/proc/self/status", encoding="ascii") as status:
            for line in status:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


class SimulationBenchmark(Benchmark):
    """Simulation speed with all five layers at 16 Hz per robot; the default scenario."""

    name: ClassVar[str] = "simulation"

    def run(self, *, quick: bool = False) -> dict[str, float]:
        """Return the real-time factors, the default scenario's wall time and peak RSS."""
        sim_s = 20.0 if quick else 120.0
        one = busy_realtime_factor(1, sim_s)
        three = busy_realtime_factor(3, sim_s)
        wall = default_scenario_wall_s(hours=1.0 if quick else None)
        figures = {
            "realtime_factor_1_robot": round(one, 1),
            "realtime_factor_3_robots": round(three, 1),
            "default_scenario_wall_s": round(wall, 1),
            "peak_rss_mb": round(peak_rss_mb(), 1),
        }
        log.info("benchmark_finished", layer="simulation", bench=self.name, quick=quick,
                 **figures)
        return figures


@hookimpl
def register_benchmarks() -> list[type[Benchmark]]:
    """The simulation benchmark."""
    return [SimulationBenchmark]

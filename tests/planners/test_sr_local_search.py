"""The local search after the shortest-remain pass: it only ever saves travel, keeps every
window, capacity and precedence, stays deterministic and within its step budget."""

from __future__ import annotations

from collections import Counter

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from executive.datatypes import Job
from executive.jobs import DispatchProblem, PlanningContext, RobotSpec, Schedule, default_robots
from plugins.planners.lilim import generate_jobs
from plugins.planners.shortest_remain import ShortestRemainScheduler
from plugins.planners.sr_local_search import PairRelocation, SearchRoute


def check_feasible(schedule: Schedule, problem: DispatchProblem) -> None:
    """Every robot's plan can be driven: each stop reached from the previous one in time,
    never before its window, loads within capacity and slots, pickup before delivery on
    the same robot, ``late_s`` and ``travel_s`` as the stops say."""
    table = problem.table
    index = {label: i for i, label in enumerate(table.labels)}
    jobs = {j.id: j for j in problem.jobs}
    s = problem.service_s
    travel = 0.0
    handed = {x.job for ss in schedule.stops.values() for x in ss if x.kind == "handover"}
    for r, spec in enumerate(problem.robots):
        stops = schedule.stops[spec.name]
        if any(x.kind not in ("pickup", "delivery") or x.job in handed for x in stops):
            continue  # charging / hand-over plans are checked by their own tests
        q, t, kg, count = int(problem.robot_start[r]), spec.available_from_s, 0.0, 0
        onboard: set[str] = set()
        for stop in stops:
            p = index[stop.place]
            job = jobs[stop.job]
            window = job.pickup_window_s if stop.kind == "pickup" else job.delivery_window_s
            assert stop.arrive_s >= t + table.travel_s[q, p] - 1e-6
            assert stop.arrive_s >= window[0] - 1e-6
            assert stop.depart_s == pytest.approx(stop.arrive_s + s)
            assert stop.late_s == pytest.approx(max(0.0, stop.arrive_s - window[1]), abs=1e-6)
            travel += table.travel_s[q, p]
            if stop.kind == "pickup":
                onboard.add(job.id)
                kg += job.payload_kg
                count += 1
            else:
                assert job.id in onboard  # picked up before, by this robot
                onboard.remove(job.id)
                kg -= job.payload_kg
                count -= 1
            assert kg <= spec.capacity_kg + 1e-9 and count <= spec.slots
            q, t = p, stop.depart_s
        assert not onboard
    if all(x.kind in ("pickup", "delivery") for ss in schedule.stops.values() for x in ss):
        assert schedule.travel_s == pytest.approx(travel)


@pytest.mark.parametrize(("count", "seed"), [(20, 120), (50, 150), (80, 4)])
def test_search_saves_travel_and_keeps_every_window(context: PlanningContext, count: int,
                                                    seed: int) -> None:
    jobs = generate_jobs(context.building, count=count, seed=seed)
    problem = context.problem(jobs, default_robots(3))
    greedy = ShortestRemainScheduler(preemptive=True, local_search=False).solve(problem)
    best = ShortestRemainScheduler(preemptive=True).solve(problem)
    check_feasible(greedy, problem)
    check_feasible(best, problem)
    assert best.travel_s < 0.95 * greedy.travel_s  # these instances leave room
    assert best.assigned_ids() == greedy.assigned_ids() == {j.id for j in jobs}
    assert best.within_windows >= greedy.within_windows
    assert best.lateness_s <= greedy.lateness_s + 1e-6
    again = ShortestRemainScheduler(preemptive=True).solve(problem)
    assert again.stops == best.stops  # deterministic: a step budget, no clock


def test_budget_bounds_the_search(context: PlanningContext) -> None:
    jobs = generate_jobs(context.building, count=60, seed=11)
    problem = context.problem(jobs, default_robots(3))
    none = ShortestRemainScheduler(preemptive=True, search_steps=0).solve(problem)
    off = ShortestRemainScheduler(preemptive=True, local_search=False).solve(problem)
    some = ShortestRemainScheduler(preemptive=True, search_steps=2000).solve(problem)
    full = ShortestRemainScheduler(preemptive=True).solve(problem)
    assert none.travel_s == off.travel_s
    assert full.travel_s <= some.travel_s <= off.travel_s
    assert some.travel_s < off.travel_s
    sr = ShortestRemainScheduler()
    assert sr.search_budget(10_000) - sr.search_budget(1000) \
        == 10 * (sr.search_budget(1000) - sr.search_budget(100))  # linear in jobs


def test_non_preemptive_search_keeps_one_item_on_board(context: PlanningContext) -> None:
    jobs = generate_jobs(context.building, count=40, seed=8)
    problem = context.problem(jobs, default_robots(3))
    plain = ShortestRemainScheduler().solve(problem)
    searched = ShortestRemainScheduler(local_search=True).solve(problem)
    check_feasible(searched, problem)
    assert searched.travel_s <= plain.travel_s
    assert searched.within_windows >= plain.within_windows
    for stops in searched.stops.values():
        carried = 0
        for s in stops:
            carried += 1 if s.kind == "pickup" else -1
            assert carried <= 1


def test_robots_with_charging_keep_their_plan(context: PlanningContext) -> None:
    jobs = generate_jobs(context.building, count=30, seed=3)
    robots = [RobotSpec(name="r1", battery=0.2, reserve=0.15, drain_per_s=1 / 7200),
              RobotSpec(name="r2"), RobotSpec(name="r3")]
    problem = context.problem(jobs, robots)
    off = ShortestRemainScheduler(preemptive=True, local_search=False).solve(problem)
    on = ShortestRemainScheduler(preemptive=True).solve(problem)
    assert any(s.kind == "charge" for s in off.stops["r1"])
    assert on.stops["r1"] == off.stops["r1"]
    assert on.assigned_ids() == off.assigned_ids()
    check_feasible(on, problem)


def test_battery_forecast_refuses_a_move() -> None:
    # Two places 100 s apart, the charger at place 0. Job 0 goes from place 0 to place 1;
    # r1 starts at place 1 (200 s of travel), r2 at place 0 (100 s) but its battery
    # would not bring it back to the charger after the delivery.
    travel = np.array([[0.0, 100.0], [100.0, 0.0]])
    routes = [SearchRoute(nodes=[0, 1], start_place=1, start_s=0.0, capacity_kg=10, slots=3),
              SearchRoute(nodes=[], start_place=0, start_s=0.0, capacity_kg=10, slots=3,
                          battery=0.2, reserve=0.15, drain_per_s=0.05 / 150)]
    search = PairRelocation(travel_s=travel, service_s=10.0, place=[0, 1], opens=[0.0, 0.0],
                            closes=[1e9, 1e9], kg=[1.0, 1.0], routes=routes,
                            to_charger_s=[0.0, 100.0])
    assert search.run(budget=1000).moves == 0  # r2 could not get back to the charger
    routes[1].battery = 1.0
    search = PairRelocation(travel_s=travel, service_s=10.0, place=[0, 1], opens=[0.0, 0.0],
                            closes=[1e9, 1e9], kg=[1.0, 1.0], routes=routes,
                            to_charger_s=[0.0, 100.0])
    result = search.run(budget=1000)
    assert result.moves == 1 and routes[1].nodes == [0, 1] and result.saved_s == 100.0


def test_moved_jobs_explain_the_move(context: PlanningContext) -> None:
    jobs = generate_jobs(context.building, count=30, seed=120)
    problem = context.problem(jobs, default_robots(3))
    schedule = ShortestRemainScheduler(preemptive=True, explain=True).solve(problem)
    moved = [e for e in schedule.explain.values() if "local_search" in e]
    assert moved
    for entry in moved:
        assert entry["robot"] == entry["local_search"]["to"] != entry["local_search"]["from"]
        assert "local search" in entry["why"]
    for job_id, entry in schedule.explain.items():
        assert job_id in schedule.assignments[entry["robot"]]


_places = st.sampled_from(["post", "kitchen", "C2-T11", "C3-T39", "C1-T27", "Müller, Anna",
                           "C1-T15", "C2-T22", "meeting"])


@settings(max_examples=30, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(st.tuples(_places, _places, st.integers(28800, 36000), st.integers(0, 3000),
                          st.integers(0, 3000), st.floats(0, 6)), min_size=1, max_size=25),
       st.integers(1, 3), st.booleans())
def test_search_never_loses_or_worsens(context, rows, robots, preemptive) -> None:
    jobs = [Job(id=f"J{i}", pickup=p, delivery=d, pickup_window_s=(a, a + w),
                delivery_window_s=(a, a + w + w2), payload_kg=kg)
            for i, (p, d, a, w, w2, kg) in enumerate(rows)]
    problem = context.problem(jobs, default_robots(robots))
    off = ShortestRemainScheduler(preemptive=preemptive, local_search=False).solve(problem)
    on = ShortestRemainScheduler(preemptive=preemptive, local_search=True).solve(problem)
    check_feasible(on, problem)
    assert on.assigned_ids() == off.assigned_ids()
    assert Counter(j for j, _ in on.unassigned) == Counter(j for j, _ in off.unassigned)
    assert on.travel_s <= off.travel_s + 1e-6
    assert on.lateness_s <= off.lateness_s + 1e-6
    assert set(on.late) <= set(off.late)

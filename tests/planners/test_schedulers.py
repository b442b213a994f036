"""Schedulers: shortest-remain (both variants), availability, hand-over, explain, OR-Tools,
and the property that no job is ever silently dropped."""

from __future__ import annotations

import builtins
from collections import Counter
from dataclasses import replace

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from executive.datatypes import Job, JobState
from executive.errors import PlanningError
from executive.jobs import JobBook, PlanningContext, RobotSpec, default_robots, load_jobs
from executive.spatialdb import Person, PersonsTable
from plugins.planners.lilim import generate_jobs
from plugins.planners.ortools_scheduler import OrToolsScheduler
from plugins.planners.shortest_remain import ShortestRemainScheduler

from .conftest import JOBS


def _served_in_order(schedule, problem) -> None:
    """Every robot's stops are in time order; each pickup precedes its delivery."""
    for stops in schedule.stops.values():
        times = [s.arrive_s for s in stops]
        assert times == sorted(times)
        for s in stops:
            if s.kind == "delivery":
                pick = [p for p in stops if p.kind == "pickup" and p.job == s.job]
                assert pick and pick[-1].arrive_s <= s.arrive_s


@pytest.mark.parametrize("preemptive", [False, True])
def test_shortest_remain_serves_a_day(context: PlanningContext, preemptive: bool) -> None:
    jobs = generate_jobs(context.building, count=60, seed=5)
    problem = context.problem(jobs, default_robots(3))
    schedule = ShortestRemainScheduler(preemptive=preemptive).solve(problem)
    assert schedule.assigned_ids() == {j.id for j in jobs}
    assert not schedule.unassigned
    assert schedule.travel_s > 0
    _served_in_order(schedule, problem)
    for stops in schedule.stops.values():
        for s in stops:
            job = next((j for j in jobs if j.id == s.job), None)
            if job is not None and s.kind == "pickup":
                assert s.arrive_s >= job.pickup_window_s[0]  # never before the window
    if not preemptive:
        for stops in schedule.stops.values():
            carried = 0
            for s in stops:
                carried += {"pickup": 1, "delivery": -1}.get(s.kind, 0)
                assert carried <= 1


def test_mixed_file_reports_each_refusal_with_id(context: PlanningContext) -> None:
    jobs = load_jobs(JOBS / "mixed.yaml")
    schedule = ShortestRemainScheduler().schedule(jobs, default_robots(2), context=context)
    reasons = dict(schedule.unassigned)
    assert set(reasons) == {"nowhere", "tight", "heavy"}
    assert "unknown place 'Atlantis'" in reasons["nowhere"]
    assert reasons["tight"].startswith("job tight: delivery window closes")
    assert "exceeds every robot's capacity" in reasons["heavy"]
    assert all(why.startswith(f"job {job}:") for job, why in reasons.items())
    assert schedule.assigned_ids() == {"ok"}


def test_person_without_office_is_refused(context: PlanningContext) -> None:
    building = context.building
    persons = PersonsTable.from_persons(list(building.persons) + [
        Person("Ohnebüro", "Olga", "olga@robobench.example", "+49-1", "")])
    ctx = PlanningContext(building.with_persons(persons), context.graph)
    job = Job(id="J9", pickup="post", delivery="Ohnebüro, Olga")
    schedule = ShortestRemainScheduler().schedule([job], default_robots(1), context=ctx)
    assert schedule.unassigned == [("J9", schedule.unassigned[0][1])]
    assert "has no office" in schedule.unassigned[0][1]


def test_explain_names_cost_terms_and_next_best(context: PlanningContext) -> None:
    jobs = generate_jobs(context.building, count=10, seed=2)
    schedule = ShortestRemainScheduler(explain=True).schedule(
        jobs, default_robots(3), context=context)
    assert set(schedule.explain) == {j.id for j in jobs}
    entry = next(iter(schedule.explain.values()))
    assert {"travel_s", "elevator_s", "door_s", "lateness_s", "battery_after"} \
        <= set(entry["terms"])
    assert entry["next_best"]["robot"] != entry["robot"]
    assert entry["terms"]["cost"] <= entry["next_best"]["terms"]["cost"] + 1e-6
    assert "explain" in schedule.to_json(explain=True)


def test_low_battery_sends_the_robot_to_charge(context: PlanningContext) -> None:
    jobs = generate_jobs(context.building, count=30, seed=3)
    robot = RobotSpec(name="r1", battery=0.2, reserve=0.15, drain_per_s=1 / 7200)
    schedule = ShortestRemainScheduler().schedule(jobs, [robot], context=context)
    kinds = [s.kind for s in schedule.stops["r1"]]
    assert "charge" in kinds
    assert kinds.index("charge") < len(kinds) - 1  # and works on afterwards
    assert schedule.assigned_ids() == {j.id for j in jobs}


def test_fault_hands_the_item_over_with_custody(context: PlanningContext) -> None:
    jobs = [Job(id="A", pickup="post", delivery="C3-T39",
                pickup_window_s=(9 * 3600, 10 * 3600), delivery_window_s=(9 * 3600, 12 * 3600))]
    robots = default_robots(2)
    problem = context.problem(jobs, [robots[0], replace(robots[1], available_from_s=9 * 3600)])
    sr = ShortestRemainScheduler(preemptive=True)
    before = sr.solve(problem)
    holder = next(r for r, ids in before.assignments.items() if ids == ["A"])
    pickup = next(s for s in before.stops[holder] if s.kind == "pickup")
    after = sr.replan(problem, robot=holder, at_s=pickup.depart_s)
    other = next(r for r in after.assignments if r != holder)
    assert after.assignments[other] == ["A"]
    assert any(s.kind == "handover" for s in after.stops[holder])
    holders = [c.holder for c in after.custody["A"]]
    assert holders[0] == holder and other in holders and holders[-1] == "C3-T39"
    book = JobBook()
    book.submit(jobs[0])
    after.record(book)
    assert book.get("A").state is JobState.DELIVERED and book.get("A").robot == other
    with pytest.raises(KeyError):
        sr.replan(problem, robot="nobody", at_s=0)


def test_fault_without_recovery_reports_the_job(context: PlanningContext) -> None:
    jobs = [Job(id="A", pickup="post", delivery="C3-T39")]
    problem = context.problem(jobs, default_robots(1))
    schedule = ShortestRemainScheduler().replan(problem, robot="r1", at_s=0.0)
    assert schedule.assigned_ids() == set()
    assert schedule.unassigned[0][0] == "A" and "no robot" in schedule.unassigned[0][1]


_places = st.sampled_from(["post", "kitchen", "C2-T11", "C3-T39", "C1-T27", "Müller, Anna",
                           "Atlantis", "Müller", "Ohnebüro", "C2-T2x", "meeting"])


@settings(max_examples=40, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(st.tuples(_places, _places, st.integers(0, 86000), st.integers(0, 4000),
                          st.integers(0, 4000), st.floats(0, 30)), max_size=25),
       st.integers(1, 4), st.booleans(), st.booleans())
def test_no_job_is_ever_silently_dropped(context, rows, robots, preemptive, fault) -> None:
    persons = PersonsTable.from_persons(list(context.building.persons) + [
        Person("Ohnebüro", "Olga", "olga@robobench.example", "+49-1", "")])
    ctx = PlanningContext(context.building.with_persons(persons), context.graph)
    jobs = [Job(id=f"J{i}", pickup=p, delivery=d, pickup_window_s=(a, a + w),
                delivery_window_s=(a, a + w + w2), payload_kg=kg)
            for i, (p, d, a, w, w2, kg) in enumerate(rows)]
    jobs.append(jobs[0] if jobs else Job(id="dup", pickup="post", delivery="kitchen"))
    problem = ctx.problem(jobs, default_robots(robots))
    sr = ShortestRemainScheduler(preemptive=preemptive)
    schedule = sr.replan(problem, robot="r1", at_s=10 * 3600) if fault else sr.solve(problem)
    assigned = schedule.assigned_ids()
    unassigned = [j for j, _ in schedule.unassigned]
    assert all(reason for _, reason in schedule.unassigned)
    # As multisets: a duplicate id is one assigned job plus one refusal.
    assert Counter(assigned) + Counter(unassigned) == Counter(j.id for j in jobs)


def test_unreachable_floor_is_refused_with_the_cut(robobench) -> None:
    from executive.spatialdb import Topology
    from executive.traveltime import TravelGraph

    graph = TravelGraph(Topology.from_building(robobench))
    lift_edges = graph.blocked_edges([30, 31])
    for k in lift_edges:  # take the elevators out of service in the graph itself
        graph.edge_cost_s[k] = float("inf")
    graph.arc_cost_s = [graph.edge_cost_s[k] for k in graph.edge_ids]
    ctx = PlanningContext(robobench, graph)
    job = Job(id="up", pickup="post", delivery="C3-T39")
    schedule = ShortestRemainScheduler().schedule([job], default_robots(1), context=ctx)
    assert schedule.unassigned[0][0] == "up"
    assert "cannot be reached" in schedule.unassigned[0][1]


def test_ortools_solves_a_small_batch(context: PlanningContext) -> None:
    pytest.importorskip("ortools")
    jobs = generate_jobs(context.building, count=12, seed=9)
    problem = context.problem(jobs, default_robots(2))
    schedule = OrToolsScheduler(time_limit_s=1.0, explain=True).solve(problem)
    assert schedule.assigned_ids() | {j for j, _ in schedule.unassigned} == {j.id for j in jobs}
    assert schedule.within_windows == len(schedule.assigned_ids())
    _served_in_order(schedule, problem)
    sr = ShortestRemainScheduler().solve(problem)
    assert schedule.travel_s <= sr.travel_s * 1.05


def test_ortools_missing_gives_one_line(monkeypatch, context: PlanningContext) -> None:
    real = builtins.__import__

    def fake(name, *args, **kwargs):
        if name.startswith("ortools"):
            raise ImportError(name)
        return real(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", fake)
    with pytest.raises(PlanningError) as info:
        OrToolsScheduler().schedule([], default_robots(1), context=context)
    assert "pip install 'ariadne-executive[ortools]'" in str(info.value)
    assert "\n" not in str(info.value)


def test_multi_item_batches_within_slots_and_serves_open_jobs(context: PlanningContext) -> None:
    jobs = generate_jobs(context.building, count=60, seed=5)
    jobs.append(Job(id="open", pickup="C3-T39", delivery="C1-T27"))  # no windows at all
    problem = context.problem(jobs, default_robots(3))
    schedule = ShortestRemainScheduler(preemptive=True).solve(problem)
    assert schedule.assigned_ids() == {j.id for j in jobs}
    most = 0
    for stops in schedule.stops.values():
        carried = 0
        for s in stops:
            carried += {"pickup": 1, "delivery": -1}.get(s.kind, 0)
            assert carried <= 3  # RobotSpec.slots
            most = max(most, carried)
    assert most >= 2  # it does carry several items on one tour
    single = ShortestRemainScheduler().solve(problem)
    assert schedule.travel_s < single.travel_s

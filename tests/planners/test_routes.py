"""Route planners: single and multi floor, optimality, blocking, the cut, travel table."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from executive.errors import PlanningError
from executive.spatialdb import Building, Topology, generate_building
from executive.traveltime import TravelGraph, TravelModel, travel_table
from plugins.planners.graph_route import BreadthFirstRoutePlanner, TimeWeightedRoutePlanner

PLANNERS = [TimeWeightedRoutePlanner, BreadthFirstRoutePlanner]


@pytest.mark.parametrize("cls", PLANNERS)
def test_same_corridor_route_passes_the_fire_door(cls, topology: Topology) -> None:
    route = cls().plan(topology, "C2-T11", "C2-T13")
    assert route.corridors == (0,)
    assert route.floors == (0,)
    assert route.doors == (1,)  # fire door 1 stands between them in corridor 0
    assert route.elevator_rides == 0
    model = TravelModel()
    assert route.estimated_s == pytest.approx(route.length_m / model.speed_mps
                                              + model.door_passage_s)


@pytest.mark.parametrize("cls", PLANNERS)
def test_multi_floor_route_rides_an_elevator(cls, topology: Topology) -> None:
    route = cls().plan(topology, "Müller, Anna", "C3-T39")
    assert route.floors == (0, 2)
    assert route.elevator_rides == 1
    assert route.corridors[0] == 0 and route.corridors[-1] == 24
    assert any(c in (30, 31) for c in route.corridors)
    ride = next(leg for leg in route.legs if leg.to_floor is not None)
    assert (ride.floor, ride.to_floor) == (0, 2)


def test_time_weighted_is_optimal_against_the_travel_table(robobench: Building,
                                                           topology: Topology) -> None:
    rooms = sorted(robobench.offices_by_designator)[::7]
    places = [robobench.find_place(r) for r in rooms]
    table = travel_table(TravelGraph(topology), places)
    planner = TimeWeightedRoutePlanner()
    bfs = BreadthFirstRoutePlanner()
    for i, a in enumerate(places):
        for j, b in enumerate(places):
            route = planner.plan(topology, a, b)
            assert route.estimated_s == pytest.approx(table.travel_s[i, j], abs=1e-6)
            assert bfs.plan(topology, a, b).estimated_s >= route.estimated_s - 1e-6


def test_blocked_corridor_is_avoided(topology: Topology) -> None:
    planner = TimeWeightedRoutePlanner()
    free = planner.plan(topology, "C2-T11", "C3-T39")
    used = next(c for c in free.corridors if c in (30, 31))
    other = 61 - used
    detour = planner.plan(topology, "C2-T11", "C3-T39", blocked_corridors=[used])
    assert used not in detour.corridors and other in detour.corridors
    assert detour.estimated_s >= free.estimated_s
    # The lobby of floor 0 is the only way on from the west wing: the cut is named.
    with pytest.raises(PlanningError, match="the cut is blocked corridor 2$"):
        planner.plan(topology, "C2-T11", "C3-T11", blocked_corridors=[2])


def test_blocked_door_is_avoided_or_named(topology: Topology) -> None:
    planner = TimeWeightedRoutePlanner()
    with pytest.raises(PlanningError, match="the cut is blocked door 1"):
        planner.plan(topology, "C2-T11", "C2-T13", blocked_doors=[1])


def test_cut_names_the_blocked_elevators(topology: Topology) -> None:
    for cls in PLANNERS:
        with pytest.raises(PlanningError, match="the cut is blocked corridors 30, 31"):
            cls().plan(topology, "C2-T11", "C3-T39", blocked_corridors=[30, 31])


def test_missing_link_is_named() -> None:
    building = generate_building(corridors=12, wall_elements=200, levels=2, seed=1)
    # Cut the elevators out of the file: floor 1 has no link to floor 0 any more.
    from dataclasses import replace

    cut = replace(building, corridors=tuple(c for c in building.corridors if not c.is_elevator))
    cut = cut.with_persons(building.persons)
    topology = Topology.from_building(cut)
    upper = next(d for d, (c, _) in cut.offices_by_designator.items() if cut.level_of(c) == 1)
    lower = next(d for d, (c, _) in cut.offices_by_designator.items() if cut.level_of(c) == 0)
    with pytest.raises(PlanningError, match="missing link"):
        TimeWeightedRoutePlanner().plan(topology, lower, upper)


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 10_000), st.integers(0, 10_000))
def test_generated_building_routes_agree(seed_a: int, seed_b: int) -> None:
    topology = _generated()
    rooms = sorted(topology.building.offices_by_designator)
    a, b = rooms[seed_a % len(rooms)], rooms[seed_b % len(rooms)]
    timed = TimeWeightedRoutePlanner().plan(topology, a, b)
    graph = TravelGraph(topology)
    pa, pb = topology.building.find_place(a), topology.building.find_place(b)
    exact = travel_table(graph, [pa, pb]).travel_s[0, 1]
    assert math.isclose(timed.estimated_s, exact, abs_tol=1e-6)
    assert timed.floors[0] == pa.floor and timed.floors[-1] == pb.floor


_CACHE: dict[str, Topology] = {}


def _generated() -> Topology:
    if "t" not in _CACHE:
        _CACHE["t"] = Topology.from_building(
            generate_building(corridors=60, wall_elements=600, levels=3, seed=2))
    return _CACHE["t"]


def test_travel_table_components(robobench: Building, topology: Topology) -> None:
    places = [robobench.find_place(p) for p in ("C2-T11", "C2-T13", "C3-T39")]
    table = travel_table(TravelGraph(topology), places)
    model = TravelModel()
    assert table.travel_s[0, 0] == 0
    assert table.door_s[0, 1] == model.door_passage_s
    assert table.elevator_s[0, 1] == 0
    assert table.elevator_s[0, 2] == pytest.approx(model.ride_s(2))
    assert table.travel_s[0, 2] == pytest.approx(table.travel_s[2, 0], rel=1e-9)

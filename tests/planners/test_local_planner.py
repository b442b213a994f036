"""Local planner: drive segments, door and elevator actions with codes, fuzzy advice."""

from __future__ import annotations

from executive.datatypes import ActionKind, Advice, Secret
from executive.spatialdb import Building, Topology
from plugins.planners.graph_route import TimeWeightedRoutePlanner
from plugins.planners.local_planner import CorridorLocalPlanner


def _route(building: Building, topology: Topology, a: str, b: str):
    goal = building.find_place(b)
    route = TimeWeightedRoutePlanner().plan(topology, building.find_place(a), goal)
    return CorridorLocalPlanner().actions(building, route, goal=goal)


def test_fire_door_is_opened_with_its_code_and_passed_centred(robobench, topology) -> None:
    route = _route(robobench, topology, "C2-T11", "C2-T13")
    kinds = [a.kind for a in route.actions]
    opened = [a for a in route.actions if a.kind is ActionKind.OPEN_DOOR]
    assert len(opened) == 1
    door = opened[0]
    assert door.code == robobench.corridor(0).code("door", 1)
    assert isinstance(door.code, Secret)
    centred = [a for a in route.actions if a.kind is ActionKind.DRIVE_CENTRED]
    assert centred and centred[0].at_m <= 9.0 <= centred[0].until_m  # door 1 centre 9.0 m
    assert door.at_m < centred[0].at_m  # opened before the robot gets there
    assert kinds[-1] is ActionKind.STOP_AT_DOOR
    stop = route.actions[-1]
    assert stop.target == "C2-T13" and stop.params["sign_at_m"] is not None
    positions = [a.at_m for a in route.actions]
    assert positions == sorted(positions)  # in travel order along the corridor


def test_elevator_call_and_floor_codes(robobench, topology) -> None:
    route = _route(robobench, topology, "Müller, Anna", "C3-T39")
    call = next(a for a in route.actions if a.kind is ActionKind.CALL_ELEVATOR)
    select = next(a for a in route.actions if a.kind is ActionKind.SELECT_FLOOR)
    car = robobench.corridor(call.params["elevator"])
    assert call.code == car.code("call", 0)
    assert select.code == car.code("floor", 2) and select.params["floor"] == 2
    lines = [a for a in route.actions if a.kind is ActionKind.FOLLOW_LINE]
    assert len(lines) >= 3  # into the lobby's line, in the car, out of the car
    for action in route.actions:
        public = action.public()
        assert "code" not in public
        assert all(not isinstance(v, Secret) for v in public.values())


def test_fuzzy_state_variables_along_the_route(robobench, topology) -> None:
    route = _route(robobench, topology, "Müller, Anna", "C3-T39")
    advices = {v.advice for v in route.advice}
    assert {Advice.KEEP_RIGHT, Advice.FOLLOW_LINE, Advice.STOP_AT, Advice.SLOW} <= advices
    assert advices & {Advice.TURN_LEFT, Advice.TURN_RIGHT}
    assert all(0.0 <= v.strength <= 1.0 for v in route.advice)
    assert all(v.corridor in route.corridors for v in route.advice)
    assert route.advice[-1].advice is Advice.STOP_AT


def test_turn_direction_follows_the_branch_side(robobench, topology) -> None:
    # Corridor 0 heads south; its branch to the crossbar is on its left (east) side, and the
    # route from C2-T11 (at 4.8 m) drives towards increasing along: a left turn.
    route = _route(robobench, topology, "C2-T11", "C1-T12")
    turns = [v for v in route.advice if v.corridor == 0 and v.advice in
             (Advice.TURN_LEFT, Advice.TURN_RIGHT)]
    assert [t.advice for t in turns] == [Advice.TURN_LEFT]

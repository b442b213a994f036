"""Fleet traffic in the simulator: doorways, parking spots, pickup places, elevator doors."""

from __future__ import annotations

import math

from executive.datatypes import JobState, Pose
from executive.simclock import SimClock
from executive.simulation.run import PARK_CLEAR_M, Simulation, parking_spots
from executive.simulation.world import DOOR_HOLD_M, SimDeviceBus
from tests.simulation.conftest import scripted_factory
from tests.simulation.test_server import BASE, accounted
from tests.simulation.test_world import building, make_world  # noqa: F401


def test_parking_spots_keep_off_elevators_chargers_and_corridor_mouths(building) -> None:  # type: ignore[no-untyped-def]  # noqa: F811
    spots = parking_spots(building)
    assert len(spots) == 6 and len({s.name for s in spots}) == 6  # two per floor's hall
    for spot in spots:
        hall = building.corridor(spot.corridor)
        assert not hall.is_elevator and hall.width_m >= 3.0
        assert abs(spot.lateral_m) + 0.3 < hall.width_m / 2.0  # the body inside the hall
        assert 1.0 <= spot.along_m <= hall.length_m - 1.0  # off the corridor mouths
        for point in hall.branch_points:  # no elevator door in the wall beside it
            same_wall = point[1] * spot.lateral_m > 0.5
            assert not (same_wall and abs(point[0] - spot.along_m) < PARK_CLEAR_M)
        for _side, e in hall.elements():
            if e.is_charger:
                assert spot.lateral_m > 0 or abs(e.centre_m - spot.along_m) >= PARK_CLEAR_M


def test_one_robot_at_a_time_in_a_doorway(building, sim_catalog) -> None:  # type: ignore[no-untyped-def]  # noqa: F811
    world = make_world(building, sim_catalog, starts=("C1-T12", "C1-T14"), people=0)
    clock = SimClock()
    a, b = SimDeviceBus(world, "r1", clock), SimDeviceBus(world, "r2", clock)
    door = next(n for n, info in world.door_info.items() if info.elevator is None)
    info = world.door_info[door]
    world.robots["r1"].drive.place(Pose(info.x_m + 1.0, info.y_m, 0.0, info.floor))
    assert a.reserve_door(door) and a.reserve_door(door)  # free, then still its own
    assert not b.reserve_door(door)  # r1 is in the doorway
    a.release_door(door)
    assert b.reserve_door(door)
    # a holder that went away (an aborted passage) does not block the door for ever
    world.robots["r2"].drive.place(Pose(info.x_m - 1.0, info.y_m, 0.0, info.floor))
    assert not a.reserve_door(door)
    world.robots["r2"].drive.place(Pose(info.x_m + DOOR_HOLD_M + 2.0, info.y_m, 0.0,
                                        info.floor))
    assert a.reserve_door(door)


def test_the_car_doors_are_open_only_for_the_robot_they_opened_for(building, sim_catalog) -> None:  # type: ignore[no-untyped-def]  # noqa: F811
    world = make_world(building, sim_catalog, starts=("C1-T12", "C1-T14"), people=0)
    clock = SimClock()
    a, b = SimDeviceBus(world, "r1", clock), SimDeviceBus(world, "r2", clock)
    car = world.elevators[30]
    car.state, car.stop = "open", 0
    car.rider = "r1"  # r1 is getting out
    b.call_elevator(30, 0, building.corridor(30).code("call", 0))
    assert a.elevator_state(30).doors_open
    assert not b.elevator_state(30).doors_open  # not while r1 is still inside
    car.rider = None  # r1 is out: r2 is first in line for the empty car
    assert b.elevator_state(30).doors_open
    assert not a.elevator_state(30).doors_open  # r1 did not call: not its doors now


JOBS_ONE_PLACE = """
- {id: P1, pickup: post, delivery: C1-T26, pickup_window: ["08:05", "09:00"]}
- {id: P2, pickup: post, delivery: C2-T24, pickup_window: ["08:05", "09:00"]}
- {id: P3, pickup: kitchen, delivery: C3-T35, pickup_window: ["08:05", "09:00"]}
"""


def test_one_robot_at_a_time_goes_to_a_pickup_place(scenario_text, sim_catalog) -> None:  # type: ignore[no-untyped-def]
    sim = Simulation(scenario_text(BASE, jobs=JOBS_ONE_PLACE), catalog=sim_catalog,
                     agent_factory=scripted_factory())
    report = sim.run()
    accounted(report)
    book = sim.server.book
    assigned = {j: next(t.at_s for t in book.history(j) if t.dest is JobState.ASSIGNED)
                for j in ("P1", "P2", "P3")}
    picked = {j: next(t.at_s for t in book.history(j) if t.dest is JobState.PICKED_UP)
              for j in ("P1", "P2")}
    first, second = sorted(("P1", "P2"), key=assigned.get)
    assert assigned[second] >= picked[first]  # the second robot set off once the first had it
    assert math.isclose(assigned["P3"], min(assigned.values()))  # another place: at once
    assert report["jobs"]["delivered"] == 3

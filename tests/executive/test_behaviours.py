"""Built-in behaviours driven tick by tick with a fake clock and fake devices; mode machines."""

from __future__ import annotations

import dataclasses

import py_trees
import pytest
import structlog
from py_trees.common import Status

from executive.context import FakeClock, FakeDeviceBus, RobotContext, RobotState
from executive.missions.build import build_tree
from executive.missions.loader import load_mission
from executive.modes import DOOR, TABLES, ModeMachine, machines_dot
from executive.spatialdb import load_building
from tests.conftest import BUILDINGS
from tests.missions.conftest import MISSIONS


@pytest.fixture(scope="module")
def tiny():
    return load_building(BUILDINGS / "tiny")


def _world(building, namespace: str, **state):
    clock = FakeClock(0.0)
    devices = FakeDeviceBus(clock, door_delay_s=2.0)
    ctx = RobotContext(clock=clock, devices=devices, building=building,
                       state=RobotState(**state), robot="r1")
    client = py_trees.blackboard.Client(name="t", namespace=namespace)
    client.register_key("context", access=py_trees.common.Access.WRITE)
    client.set("context", ctx, overwrite=True)
    return ctx, clock, devices


def _mission(tmp_path, registry, body: str):
    path = tmp_path / "m.yaml"
    path.write_text("name: m\ntree:\n" + body, encoding="utf-8")
    return load_mission(path, registry=registry)


def test_pass_door_requests_waits_and_passes(tmp_path, registry, tiny) -> None:
    ctx, clock, devices = _world(tiny, "/door", corridor=1, along_m=6.0)
    root = build_tree(_mission(tmp_path, registry, "  type: pass_door\n  door: 1\n"),
                      registry=registry, namespace="/door")
    root.tick_once()
    assert root.status == Status.RUNNING
    assert ctx.machines.door.state == "waiting"
    assert devices.requests == [("door", 1)]
    clock.advance(2.0)
    root.tick_once()
    assert ctx.machines.door.state == "passing"
    assert ctx.target.active and ctx.target.along_m == pytest.approx(9.5)
    ctx.state.along_m = 9.5  # the drive got there
    root.tick_once()
    assert root.status == Status.SUCCESS
    assert ctx.machines.door.state == "done"


def test_jammed_door_fails_with_an_incident(tmp_path, registry, tiny) -> None:
    ctx, clock, devices = _world(tiny, "/jam", corridor=1, along_m=6.0)
    devices.jam_door(1)
    root = build_tree(_mission(tmp_path, registry, "  type: pass_door\n  door: 1\n"),
                      registry=registry, namespace="/jam")
    root.tick_once()
    assert root.status == Status.FAILURE
    assert ctx.machines.door.state == "blocked"
    assert ctx.events.of_kind("incident")[0].data == {"door": 1}


def test_recharge_docks_charges_and_undocks(registry, tiny) -> None:
    ctx, clock, devices = _world(tiny, "/dock", corridor=2, along_m=0.5, battery_fraction=0.1)
    mission = load_mission(MISSIONS / "recharge.yaml", registry=registry)
    root = build_tree(mission, registry=registry, namespace="/dock")
    root.tick_once()  # battery low -> announce, dock: approaching
    assert root.status == Status.RUNNING
    assert ctx.machines.docking.state == "approaching"
    ctx.state.along_m, ctx.state.line_seen = 3.0, True
    ctx.machines.drive.force("autonomous")
    root.tick_once()
    assert ctx.machines.docking.state == "aligning"
    assert ctx.machines.drive.state == "line_tracking"
    devices.contact = True
    root.tick_once()  # contact -> charge starts
    assert ctx.machines.docking.state == "charging" and devices.charging
    ctx.state.battery_fraction = 0.96
    root.tick_once()  # full -> undock sets a target behind
    assert ctx.machines.docking.state == "undocking"
    ctx.state.along_m = 2.0
    root.tick_once()
    assert root.status == Status.SUCCESS
    assert ctx.machines.docking.state == "idle"
    # battery fine: the selector's condition succeeds at once
    root.tick_once()
    assert root.status == Status.SUCCESS


def test_pickup_and_deliver_wait_for_the_payload(tmp_path, registry, tiny) -> None:
    ctx, clock, _ = _world(tiny, "/pd")
    body = ("  type: sequence\n  children:\n    - {type: pickup, item: mail, timeout_s: 60}\n"
            "    - {type: deliver, recipient: Anna, timeout_s: 30}\n")
    root = build_tree(_mission(tmp_path, registry, body), registry=registry, namespace="/pd")
    root.tick_once()
    assert root.status == Status.RUNNING and "mail" in ctx.display
    ctx.state.payload = "mail"
    root.tick_once()
    assert root.status == Status.RUNNING and "Anna" in ctx.display
    clock.advance(31.0)
    root.tick_once()
    assert root.status == Status.FAILURE
    assert ctx.events.of_kind("report")[-1].data == {"recipient": "Anna"}


def test_wait_until_next_occurrence(tmp_path, registry, tiny) -> None:
    ctx, clock, _ = _world(tiny, "/wu")
    clock.set(23 * 3600.0)
    root = build_tree(_mission(tmp_path, registry, "  type: wait_until\n  time: '06:00'\n"),
                      registry=registry, namespace="/wu")
    root.tick_once()
    assert root.status == Status.RUNNING
    clock.set(24 * 3600.0 + 5 * 3600.0)
    root.tick_once()
    assert root.status == Status.RUNNING
    clock.set(24 * 3600.0 + 6 * 3600.0)
    root.tick_once()
    assert root.status == Status.SUCCESS


def test_blackboard_reference_is_read_at_tick_time(tmp_path, registry, tiny) -> None:
    ctx, _, _ = _world(tiny, "/bb", battery_fraction=0.5)
    client = py_trees.blackboard.Client(name="w", namespace="/bb")
    client.register_key("battery_fraction", access=py_trees.common.Access.WRITE)
    client.set("battery_fraction", 0.9, overwrite=True)
    root = build_tree(_mission(tmp_path, registry,
                               "  type: check_battery\n"
                               "  min_fraction: $blackboard.battery_fraction\n"),
                      registry=registry, namespace="/bb")
    root.tick_once()
    assert root.status == Status.FAILURE  # 0.5 < 0.9
    client.set("battery_fraction", 0.4, overwrite=True)
    root.tick_once()
    assert root.status == Status.SUCCESS


def _ride_to_the_exit(tmp_path, registry, namespace):  # type: ignore[no-untyped-def]  # noqa: ANN001, ANN202
    """A ride_elevator tree on robobench's first elevator, from floor 0 to 1, up to the
    moment the robot is to drive out at floor 1."""
    building = load_building(BUILDINGS / "robobench")
    elevator = building.elevators[0]
    ctx, clock, devices = _world(building, namespace, corridor=1, along_m=5.0, floor=0)
    root = build_tree(_mission(tmp_path, registry,
                               f"  type: ride_elevator\n  elevator: {elevator.number}\n"
                               "  to_floor: 1\n"), registry=registry, namespace=namespace)
    ctx.machines.drive.force("autonomous")
    root.tick_once()
    ctx.state.line_seen = True
    root.tick_once()
    ctx.state.corridor, ctx.state.along_m = elevator.number, ctx.target.along_m
    root.tick_once()
    clock.advance(10.0)
    root.tick_once()
    assert ctx.machines.elevator.state == "exiting"
    return ctx, clock, devices, root


def test_a_blocked_way_out_of_the_car_is_waited_out_not_called_again(tmp_path, registry) -> None:
    """Someone stands in front of the car at the destination: each timeout is an incident
    and the robot keeps trying to get out (it once called the car back to the floor it
    came from, drove out forwards there and wedged itself beside the door)."""
    from plugins.behaviours.navigation import EXIT_ATTEMPTS

    ctx, clock, devices, root = _ride_to_the_exit(tmp_path, registry, "/blocked")
    calls = list(devices.requests)
    exit_target = ctx.target
    for attempt in range(1, EXIT_ATTEMPTS):
        clock.advance(61.0)
        root.tick_once()
        assert root.status == Status.RUNNING
        assert ctx.machines.elevator.state == "exiting"
        assert ctx.target == exit_target and devices.requests == calls  # no new call
        assert len(ctx.events.of_kind("incident")) == attempt
    # the way clears: out
    ctx.state.corridor, ctx.state.along_m, ctx.state.floor = (exit_target.corridor,
                                                               exit_target.along_m, 1)
    ctx.state.lateral_m = exit_target.lateral_m
    root.tick_once()
    assert root.status == Status.SUCCESS
    # never clearing, the ride fails after EXIT_ATTEMPTS timeouts
    ctx, clock, devices, root = _ride_to_the_exit(tmp_path, registry, "/never")
    for _ in range(EXIT_ATTEMPTS):
        clock.advance(61.0)
        root.tick_once()
    assert root.status == Status.FAILURE
    assert len(ctx.events.of_kind("incident")) == EXIT_ATTEMPTS


def test_elevator_ride_with_fake_cabin(tmp_path, registry) -> None:
    building = load_building(BUILDINGS / "robobench")
    elevator = building.elevators[0]
    ctx, clock, devices = _world(building, "/lift", corridor=1, along_m=5.0, floor=0)
    root = build_tree(_mission(tmp_path, registry,
                               f"  type: ride_elevator\n  elevator: {elevator.number}\n"
                               "  to_floor: 1\n"), registry=registry, namespace="/lift")
    ctx.machines.drive.force("autonomous")
    root.tick_once()  # called; the cabin is already at stop 0 with its doors open
    assert ctx.machines.elevator.state == "doors_open"
    assert devices.requests == [("elevator", elevator.number)]
    root.tick_once()  # no line seen yet: the guard keeps the robot out
    assert ctx.machines.elevator.state == "doors_open"
    link = elevator.link(0)
    assert link is not None
    outside = building.corridor(link.corridor)
    # it drives onto the guide line in front of the car, at the car's branch
    assert ctx.target.active and ctx.target.corridor == outside.number
    assert ctx.target.along_m == outside.branch_points[link.other_branch][0]
    ctx.state.line_seen = True
    root.tick_once()
    assert ctx.machines.elevator.state == "entering"
    ctx.state.corridor, ctx.state.along_m = elevator.number, ctx.target.along_m
    root.tick_once()
    assert ctx.machines.elevator.state == "riding"
    clock.advance(10.0)
    root.tick_once()
    assert ctx.machines.elevator.state == "exiting"
    exit_target = ctx.target
    hall = building.corridor(exit_target.corridor)
    # out of the car the robot first drives 1 m off the hall's wall, then turns
    assert exit_target.lateral_m is not None
    assert exit_target.reverse  # out backwards: no room to turn in the car
    assert abs(exit_target.lateral_m) == hall.width_m / 2.0 - 1.0
    ctx.state.corridor, ctx.state.along_m, ctx.state.floor = (exit_target.corridor,
                                                               exit_target.along_m, 1)
    ctx.state.lateral_m = hall.width_m / 2.0  # still in the doorway
    root.tick_once()
    assert root.status == Status.RUNNING
    ctx.state.lateral_m = exit_target.lateral_m
    root.tick_once()
    assert root.status == Status.SUCCESS
    assert ctx.machines.drive.state == "autonomous"


def test_stuck_elevator_retries_then_fails(tmp_path, registry) -> None:
    building = load_building(BUILDINGS / "robobench")
    elevator = building.elevators[0]
    ctx, clock, devices = _world(building, "/stuck", corridor=1, along_m=5.0, floor=0)
    devices.stick_elevator(elevator.number)
    root = build_tree(_mission(tmp_path, registry,
                               f"  type: ride_elevator\n  elevator: {elevator.number}\n"
                               "  to_floor: 2\n  attempts: 2\n"),
                      registry=registry, namespace="/stuck")
    root.tick_once()
    assert root.status == Status.RUNNING  # first attempt failed, retrying
    root.tick_once()
    assert root.status == Status.FAILURE
    assert len(ctx.events.of_kind("incident")) == 2


def test_machine_logs_every_transition() -> None:
    seen = []
    machine = ModeMachine(DOOR, guards={"protection_free": lambda: False}, robot="r9",
                          listeners=[lambda *a: seen.append(a)])
    with structlog.testing.capture_logs() as logs:
        assert machine.fire("request")
        assert machine.fire("requested")
        assert not machine.fire("opened")  # guard: protection zone not free
        assert not machine.fire("passed")  # not defined from waiting
    assert machine.state == "waiting"
    assert seen == [("door", "idle", "requesting", "request"),
                    ("door", "requesting", "waiting", "requested")]
    changes = [e for e in logs if e["event"] == "mode_changed"]
    assert changes[0] == {"event": "mode_changed", "log_level": "info", "layer": "executive",
                          "machine": "door", "source": "idle", "dest": "requesting",
                          "trigger": "request", "robot": "r9"}


def test_tables_are_consistent() -> None:
    for table in TABLES:
        assert table.initial in table.states
        for row in table.transitions:
            sources = row.source if isinstance(row.source, tuple) else (row.source,)
            assert set(sources) <= set(table.states) and row.dest in table.states
    dot = machines_dot()
    assert dot.count("subgraph cluster_") == len(TABLES)
    assert '"elevator.riding" -> "elevator.arrived"' in dot


def test_params_are_frozen(registry) -> None:
    for spec in registry.specs():
        params_cls = spec.cls.parameters
        assert dataclasses.is_dataclass(params_cls)
        assert params_cls.__dataclass_params__.frozen

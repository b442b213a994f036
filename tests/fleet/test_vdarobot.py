"""The kinematic VDA 5050 robot: it waits for the device it commanded, not for any device."""

from __future__ import annotations

from typing import Any

from executive.fleet import vda5050
from executive.fleet.bus import InProcessBus
from executive.fleet.vdarobot import DEVICE_PREFIX, KinematicVdaRobot, device_topic
from tests.fleet.test_vda5050 import _dispatcher, _order


def test_a_door_closing_behind_the_robot_does_not_hide_the_cars_arrival(building):
    """Every device answers at once; right after each elevator arrives, every door the
    robot opened reports ``closed`` before the robot's next step. The robot must still see
    the car's arrival and finish the order (it once kept one reply for all devices, so the
    door's ``closed`` overwrote ``arrived`` and the ride timed out: a FATAL error)."""
    hub = InProcessBus()
    devices = hub.client()
    devices.connect()
    doors: set[int] = set()
    arrived: list[str] = []

    def answer(topic: str, payload: dict[str, Any]) -> None:
        kind, number = topic.split("/")[-3], int(topic.split("/")[-2])
        if kind == "door":
            doors.add(number)
            devices.publish(device_topic("door", number, "state"), {"state": "open"})
        else:
            devices.publish(device_topic("elevator", number, "state"), {"state": "moving"})
            arrived.append(device_topic("elevator", number, "state"))

    devices.subscribe(f"{DEVICE_PREFIX}/+/+/command", answer)
    order = _order(building)  # C2-T11 -> C2-T12 -> (elevator) C3-T311
    robot = KinematicVdaRobot(serial="r1", bus=hub.client(), speed_mps=25.0, service_s=0.0,
                              device_timeout_s=5.0, start=_dispatcher(building).place_xy("C2-T12"))
    robot.connect()
    hub.publish(robot.topic("order"), order)
    assert robot.order is not None
    now = 0.0
    for _ in range(2000):
        now += 0.1
        robot.step(now, 0.1)
        while arrived:  # the car arrives, then the doors behind the robot close
            devices.publish(arrived.pop(0), {"state": "arrived"})
            for number in doors:
                devices.publish(device_topic("door", number, "state"), {"state": "closed"})
        if robot.done or robot.errors:
            break
    assert not robot.errors, robot.errors
    assert robot.done
    kinds = [a.action_type for n in robot.order.nodes for a in n.actions]
    assert "callElevator" in kinds and "openDoor" in kinds
    states = vda5050.action_states(robot._action_states)
    assert all(s["actionStatus"] == "FINISHED" for s in states)

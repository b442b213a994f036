"""The robot process on the in-process bus: orders run by the executive in the simulated
building, doors opened with the order's codes, state, instant actions, dropped messages.

Simulated time runs as fast as the CPU allows (no pacing); every message the robot sends or
accepts is validated against the official VDA 5050 schemas.
"""

from __future__ import annotations

from typing import Any

import pytest
import structlog
from structlog.testing import capture_logs

from executive.datatypes import JobState
from executive.fleet import vda5050
from executive.fleet.bus import InProcessBus
from executive.fleet.robot import NetworkDeviceBus, OrderCodes, RobotProcess
from executive.pluginmanager import load_catalog
from executive.simclock import SimClock
from tests.fleet.hub import FleetHub, validate_all

START_S = 8 * 3600.0


class Rig(FleetHub):
    """Hub bus, network door/elevator controllers, a dispatcher and one robot process."""

    def __init__(self, building: Any, tmp_path: Any, *, start: str = "post") -> None:
        super().__init__(building, tmp_path)
        self.robot = RobotProcess(serial="r1", bus=self.hub.client(), building=building,
                                  sim=True, start=start, catalog=self.catalog,
                                  clock=SimClock(start_s=START_S))
        self.robot.connect()
        self.robot.publish_state()

    def door(self, number: int) -> Any:
        return next(d for d in self.devices if d.kind == "door" and d.number == number)

    def run(self, until: Any, sim_s: float) -> bool:
        """Step the robot (state every 0.5 simulated s) until ``until()`` or ``sim_s``."""
        end = self.robot.clock.now_s() + sim_s
        k = 0
        while self.robot.clock.now_s() < end:
            self.robot.step()
            k += 1
            if k % 8 == 0:
                self.robot.publish_state()
                if until():
                    return True
        return bool(until())


@pytest.fixture
def rig(building, tmp_path):  # type: ignore[no-untyped-def]
    r = Rig(building, tmp_path)
    yield r
    r.close()


def test_a_job_is_delivered_by_the_executive_with_the_orders_door_code(rig, vda_schema):  # type: ignore[no-untyped-def]
    job, _ = rig.store.submit(pickup="post", delivery="C1-T16")
    structlog.reset_defaults()
    with capture_logs() as logs:
        assert rig.dispatcher.dispatch() == 1
        assert rig.run(lambda: rig.store.get(job.id).state is JobState.DELIVERED, 400.0)
    text = repr(logs)
    assert "order_accepted" in text and "door_opened" in text
    for code in {e.code.reveal() for c in rig.dispatcher.building.corridors for e in c.codes}:
        assert code not in text, "a code reached a log line"
    history = [dest for _, dest, _, _ in rig.store.history(job.id)]
    assert history.index("picked_up") < history.index("delivered")
    # the door on the way was opened by the network controller with the order's code
    assert ("door", 3) in rig.robot.devices.sent
    assert rig.door(3).openings >= 1 and rig.door(3).rejected == 0
    # the executive ran every 1/16 s while busy
    assert rig.robot.cycles > 16 * 20
    state = rig.robot.publish_state()
    order = next(p for t, p in rig.messages if t.endswith("/order"))
    assert state["orderId"] == order["orderId"]
    assert state["lastNodeId"] == order["nodes"][-1]["nodeId"]
    assert state["nodeStates"] == [] and state["edgeStates"] == []
    statuses = {a["actionId"]: a["actionStatus"] for a in state["actionStates"]}
    assert statuses[f"{order['orderId']}-pick"] == "FINISHED"
    assert statuses[f"{order['orderId']}-drop"] == "FINISHED"
    assert state["agvPosition"]["mapId"] == "level0"
    # order progress: the last node passed only moves on, the nodes ahead shrink
    states = [p for t, p in rig.messages if t.endswith("/state")
              and p["orderId"] == order["orderId"]]
    seqs = [p["lastNodeSequenceId"] for p in states]
    assert seqs == sorted(seqs) and len(set(seqs)) >= 3
    ahead = [len(p["nodeStates"]) for p in states]
    assert ahead == sorted(ahead, reverse=True) and 0 < ahead[0] < len(order["nodes"])
    assert any(p["driving"] for p in states)
    kinds = validate_all(rig.messages, vda_schema)
    assert {"order", "state", "connection", "visualization"} <= kinds


def _order(building: Any, rig: Rig, *, strip_codes: bool, order_id: str = "X.1"
           ) -> dict[str, Any]:
    d = rig.dispatcher
    px, py, pf = d.place_xy("post")
    dx, dy, df = d.place_xy("C1-T16")
    order = vda5050.build_order(
        d.header, order_id=order_id,
        segments=[(None, vda5050.OrderStop("pick", "post", "X", px, py, pf,
                                           action_id=f"{order_id}-pick")),
                  (d._plan("post", "C1-T16"),
                   vda5050.OrderStop("drop", "C1-T16", "X", dx, dy, df,
                                     action_id=f"{order_id}-drop"))],
        position_of=d._position_of, start=(px, py, pf))
    if strip_codes:
        for node in order["nodes"]:
            for action in node["actions"]:
                params = action.get("actionParameters", [])
                action["actionParameters"] = [p for p in params if p["key"] != "code"]
    return order


def test_without_the_code_in_the_order_the_door_refuses_and_the_order_fails(  # type: ignore[no-untyped-def]
        rig, building, vda_schema):
    order = _order(building, rig, strip_codes=True)
    rig.hub.publish(rig.robot.topic("order"), order)

    def failed() -> bool:
        return any(e["errorType"] == "orderFailed" for e in rig.robot.errors)

    assert rig.run(failed, 200.0)
    assert rig.door(3).rejected >= 1 and rig.door(3).openings == 0
    state = rig.robot.publish_state()
    statuses = {a["actionId"]: a["actionStatus"] for a in state["actionStates"]}
    assert statuses["X.1-drop"] == "FAILED"
    assert state["errors"][0]["errorLevel"] == "WARNING"
    validate_all(rig.messages, vda_schema)


def test_malformed_and_schema_invalid_messages_are_logged_and_dropped(rig, vda_schema):  # type: ignore[no-untyped-def]
    good = _order(None, rig, strip_codes=False, order_id="G.1")
    bad_orders = [
        {k: v for k, v in good.items() if k != "nodes"},
        {**good, "orderUpdateId": -1},
        {**good, "nodes": [{**good["nodes"][0], "released": "yes"}]},
        {**good, "timestamp": "yesterday"},
    ]
    structlog.reset_defaults()
    with capture_logs() as logs:
        rig.hub.publish_raw(rig.robot.topic("order"), b"{not json")
        rig.hub.publish_raw(rig.robot.topic("instantActions"), b"[1, 2]")
        for bad in bad_orders:
            rig.hub.publish(rig.robot.topic("order"), bad)
        rig.hub.publish(rig.robot.topic("instantActions"), {"actions": "cancel"})
        for _ in range(16):
            rig.robot.step()
    dropped = [e for e in logs if e["event"] == "message_dropped"]
    undecodable = [e for e in dropped if "JSON" in e["reason"]]
    invalid = [e for e in dropped if "JSON" not in e["reason"]]
    assert len(invalid) == len(bad_orders) + 1  # each schema-invalid message once
    assert {e["topic"].rsplit("/", 1)[1] for e in undecodable} == {"order", "instantActions"}
    assert all("topic" in e and "reason" in e for e in dropped)
    assert rig.robot.run is None  # nothing was accepted
    # the robot still works: a good order is taken
    rig.hub.publish(rig.robot.topic("order"), good)
    rig.robot.step()
    assert rig.robot.run is not None and rig.robot.run.order.order_id == "G.1"
    vda_schema("order", good)


def test_pause_resume_and_cancel(rig, vda_schema):  # type: ignore[no-untyped-def]
    h = vda5050.HeaderFactory(manufacturer="ariadne-server", serial="server")
    order = _order(None, rig, strip_codes=False, order_id="P.1")
    rig.hub.publish(rig.robot.topic("order"), order)
    rig.hub.publish(rig.robot.topic("order"), order)  # a QoS 1 repeat is not restarted
    rig.run(lambda: False, 30.0)  # loaded after 20 s, then driving
    assert rig.robot.run is not None and rig.robot.run.states["P.1-pick"][1] == "FINISHED"
    rig.hub.publish(rig.robot.topic("instantActions"),
                    vda5050.build_instant_actions(h, [("startPause", "i1")]))
    rig.robot.step()
    pose = rig.robot.world.robots["r1"].pose
    rig.run(lambda: False, 5.0)
    after = rig.robot.world.robots["r1"].pose
    assert abs(after.x_m - pose.x_m) < 0.02 and abs(after.y_m - pose.y_m) < 0.02
    state = rig.robot.publish_state()
    assert state["paused"] is True and state["driving"] is False
    rig.hub.publish(rig.robot.topic("instantActions"),
                    vda5050.build_instant_actions(h, [("stopPause", "i2"),
                                                      ("cancelOrder", "i3")]))
    rig.robot.step()
    state = rig.robot.publish_state()
    assert state["paused"] is False
    statuses = {a["actionId"]: a["actionStatus"] for a in state["actionStates"]}
    assert statuses["P.1-drop"] == "FAILED"
    assert statuses["i1"] == statuses["i2"] == statuses["i3"] == "FINISHED"
    assert state["nodeStates"] == [] and not rig.robot.busy
    assert rig.robot.agent.task is None
    validate_all(rig.messages, vda_schema)


def test_order_codes_are_keyed_by_device_and_never_printed(rig):  # type: ignore[no-untyped-def]
    d = rig.dispatcher
    route = d._plan("post", "C1-T21")  # across floors: door, elevator call and floor
    x, y, f = d.place_xy("C1-T21")
    raw = vda5050.build_order(d.header, order_id="C.1", segments=[
        (route, vda5050.OrderStop("drop", "C1-T21", "C", x, y, f))],
        position_of=d._position_of)
    codes = OrderCodes(vda5050.parse_order(raw))
    building = d.building
    car = building.corridor(30)
    assert codes.door(3) == building.corridor(1).code("door", 3)
    assert codes.call(30, 0) == car.code("call", 0)
    assert codes.floor(30, 1) == car.code("floor", 1)
    assert codes.door(999) is None
    assert "code" not in repr(codes.door(3)).lower() or "*" in repr(codes.door(3))
    assert car.code("call", 0).reveal() not in repr(vars(codes))


def test_network_device_bus_without_a_twin_reads_the_controllers(building):  # type: ignore[no-untyped-def]
    hub = InProcessBus()
    catalog = load_catalog()
    car = building.corridor(30)
    elevator = catalog.get("device", "mqtt_elevator")(bus=hub.client(), car=car,
                                                      stop_levels=building.stop_levels(car),
                                                      ride_s=0.0)
    elevator.start()
    net = NetworkDeviceBus(bus=hub.client(), serial="r1", building=building)
    net.start()
    assert net.elevator_state(30).state == "idle"
    net.call_elevator(30, 1, None)  # no code in the order: refused
    assert net.elevator_state(30).state == "stuck"
    assert net.door_state(3) == "unknown"
    assert net.charger_state().contact is False


def test_robot_command_needs_a_broker():  # type: ignore[no-untyped-def]
    from tests.conftest import run_ariadne

    done = run_ariadne("robot", "--sim", "--serial", "r9", timeout=60)
    assert done.returncode == 2
    assert "--broker" in done.stderr and "Traceback" not in done.stderr

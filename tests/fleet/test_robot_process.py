"""The robot process on the in-process bus: mission runs sent by the mission server, plain
orders of a third-party master control, doors opened with the order's codes, state, instant
actions, dropped messages.

Simulated time runs as fast as the CPU allows (no pacing); every message the robot sends or
accepts is validated against the official VDA 5050 schemas.
"""

from __future__ import annotations

import math
from typing import Any

import pytest
import structlog
from structlog.testing import capture_logs

from executive.datatypes import JobState
from executive.fleet import vda5050, vdamission
from executive.fleet.bus import InProcessBus
from executive.fleet.devicebus import NetworkDeviceBus, OrderCodes
from executive.pluginmanager import load_catalog
from executive.simulation.fleet import sim_robot_process
from tests.fleet.hub import FleetHub, validate_all


class Rig(FleetHub):
    """Hub bus, network door/elevator controllers, the mission server and one robot."""

    def __init__(self, building: Any, tmp_path: Any, *, start: str = "post") -> None:
        super().__init__(building, tmp_path)
        self.sim = sim_robot_process(serial="r1", bus=self.hub.client(), building=building,
                                     catalog=self.catalog, library=self.library, start=start,
                                     clock=self.clock, wall=self.clock.now_s)
        self.robot = self.sim.process
        self.robot.connect()
        self.robot.publish_state()

    def door(self, number: int) -> Any:
        return next(d for d in self.devices if d.kind == "door" and d.number == number)

    def step(self) -> None:
        self.robot.cycle()
        self.sim.step()
        self.server.tick()

    def run(self, until: Any, sim_s: float) -> bool:
        """Step the robot and the server until ``until()`` or ``sim_s``."""
        end = self.clock.now_s() + sim_s
        while self.clock.now_s() < end:
            self.step()
            if until():
                return True
        return bool(until())


@pytest.fixture
def rig(building, tmp_path):  # type: ignore[no-untyped-def]
    r = Rig(building, tmp_path)
    yield r
    r.close()


def test_a_job_runs_the_delivery_mission_with_the_orders_door_code(rig, vda_schema):  # type: ignore[no-untyped-def]
    job, _ = rig.server.submit_job(pickup="post", delivery="C1-T16")
    structlog.reset_defaults()
    with capture_logs() as logs:
        assert rig.server.dispatch() == 1
        assert rig.run(lambda: rig.store.get(job.id).state is JobState.DELIVERED, 400.0)
    text = repr(logs)
    assert "order_accepted" in text and "door_opened" in text
    for code in {e.code.reveal() for c in rig.server.building.corridors for e in c.codes}:
        assert code not in text, "a code reached a log line"
    history = [dest for _, dest, _, _ in rig.store.history(job.id)]
    assert history.index("picked_up") < history.index("delivered")
    # the door on the way was opened by the network controller with the order's code
    assert ("door", 3) in rig.robot.devices.sent
    assert rig.door(3).openings >= 1 and rig.door(3).rejected == 0
    # the executive ran every 1/16 s while busy
    assert rig.robot.cycles > 16 * 20
    # the server's orders name the robot they are for in their header (VDA 5050 2.1, 6.4)
    sent = [p for t, p in rig.messages if t == rig.robot.topic("order")]
    assert sent and all((p["manufacturer"], p["serialNumber"]) ==
                        (rig.robot.header.manufacturer, "r1") for p in sent)
    assert [p["headerId"] for p in sent] == list(range(len(sent)))
    order = next(p for t, p in rig.messages if t.endswith("/order"))
    [action] = order["nodes"][0]["actions"]
    assert action["actionType"] == "runMission"
    params = {p["key"]: p["value"] for p in action["actionParameters"]}
    assert params["mission"] == "deliver.yaml" and params["job"] == job.id
    assert params["parameters"]["pickup"] == "post"
    state = rig.robot.publish_state()
    assert state["orderId"] == order["orderId"] == f"{job.id}.1"
    statuses = {a["actionId"]: a["actionStatus"] for a in state["actionStates"]}
    assert statuses[f"{order['orderId']}-run"] == "FINISHED"
    assert state["agvPosition"]["mapId"] == "level0" and state["loads"] == []
    # the item was reported on board (the server's picked-up) while it was carried
    states = [p for t, p in rig.messages if t.endswith("/state")
              and p["orderId"] == order["orderId"]]
    assert any(p.get("loads") and p["loads"][0]["loadId"] == job.id for p in states)
    # the node results went to the server's run record
    [run] = rig.store.runs(job_id=job.id, events=True)
    assert run["status"] == "succeeded" and run["mission"] == "deliver.yaml"
    nodes = {e["node"]: e["status"] for e in run["events"] if e["type"] == "missionNode"}
    assert nodes["delivery/load/collect/to pickup"] == "success"
    assert nodes["delivery/deliver"] == "success"
    kinds = validate_all(rig.messages, vda_schema)
    assert {"order", "state", "connection", "visualization", "factsheet"} <= kinds


def _order(rig: Rig, *, strip_codes: bool, order_id: str = "X.1") -> dict[str, Any]:
    """A plain node-and-edge order, as a third-party master control sends one."""
    s = rig.server
    px, py, pf = s.place_xy("post")
    dx, dy, df = s.place_xy("C1-T16")
    order = vda5050.build_order(
        vda5050.HeaderFactory(manufacturer="acme-master", serial="master"),
        order_id=order_id,
        segments=[(None, vda5050.OrderStop("pick", "post", "X", px, py, pf,
                                           action_id=f"{order_id}-pick")),
                  (s._plan("post", "C1-T16"),
                   vda5050.OrderStop("drop", "C1-T16", "X", dx, dy, df,
                                     action_id=f"{order_id}-drop"))],
        position_of=lambda c, a: s.building.corridor(c).to_global(a, 0.0),
        start=(px, py, pf))
    if strip_codes:
        for node in order["nodes"]:
            for action in node["actions"]:
                params = action.get("actionParameters", [])
                action["actionParameters"] = [p for p in params if p["key"] != "code"]
    return order


def test_a_plain_order_is_served_by_the_order_following_mission(rig, vda_schema):  # type: ignore[no-untyped-def]
    order = _order(rig, strip_codes=False, order_id="T.1")
    rig.hub.publish(rig.robot.topic("order"), order)
    assert rig.run(lambda: rig.robot.run is not None and rig.robot.run.done, 400.0)
    state = rig.robot.publish_state()
    statuses = {a["actionId"]: a["actionStatus"] for a in state["actionStates"]}
    assert statuses["T.1-pick"] == statuses["T.1-drop"] == "FINISHED"
    assert state["lastNodeId"] == order["nodes"][-1]["nodeId"]
    assert state["nodeStates"] == [] and state["edgeStates"] == []
    states = [p for t, p in rig.messages if t.endswith("/state") and p["orderId"] == "T.1"]
    seqs = [p["lastNodeSequenceId"] for p in states]
    assert seqs == sorted(seqs) and len(set(seqs)) >= 3
    assert rig.robot.run is not None and rig.robot.run.run is not None
    assert rig.robot.run.run.mission == "deliver.yaml"
    assert rig.door(3).openings >= 1
    validate_all(rig.messages, vda_schema)


def test_without_the_code_in_the_order_the_door_refuses_and_the_order_fails(  # type: ignore[no-untyped-def]
        rig, vda_schema):
    order = _order(rig, strip_codes=True)
    rig.hub.publish(rig.robot.topic("order"), order)

    def failed() -> bool:
        return any(e["errorType"] == "orderFailed" for e in rig.robot.errors)

    assert rig.run(failed, 200.0)
    assert rig.door(3).rejected >= 1 and rig.door(3).openings == 0
    state = rig.robot.publish_state()
    statuses = {a["actionId"]: a["actionStatus"] for a in state["actionStates"]}
    assert statuses["X.1-drop"] == "FAILED"
    assert state["errors"][0]["errorLevel"] == "WARNING"
    incidents = [e for e in state["errors"] if e["errorType"] == "missionIncident"]
    assert incidents and {"referenceKey": "door", "referenceValue": "3"} in (
        incidents[0]["errorReferences"])
    validate_all(rig.messages, vda_schema)


def test_malformed_and_schema_invalid_messages_are_logged_and_dropped(rig, vda_schema):  # type: ignore[no-untyped-def]
    good = _order(rig, strip_codes=False, order_id="G.1")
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
            rig.step()
    dropped = [e for e in logs if e["event"] == "message_dropped"]
    undecodable = [e for e in dropped if "JSON" in e["reason"]]
    invalid = [e for e in dropped if "JSON" not in e["reason"]]
    assert len(invalid) == len(bad_orders) + 1  # each schema-invalid message once
    assert {e["topic"].rsplit("/", 1)[1] for e in undecodable} == {"order", "instantActions"}
    assert all("topic" in e and "reason" in e for e in dropped)
    assert rig.robot.run is None  # nothing was accepted
    # the robot still works: a good order is taken
    rig.hub.publish(rig.robot.topic("order"), good)
    rig.step()
    assert rig.robot.run is not None and rig.robot.run.order.order_id == "G.1"
    vda_schema("order", good)


def test_a_malformed_run_mission_fails_the_order_naming_the_parameter(rig):  # type: ignore[no-untyped-def]
    header = vda5050.HeaderFactory(manufacturer="acme-master", serial="master")
    action = vdamission.run_action("M.1-run", mission="deliver.yaml", parameters={}, run="M.1")
    action["actionParameters"] = [p for p in action["actionParameters"]
                                  if p["key"] != "parameters"] + [
        {"key": "parameters", "value": "not an object"}]
    order = vdamission.build_run_order(header, order_id="M.1", at=(0.0, 0.0, 0),
                                       action=action)
    rig.hub.publish(rig.robot.topic("order"), order)
    rig.step()
    [error] = rig.robot.errors
    assert error["errorType"] == "orderFailed"
    assert "runMission.parameters" in error["errorDescription"]
    # an unknown mission fails the run with the reason, the robot stays usable
    unknown = vdamission.build_run_order(header, order_id="M.2", at=(0.0, 0.0, 0),
                                         action=vdamission.run_action(
                                             "M.2-run", mission="../../etc/passwd",
                                             parameters={}, run="M.2"))
    rig.hub.publish(rig.robot.topic("order"), unknown)
    rig.step()
    state = rig.robot.publish_state()
    statuses = {a["actionId"]: a for a in state["actionStates"]}
    assert statuses["M.2-run"]["actionStatus"] == "FAILED"
    assert "'..'" in statuses["M.2-run"]["resultDescription"]
    assert not rig.robot.agent.busy


def test_pause_resume_and_cancel(rig, vda_schema):  # type: ignore[no-untyped-def]
    h = vda5050.HeaderFactory(manufacturer="ariadne-server", serial="server")
    order = _order(rig, strip_codes=False, order_id="P.1")
    rig.hub.publish(rig.robot.topic("order"), order)
    rig.hub.publish(rig.robot.topic("order"), order)  # a QoS 1 repeat is not restarted
    rig.run(lambda: False, 30.0)  # loaded after 20 s, then driving
    assert rig.robot.run is not None and rig.robot.run.states["P.1-pick"][1] == "FINISHED"
    rig.hub.publish(rig.robot.topic("instantActions"),
                    vda5050.build_instant_actions(h, [("startPause", "i1")]))
    rig.step()
    pose = rig.sim.world.robots["r1"].pose
    rig.run(lambda: False, 5.0)
    after = rig.sim.world.robots["r1"].pose
    assert abs(after.x_m - pose.x_m) < 0.02 and abs(after.y_m - pose.y_m) < 0.02
    state = rig.robot.publish_state()
    assert state["paused"] is True and state["driving"] is False
    rig.hub.publish(rig.robot.topic("instantActions"),
                    vda5050.build_instant_actions(h, [("stopPause", "i2"),
                                                      ("cancelOrder", "i3")]))
    rig.step()
    state = rig.robot.publish_state()
    assert state["paused"] is False
    statuses = {a["actionId"]: a["actionStatus"] for a in state["actionStates"]}
    assert statuses["P.1-drop"] == "FAILED"
    assert statuses["i1"] == statuses["i2"] == statuses["i3"] == "FINISHED"
    assert state["nodeStates"] == [] and not rig.robot.busy
    assert not rig.robot.agent.busy
    validate_all(rig.messages, vda_schema)


def test_avoid_reaches_the_robots_route_planner(rig):  # type: ignore[no-untyped-def]
    h = vda5050.HeaderFactory(manufacturer="ariadne-server", serial="server")
    message = vdamission.build_instant(h, [vdamission.avoid_action(
        "a1", corridors=[30], doors=[3], for_s=600.0)])
    rig.hub.publish(rig.robot.topic("instantActions"), message)
    rig.step()
    corridors, doors = rig.robot.agent.blockages.now(rig.clock.now_s())
    assert corridors == {30} and doors == {3}
    assert rig.robot.agent.blockages.now(rig.clock.now_s() + 601.0) == (frozenset(),
                                                                         frozenset())


def test_order_codes_are_keyed_by_device_and_never_printed(rig):  # type: ignore[no-untyped-def]
    s = rig.server
    route = s._plan("post", "C1-T21")  # across floors: door, elevator call and floor
    x, y, f = s.place_xy("C1-T21")
    raw = vda5050.build_order(s.header_for(s.robots["r1"]), order_id="C.1", segments=[
        (route, vda5050.OrderStop("drop", "C1-T21", "C", x, y, f))],
        position_of=lambda c, a: s.building.corridor(c).to_global(a, 0.0))
    codes = OrderCodes(vda5050.parse_order(raw))
    building = s.building
    car = building.corridor(30)
    assert codes.door(3) == building.corridor(1).code("door", 3)
    assert codes.call(30, 0) == car.code("call", 0)
    assert codes.floor(30, 1) == car.code("floor", 1)
    assert codes.door(999) is None
    assert "code" not in repr(codes.door(3)).lower() or "*" in repr(codes.door(3))
    assert car.code("call", 0).reveal() not in repr(vars(codes))


def test_run_mission_codes_cover_the_elevators_a_mission_may_fall_back_to(rig):  # type: ignore[no-untyped-def]
    from executive.fleet import orders
    from executive.missions.dispatch import plan_of

    s = rig.server
    mission = s.library.load("deliver.yaml")
    plan = plan_of(mission.dispatch, {**mission.defaults(), "pickup": "post",
                                      "delivery": "C3-T35"})
    codes = orders.run_codes(s.building, s._plan, None, plan, mission)
    elevators = {c["elevator"] for c in codes if "elevator" in c}
    assert elevators == {c.number for c in s.building.elevators}
    parsed = vdamission._codes(codes)
    keys = {k for k, _ in parsed}
    assert ("door", 3) in keys and any(k[0] == "call" and k[1] == 31 for k in keys)
    assert all("*" in repr(secret) for _, secret in parsed)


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


# ----------------------------------------------------------------- orders as the standard says


def _door_xy(rig: Rig, room: str) -> tuple[float, float]:
    """A point at ``room``'s door, by the wall of its side of the corridor."""
    place = rig.server.building.find_place(room)
    corridor = rig.server.building.corridor(place.corridor)
    side = 1.0 if place.side == "L" else -1.0
    return corridor.to_global(place.along_m, side * (corridor.width_m / 2 - 0.3))


def _standard_order(rig: Rig, order_id: str, update_id: int,
                    nodes: list[tuple[str, int, str, bool]],
                    edges: list[tuple[str, int, bool]]) -> dict[str, Any]:
    """An order written from VDA 5050 2.1 alone: ``nodes`` are (nodeId, sequenceId, room,
    released), ``edges`` (edgeId, sequenceId, released) between consecutive nodes."""
    raw_nodes = []
    for node_id, seq, room, released in nodes:
        x, y = _door_xy(rig, room)
        raw_nodes.append({"nodeId": node_id, "sequenceId": seq, "released": released,
                          "nodePosition": {"x": x, "y": y, "mapId": "level0"},
                          "actions": []})
    raw_edges = [{"edgeId": edge_id, "sequenceId": seq, "released": released,
                  "startNodeId": nodes[i][0], "endNodeId": nodes[i + 1][0], "actions": []}
                 for i, (edge_id, seq, released) in enumerate(edges)]
    return {"headerId": 7 + update_id, "timestamp": "2026-12-25T10:00:00.00Z",
            "version": "2.1.0", "manufacturer": "acme-master", "serialNumber": "r1",
            "orderId": order_id, "orderUpdateId": update_id, "nodes": raw_nodes,
            "edges": raw_edges}


def _errors(state: dict[str, Any], kind: str) -> list[dict[str, Any]]:
    return [e for e in state["errors"] if e["errorType"] == kind]


def test_the_robot_stops_at_the_decision_point_and_drives_on_after_an_update(  # type: ignore[no-untyped-def]
        rig, vda_schema):
    """VDA 5050 2.1, 6.6.1-6.6.2: only the base (released nodes and edges) is driven; the
    horizon is reported unreleased until an order update, stitched at the decision point,
    releases it."""
    base = [("n0", 0, "C1-T11", True), ("n1", 2, "C1-T12", True), ("n2", 4, "C1-T13", False)]
    order = _standard_order(rig, "H.1", 0, base, [("e1", 1, True), ("e3", 3, False)])
    vda_schema("order", order)
    rig.hub.publish(rig.robot.topic("order"), order)
    assert rig.run(lambda: rig.robot.run is not None and rig.robot.run.node == 1
                   and not rig.robot.agent.busy, 200.0)
    rig.run(lambda: False, 10.0)  # waits at the decision point
    state = rig.robot.publish_state()
    assert state["lastNodeId"] == "n1" and state["lastNodeSequenceId"] == 2
    assert state["nodeStates"] == [{"nodeId": "n2", "sequenceId": 4, "released": False}]
    assert state["edgeStates"] == [{"edgeId": "e3", "sequenceId": 3, "released": False}]
    assert rig.robot.busy and not state["driving"]
    at, room = rig.sim.world.robots["r1"].pose, _door_xy(rig, "C1-T12")
    assert math.hypot(at.x_m - room[0], at.y_m - room[1]) < 1.5  # not on to the horizon
    assert rig.robot.run is not None and rig.robot.run.run is not None
    assert rig.robot.run.run.parameters == {"place": "C1-T12"}  # not the horizon's room
    update = _standard_order(rig, "H.1", 1, [("n1", 2, "C1-T12", True),
                                             ("n2", 4, "C1-T13", True)], [("e3", 3, True)])
    rig.hub.publish(rig.robot.topic("order"), update)
    assert rig.run(lambda: rig.robot.run is not None and rig.robot.run.done, 200.0)
    state = rig.robot.publish_state()
    assert state["orderUpdateId"] == 1 and state["lastNodeId"] == "n2"
    assert [m["mapId"] for m in state["maps"]] == ["level0", "level1", "level2"]  # 6.7.2
    assert {m["mapStatus"] for m in state["maps"]} == {"ENABLED"}
    assert state["nodeStates"] == [] and state["edgeStates"] == [] and state["errors"] == []
    assert rig.robot.run.run is not None and rig.robot.run.run.parameters == {"place": "C1-T13"}
    validate_all(rig.messages, vda_schema)


def test_order_updates_follow_the_standards_rules(rig, vda_schema):  # type: ignore[no-untyped-def]
    """6.6.4.3: a lower orderUpdateId is an orderUpdateError and the order goes on; the same
    one again is ignored; an update that does not start at the decision point is refused."""
    base = [("n0", 0, "C1-T11", True), ("n1", 2, "C1-T12", True), ("n2", 4, "C1-T13", False)]
    rig.hub.publish(rig.robot.topic("order"), _standard_order(
        rig, "U.1", 3, base, [("e1", 1, True), ("e3", 3, False)]))
    rig.step()
    for update_id in (3, 2):
        rig.hub.publish(rig.robot.topic("order"), _standard_order(
            rig, "U.1", update_id, base, [("e1", 1, True), ("e3", 3, False)]))
        rig.step()
        errors = _errors(rig.robot.publish_state(), "orderUpdateError")
        assert bool(errors) == (update_id == 2)
    assert {"referenceKey": "orderUpdateId", "referenceValue": "2"} in errors[0][
        "errorReferences"]
    assert errors[0]["errorLevel"] == "WARNING"
    assert rig.robot.run is not None and rig.robot.run.order.order_update_id == 3
    wrong = _standard_order(rig, "U.1", 4, [("n0", 0, "C1-T11", True),
                                            ("n2", 4, "C1-T13", True)], [("e9", 1, True)])
    rig.hub.publish(rig.robot.topic("order"), wrong)
    rig.step()
    errors = _errors(rig.robot.publish_state(), "orderUpdateError")
    assert errors and "decision point 'n1'" in errors[0]["errorDescription"]
    assert rig.robot.run.order.order_update_id == 3 and rig.robot.busy
    validate_all(rig.messages, vda_schema)


def test_refused_orders_are_reported_in_state_until_one_is_taken(rig, vda_schema):  # type: ignore[no-untyped-def]
    """6.6.4.1-2: a malformed order is a validationError, a node without a position (which
    Ariadne's robots need) an orderError naming the node; each stays in ``state.errors``
    until an order is accepted."""
    nodes = [("n0", 0, "C1-T11", True), ("n1", 2, "C1-T12", True)]
    too_few_edges = _standard_order(rig, "V.1", 0, nodes, [])
    released_after_horizon = _standard_order(
        rig, "V.2", 0, [*nodes[:1], ("n1", 2, "C1-T12", False)], [("e1", 1, True)])
    no_position = _standard_order(rig, "V.3", 0, nodes, [("e1", 1, True)])
    del no_position["nodes"][1]["nodePosition"]
    for bad, kind, reference in ((too_few_edges, "validationError", ("orderId", "V.1")),
                                 (released_after_horizon, "validationError",
                                  ("edgeId", "e1")),
                                 (no_position, "orderError", ("nodeId", "n1"))):
        vda_schema("order", bad)  # valid against the schema: the standard's rules refuse it
        rig.hub.publish(rig.robot.topic("order"), bad)
        rig.run(lambda: False, 2.0)
        errors = _errors(rig.robot.publish_state(), kind)
        assert errors, kind
        refs = {(r["referenceKey"], r["referenceValue"]) for r in errors[0]["errorReferences"]}
        assert reference in refs
        assert rig.robot.run is None
    good = _standard_order(rig, "V.4", 0, nodes, [("e1", 1, True)])
    rig.hub.publish(rig.robot.topic("order"), good)
    rig.step()
    state = rig.robot.publish_state()
    assert state["orderId"] == "V.4" and not _errors(state, "orderError")
    validate_all(rig.messages, vda_schema)


def test_standard_pick_and_drop_need_no_ariadne_parameters(rig):  # type: ignore[no-untyped-def]
    """A pick and a drop with only the standard's parameters happen at the rooms nearest
    their nodes."""
    order = _order(rig, strip_codes=False, order_id="S.1")
    for node in order["nodes"]:
        for action in node["actions"]:
            if action["actionType"] in ("pick", "drop"):
                action["actionParameters"] = [{"key": "loadType", "value": "mail"}]
    rig.hub.publish(rig.robot.topic("order"), order)
    rig.step()
    run = rig.robot.run
    assert run is not None and run.run is not None and run.run.mission == "deliver.yaml"
    assert run.run.parameters == {"pickup": "C1-T11", "delivery": "C1-T16"}  # C1-T11: post
    assert rig.run(lambda: run.done, 400.0)
    assert run.states["S.1-drop"][1] == "FINISHED"


def test_a_master_on_2_0_is_answered_in_2_0(rig, vda_schema):  # type: ignore[no-untyped-def]
    """A 2.0.x master control gets state in 2.0.0 (without the 2.1 ``maps``); a 2.1 master's
    order switches the robot back."""
    nodes = [("n0", 0, "C1-T11", True), ("n1", 2, "C1-T12", True)]
    old = {**_standard_order(rig, "W.1", 0, nodes, [("e1", 1, True)]), "version": "2.0.0"}
    rig.hub.publish(rig.robot.topic("order"), old)
    rig.step()
    state = rig.robot.publish_state()
    assert state["orderId"] == "W.1" and state["version"] == "2.0.0" and "maps" not in state
    new = _standard_order(rig, "W.2", 0, nodes, [("e1", 1, True)])
    rig.hub.publish(rig.robot.topic("order"), new)
    rig.step()
    state = rig.robot.publish_state()
    assert state["orderId"] == "W.2" and state["version"] == "2.1.0" and state["maps"]
    validate_all(rig.messages, vda_schema)

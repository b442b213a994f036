"""The mission server on its own (no robot process): what it does with robot states."""

from __future__ import annotations

from typing import Any

import pytest

from executive.datatypes import JobState
from executive.errors import ConfigErrors
from executive.fleet import vda5050
from executive.fleet.vda5050 import HeaderFactory, RobotStateReport
from tests.fleet.hub import FleetHub


def _state(header: HeaderFactory, order_id: str, status: str, **extra: Any) -> dict[str, Any]:
    return vda5050.build_state(header, RobotStateReport(
        order_id=order_id, x_m=12.0, y_m=-10.95, floor=0,
        action_states=[{"actionId": f"{order_id}-run", "actionType": "runMission",
                        "actionStatus": status, **extra}]))


def test_an_ended_order_is_taken_up_once_after_a_restart(building, tmp_path) -> None:  # type: ignore[no-untyped-def]
    """After a server restart a robot still reports the order it ran; the job is assigned
    to it in the store. The server takes the order up once: a failed run is retried once,
    however many states repeat it (it used to adopt the order on every state)."""
    hub = FleetHub(building, tmp_path)
    try:
        server, store = hub.server, hub.store
        job, _ = server.submit_job(pickup="post", delivery="C2-T12", job_id="J1")
        store.transition(job.id, JobState.ASSIGNED, robot="r9")
        robot = hub.hub.client()
        header = HeaderFactory(manufacturer="ariadne", serial="r9")
        robot.connect()
        robot.publish("uagv/v2/ariadne/r9/factsheet", vda5050_factsheet(header))
        for _ in range(5):
            robot.publish("uagv/v2/ariadne/r9/state",
                          _state(header, "J1.1", "FAILED", resultDescription="to pickup: no"))
        history = [(to, reason) for _, to, _, reason in store.history(job.id)]
        assert [to for to, _ in history].count("queued") == 2  # submitted, and the one retry
        assert store.get(job.id).state is JobState.QUEUED
        assert server.robots["r9"].assignment is None
    finally:
        hub.close()


def test_a_fatal_run_is_recorded_with_the_robots_reason(building, tmp_path) -> None:  # type: ignore[no-untyped-def]
    hub = FleetHub(building, tmp_path)
    try:
        server, store = hub.server, hub.store
        robot = hub.hub.client()
        robot.connect()
        header = HeaderFactory(manufacturer="ariadne", serial="r9")
        robot.publish("uagv/v2/ariadne/r9/factsheet", vda5050_factsheet(header))
        robot.publish("uagv/v2/ariadne/r9/state", vda5050.build_state(
            header, RobotStateReport(x_m=12.0, y_m=-10.95)))
        server.submit_job(pickup="post", delivery="C2-T12", job_id="J2")
        assert server.dispatch() == 1
        order = server.robots["r9"].assignment.order_id
        fatal = _state(header, order, "FAILED", resultDescription="hardware failed")
        fatal["errors"] = [{"errorType": "hardwareFailure", "errorLevel": "FATAL",
                            "errorDescription": "scanner silent"}]
        robot.publish("uagv/v2/ariadne/r9/state", fatal)
        [run] = store.runs(job_id="J2")
        assert run["status"] == "failed" and run["reason"] == "hardware failed"
        assert run["started_s"] <= run["ended_s"] <= run["started_s"] + 1.0  # one clock
    finally:
        hub.close()


def vda5050_factsheet(header: HeaderFactory) -> dict[str, Any]:
    """A factsheet declaring runMission (an Ariadne robot)."""
    from executive.fleet.vdamission import build_factsheet

    return build_factsheet(header)


def _robot(hub: FleetHub, serial: str) -> tuple[Any, HeaderFactory]:
    client = hub.hub.client()
    client.connect()
    header = HeaderFactory(manufacturer="ariadne", serial=serial)
    client.publish(f"uagv/v2/ariadne/{serial}/factsheet", vda5050_factsheet(header))
    return client, header


def _position(client: Any, header: HeaderFactory, *, lost: bool = False) -> None:
    client.publish(f"uagv/v2/ariadne/{header.serial}/state", vda5050.build_state(
        header, RobotStateReport(x_m=12.0, y_m=-10.95, position_initialized=not lost)))


def test_a_lost_robot_goes_out_of_service_and_comes_back(building, tmp_path) -> None:  # type: ignore[no-untyped-def]
    """A robot reporting its last position with ``positionInitialized: false`` for
    ``lost_s`` is out of service (an incident says so) until it knows its pose again. (The
    parsed state drops an uninitialised position, and the check used to need one, so a
    lost robot was never taken out of service.)"""
    hub = FleetHub(building, tmp_path)
    try:
        server = hub.server
        client, header = _robot(hub, "r9")
        _position(client, header, lost=True)
        server.tick()
        hub.clock.advance(server.policy.lost_s + server.policy.check_every_s + 1.0)
        _position(client, header, lost=True)
        server.tick()
        assert server.robots["r9"].out_of_service
        assert [i["what"] for i in server.incidents] == ["pose lost: out of service"]
        _position(client, header)
        hub.clock.advance(server.policy.check_every_s + 1.0)
        server.tick()
        assert not server.robots["r9"].out_of_service
    finally:
        hub.close()


def test_an_idle_lost_robot_is_sent_to_find_its_pose(building, tmp_path) -> None:  # type: ignore[no-untyped-def]
    """An idle robot reporting ``positionInitialized: false`` gets the relocalize mission
    (standing still, layer III's search never decides and the robot stayed out of service
    all day: seed 20 of the working day). A failed search is tried again after the retry
    pause, at most ``max_attempts`` times in a row; a robot that knows its pose is left
    alone."""
    hub = FleetHub(building, tmp_path)
    try:
        server, policy = hub.server, hub.server.policy
        client, header = _robot(hub, "r9")
        _position(client, header)
        _position(client, header, lost=True)
        server.tick()
        view = server.robots["r9"]
        assert view.assignment is not None and view.assignment.purpose == "relocalize"
        topic, order = [(t, m) for t, m in hub.messages if t.endswith("/r9/order")][-1]
        [action] = order["nodes"][0]["actions"]
        params = {p["key"]: p["value"] for p in action["actionParameters"]}
        assert action["actionType"] == "runMission" and params["mission"] == "relocalize.yaml"
        assert (order["nodes"][0]["nodePosition"]["x"], order["nodes"][0]["nodePosition"]["y"]
                ) == (12.0, -10.95)  # where it was last known
        for attempt in range(1, policy.max_attempts + 1):
            order_id = view.assignment.order_id
            client.publish("uagv/v2/ariadne/r9/state", _state(
                header, order_id, "FAILED", resultDescription="relocalize_timed_out"))
            assert view.assignment is None and server.relocalize_tries["r9"] == attempt
            server.tick()
            assert view.assignment is None  # not before the retry pause
            hub.clock.advance(policy.retry_delay_s + 1.0)
            _position(client, header, lost=True)
            server.tick()
            if attempt < policy.max_attempts:
                assert view.assignment is not None and view.assignment.order_id != order_id
        assert view.assignment is None  # given up: an operator sets the pose
        _position(client, header)  # an operator set the pose
        hub.clock.advance(policy.check_every_s + 1.0)
        server.tick()
        assert view.assignment is None or view.assignment.purpose != "relocalize"
        assert server.relocalize_tries["r9"] == 0  # lost again later, it searches again
    finally:
        hub.close()


def test_a_failed_job_goes_back_to_its_robot_when_the_other_is_lost(building, tmp_path) -> None:  # type: ignore[no-untyped-def]
    """A failed job waits for another robot than the one it failed on while another one can
    take it. A lost robot cannot: the job goes back to the robot it failed on after the
    retry pause (it used to stay queued for the rest of the day, seed 20 of the working
    day, because the lost robot still counted)."""
    hub = FleetHub(building, tmp_path)
    try:
        server = hub.server
        robots = {serial: _robot(hub, serial) for serial in ("r1", "r2")}
        for client, header in robots.values():
            _position(client, header)
        server.submit_job(pickup="post", delivery="C2-T12", job_id="J3")
        assert server.dispatch() == 1
        [first] = [s for s, v in server.robots.items() if v.assignment is not None]
        [other] = set(robots) - {first}
        client, header = robots[first]
        order = server.robots[first].assignment.order_id
        client.publish(f"uagv/v2/ariadne/{first}/state",
                       _state(header, order, "FAILED", resultDescription="to pickup: no"))
        assert hub.store.get("J3").state is JobState.QUEUED
        _position(*robots[other], lost=True)
        hub.clock.advance(server.policy.retry_delay_s + 1.0)
        server.tick()
        assert server.robots[first].assignment is not None
        assert server.robots[first].assignment.order_id == "J3.2"
    finally:
        hub.close()


def test_a_mission_request_with_a_refused_value_is_refused(building, tmp_path) -> None:  # type: ignore[no-untyped-def]
    """The server refuses the request before it is stored (the HTTP API answers 422)."""
    hub = FleetHub(building, tmp_path)
    try:
        with pytest.raises(ConfigErrors, match=r"patrol rounds: must be > 0, got -1"):
            hub.server.check_request("night_patrol", {"rounds": -1})
        hub.server.check_request("night_patrol", {"rounds": 2})
    finally:
        hub.close()


def test_plain_order_ids_count_attempts_per_job_not_per_robot(building, tmp_path) -> None:  # type: ignore[no-untyped-def]
    """A robot without runMission gets order ``<job>.<attempt>``: its second job's first
    order is ``J2.1`` (the count was the robot's, so J2 went out as J2.2 and a robot's
    fourth order of any job counted as a job's fourth attempt)."""
    from executive.fleet.vdarobot import KinematicVdaRobot

    hub = FleetHub(building, tmp_path)
    try:
        server = hub.server
        robot = KinematicVdaRobot(serial="k1", bus=hub.hub.client(), speed_mps=25.0,
                                  service_s=0.0, start=server.place_xy("post"))
        robot.connect()
        robot.publish_state()
        server.tick()
        sent: list[str] = []
        hub.hub.subscribe(robot.topic("order"), lambda t, p: sent.append(p["orderId"]))
        for job_id in ("J1", "J2"):
            job, _ = server.submit_job(pickup="post", delivery="C1-T12")
            for _ in range(400):
                hub.clock.advance(0.1)
                robot.step(hub.clock.now_s(), 0.1)
                robot.publish_state()
                server.tick()
                if hub.store.get(job.id).state is JobState.DELIVERED:
                    break
            assert hub.store.get(job.id).state is JobState.DELIVERED, job_id
        assert [s.rsplit(".", 1)[1] for s in sent] == ["1", "1"]
        assert server._orders_sent(sent[1].rsplit(".", 1)[0]) == 1
    finally:
        hub.close()


def test_with_an_allow_list_only_admitted_robots_get_orders(building, tmp_path) -> None:  # type: ignore[no-untyped-def]
    """``ServerPolicy.admit``: a robot the list does not name (``evil``) is listed but
    never sent an order, not even to park; once admitted it works."""
    from executive.fleet.missionserver import MissionServer, ServerPolicy

    hub = FleetHub(building, tmp_path)
    try:
        server = MissionServer(store=hub.store, bus=hub.hub.client(), building=building,
                               catalog=hub.catalog, clock=hub.clock, library=hub.library,
                               policy=ServerPolicy(admit=frozenset({("ariadne", "r1")})))
        server.bus.connect()
        server.start()
        client, header = _robot(hub, "evil")
        _position(client, header)
        orders: list[str] = []
        hub.hub.subscribe("uagv/v2/ariadne/evil/order", lambda t, p: orders.append(t))
        server.tick()
        server.submit_job(pickup="post", delivery="C1-T12")
        for _ in range(5):
            hub.clock.advance(server.policy.check_every_s + 0.1)
            _position(client, header)
            server.tick()
        [listed] = server.robot_list()
        assert listed["serial"] == "evil" and listed["admitted"] is False
        assert orders == []
        server.admit("ariadne", "evil")
        hub.clock.advance(server.policy.check_every_s + 0.1)
        _position(client, header)
        server.tick()
        assert orders and server.robot_list()[0]["admitted"] is True
    finally:
        hub.close()

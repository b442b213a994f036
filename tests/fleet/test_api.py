"""The HTTP API on the in-process bus: tokens, idempotency, OpenAPI, dispatch, no codes;
hostile inputs answered 422 (never 500), and ``ariadne server`` stopping on SIGTERM with a
live stream open."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time

import pytest
import structlog
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from executive.fleet import vda5050
from executive.fleet.api import create_app
from executive.fleet.bus import InProcessBus, wait_until
from executive.fleet.mosquitto import free_port, wait_for_port
from executive.fleet.server import FleetServer
from executive.fleet.vdarobot import KinematicVdaRobot

from .conftest import ROOT, TOKEN

AUTH = {"Authorization": f"Bearer {TOKEN}"}


@pytest.fixture()
def server(tmp_path, building):
    bus = InProcessBus()
    fleet = FleetServer(db=tmp_path / "jobs.db", building=building, bus=bus, token=TOKEN)
    fleet.start()
    yield fleet
    fleet.stop()


@pytest.fixture()
def client(server):
    with TestClient(create_app(server)) as c:
        yield c


def _codes(building):
    return {e.code.reveal() for c in building.corridors for e in c.codes}


def test_writes_need_the_token(client):
    body = {"pickup": "post", "delivery": "C2-T12"}
    assert client.post("/api/jobs", json=body).status_code == 401
    assert client.post("/api/jobs", json=body,
                       headers={"Authorization": "Bearer wrong"}).status_code == 401
    assert client.post("/api/jobs/J1/cancel").status_code == 401
    assert client.get("/api/jobs").json()["jobs"] == []
    assert client.post("/api/jobs", json=body, headers=AUTH).status_code == 201


def test_idempotency_key(client):
    body = {"pickup": "post", "delivery": "C2-T12"}
    headers = {**AUTH, "Idempotency-Key": "abc"}
    first = client.post("/api/jobs", json=body, headers=headers)
    again = client.post("/api/jobs", json={**body, "delivery": "C2-T15"}, headers=headers)
    assert (first.status_code, again.status_code) == (201, 200)
    assert again.json()["id"] == first.json()["id"]
    assert again.json()["delivery"] == "C2-T12"
    assert len(client.get("/api/jobs").json()["jobs"]) == 1


def test_bad_places_and_windows_are_refused_with_a_reason(client):
    r = client.post("/api/jobs", json={"pickup": "nowhere", "delivery": "C2-T12"},
                    headers=AUTH)
    assert r.status_code == 422 and "nowhere" in r.json()["detail"][0]["msg"]
    r = client.post("/api/jobs", json={"pickup": "post", "delivery": "C2-T12",
                                       "delivery_window": ["10:00", "09:00"]}, headers=AUTH)
    assert r.status_code == 422


def test_openapi_describes_the_api(client):
    spec = client.get("/openapi.json").json()
    assert {"/api/jobs", "/api/jobs/{job_id}", "/api/jobs/{job_id}/cancel", "/api/robots",
            "/api/positions", "/api/building", "/api/floors/{level}/plan.svg",
            "/api/stream"} <= set(spec["paths"])


def test_cancel_a_queued_job(client):
    job = client.post("/api/jobs", json={"pickup": "post", "delivery": "C2-T12"},
                      headers=AUTH).json()
    r = client.post(f"/api/jobs/{job['id']}/cancel", headers=AUTH)
    assert r.status_code == 200 and r.json()["state"] == "cancelled"
    assert client.post(f"/api/jobs/{job['id']}/cancel", headers=AUTH).status_code == 409
    assert client.post("/api/jobs/nope/cancel", headers=AUTH).status_code == 404


def _fleet(server, building, n=2):
    from plugins.devices.mqtt_door import MqttDoorDevice
    from plugins.devices.mqtt_elevator import MqttElevatorDevice

    bus = server.bus
    devices = (MqttDoorDevice.for_building(building, bus.client(), hold_open_s=0.5)
               + MqttElevatorDevice.for_building(building, bus.client(), ride_s=0.01))
    for d in devices:
        d.start()
    robots = []
    for i in range(n):
        x, y, f = server.missions.place_xy(["C2-T11", "C3-T311"][i % 2])
        # the devices answer on wall-clock timers while the robots step simulated time
        # about 60x faster: a generous device timeout keeps a busy machine from failing rides
        r = KinematicVdaRobot(serial=f"r{i + 1}", bus=bus.client(), start=(x, y, f),
                              speed_mps=25.0, service_s=0.0, device_timeout_s=120.0)
        r.connect()
        r.publish_state()
        robots.append(r)
    return robots, devices


def _drive(robots, until, *, steps=4000):
    now = 0.0
    for _ in range(steps):
        now += 0.1
        for r in robots:
            if r.bus.connected:
                r.step(now, 0.1)
                r.publish_state()
        if until():
            return True
        time.sleep(0.001)
    return False


def test_jobs_are_delivered_across_floors_and_handed_over(server, client, building):
    robots, _ = _fleet(server, building)
    ids = [client.post("/api/jobs", json={"pickup": p, "delivery": d}, headers=AUTH).json()["id"]
           for p, d in (("C2-T12", "C3-T311"), ("C3-T311", "C2-T15"))]

    def state(i):
        return client.get(f"/api/jobs/{i}").json()["state"]

    assert wait_until(lambda: all(state(i) == "assigned" for i in ids), 5.0)
    # robot r1 breaks its connection mid-job: its job goes to r2
    victim = next(r for r in robots if r.order and r.order.order_id.startswith(ids[0]))
    victim.bus.drop()
    assert _drive(robots, lambda: all(state(i) == "delivered" for i in ids))
    job = client.get(f"/api/jobs/{ids[0]}").json()
    robots_seen = {h["robot"] for h in job["history"] if h["robot"]}
    assert len(robots_seen) == 2, job["history"]
    assert any("connection" in (h["reason"] or "") for h in job["history"])


def test_no_code_in_any_response_page_or_log(server, client, building, tmp_path):
    codes = _codes(building)
    assert codes
    lines = []
    structlog.configure(processors=[lambda _, __, event: lines.append(
        json.dumps(event, default=str)) or json.dumps(event, default=str)],
        logger_factory=structlog.PrintLoggerFactory(file=open("/dev/null", "w")))  # noqa: SIM115
    robots, _ = _fleet(server, building, n=1)
    job = client.post("/api/jobs", json={"pickup": "C2-T12", "delivery": "C3-T311"},
                      headers=AUTH).json()
    assert _drive(robots, lambda: client.get(f"/api/jobs/{job['id']}").json()["state"]
                  == "delivered")
    bodies = [client.get(p).text for p in (
        "/api/jobs", f"/api/jobs/{job['id']}", "/api/robots", "/api/positions",
        "/api/building", "/api/floors/0/track.svg", "/api/floors/2/plan.svg", "/form",
        "/jobs", "/track", "/openapi.json", "/api/schedules")]
    # a wrong code and a malformed message are logged too
    robots[0].bus.publish("ariadne/v1/devices/door/1/command",
                          {"command": "open", "code": "not-the-code"})
    robots[0].bus.publish_raw("uagv/v2/ariadne/r1/state", b"{broken")
    text = "\n".join(bodies + lines)
    assert "order_sent" in text and "message_dropped" in text
    for code in codes:
        assert code not in text, "a code leaked"


def test_malformed_and_schema_invalid_states_are_dropped(server, client):
    bus = server.bus.client()
    bus.publish_raw("uagv/v2/ariadne/r9/state", b"\x00\xff not json")
    bus.publish("uagv/v2/ariadne/r9/state", {"headerId": 1})
    bus.publish("uagv/v2/ariadne/r9/connection", {"connectionState": "MAYBE"})
    h = vda5050.HeaderFactory(manufacturer="ariadne", serial="r9")
    bus.publish(h.topic("state"), vda5050.build_state(h, vda5050.RobotStateReport(x_m=1.0,
                                                                                  y_m=2.0)))
    robots = client.get("/api/robots").json()["robots"]
    assert [r["serial"] for r in robots] == ["r9"] and robots[0]["x_m"] == 1.0


# ----------------------------------------------------------------- hostile inputs

BIG = 2**63  # one past SQLite's largest integer


def _strict_json(response):
    """The response's JSON, refusing NaN/Infinity and anything that is not UTF-8."""
    def refuse(constant):
        raise AssertionError(f"{constant} in a response")

    return json.loads(response.content.decode("utf-8"), parse_constant=refuse)


@pytest.mark.parametrize("url", [
    f"/api/jobs?offset={BIG}", f"/api/jobs?limit={BIG}", f"/api/runs?offset={BIG}",
    f"/api/runs?limit={BIG}", "/api/jobs?offset=-1", "/api/jobs?offset=1000000001",
    "/api/runs?offset=1000000001", f"/api/floors/{BIG}/plan.svg",
    f"/api/floors/-{BIG}/track.svg", "/api/floors/-1/plan.svg", "/api/floors/1000/track.svg",
])
def test_integer_parameters_out_of_range_answer_422(client, url):
    r = client.get(url)  # reads need no token
    assert r.status_code == 422, r.text
    detail = _strict_json(r)["detail"]
    assert detail[0]["loc"][-1] in ("offset", "limit", "level")


def test_the_largest_offset_is_served(client):
    assert client.get("/api/jobs?offset=1000000000&limit=10000").json()["jobs"] == []
    assert client.get("/api/runs?offset=1000000000").json()["runs"] == []


JOB = '"pickup": "post", "delivery": "C2-T12"'


@pytest.mark.parametrize("path, body, field, words", [
    ("/api/jobs", f'{{{JOB}, "payload_kg": NaN}}', "payload_kg", "finite"),
    ("/api/jobs", f'{{{JOB}, "payload_kg": 1e999}}', "payload_kg", "finite"),
    ("/api/jobs", f'{{{JOB}, "payload_kg": -Infinity}}', "payload_kg", "finite"),
    ("/api/jobs", f'{{{JOB}, "priority": 1e400}}', "priority", "finite"),
    ("/api/jobs", f'{{{JOB}, "priority": {BIG}}}', "priority", "100"),
    ("/api/jobs", '{"pickup": "\\ud800", "delivery": "C2-T12"}', "pickup", "unicode"),
    ("/api/jobs", '{"pickup": "post", "delivery": "C2\\u001b[31m"}', "delivery", "control"),
    ("/api/jobs", f'{{{JOB}, "source": "\\udfff"}}', "source", "unicode"),
    ("/api/jobs", f'{{{JOB}, "pickup_window": ["\\ud800", ""]}}', "pickup_window", "unicode"),
    ("/api/jobs", f'{{{JOB}, "pickup_window": ["{"9" * 100}", ""]}}', "pickup_window", "40"),
    ("/api/jobs", f'{{{JOB}, "delivery_window": ["", 1e30]}}', "delivery_window", "86400"),
    ("/api/jobs", f'{{{JOB}, "delivery_window": ["", NaN]}}', "delivery_window", "finite"),
    ("/api/missions", '{"mission": "\\ud800"}', "mission", "unicode"),
    ("/api/missions", '{"mission": "deliver.yaml", "priority": 1e400}', "priority", "finite"),
    ("/api/missions", '{"mission": "mail_delivery.yaml", "parameters": {"wait_s": 1e999}}',
     "parameters", "wait_s: not a finite number"),
    ("/api/missions", '{"mission": "mail_delivery.yaml", "parameters": {"wait_s": NaN}}',
     "parameters", "wait_s: not a finite number"),
    ("/api/missions", f'{{"mission": "night_patrol.yaml", "parameters": {{"rounds": {BIG}}}}}',
     "parameters", "rounds: an integer outside"),
    ("/api/missions", '{"mission": "deliver.yaml", "parameters": {"pickup": "post", '
                      '"delivery": "\\ud800"}}', "parameters", "delivery: a lone surrogate"),
    ("/api/missions", '{"mission": "deliver.yaml", "parameters": {"\\ud800": 1}}',
     "parameters", "lone surrogate"),
    ("/api/missions", '{"mission": "deliver.yaml", "parameters": {"pickup": "post", '
                      '"delivery": "C2-T12", "item": "a\\u0007b"}}', "parameters",
     "item: a control character"),
    ("/api/missions", '{"mission": "mail_delivery.yaml", "parameters": {"recipients": '
                      '["C2-T12", "' + "x" * 1001 + '"]}}', "parameters", "recipients[1]"),
    ("/api/missions", '{"mission": "go_to.yaml", "parameters": {"place": '
                      + "[" * 40 + "]" * 40 + "}}", "parameters", "nested deeper"),
])
def test_hostile_bodies_answer_422_naming_the_field(client, path, body, field, words):
    r = client.post(path, content=body.encode("utf-8"),
                    headers={**AUTH, "Content-Type": "application/json"})
    assert r.status_code == 422, r.text
    detail = _strict_json(r)["detail"]
    assert isinstance(detail, list), detail
    assert any(field in e["loc"] and words in e["msg"] for e in detail), detail
    assert client.get("/api/jobs").json()["jobs"] == []


_HOSTILE_TEXT = st.one_of(
    st.text(max_size=20),
    st.text(st.sampled_from(["a", "\ud800", "\udfff", "\x00", "\x1b", "\x9b", "\u00e9",
                             "\U0001f600"]), max_size=8),
    st.sampled_from(["C2-T12", "post", "deliver.yaml", "x" * 1001]))
_HOSTILE_JSON = st.recursive(
    st.none() | st.booleans() | st.floats() | st.integers(min_value=-(2**70),
                                                          max_value=2**70) | _HOSTILE_TEXT,
    lambda children: st.lists(children, max_size=4)
    | st.dictionaries(_HOSTILE_TEXT, children, max_size=4),
    max_leaves=12)


@settings(max_examples=60, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(mission=_HOSTILE_TEXT, parameters=st.dictionaries(_HOSTILE_TEXT, _HOSTILE_JSON,
                                                         max_size=4),
       priority=st.one_of(st.integers(min_value=-(2**70), max_value=2**70), st.floats()))
def test_random_hostile_mission_requests_never_answer_500(client, mission, parameters,
                                                          priority):
    body = json.dumps({"mission": mission, "parameters": parameters, "priority": priority})
    r = client.post("/api/missions", content=body.encode("ascii"),
                    headers={**AUTH, "Content-Type": "application/json"})
    assert r.status_code in (201, 422), r.text
    _strict_json(r)


def test_a_hostile_body_without_a_token_answers_401(client):
    """The token is checked before the fields (a body that is not JSON is 422 first)."""
    r = client.post("/api/jobs", content=f'{{{JOB}, "payload_kg": NaN}}'.encode(),
                    headers={"Content-Type": "application/json"})
    assert r.status_code == 401
    r = client.post("/api/jobs", content=b'{"pickup": ', headers={
        "Content-Type": "application/json"})
    assert r.status_code == 422


def test_validation_errors_echo_a_clipped_json_safe_input(client):
    r = client.post("/api/jobs", json={"pickup": "x" * 100_000, "delivery": "C2-T12"},
                    headers=AUTH)
    assert r.status_code == 422
    assert len(r.content) < 2000
    r = client.post("/api/jobs", content=f'{{{JOB}, "payload_kg": NaN}}'.encode(),
                    headers={**AUTH, "Content-Type": "application/json"})
    assert _strict_json(r)["detail"][0]["input"] == "nan"


# ----------------------------------------------------------------- the bearer scheme


@pytest.mark.parametrize("scheme", ["bearer", "BEARER", "BeArEr"])
def test_the_bearer_scheme_name_is_case_insensitive(client, scheme):
    r = client.post("/api/jobs", json={"pickup": "post", "delivery": "C2-T12"},
                    headers={"Authorization": f"{scheme} {TOKEN}"})
    assert r.status_code == 201, r.text


@pytest.mark.parametrize("header", [None, f"Basic {TOKEN}", "Bearer wrong", f"Bearer{TOKEN}",
                                    f"Bearer {TOKEN}x", TOKEN])
def test_refused_writes_are_logged_without_the_token(client, header):
    headers = {} if header is None else {"Authorization": header}
    with structlog.testing.capture_logs() as logs:
        r = client.post("/api/jobs", json={"pickup": "post", "delivery": "C2-T12"},
                        headers=headers)
    assert r.status_code == 401
    refused = [e for e in logs if e["event"] == "request_refused"]
    assert len(refused) == 1, logs
    assert refused[0]["status"] == 401 and refused[0]["path"] == "/api/jobs"
    assert refused[0]["reason"] and refused[0]["layer"] == "fleet"
    assert TOKEN not in json.dumps(logs, default=str)


def test_refused_bodies_are_logged_with_the_field(client):
    with structlog.testing.capture_logs() as logs:
        r = client.post("/api/jobs", content=f'{{{JOB}, "payload_kg": NaN}}'.encode(),
                        headers={**AUTH, "Content-Type": "application/json"})
    assert r.status_code == 422
    refused = [e for e in logs if e["event"] == "request_refused"]
    assert len(refused) == 1 and refused[0]["status"] == 422
    assert "payload_kg" in refused[0]["reason"]
    assert TOKEN not in json.dumps(logs, default=str)


# ----------------------------------------------------------------- SIGTERM


@pytest.mark.slow
def test_sigterm_stops_the_server_with_a_live_stream_open(tmp_path):
    """``ariadne server`` (embedded fleet of one robot) drains and exits within 5 s of
    SIGTERM while an ``/api/stream`` client stays connected."""
    import httpx

    port = free_port()
    log_path = tmp_path / "server.log"
    with open(log_path, "wb") as out:
        process = subprocess.Popen(
            [sys.executable, "-m", "executive", "server", "--db", str(tmp_path / "jobs.db"),
             "--port", str(port), "--token", TOKEN, "--sim-robots", "1",
             "--building", str(ROOT / "buildings" / "robobench")],
            cwd=ROOT, stdout=out, stderr=subprocess.STDOUT,
            env={**os.environ, "PYTHONUNBUFFERED": "1"})
    seen: list[str] = []
    ended = threading.Event()

    def follow() -> None:
        try:
            with httpx.stream("GET", f"http://127.0.0.1:{port}/api/stream",
                              timeout=httpx.Timeout(5.0, read=60.0)) as response:
                for line in response.iter_lines():
                    seen.append(line)
        except httpx.HTTPError as error:
            seen.append(f"error: {type(error).__name__}")
        finally:
            ended.set()

    try:
        assert wait_for_port(port, 60.0), log_path.read_text(errors="replace")
        reader = threading.Thread(target=follow, daemon=True)
        reader.start()
        assert wait_until(lambda: httpx.get(f"http://127.0.0.1:{port}/api/health").json()[
            "stream_clients"] == 1, 10.0, poll_s=0.1)
        assert "retry: 1000" in seen
        process.send_signal(signal.SIGTERM)
        try:
            code = process.wait(timeout=5.0)
        except subprocess.TimeoutExpired:
            pytest.fail("the server was still running 5 s after SIGTERM")
        assert code == 0, log_path.read_text(errors="replace")
        assert ended.wait(1.0), "the stream did not end"
        assert not [line for line in seen if line.startswith("error:")], seen  # ended cleanly
    finally:
        if process.poll() is None:
            process.kill()
            process.wait(timeout=10)


def test_an_operator_admits_a_robot_with_the_token(tmp_path, building):  # type: ignore[no-untyped-def]
    fleet = FleetServer(db=tmp_path / "jobs.db", building=building, bus=InProcessBus(),
                        token=TOKEN, admit=[("ariadne", "r1")])
    fleet.start()
    try:
        with TestClient(create_app(fleet)) as c:
            assert c.post("/api/robots/acme/x7/admit").status_code == 401
            r = c.post("/api/robots/acme/x7/admit", headers=AUTH)
            assert r.status_code == 200 and r.json()["admitted"] is True
            assert ("acme", "x7") in (fleet.missions.admitted or set())
            assert c.post("/api/robots/acme/" + "x" * 300 + "/admit",
                          headers=AUTH).status_code == 422
    finally:
        fleet.stop()


def test_the_openapi_document_is_valid_and_declares_security_and_errors(client):  # type: ignore[no-untyped-def]
    """OpenAPI 3.1 as the validator reads it; the bearer scheme on every write; the error
    responses each route answers with; a refused value's 422 shaped as the document says."""
    from openapi_spec_validator import validate

    doc = client.get("/openapi.json").json()
    validate(doc)
    assert doc["components"]["securitySchemes"]["bearer"] == {
        "type": "http", "scheme": "bearer",
        "description": "The server's write token (--token or $ARIADNE_TOKEN)."}
    for path, operations in doc["paths"].items():
        for method, operation in operations.items():
            written = method != "get"
            assert (operation.get("security") == [{"bearer": []}]) == written, (method, path)
            if written:
                assert "401" in operation["responses"], (method, path)
    assert {"401", "404", "409"} <= set(doc["paths"]["/api/jobs/{job_id}/cancel"]["post"][
        "responses"])
    assert "404" in doc["paths"]["/api/jobs/{job_id}"]["get"]["responses"]
    r = client.post("/api/jobs", json={"pickup": "nowhere", "delivery": "C2-T12"},
                    headers=AUTH)
    schema = doc["components"]["schemas"]["ValidationError"]
    import jsonschema

    for entry in r.json()["detail"]:
        jsonschema.validate(entry, schema)
    missing = client.get("/api/jobs/NOPE")
    assert missing.status_code == 404 and isinstance(missing.json()["detail"], str)


def test_health_counts_the_robots_messages_it_dropped(server, client):  # type: ignore[no-untyped-def]
    before = client.get("/api/health").json()
    sender = server.bus.client()
    sender.connect()
    sender.publish_raw("uagv/v2/ariadne/r1/state", b"[" * 1000)  # undecodable
    sender.publish("uagv/v2/ariadne/r1/state", {"headerId": 1})  # not a state
    after = client.get("/api/health").json()
    assert after["dropped_messages"] - before["dropped_messages"] == 2
    assert after["callback_failures"] == 0 and after["ok"] is True

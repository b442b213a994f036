"""End to end on a locked Mosquitto: ``ariadne server`` and ``ariadne robot --sim`` log in
with their own credentials files (``--mqtt-credentials``), the ACL of
:func:`executive.fleet.mosquitto.write_fleet_logins` keeps every robot to its own topics.

A job goes in through the HTTP API and is delivered; meanwhile another robot's login,
subscribed to everything, reads none of the working robot's orders (nor their door codes),
cannot make the server see a robot named ``evil``, and an anonymous client cannot connect.
No password reaches a log.
"""

from __future__ import annotations

import threading
from typing import Any

import pytest

from executive.fleet.bus import BrokerAuth, MqttBus, wait_until
from executive.fleet.mosquitto import robot_user
from executive.fleet.vda5050 import DEFAULT_MANUFACTURER
from tests.fleet.processes import Fleet, need_mosquitto

pytestmark = [pytest.mark.slow, pytest.mark.service]

START = "C2-T16"


@pytest.fixture(scope="module")
def fleet(tmp_path_factory: pytest.TempPathFactory) -> Any:
    need_mosquitto()
    f = Fleet(tmp_path_factory.mktemp("locked-e2e"), locked=("r1", "r2"))
    try:
        f.start_server()
        f.start_robot("r1", START)
        assert f.wait(lambda: f.robots_online() == {"r1"}, 90.0), (
            f"robots online: {f.robots_online()}")
        yield f
    finally:
        f.close()


def test_a_job_is_delivered_while_another_robot_reads_nothing_of_it(fleet):  # type: ignore[no-untyped-def]
    assert fleet.logins is not None
    seen: list[str] = []
    lock = threading.Lock()

    def record(topic: str, payload: dict[str, Any]) -> None:
        with lock:
            seen.append(topic)

    r2 = BrokerAuth.load(credentials=fleet.logins.credentials[
        robot_user(DEFAULT_MANUFACTURER, "r2")], environ={})
    eavesdropper = MqttBus(fleet.broker.url, auth=r2, connect_timeout_s=5.0)
    eavesdropper.subscribe("#", record)
    eavesdropper.connect()
    try:
        evil = "uagv/v2/ariadne/evil"
        eavesdropper.publish(f"{evil}/connection", {"connectionState": "ONLINE"})
        eavesdropper.publish(f"{evil}/state", {"orderId": ""})
        job = fleet.submit("C2-T17", "C2-T11", "locked-1")
        assert fleet.wait(lambda: fleet.job(job)["state"] == "delivered", 240.0), (
            fleet.job(job))
        assert fleet.job(job)["robot"] == "r1"
        orders = [t for t, _ in fleet.messages if t.endswith("/r1/order")]
        assert orders, "the monitor (server login) saw the order"
        with lock:
            # r1's topics, and the door and elevator commands (they carry the codes)
            leaked = [t for t in seen if "/r1/" in t or t.endswith("/command")]
        assert leaked == []
        serials = {r["serial"] for r in fleet.get("/api/robots").json()["robots"]}
        assert "evil" not in serials
    finally:
        eavesdropper.close()


def test_an_anonymous_client_cannot_connect(fleet):  # type: ignore[no-untyped-def]
    anonymous = MqttBus(fleet.broker.url, connect_timeout_s=3.0)
    with pytest.raises(ConnectionError, match="refused"):
        anonymous.connect()
    anonymous.close()


def test_no_password_reaches_a_log(fleet):  # type: ignore[no-untyped-def]
    assert fleet.logins is not None
    passwords = [path.read_text(encoding="utf-8").splitlines()[1]
                 for path in fleet.logins.credentials.values()]
    assert wait_until(lambda: all(p.exists() for p in fleet.logs), 5.0)
    for log in fleet.logs:
        text = log.read_text(encoding="utf-8", errors="replace")
        assert not any(p in text for p in passwords), log.name

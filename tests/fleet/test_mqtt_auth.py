"""The fleet on a Mosquitto with authentication and an ACL (executive/fleet/mosquitto.py):
anonymous clients are refused, a robot reads only its own orders, credentials never reach
the command line or the log."""

from __future__ import annotations

import shutil
import stat
import threading
from pathlib import Path
from typing import Any

import pytest
import structlog
from structlog.testing import capture_logs

from executive.errors import UserError
from executive.fleet.bus import (
    PASSWORD_VARIABLE,
    USERNAME_VARIABLE,
    BrokerAuth,
    MqttBus,
    parse_broker_url,
    wait_until,
)
from executive.fleet.mosquitto import (
    SERVER_USER,
    MosquittoBroker,
    make_test_certificates,
    robot_user,
    write_fleet_logins,
)
from tests.fleet.processes import need_mosquitto

pytestmark = pytest.mark.service

ROBOTS = [("ariadne", "r1"), ("ariadne", "r2"), ("acme", "r1")]


@pytest.fixture(scope="module")
def locked(tmp_path_factory: pytest.TempPathFactory) -> Any:
    """A broker that knows only the fleet's users (server, devices, three robots)."""
    need_mosquitto()
    folder = tmp_path_factory.mktemp("locked")
    logins = write_fleet_logins(folder / "auth", ROBOTS)
    broker = MosquittoBroker(folder, logins=logins).start()
    yield broker, logins
    broker.stop()


def _bus(broker: MosquittoBroker, credentials: Path | None, **kwargs: Any) -> MqttBus:
    auth = BrokerAuth.load(credentials=credentials, environ={}) if credentials else None
    return MqttBus(broker.url, auth=auth, connect_timeout_s=3.0, **kwargs)


def _collector() -> tuple[list[tuple[str, dict]], Any]:
    got: list[tuple[str, dict]] = []
    lock = threading.Lock()

    def callback(topic: str, payload: dict) -> None:
        with lock:
            got.append((topic, payload))
    return got, callback


def test_an_anonymous_client_is_refused_with_the_brokers_reason(locked) -> None:  # type: ignore[no-untyped-def]
    broker, _ = locked
    bus = _bus(broker, None)
    with pytest.raises(ConnectionError, match="refused the connection"):
        bus.connect()
    bus.close()


def test_a_robot_reads_only_its_own_orders_and_writes_only_its_own_state(locked) -> None:  # type: ignore[no-untyped-def]
    """An order for ariadne/r1 reaches r1, not r2 listening on every robot's order topic;
    r2 cannot publish r1's state."""
    broker, logins = locked
    server = _bus(broker, logins.credentials[SERVER_USER])
    r1 = _bus(broker, logins.credentials[robot_user("ariadne", "r1")])
    r2 = _bus(broker, logins.credentials[robot_user("ariadne", "r2")])
    seen_by_r1, on_r1 = _collector()
    seen_by_r2, on_r2 = _collector()
    states, on_state = _collector()
    r1.subscribe("uagv/v2/ariadne/r1/order", on_r1)
    r2.subscribe("uagv/v2/+/+/order", on_r2)  # an eavesdropper among the robots
    r2.subscribe("uagv/v2/ariadne/r2/order", on_r2)
    server.subscribe("uagv/v2/+/+/state", on_state)
    for bus in (server, r1, r2):
        bus.connect()
    server.publish("uagv/v2/ariadne/r1/order", {"orderId": "o1"})
    server.publish("uagv/v2/ariadne/r2/order", {"orderId": "o2"})
    r2.publish("uagv/v2/ariadne/r1/state", {"spoofed": True})
    r2.publish("uagv/v2/ariadne/r2/state", {"own": True})
    assert wait_until(lambda: seen_by_r1 and seen_by_r2 and states, 5.0)
    wait_until(lambda: False, 0.5)  # anything else that would come
    assert [p["orderId"] for _, p in seen_by_r1] == ["o1"]
    assert {p["orderId"] for _, p in seen_by_r2} == {"o2"}  # (once per matching pattern)
    assert states == [("uagv/v2/ariadne/r2/state", {"own": True})]
    for bus in (server, r1, r2):
        bus.close()


def test_credentials_files_are_private_and_the_password_is_never_logged(locked) -> None:  # type: ignore[no-untyped-def]
    broker, logins = locked
    path = logins.credentials[robot_user("acme", "r1")]
    assert stat.S_IMODE(path.stat().st_mode) == 0o600
    password = path.read_text(encoding="utf-8").splitlines()[1]
    assert password not in logins.password_file.read_text(encoding="utf-8")  # hashed
    structlog.reset_defaults()
    with capture_logs() as logs:
        auth = BrokerAuth.load(credentials=path, environ={})
        bus = MqttBus(broker.url, auth=auth, connect_timeout_s=3.0)
        bus.connect()
        bus.close()
    assert password not in repr(logs) and password not in repr(auth)
    assert auth.username == "acme-r1"


def test_the_login_comes_from_a_file_or_the_environment_never_the_url(tmp_path) -> None:  # type: ignore[no-untyped-def]
    env = {USERNAME_VARIABLE: "ariadne-r1", PASSWORD_VARIABLE: "s3cret"}
    auth = BrokerAuth.load(environ=env)
    assert auth.username == "ariadne-r1" and auth.password is not None
    assert auth.password.reveal() == "s3cret"
    with pytest.raises(UserError, match="must not carry a user or password"):
        parse_broker_url("mqtt://r1:s3cret@localhost:1883")
    assert parse_broker_url("mqtts://broker.example") == ("broker.example", 8883)
    bad = tmp_path / "one-line"
    bad.write_text("only-a-user\n", encoding="utf-8")
    with pytest.raises(UserError, match=r"one-line:1: a credentials file holds"):
        BrokerAuth.load(credentials=bad, environ={})
    with pytest.raises(UserError, match="no such CA file"):
        BrokerAuth.load(ca_file=tmp_path / "missing.pem", environ={})
    junk = tmp_path / "junk.pem"
    junk.write_text("not a certificate\n", encoding="utf-8")
    with pytest.raises(UserError, match="junk.pem: cannot use for TLS"):
        MqttBus("mqtts://127.0.0.1:8883", auth=BrokerAuth.load(ca_file=junk, environ={}))


def test_broker_logins_writes_what_mosquitto_and_the_robots_need(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """``ariadne broker-logins`` as an operator runs it; the broker starts on its files and
    the robot's credentials file logs in."""
    from executive.fleet.mosquitto import BrokerLogins
    from tests.conftest import run_ariadne

    need_mosquitto()
    done = run_ariadne("broker-logins", str(tmp_path / "auth"), "--robot", "acme/x7")
    assert done.returncode == 0, done.stderr
    assert "acme-x7: --mqtt-credentials" in done.stdout
    folder = tmp_path / "auth"
    logins = BrokerLogins(folder / "passwords", folder / "acl",
                          {"acme-x7": folder / "acme-x7.credentials"})
    with MosquittoBroker(tmp_path / "broker", logins=logins) as broker:
        bus = _bus(broker, folder / "acme-x7.credentials")
        bus.connect()
        bus.close()
    bad = run_ariadne("broker-logins", str(tmp_path / "x"), "--robot", "no-serial")
    assert bad.returncode == 2 and "MANUFACTURER/SERIAL" in bad.stderr


def test_tls_with_the_fleets_ca_and_a_login(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """``mqtts://`` verifies the broker against ``--mqtt-ca``; without the CA the
    certificate is refused, and the login still applies."""
    need_mosquitto()
    if shutil.which("openssl") is None:
        pytest.skip("openssl is not installed")
    ca, cert, key = make_test_certificates(tmp_path / "certs")
    logins = write_fleet_logins(tmp_path / "auth", [("ariadne", "r1")])
    credentials = logins.credentials[robot_user("ariadne", "r1")]
    with MosquittoBroker(tmp_path / "broker", logins=logins, tls=(ca, cert, key)) as broker:
        assert broker.url.startswith("mqtts://")
        good = MqttBus(broker.url, connect_timeout_s=5.0, auth=BrokerAuth.load(
            credentials=credentials, ca_file=ca, environ={}))
        good.connect()
        assert good.connected
        good.close()
        untrusted = MqttBus(broker.url, connect_timeout_s=3.0,
                            auth=BrokerAuth.load(credentials=credentials, environ={}))
        with pytest.raises(ConnectionError):
            untrusted.connect()
        untrusted.close()

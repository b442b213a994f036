"""The processes of an end-to-end fleet on loopback: Mosquitto, ``ariadne server --broker``,
``ariadne robot --sim`` processes and the building's network door and elevator controllers
(in this process). Used by the end-to-end tests; each robot process has its own simulated
building."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from executive.fleet.bus import BrokerAuth, MqttBus, wait_until
from executive.fleet.mosquitto import (
    DEVICES_USER,
    SERVER_USER,
    MosquittoBroker,
    free_port,
    mosquitto_binary,
    robot_user,
    wait_for_port,
    write_fleet_logins,
)
from executive.fleet.vda5050 import DEFAULT_MANUFACTURER

ROOT = Path(__file__).resolve().parents[2]
BUILDING = ROOT / "buildings" / "robobench"
TOKEN = "e2e-token"
AUTH = {"Authorization": f"Bearer {TOKEN}"}
SPEED = "8"


def need_mosquitto() -> None:
    """Skip (fail on CI) without the mosquitto binary."""
    if mosquitto_binary() is None:
        if os.environ.get("CI"):
            pytest.fail("mosquitto is not installed (scripts/install-system-deps installs it)")
        pytest.skip("mosquitto is not installed: run scripts/install-system-deps")


class Fleet:
    """The processes of the fleet and their log files."""

    def __init__(self, folder: Path, *, locked: tuple[str, ...] = ()) -> None:
        """``locked``: serials of the robots the broker knows (``write_fleet_logins``):
        then only they, the server, the devices and the monitor log in, each with its own
        credentials file and ACL; empty: an open broker."""
        self.folder = folder
        self.logins = (write_fleet_logins(folder / "auth", [(DEFAULT_MANUFACTURER, s)
                                                            for s in locked])
                       if locked else None)
        self.broker = MosquittoBroker(folder / "mosquitto", logins=self.logins).start()
        self.port = free_port()
        self.base = f"http://127.0.0.1:{self.port}"
        self.db = folder / "jobs.db"
        self.server: subprocess.Popen[bytes] | None = None
        self.robots: dict[str, subprocess.Popen[bytes]] = {}
        self.expected: set[str] = set()  # the robots that should be online
        self.logs: list[Path] = []
        self.responses: list[str] = []
        self.messages: list[tuple[str, dict[str, Any]]] = []
        from executive.pluginmanager import load_catalog
        from executive.spatialdb import load_building

        self.building = load_building(BUILDING)
        self.device_bus = MqttBus(self.broker.url, min_backoff_s=0.1, max_backoff_s=0.5,
                                  auth=self.auth(DEVICES_USER))
        self.devices = []
        catalog = load_catalog()
        for name in ("mqtt_door", "mqtt_elevator"):
            for device in catalog.get("device", name).for_building(self.building,
                                                                   self.device_bus):
                self.devices.append(device)
        self.device_bus.connect()
        for device in self.devices:
            device.start()
        self.monitor = MqttBus(self.broker.url, min_backoff_s=0.1, max_backoff_s=0.5,
                               auth=self.auth(SERVER_USER))
        self.monitor.subscribe("uagv/#", lambda t, p: self.messages.append((t, p)))
        self.monitor.connect()

    def credentials(self, user: str) -> list[str]:
        """``--mqtt-credentials FILE`` of ``user`` on a locked broker (nothing on an open one)."""
        if self.logins is None:
            return []
        return ["--mqtt-credentials", str(self.logins.credentials[user])]

    def auth(self, user: str) -> BrokerAuth | None:
        """The login of ``user`` on a locked broker (``None`` on an open one)."""
        if self.logins is None:
            return None
        return BrokerAuth.load(credentials=self.logins.credentials[user], environ={})

    def _spawn(self, name: str, *args: str) -> subprocess.Popen[bytes]:
        log = self.folder / f"{name}.{len(self.logs)}.log"
        self.logs.append(log)
        with open(log, "wb") as out:
            return subprocess.Popen([sys.executable, "-m", "executive", "--log-level", "info",
                                     *args], cwd=ROOT, stdout=out, stderr=subprocess.STDOUT,
                                    env={**os.environ, "PYTHONUNBUFFERED": "1"})

    def start_server(self, *extra: str) -> None:
        self.server = self._spawn("server", "server", "--db", str(self.db), "--port",
                                  str(self.port), "--broker", self.broker.url, "--token",
                                  TOKEN, "--building", str(BUILDING), "--robot-timeout-s",
                                  "20", *self.credentials(SERVER_USER), *extra)
        assert wait_for_port(self.port, 60.0), "the server did not listen"

    def start_robot(self, serial: str, start: str, *extra: str) -> None:
        self.robots[serial] = self._spawn(
            serial, "robot", "--sim", "--serial", serial, "--broker", self.broker.url,
            "--building", str(BUILDING), "--start", start, "--speed", SPEED,
            *self.credentials(robot_user(DEFAULT_MANUFACTURER, serial)), *extra)
        self.expected.add(serial)

    def kill(self, process: subprocess.Popen[bytes] | None) -> None:
        if process is not None and process.poll() is None:
            process.send_signal(signal.SIGKILL)
            process.wait(timeout=10)

    def get(self, path: str) -> Any:
        import httpx

        r = httpx.get(self.base + path, timeout=10.0)
        self.responses.append(r.text)
        return r

    def submit(self, pickup: str, delivery: str, key: str) -> str:
        import httpx

        r = httpx.post(self.base + "/api/jobs", json={"pickup": pickup, "delivery": delivery},
                       headers={**AUTH, "Idempotency-Key": key}, timeout=10.0)
        self.responses.append(r.text)
        assert r.status_code in (200, 201), r.text
        return str(r.json()["id"])

    def post(self, path: str, body: dict[str, Any], key: str) -> Any:
        """``POST`` ``body`` with the token and an ``Idempotency-Key``; the response."""
        import httpx

        r = httpx.post(self.base + path, json=body,
                       headers={**AUTH, "Idempotency-Key": key}, timeout=10.0)
        self.responses.append(r.text)
        return r

    def job(self, job_id: str) -> dict[str, Any]:
        return self.get(f"/api/jobs/{job_id}").json()  # type: ignore[no-any-return]

    def robots_online(self) -> set[str]:
        try:
            robots = self.get("/api/robots").json()["robots"]
        except Exception:
            return set()
        return {r["serial"] for r in robots if r["connection"] == "ONLINE"
                and r["x_m"] is not None}

    def wait(self, predicate: Callable[[], bool], timeout_s: float) -> bool:
        def safe() -> bool:
            try:
                return predicate()
            except Exception:
                return False

        return wait_until(safe, timeout_s, poll_s=0.5)

    def close(self) -> None:
        for process in [*self.robots.values(), self.server]:
            if process is not None and process.poll() is None:
                process.terminate()
                try:
                    process.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    self.kill(process)
        for device in self.devices:
            if device.kind == "door":
                device.stop()
        self.device_bus.close()
        self.monitor.close()
        self.broker.stop()

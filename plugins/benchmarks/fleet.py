"""The ``fleet`` benchmark: the mission server under load, through a real Mosquitto.

On loopback only: a private Mosquitto, the mission server (MQTT bus, SQLite job store with
its default durability, HTTP with uvicorn) in this process, an SSE client on
``/api/stream``.

1. ``robots`` (100; quick 10) simulated VDA 5050 robots, one MQTT client each, publish
   ``state`` at 2 Hz for 10 s (quick 3 s), moving along a line. Each message's send time
   is kept by (serial, headerId); the SSE client stamps each robot event it receives.
   ``state_to_view_p99_ms`` is the 99th percentile of publish-to-SSE latency (target
   < 200 ms); a state that never reaches the stream counts as 10 s.
   The same phase runs again on a locked broker (TLS with a throw-away CA, a login per
   robot and for the server, the ACL of ``write_fleet_logins``): ``auth_overhead_pct``
   is how much higher its p99 is (target <= 20 %; ``state_to_view_p99_locked_ms`` beside
   it).
2. The robots go OFFLINE; then 10,000 (quick 500) jobs are POSTed to ``/api/jobs`` by 4
   client threads with idempotency keys. ``jobs_submitted`` counts the 201 answers;
   ``jobs_lost`` the accepted jobs missing when the database is reopened after the server
   has stopped.

Bounded: every phase has a deadline; the broker is ours and stopped at the end.
"""

from __future__ import annotations

import contextlib
import json
import math
import tempfile
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import structlog

from executive.hookspecs import hookimpl
from executive.interfaces import Benchmark

log = structlog.get_logger()

LOST_LATENCY_MS = 10_000.0


class _SseRecorder(threading.Thread):
    """Reads ``/api/stream`` and stamps each robot event by (serial, header_id)."""

    def __init__(self, url: str) -> None:
        super().__init__(name="sse-recorder", daemon=True)
        self.url = url
        self.received: dict[tuple[str, int], float] = {}
        self.ready = threading.Event()
        self.stop = threading.Event()

    def run(self) -> None:
        import httpx

        with httpx.Client(timeout=httpx.Timeout(5.0, read=30.0)) as client, client.stream(
                "GET", self.url) as response:
            self.ready.set()
            kind = None
            for line in response.iter_lines():
                if self.stop.is_set():
                    return
                if line.startswith("event: "):
                    kind = line[7:]
                elif line.startswith("data: ") and kind == "robot":
                    data = json.loads(line[6:])
                    if data.get("header_id") is not None:
                        self.received.setdefault((data["serial"], data["header_id"]),
                                                 time.perf_counter())


class FleetBenchmark(Benchmark):
    """100 VDA 5050 robots at 2 Hz through Mosquitto to the SSE view; 10,000 job submissions."""

    name: ClassVar[str] = "fleet"

    def run(self, *, quick: bool = False) -> dict[str, float]:
        """Return ``robots``, ``state_to_view_p99_ms``, ``state_to_view_p99_locked_ms``,
        ``auth_overhead_pct``, ``jobs_submitted``, ``jobs_lost``."""
        from executive.fleet.jobstore import JobStore
        from executive.spatialdb import load_building

        robots, seconds, jobs = (10, 3.0, 500) if quick else (100, 10.0, 10_000)
        building = load_building(Path(__file__).resolve().parents[2] / "buildings" / "robobench")
        with tempfile.TemporaryDirectory(prefix="ariadne-fleet-bench-") as tmp:
            folder = Path(tmp)
            with self._fleet(folder / "open", building) as (base, url, _server, _auth):
                p99 = self._states(base, url, robots, seconds, lambda serial: None)
                submitted, accepted_ids = self._jobs(base, "bench-token", jobs, building)
            serials = [f"load{i:03d}" for i in range(robots)]
            with self._fleet(folder / "locked", building, locked=serials) as (
                    base, url, _server, auth):
                p99_locked = self._states(base, url, robots, seconds, auth)
            store = JobStore(folder / "open" / "jobs.db")
            present = {j.id for j in store.jobs()}
            store.close()
        lost = len(accepted_ids - present)
        return {"robots": float(robots), "state_to_view_p99_ms": round(p99, 2),
                "state_to_view_p99_locked_ms": round(p99_locked, 2),
                "auth_overhead_pct": round(100.0 * (p99_locked - p99) / p99, 1),
                "jobs_submitted": float(submitted), "jobs_lost": float(lost)}

    @contextlib.contextmanager
    def _fleet(self, folder: Path, building: Any, *, locked: list[str] | None = None
               ) -> Iterator[tuple[str, str, Any, Callable[[str], Any]]]:
        """A broker (``locked``: TLS, logins for these serials and an ACL), the server on
        it with HTTP; yields (HTTP base, broker URL, server, the login of a serial)."""
        import uvicorn

        from executive.fleet.api import create_app
        from executive.fleet.bus import BrokerAuth, MqttBus
        from executive.fleet.mosquitto import (
            SERVER_USER,
            MosquittoBroker,
            free_port,
            make_test_certificates,
            robot_user,
            wait_for_port,
            write_fleet_logins,
        )
        from executive.fleet.server import FleetServer

        logins = tls = None
        if locked is not None:
            logins = write_fleet_logins(folder / "auth", [("bench", s) for s in locked])
            tls = make_test_certificates(folder / "certs")

        def auth(user: str) -> Any:
            if logins is None or tls is None:
                return None
            return BrokerAuth.load(credentials=logins.credentials[user], ca_file=tls[0],
                                   environ={})

        broker = MosquittoBroker(folder / "broker", logins=logins, tls=tls).start()
        server = FleetServer(db=folder / "jobs.db", building=building,
                             bus=MqttBus(broker.url, client_id="bench-server",
                                         auth=auth(SERVER_USER)),
                             token="bench-token", robot_timeout_s=3600.0)
        port = free_port()
        http = uvicorn.Server(uvicorn.Config(create_app(server), host="127.0.0.1", port=port,
                                             log_level="warning", access_log=False,
                                             lifespan="off"))
        web = threading.Thread(target=http.run, name="bench-http", daemon=True)
        try:
            server.start()
            web.start()
            if not wait_for_port(port, 20.0):
                raise RuntimeError("the server's HTTP port did not open")
            yield (f"http://127.0.0.1:{port}", broker.url, server,
                   lambda serial: auth(robot_user("bench", serial)))
        finally:
            http.should_exit = True
            web.join(timeout=10)
            server.stop()
            broker.stop()

    # ----------------------------------------------------------------- phase 1

    def _states(self, base: str, url: str, robots: int, seconds: float,
                login: Callable[[str], Any]) -> float:
        from executive.fleet import vda5050
        from executive.fleet.bus import MqttBus

        recorder = _SseRecorder(base + "/api/stream")
        recorder.start()
        recorder.ready.wait(10.0)
        clients = []
        headers = []
        for i in range(robots):
            serial = f"load{i:03d}"
            bus = MqttBus(url, client_id=f"bench-{serial}", auth=login(serial))
            header = vda5050.HeaderFactory(manufacturer="bench", serial=serial)
            bus.set_will(header.topic("connection"),
                         vda5050.build_connection(header, "CONNECTIONBROKEN"))
            bus.connect()
            bus.publish(header.topic("connection"), vda5050.build_connection(header, "ONLINE"))
            clients.append(bus)
            headers.append(header)
        sent: dict[tuple[str, int], float] = {}
        period = 0.5
        start = time.perf_counter()
        tick = 0
        while time.perf_counter() - start < seconds:
            for i, (bus, header) in enumerate(zip(clients, headers, strict=True)):
                # stagger the robots over the period, as independent robots would be
                due = start + tick * period + period * i / robots
                delay = due - time.perf_counter()
                if delay > 0:
                    time.sleep(delay)
                report = vda5050.RobotStateReport(
                    x_m=float(i % 10) * 3.0 + 0.1 * tick, y_m=float(i // 10) * 2.0,
                    floor=0, driving=True, battery_charge=90.0, velocity_mps=0.2)
                message = vda5050.build_state(header, report)
                sent[(header.serial, message["headerId"])] = time.perf_counter()
                bus.publish(header.topic("state"), message)
            tick += 1
        time.sleep(1.0)  # let the last messages arrive
        for bus, header in zip(clients, headers, strict=True):
            bus.publish(header.topic("connection"), vda5050.build_connection(header, "OFFLINE"))
        time.sleep(0.5)
        for bus in clients:
            bus.close()
        recorder.stop.set()
        latencies = [
            (recorder.received[key] - t) * 1000.0 if key in recorder.received
            else LOST_LATENCY_MS for key, t in sent.items()]
        missing = sum(1 for key in sent if key not in recorder.received)
        log.info("fleet_bench_states", layer="tools", sent=len(sent), missing=missing)
        return float(np.percentile(latencies, 99)) if latencies else math.nan

    # ----------------------------------------------------------------- phase 2

    def _jobs(self, base: str, token: str, jobs: int, building: Any) -> tuple[int, set[str]]:
        import httpx

        rooms = sorted(building.offices_by_designator)
        accepted: set[str] = set()
        lock = threading.Lock()
        counter = iter(range(jobs))
        deadline = time.monotonic() + 600.0

        def worker() -> None:
            with httpx.Client(base_url=base, timeout=30.0,
                              headers={"Authorization": f"Bearer {token}"}) as client:
                for n in counter:
                    if time.monotonic() > deadline:
                        return
                    body = {"pickup": rooms[n % len(rooms)],
                            "delivery": rooms[(n * 7 + 3) % len(rooms)]}
                    r = client.post("/api/jobs", json=body,
                                    headers={"Idempotency-Key": f"bench-{n}"})
                    if r.status_code == 201:
                        with lock:
                            accepted.add(r.json()["id"])

        threads = [threading.Thread(target=worker, daemon=True) for _ in range(4)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        return len(accepted), accepted


@hookimpl
def register_benchmarks() -> list[type[Benchmark]]:
    """The fleet benchmark."""
    return [FleetBenchmark]

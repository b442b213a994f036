"""``ariadne server``: the mission server on the wall clock, with its HTTP API and pages.

:class:`FleetServer` wires the parts around the one
:class:`~executive.fleet.missionserver.MissionServer` (the same one ``ariadne simulate``
runs): the job store in an SQLite file, the bus (MQTT, or the in-process bus), the wall
clock (seconds since local midnight of the day it started), the schedules
(:class:`~executive.fleet.schedules.ScheduleRunner`), the live stream, and a thread that
ticks the server. :mod:`executive.fleet.api` makes the FastAPI app of it; :func:`serve` runs
it with uvicorn until SIGINT or SIGTERM (which drains: live streams end, requests in flight
get :data:`GRACEFUL_S` to finish, then the threads, the bus and the store are closed).
Without a broker the command line gives it an ``embedded`` fleet on the in-process bus
(simulated robots and door and elevator controllers, started and stopped with the server).
"""

from __future__ import annotations

import asyncio
import math
import secrets
import signal
import tempfile
import threading
import time
from collections.abc import Callable, Sequence
from datetime import datetime
from pathlib import Path
from typing import Any
from xml.sax.saxutils import escape
from zoneinfo import ZoneInfo

import structlog

from executive.datatypes import Job
from executive.errors import UserError, escape_controls
from executive.fleet.bus import BrokerAuth, InProcessBus, MessageBus, MqttBus
from executive.fleet.jobstore import JobStore
from executive.fleet.missionserver import MissionServer, ServerPolicy
from executive.fleet.schedules import ScheduleRunner
from executive.missions.library import MissionLibrary
from executive.pluginmanager import load_catalog
from executive.simclock import WallClock
from executive.spatialdb import Building, floor_geometry

log = structlog.get_logger()

#: Seconds uvicorn gives requests in flight after SIGTERM before it cancels them.
GRACEFUL_S = 2


class StreamHub:
    """Fans dispatcher events out to the SSE clients (asyncio queues, any thread in).

    :meth:`close` ends the streams: every client's queue gets the end marker ``None``.
    """

    def __init__(self, *, max_queue: int = 2000) -> None:
        self._clients: set[tuple[asyncio.AbstractEventLoop, asyncio.Queue[Any]]] = set()
        self._lock = threading.Lock()
        self._closed = False
        self.max_queue = max_queue

    def add(self) -> tuple[asyncio.AbstractEventLoop, asyncio.Queue[Any]]:
        """Register the calling coroutine's client; returns its handle."""
        handle = (asyncio.get_running_loop(), asyncio.Queue(self.max_queue))
        with self._lock:
            self._clients.add(handle)
        return handle

    def remove(self, handle: tuple[asyncio.AbstractEventLoop, asyncio.Queue[Any]]) -> None:
        """Forget a client."""
        with self._lock:
            self._clients.discard(handle)

    def publish(self, kind: str, data: dict[str, Any]) -> None:
        """Queue ``(kind, data)`` for every client (dropped for a client that lags)."""
        with self._lock:
            clients = [] if self._closed else list(self._clients)
        self._send(clients, (kind, data))

    def close(self) -> None:
        """End every stream (the server stops): each client gets the end marker ``None``;
        a client that comes later sees :attr:`closed` and ends at once."""
        with self._lock:
            self._closed = True
            clients = list(self._clients)
        self._send(clients, None)

    @property
    def closed(self) -> bool:
        """Whether :meth:`close` was called."""
        return self._closed

    def _send(self, clients: list[tuple[asyncio.AbstractEventLoop, asyncio.Queue[Any]]],
              item: Any) -> None:
        for loop, queue in clients:
            try:
                loop.call_soon_threadsafe(_put, queue, item)
            except RuntimeError:  # loop closed
                self.remove((loop, queue))

    @property
    def clients(self) -> int:
        """Connected SSE clients."""
        return len(self._clients)


def _put(queue: asyncio.Queue[Any], item: Any) -> None:
    if queue.full():
        queue.get_nowait()
    queue.put_nowait(item)


class FleetServer:
    """Everything ``ariadne server`` runs, without the HTTP transport."""

    def __init__(
        self,
        *,
        db: str | Path,
        building: Building,
        bus: MessageBus,
        token: str,
        scheduler: str = "shortest-remain",
        schedules: Sequence[Any] = (),
        timezone: str = "Europe/Berlin",
        grace_s: float = 900.0,
        robot_timeout_s: float = 30.0,
        synchronous: str = "FULL",
        library: MissionLibrary | None = None,
        delivery_mission: str = "deliver.yaml",
        clock: Any = None,
        embedded: Any = None,
        tick_s: float = 0.25,
        schedule_clock: Callable[[], datetime] | None = None,
        schedule_tick_s: float = 20.0,
        admit: Sequence[tuple[str, str]] | None = None,
    ) -> None:
        if not token:
            raise UserError("the server needs a non-empty token")
        self.token = token
        self.building = building
        self.bus = bus
        self.catalog = load_catalog()
        self.clock = clock or WallClock()
        self.store = JobStore(db, synchronous=synchronous, clock=time.time)
        self.hub = StreamHub()
        self.library = library or MissionLibrary()
        self.missions = MissionServer(
            store=self.store, bus=bus, building=building, catalog=self.catalog,
            clock=self.clock, library=self.library, scheduler=scheduler,
            policy=ServerPolicy(robot_timeout_s=robot_timeout_s,
                                delivery_mission=self.library.name_of(
                                    self.library.resolve(delivery_mission)),
                                admit=None if admit is None else frozenset(admit)))
        self.missions.listeners.append(self.hub.publish)
        try:
            tz = ZoneInfo(timezone)
        except Exception:
            raise UserError(f"unknown time zone {timezone!r}") from None
        self.schedules = ScheduleRunner(store=self.store, schedules=schedules, tz=tz,
                                        grace_s=grace_s, submit=self.missions.submit_mission,
                                        **({"clock": schedule_clock} if schedule_clock
                                           else {}))
        self.schedule_tick_s = schedule_tick_s
        self.embedded = embedded
        self.tick_s = tick_s
        self._stop = threading.Event()
        self._threads: list[threading.Thread] = []
        self._plans: dict[int, bytes] = {}
        self._plan_lock = threading.Lock()
        self._tracks: dict[int, str] = {}
        self.started_s = time.time()

    # ----------------------------------------------------------------- lifecycle

    def start(self) -> None:
        """Connect the bus, start the mission server, the schedules and (embedded) the
        simulated fleet."""
        self.bus.connect()
        self.missions.start()
        if self.embedded is not None:
            self.embedded.start()
        self.schedules.tick()
        for target, name in ((self._tick_loop, "mission-server"),
                             (self._schedule_loop, "schedules")):
            thread = threading.Thread(target=target, name=name, daemon=True)
            thread.start()
            self._threads.append(thread)
        log.info("server_started", layer="fleet", jobs=len(self.store),
                 bus=type(self.bus).__name__)

    def _tick_loop(self) -> None:
        while not self._stop.wait(self.tick_s):
            try:
                self.missions.tick()
            except Exception as error:  # keep the server dispatching
                log.error("dispatch_failed", layer="fleet", error=type(error).__name__,
                          detail=str(error)[:200])

    def _schedule_loop(self) -> None:
        while not self._stop.wait(self.schedule_tick_s):
            try:
                self.schedules.tick()
            except Exception as error:
                log.error("schedule_failed", layer="fleet", error=type(error).__name__)

    def stop(self) -> None:
        """End the live streams, stop the threads (and the embedded fleet), close the bus
        and the store."""
        self.hub.close()
        self._stop.set()
        if self.embedded is not None:
            self.embedded.stop()
        for thread in self._threads:
            thread.join(timeout=5.0)
        self.bus.close()
        self.store.close()

    # ----------------------------------------------------------------- jobs

    def today_s(self) -> float:
        """The server clock's start of today (windows given as times of day are today's)."""
        return math.floor(self.clock.now_s() / 86400.0) * 86400.0

    def submit(self, *, pickup: str, delivery: str,
               pickup_window_s: tuple[float, float] = (0.0, math.inf),
               delivery_window_s: tuple[float, float] = (0.0, math.inf), priority: int = 0,
               payload_kg: float = 0.0, source: str = "api",
               idempotency_key: str | None = None) -> tuple[Job, bool]:
        """A pickup-and-delivery job (windows: times of today); UserError for an unknown
        place."""
        day = self.today_s()

        def today(window: tuple[float, float]) -> tuple[float, float]:
            lo, hi = window
            return (lo + day if lo > 0 else 0.0, hi + day if math.isfinite(hi) else hi)

        return self.missions.submit_job(
            pickup=pickup, delivery=delivery, pickup_window_s=today(pickup_window_s),
            delivery_window_s=today(delivery_window_s), priority=priority,
            payload_kg=payload_kg, source=source, idempotency_key=idempotency_key)

    def submit_mission(self, mission: str, parameters: dict[str, Any] | None = None, *,
                       priority: int = 0, source: str = "api",
                       idempotency_key: str | None = None) -> tuple[Job, bool]:
        """A mission request (a library mission and its parameters); ConfigErrors or
        UserError naming every problem."""
        return self.missions.submit_mission(mission, parameters, priority=priority,
                                            source=source, idempotency_key=idempotency_key)

    # ----------------------------------------------------------------- building views

    def places(self) -> dict[str, Any]:
        """Offices and persons a transport form may offer (no codes, no phone numbers)."""
        offices = [{"designator": d, "usage": o.usage, "floor": self.building.level_of(c)}
                   for d, (c, o) in sorted(self.building.offices_by_designator.items())]
        persons = []
        if self.building.persons is not None:
            persons = [{"name": p.display_name, "door": p.door}
                       for p in self.building.persons if p.door]
        return {"offices": offices, "persons": persons}

    def floor_plan_svg(self, level: int) -> bytes:
        """The ``svg`` exporter's floor plan of ``level`` (made once, then cached)."""
        if not 0 <= level < len(self.building.levels):
            raise KeyError(level)
        with self._plan_lock:
            if not self._plans:
                exporter = self.catalog.get("exporter", "svg")()
                with tempfile.TemporaryDirectory(prefix="ariadne-plans-") as folder:
                    for k, path in enumerate(exporter.export(self.building, Path(folder))):
                        self._plans[k] = Path(path).read_bytes()
            return self._plans[level]

    def track_svg(self, level: int) -> str:
        """A light SVG of ``level`` in world metres (viewBox), for the live tracking view.

        The ``<g id="world">`` group flips y, so a child at ``(x, y)`` sits at world metres;
        robots and paths are drawn into ``<g id="robots">`` by the page's script. Room
        designators come from the building file: they are XML-escaped, control characters
        shown as ``\\xNN`` (XML does not allow them even escaped).
        """
        if not 0 <= level < len(self.building.levels):
            raise KeyError(level)
        if level in self._tracks:
            return self._tracks[level]
        g = floor_geometry(self.building, level)
        x0, y0, x1, y1 = g.bounds
        pad = 2.0
        w, h = (x1 - x0) + 2 * pad, (y1 - y0) + 2 * pad
        parts = [f'<svg xmlns="http://www.w3.org/2000/svg" id="plan-{level}" '
                 f'viewBox="{x0 - pad:.2f} {-(y1 + pad):.2f} {w:.2f} {h:.2f}" '
                 f'data-level="{level}" class="plan">',
                 '<g id="world" transform="scale(1,-1)">']
        for poly in g.corridor_outlines:
            pts = " ".join(f"{px:.2f},{py:.2f}" for px, py in poly)
            parts.append(f'<polygon points="{pts}" class="corridor"/>')
        for designator, poly in zip(g.office_designators, g.office_polygons, strict=False):
            pts = " ".join(f"{px:.2f},{py:.2f}" for px, py in poly)
            title = escape(escape_controls(str(designator), one_line=True))
            parts.append(f'<polygon points="{pts}" class="room"><title>{title}</title>'
                         f'</polygon>')
        for (ax, ay, bx, by), kind in zip(g.segments, g.kinds, strict=False):
            parts.append(f'<line x1="{ax:.2f}" y1="{ay:.2f}" x2="{bx:.2f}" y2="{by:.2f}" '
                         f'class="seg k{int(kind)}"/>')
        parts.append('<g id="paths"></g><g id="robots"></g></g></svg>')
        self._tracks[level] = "".join(parts)
        return self._tracks[level]


def serve(server: FleetServer, *, host: str = "127.0.0.1", port: int = 8080) -> None:
    """Run ``server`` over HTTP with uvicorn until SIGINT (KeyboardInterrupt) or SIGTERM.

    SIGTERM drains and returns: no new connections, the ``/api/stream`` clients' streams
    end, requests in flight get :data:`GRACEFUL_S` seconds, then :meth:`FleetServer.stop`
    closes the threads, the embedded fleet, the bus and the store (a few seconds in all).
    A SIGTERM during start-up stops the server as soon as it has started.
    """
    import uvicorn

    from executive.fleet.api import create_app

    hub = server.hub

    class DrainingServer(uvicorn.Server):
        """uvicorn's server, ending the live streams when its shutdown begins (uvicorn
        waits for every open response, and a stream never ends by itself)."""

        async def shutdown(self, *args: Any, **kwargs: Any) -> None:
            hub.close()
            await super().shutdown(*args, **kwargs)

    config = uvicorn.Config(create_app(server), host=host, port=port, log_level="warning",
                            access_log=False, lifespan="off",
                            timeout_graceful_shutdown=GRACEFUL_S)
    http = DrainingServer(config)

    def terminated(signum: int, frame: Any) -> None:
        http.should_exit = True

    # uvicorn handles SIGTERM while it runs and raises it again when it has stopped: this
    # handler receives that one (and one before uvicorn runs), so that the finally clause
    # stops the server and the command exits 0 instead of dying of the signal
    previous = None
    if threading.current_thread() is threading.main_thread():
        previous = signal.signal(signal.SIGTERM, terminated)
    try:
        server.start()
        if not http.should_exit:
            http.run()
    finally:
        server.stop()
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
        log.info("server_stopped", layer="fleet")


def make_bus(broker: str | None, *, client_id: str | None = None,
             auth: BrokerAuth | None = None) -> MessageBus:
    """The in-process bus for ``None``, an :class:`MqttBus` for ``mqtt(s)://host:port``
    (logged in with ``auth``)."""
    if broker is None:
        return InProcessBus()
    return MqttBus(broker, client_id=client_id, auth=auth)


def new_token() -> str:
    """A random write token."""
    return secrets.token_urlsafe(24)

"""The HTTP API and web pages of the mission server (FastAPI; schema at ``/openapi.json``).

Reads are open; writes (``POST /api/jobs``, ``POST /api/missions``,
``POST /api/jobs/{id}/cancel``) need ``Authorization: Bearer <token>`` (the scheme name in
any case, RFC 7235 section 2.1) and answer 401 without it. ``POST /api/jobs`` takes an
``Idempotency-Key`` header: a repeated key returns the first job (200) instead of a new
one (201). ``GET /api/stream`` is the server-sent-event stream of robot and job updates that
the live tracking view follows; it ends when the server stops. No response carries a door or
elevator code.

Every input is checked before it reaches the job store: integers in documented ranges
(:data:`MAX_LIMIT`, :data:`MAX_OFFSET`, :data:`MAX_LEVEL`), numbers finite, names and texts
bounded, valid Unicode (no lone surrogate) and free of control characters, mission
parameters plain JSON of bounded depth and size (:func:`check_parameters`). A refused input
is a 422 whose ``detail`` lists pydantic's errors (``loc``, ``msg``, ``type``, the ``input``
made safe for strict JSON and clipped); a 4xx answer to a write is logged as
``request_refused`` (never with the token).
"""

from __future__ import annotations

import asyncio
import json
import math
import re
import secrets
from collections.abc import AsyncIterator
from importlib import resources
from typing import Annotated, Any

import structlog
from fastapi import Depends, FastAPI, Header, HTTPException, Path, Query, Request, Response
from fastapi.exception_handlers import http_exception_handler
from fastapi.exceptions import RequestValidationError
from fastapi.responses import HTMLResponse, JSONResponse, RedirectResponse, StreamingResponse
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer
from fastapi.staticfiles import StaticFiles
from jinja2 import Environment, PackageLoader, select_autoescape
from pydantic import AfterValidator, BaseModel, ConfigDict, Field, field_validator
from starlette.exceptions import HTTPException as StarletteHTTPException

from executive import __version__
from executive.datatypes import JobState
from executive.errors import PlanningError, UserError, escape_controls
from executive.fleet.server import FleetServer
from executive.jobs import DAY_S, parse_time_s

log = structlog.get_logger()

HEARTBEAT_S = 15.0
#: Most rows one page of ``/api/jobs`` or ``/api/runs`` holds.
MAX_LIMIT = 10_000
#: Largest ``offset`` of ``/api/jobs`` and ``/api/runs`` (SQLite takes 64-bit integers).
MAX_OFFSET = 1_000_000_000
#: Largest ``{level}`` of the floor plans (an existing level is 0 .. levels - 1).
MAX_LEVEL = 999
#: Longest place, person or mission name, and longest window time text.
MAX_NAME = 200
MAX_TIME_TEXT = 40
#: Mission parameters: longest string, deepest nesting, most values in all, and the
#: integer range (SQLite's and JSON interoperability's 64 bits).
MAX_TEXT = 1000
MAX_DEPTH = 8
MAX_VALUES = 1000
MAX_INT = 2**63 - 1
#: A refused input is echoed in a 422 clipped to this many characters.
ECHO_CHARS = 100

_CONTROL = re.compile("[\x00-\x1f\x7f-\x9f]")
_SURROGATE = re.compile("[\ud800-\udfff]")
_READS = ("GET", "HEAD", "OPTIONS")


def _shown(text: str, limit: int = 40) -> str:
    """``text`` for a message: surrogates and control characters escaped, clipped."""
    safe = escape_controls(text.encode("utf-8", "backslashreplace").decode("utf-8"),
                           one_line=True)
    return safe if len(safe) <= limit else safe[:limit] + "..."


def _text_problem(text: str, limit: int) -> str | None:
    """Why ``text`` is no name or text (``None`` when it is one)."""
    if (m := _SURROGATE.search(text)) is not None:
        return f"a lone surrogate ({_shown(m.group())}) is not text"
    if (m := _CONTROL.search(text)) is not None:
        return f"a control character ({_shown(m.group())}) is not allowed"
    if len(text) > limit:
        return f"longer than {limit} characters"
    return None


def _name(value: str) -> str:
    problem = _text_problem(value, MAX_NAME)
    if problem is not None:
        raise ValueError(problem)
    return value


#: A place, person or mission name: 1 .. 200 characters, no control character.
Name = Annotated[str, Field(min_length=1, max_length=MAX_NAME), AfterValidator(_name)]


def check_parameters(parameters: dict[str, Any]) -> dict[str, Any]:
    """``parameters`` if they are plain JSON Ariadne can store and send; else ValueError
    naming the first bad value by its path (``recipients[1]: ...``).

    Strings at most :data:`MAX_TEXT` characters without control characters or lone
    surrogates (keys: names), numbers finite, integers within +-:data:`MAX_INT`, nesting at
    most :data:`MAX_DEPTH` deep, at most :data:`MAX_VALUES` values in all.
    """
    count = 0

    def walk(value: Any, where: str, depth: int) -> None:
        nonlocal count
        count += 1
        if count > MAX_VALUES:
            raise ValueError(f"more than {MAX_VALUES} values")
        if depth > MAX_DEPTH:
            raise ValueError(f"{where}: nested deeper than {MAX_DEPTH}")
        if value is None or isinstance(value, bool):
            return
        if isinstance(value, int):
            if abs(value) > MAX_INT:
                raise ValueError(f"{where}: an integer outside +-(2**63 - 1)")
        elif isinstance(value, float):
            if not math.isfinite(value):
                raise ValueError(f"{where}: not a finite number")
        elif isinstance(value, str):
            problem = _text_problem(value, MAX_TEXT)
            if problem is not None:
                raise ValueError(f"{where}: {problem}")
        elif isinstance(value, list):
            for i, item in enumerate(value):
                walk(item, f"{where}[{i}]", depth + 1)
        elif isinstance(value, dict):
            for key, item in value.items():
                problem = (_text_problem(key, MAX_NAME) if isinstance(key, str)
                           else "a key that is not a string")
                place = f"{where}.{_shown(str(key))}" if where else _shown(str(key))
                if problem is not None:
                    raise ValueError(f"{place} (a key): {problem}")
                walk(item, place, depth + 1)
        else:
            raise ValueError(f"{where}: {type(value).__name__} is not JSON")

    walk(parameters, "", 0)
    return parameters


def window_s(window: tuple[str, str]) -> tuple[float, float]:
    """``[from, until]`` (``HH:MM[:SS]`` or seconds of the day, empty: open) as seconds of
    the day; ValueError for a time that is not one, past :data:`~executive.jobs.DAY_S`,
    or a window that closes before it opens."""
    lo = parse_time_s(window[0]) if window[0].strip() else 0.0
    hi = parse_time_s(window[1]) if window[1].strip() else math.inf
    for text, t in zip(window, (lo, hi), strict=True):
        if text.strip() and not 0.0 <= t <= DAY_S:
            raise ValueError(f"time {_shown(text)!r} is past the end of the day "
                             f"({DAY_S:.0f} s)")
    if hi < lo:
        raise ValueError("closes before it opens")
    return (lo, hi)


def _window_texts(value: Any) -> Any:
    if isinstance(value, list | tuple):
        for v in value:
            if isinstance(v, float) and not math.isfinite(v):
                raise ValueError("not a finite number")
        return tuple("" if v is None else str(v) for v in value)
    return value


_TimeText = Annotated[str, Field(max_length=MAX_TIME_TEXT)]


class JobRequest(BaseModel):
    """A pickup-and-delivery job to submit."""

    model_config = ConfigDict(allow_inf_nan=False)

    pickup: Name = Field(description="office designator, room usage or person")
    delivery: Name
    pickup_window: tuple[_TimeText, _TimeText] | None = Field(
        default=None, description="[from, until] as HH:MM[:SS] or seconds of the day "
                                  "(0 .. 86400); empty: open")
    delivery_window: tuple[_TimeText, _TimeText] | None = None
    priority: int = Field(default=0, ge=0, le=100)
    payload_kg: float = Field(default=0.0, ge=0.0, le=1000.0)
    source: str = Field(default="api", pattern="^(api|web|schedule)$")

    @field_validator("pickup_window", "delivery_window", mode="before")
    @classmethod
    def _strings(cls, value: Any) -> Any:
        return _window_texts(value)

    @field_validator("pickup_window", "delivery_window")
    @classmethod
    def _times(cls, value: tuple[str, str] | None) -> tuple[str, str] | None:
        if value is not None:
            window_s(value)
        return value


class MissionRequest(BaseModel):
    """A mission run to request: a mission of the server's library and its parameters."""

    model_config = ConfigDict(allow_inf_nan=False)

    mission: Name = Field(description="the mission's name in the library, e.g. deliver.yaml")
    parameters: Annotated[dict[str, Any], AfterValidator(check_parameters)] = Field(
        default_factory=dict, description="the mission's parameters (plain JSON: strings "
                                          "of at most 1000 characters, finite numbers, "
                                          "nesting at most 8 deep)")
    priority: int = Field(default=0, ge=0, le=100)


def _window(window: tuple[str, str] | None) -> tuple[float, float]:
    return (0.0, math.inf) if window is None else window_s(window)


def _json_safe(value: Any, *, chars: int = ECHO_CHARS, depth: int = 0) -> Any:
    """``value`` as strict UTF-8 JSON can carry it, for an error answer: non-finite
    numbers as text, lone surrogates escaped, strings clipped to ``chars``, containers cut
    at 3 levels and 20 items (``chars`` applies inside them too), anything else as its
    (clipped) text."""
    if value is None or isinstance(value, bool):
        return value
    if isinstance(value, int):
        return value if value.bit_length() <= 64 else f"an integer of {value.bit_length()} bits"
    if isinstance(value, float):
        return value if math.isfinite(value) else str(value)
    if isinstance(value, str):
        safe = value.encode("utf-8", "backslashreplace").decode("utf-8")
        return safe if len(safe) <= chars else safe[:chars] + "..."
    if depth >= 3:
        return "..."
    if isinstance(value, dict):
        return {str(_json_safe(str(k))): _json_safe(v, chars=chars, depth=depth + 1)
                for k, v in list(value.items())[:20]}
    if isinstance(value, list | tuple):
        return [_json_safe(v, chars=chars, depth=depth + 1) for v in list(value)[:20]]
    return _json_safe(str(value), chars=chars)


def _log_refused(request: Request, status: int, reason: str) -> None:
    """Log a refused write (never a header, so never the token)."""
    if request.method in _READS:
        return
    log.info("request_refused", layer="fleet", method=request.method,
             path=_shown(request.url.path, 200), status=status, reason=_shown(reason, 300))


async def _invalid_request(request: Request, exc: Exception) -> Response:
    """422 for a request that failed validation: pydantic's errors, made JSON-safe."""
    assert isinstance(exc, RequestValidationError)
    errors = [_json_safe(dict(e), depth=-1) for e in exc.errors()[:20]]
    _log_refused(request, 422, "; ".join(
        f"{'.'.join(str(p) for p in e.get('loc', ()))}: {e.get('msg', '')}" for e in errors))
    return JSONResponse({"detail": errors}, status_code=422)


async def _http_error(request: Request, exc: Exception) -> Response:
    """FastAPI's answer to an HTTPException, its detail made JSON-safe; a 4xx to a write
    logged."""
    assert isinstance(exc, StarletteHTTPException)
    detail = _json_safe(exc.detail, chars=4000)
    if 400 <= exc.status_code < 500:
        reason = getattr(request.state, "refused_reason", None) or str(detail)
        _log_refused(request, exc.status_code, reason)
    return await http_exception_handler(
        request, StarletteHTTPException(exc.status_code, detail, headers=exc.headers))


def bearer_problem(authorization: str | None, token: str) -> str | None:
    """Why ``authorization`` (the header's value) does not carry ``token``; ``None`` when it
    does. The scheme name ``Bearer`` is matched in any case (RFC 7235 section 2.1, RFC 6750
    section 2.1); the reason never quotes the header."""
    if authorization is None:
        return "no Authorization header"
    scheme, _, credentials = authorization.strip().partition(" ")
    if scheme.lower() != "bearer":
        return "not the Bearer scheme"
    if not secrets.compare_digest(credentials.strip().encode(), token.encode()):
        return "wrong token"
    return None


#: The bearer scheme of the write endpoints, as the OpenAPI document declares it.
BEARER = HTTPBearer(auto_error=False, scheme_name="bearer",
                    description="The server's write token (--token or $ARIADNE_TOKEN).")


class ErrorMessage(BaseModel):
    """A refusal: what was wrong, in words."""

    detail: str


_ERROR_TEXT = {401: "No or a wrong bearer token", 404: "Not found",
               409: "Too late for that (e.g. the job is already being delivered)",
               422: "The request is invalid (``detail``: what and where)"}


def _errors(*codes: int) -> dict[int | str, dict[str, Any]]:
    """The OpenAPI ``responses`` of the error ``codes`` a route answers with."""
    return {code: ({"description": _ERROR_TEXT[code]} if code == 422 else
                   {"model": ErrorMessage, "description": _ERROR_TEXT[code]})
            for code in codes}


def _refused(error: UserError) -> HTTPException:
    """A 422 for a value the server refused, shaped like a validation error (the
    document's ``HTTPValidationError``: a list of ``loc``, ``msg``, ``type``)."""
    return HTTPException(422, [{"loc": ["body"], "msg": str(error), "type": "value_error"}])


def create_app(server: FleetServer) -> FastAPI:
    """The FastAPI application of ``server``."""
    app = FastAPI(title="Ariadne mission server", version=__version__,
                  description="Jobs, robots, floor plans and live positions of an Ariadne "
                              "fleet. Write endpoints need a bearer token.")
    templates = Environment(loader=PackageLoader("executive.fleet", "web/templates"),
                            autoescape=select_autoescape(["html"]))
    static = resources.files("executive.fleet") / "web" / "static"
    app.mount("/static", StaticFiles(directory=str(static)), name="static")
    app.add_exception_handler(RequestValidationError, _invalid_request)
    app.add_exception_handler(StarletteHTTPException, _http_error)

    def require_token(request: Request, _: Annotated[
            HTTPAuthorizationCredentials | None, Depends(BEARER)] = None) -> None:
        # the header as sent (the scheme name in any case, RFC 7235); BEARER declares it
        problem = bearer_problem(request.headers.get("authorization"), server.token)
        if problem is not None:
            request.state.refused_reason = problem
            raise HTTPException(401, "a write needs 'Authorization: Bearer <token>'",
                                headers={"WWW-Authenticate": "Bearer"})

    def page(name: str, **context: Any) -> HTMLResponse:
        return HTMLResponse(templates.get_template(name).render(
            building=server.building.name or "building", levels=len(server.building.levels),
            **context))

    # ----------------------------------------------------------------- pages

    @app.get("/", include_in_schema=False)
    def index() -> RedirectResponse:
        return RedirectResponse("/track")

    @app.get("/form", response_class=HTMLResponse, summary="The transport form")
    def form_page() -> HTMLResponse:
        return page("form.html", places=server.places())

    @app.get("/jobs", response_class=HTMLResponse, summary="The job list")
    def jobs_page() -> HTMLResponse:
        return page("jobs.html")

    @app.get("/track", response_class=HTMLResponse, summary="Live tracking view")
    def track_page() -> HTMLResponse:
        return page("track.html")

    # ----------------------------------------------------------------- jobs

    @app.post("/api/jobs", status_code=201, summary="Submit a job",
              dependencies=[Depends(require_token)], responses=_errors(401, 422))
    def submit_job(request: JobRequest, response: Response,
                   idempotency_key: Annotated[str | None, Header(max_length=200)] = None
                   ) -> dict[str, Any]:
        try:
            job, created = server.submit(
                pickup=request.pickup, delivery=request.delivery,
                pickup_window_s=_window(request.pickup_window),
                delivery_window_s=_window(request.delivery_window),
                priority=request.priority, payload_kg=request.payload_kg,
                source=request.source, idempotency_key=idempotency_key)
        except UserError as error:
            raise _refused(error) from None
        if not created:
            response.status_code = 200
        return server.store.record(job.id)

    @app.post("/api/missions", status_code=201, summary="Request a mission run",
              dependencies=[Depends(require_token)], responses=_errors(401, 422))
    def submit_mission(request: MissionRequest, response: Response,
                       idempotency_key: Annotated[str | None, Header(max_length=200)] = None
                       ) -> dict[str, Any]:
        try:
            job, created = server.submit_mission(request.mission, request.parameters,
                                                 priority=request.priority,
                                                 idempotency_key=idempotency_key)
        except UserError as error:
            raise _refused(error) from None
        if not created:
            response.status_code = 200
        return server.store.record(job.id)

    @app.get("/api/runs", summary="Mission runs (each with its node results)")
    def list_runs(job: Annotated[str | None, Query(max_length=200)] = None,
                  limit: Annotated[int, Query(ge=1, le=MAX_LIMIT)] = 1000,
                  offset: Annotated[int, Query(ge=0, le=MAX_OFFSET)] = 0) -> dict[str, Any]:
        return {"runs": server.store.runs(job_id=job, limit=limit, offset=offset,
                                          events=True)}

    @app.get("/api/patrol", summary="Patrol visits, findings and incidents")
    def patrol() -> dict[str, Any]:
        m = server.missions
        return {"visits": {k: list(v) for k, v in m.visits.items()},
                "findings": list(m.findings), "incidents": list(m.incidents)}

    @app.get("/api/jobs", summary="List jobs")
    def list_jobs(state: Annotated[JobState | None, Query()] = None,
                  limit: Annotated[int, Query(ge=1, le=MAX_LIMIT)] = 1000,
                  offset: Annotated[int, Query(ge=0, le=MAX_OFFSET)] = 0) -> dict[str, Any]:
        return {"jobs": server.store.records(state, limit=limit, offset=offset),
                "counts": server.store.counts()}

    @app.get("/api/jobs/{job_id}", summary="One job with its history",
             responses=_errors(404))
    def get_job(job_id: str) -> dict[str, Any]:
        try:
            return server.store.record(job_id)
        except KeyError:
            raise HTTPException(404, f"no job {job_id!r}") from None

    @app.post("/api/jobs/{job_id}/cancel", summary="Cancel a job",
              dependencies=[Depends(require_token)], responses=_errors(401, 404, 409))
    def cancel_job(job_id: str) -> dict[str, Any]:
        try:
            server.store.get(job_id)
        except KeyError:
            raise HTTPException(404, f"no job {job_id!r}") from None
        try:
            server.missions.cancel(job_id)
        except PlanningError as error:
            raise HTTPException(409, str(error)) from None
        return server.store.record(job_id)

    # ----------------------------------------------------------------- robots

    @app.get("/api/robots", summary="Robots and their states")
    def robots() -> dict[str, Any]:
        return {"robots": server.missions.robot_list()}

    @app.post("/api/robots/{manufacturer}/{serial}/admit",
              summary="Let orders go to a robot (with --admit, only admitted robots get any)",
              dependencies=[Depends(require_token)], responses=_errors(401))
    def admit_robot(manufacturer: Annotated[str, Path(min_length=1, max_length=MAX_NAME)],
                    serial: Annotated[str, Path(min_length=1, max_length=MAX_NAME)]
                    ) -> dict[str, Any]:
        server.missions.admit(manufacturer, serial)
        return {"manufacturer": manufacturer, "serial": serial, "admitted": True}

    @app.get("/api/robots/{serial}", summary="One robot", responses=_errors(404))
    def robot(serial: str) -> dict[str, Any]:
        view = server.missions.robots.get(serial)
        if view is None:
            raise HTTPException(404, f"no robot {serial!r}")
        return view.as_json()

    @app.get("/api/positions", summary="Robot positions")
    def positions() -> dict[str, Any]:
        return {"positions": [
            {k: r[k] for k in ("serial", "floor", "x_m", "y_m", "yaw_rad", "timestamp")}
            for r in server.missions.robot_list()]}

    # ----------------------------------------------------------------- building

    @app.get("/api/building", summary="The building: levels, rooms, persons")
    def building() -> dict[str, Any]:
        b = server.building
        return {"name": b.name, "levels": len(b.levels), "corridors": len(b.corridors),
                **server.places()}

    @app.get("/api/floors/{level}/plan.svg", summary="Floor plan (the svg exporter)",
             response_class=Response)
    def floor_plan(level: Annotated[int, Path(ge=0, le=MAX_LEVEL)]) -> Response:
        try:
            return Response(server.floor_plan_svg(level), media_type="image/svg+xml")
        except KeyError:
            raise HTTPException(404, f"no level {level}") from None

    @app.get("/api/floors/{level}/track.svg", summary="Tracking base map (world metres)",
             response_class=Response)
    def track_svg(level: Annotated[int, Path(ge=0, le=MAX_LEVEL)]) -> Response:
        try:
            return Response(server.track_svg(level), media_type="image/svg+xml")
        except KeyError:
            raise HTTPException(404, f"no level {level}") from None

    @app.get("/api/schedules", summary="Schedules, next runs and runs made")
    def schedules() -> dict[str, Any]:
        return server.schedules.status()

    @app.get("/api/health", summary="Liveness")
    def health() -> dict[str, Any]:
        bus = server.bus
        return {"ok": True, "jobs": len(server.store), "robots": len(server.missions.robots),
                "stream_clients": server.hub.clients,
                # robots' messages dropped: undecodable on the bus, or not standard
                "dropped_messages": bus.dropped + server.missions.dropped_messages,
                "callback_failures": bus.callback_failures}

    # ----------------------------------------------------------------- live stream

    @app.get("/api/stream", summary="Server-sent events: robot and job updates",
             response_class=StreamingResponse)
    async def stream(request: Request) -> StreamingResponse:
        handle = server.hub.add()
        snapshot = server.missions.robot_list()

        async def events() -> AsyncIterator[str]:
            try:
                yield "retry: 1000\n\n"
                for robot_view in snapshot:
                    yield f"event: robot\ndata: {json.dumps(robot_view)}\n\n"
                queue = handle[1]
                # the hub's end marker (None) ends the stream when the server stops, so
                # that uvicorn's graceful shutdown does not wait for the client
                while not server.hub.closed:
                    try:
                        item = await asyncio.wait_for(queue.get(), HEARTBEAT_S)
                    except TimeoutError:
                        if await request.is_disconnected():
                            return
                        yield ": heartbeat\n\n"
                        continue
                    if item is None:
                        return
                    kind, data = item
                    yield f"event: {kind}\ndata: {json.dumps(data)}\n\n"
            finally:
                server.hub.remove(handle)

        return StreamingResponse(events(), media_type="text/event-stream",
                                 headers={"Cache-Control": "no-cache",
                                          "X-Accel-Buffering": "no"})

    return app

"""VDA 5050 2.1.0: topics, headers, message builders and strict parsers.

Topics are ``<interfaceName>/<majorVersion>/<manufacturer>/<serialNumber>/<topic>``
(``uagv/v2/...`` by default). Every message carries the header fields ``headerId`` (counted
per topic by :class:`HeaderFactory`), ``timestamp`` (ISO 8601, UTC, milliseconds),
``version`` (``"2.1.0"``), ``manufacturer`` and ``serialNumber``.

The official JSON schemas are not shipped with Ariadne, so the run-time check of an incoming
message is the strict parser here (:func:`parse_message`): required keys, JSON types, enums
and ranges of the schemas, plus the header. The tests validate every message built or
accepted here against the official schemas with jsonschema.

Door and elevator codes travel in exactly one place: the ``code`` action parameter of an
``openDoor`` / ``callElevator`` / ``selectFloor`` action in an ``order``. Parse errors
(:class:`MessageError`) name the JSON path and what was expected, never a value, so a code
cannot reach a log line through a rejected message.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime
from typing import Any

from executive.datatypes import Action, ActionKind, Route, Secret
from executive.errors import AriadneError

VERSION = "2.1.0"
INTERFACE_NAME = "uagv"
MAJOR_VERSION = "v2"
DEFAULT_MANUFACTURER = "ariadne"
TOPICS = ("order", "instantActions", "state", "visualization", "connection", "factsheet")
CONNECTION_STATES = ("ONLINE", "OFFLINE", "CONNECTIONBROKEN")
ACTION_STATUSES = ("WAITING", "INITIALIZING", "RUNNING", "FINISHED", "FAILED")
BLOCKING_TYPES = ("NONE", "SOFT", "HARD")
OPERATING_MODES = ("AUTOMATIC", "SEMIAUTOMATIC", "MANUAL", "SERVICE", "TEACHIN")
INSTANT_ACTIONS = ("cancelOrder", "startPause", "stopPause", "factsheetRequest",
                   "stateRequest", "avoid")

#: How each local-planner action travels in an order: VDA 5050 action type, blocking type.
ACTION_TYPES: Mapping[ActionKind, tuple[str, str]] = {
    ActionKind.DRIVE_KEEP_RIGHT: ("driveKeepRight", "NONE"),
    ActionKind.DRIVE_CENTRED: ("driveCentred", "NONE"),
    ActionKind.FOLLOW_LINE: ("followLine", "NONE"),
    ActionKind.OPEN_DOOR: ("openDoor", "HARD"),
    ActionKind.CALL_ELEVATOR: ("callElevator", "HARD"),
    ActionKind.SELECT_FLOOR: ("selectFloor", "HARD"),
    ActionKind.STOP_AT_DOOR: ("stopAtDoor", "HARD"),
    ActionKind.DOCK: ("dock", "HARD"),
}
#: Action types whose parameters may carry a ``code``.
CODED_ACTIONS = frozenset({"openDoor", "callElevator", "selectFloor"})


class MessageError(AriadneError):
    """A VDA 5050 message (or topic) that is malformed or breaks the schema.

    ``error_type`` is the error a robot reports for such an order in ``state.errors``
    (VDA 5050 2.1, 6.6.4): ``validationError`` for a malformed order, ``orderError`` for
    a valid one it cannot run; ``references`` are the error references (key, value).
    """

    def __init__(self, message: str, *, error_type: str = "validationError",
                 references: Sequence[tuple[str, str]] = ()) -> None:
        super().__init__(message)
        self.error_type = error_type
        self.references = tuple(references)


# --------------------------------------------------------------------------- topics


@dataclass(frozen=True)
class TopicAddress:
    """The parts of a VDA 5050 topic."""

    interface: str
    major: str
    manufacturer: str
    serial: str
    topic: str

    def __str__(self) -> str:
        return f"{self.interface}/{self.major}/{self.manufacturer}/{self.serial}/{self.topic}"


def topic_for(
    serial: str,
    topic: str,
    *,
    manufacturer: str = DEFAULT_MANUFACTURER,
    interface: str = INTERFACE_NAME,
    major: str = MAJOR_VERSION,
) -> str:
    """``<interface>/<major>/<manufacturer>/<serial>/<topic>``; MessageError on a bad part."""
    if topic not in TOPICS:
        raise MessageError(f"unknown VDA 5050 topic {topic!r}; known: {', '.join(TOPICS)}")
    for part in (serial, manufacturer, interface, major):
        if not part or any(c in part for c in "/+#"):
            raise MessageError("topic parts must be non-empty and free of '/', '+' and '#'")
    return f"{interface}/{major}/{manufacturer}/{serial}/{topic}"


def topic_pattern(topic: str, *, interface: str = INTERFACE_NAME,
                  major: str = MAJOR_VERSION) -> str:
    """The MQTT subscription pattern for ``topic`` of every robot of every manufacturer."""
    return f"{interface}/{major}/+/+/{topic}"


def parse_topic(text: str) -> TopicAddress:
    """Split a topic into its five parts; MessageError if it has another shape."""
    parts = text.split("/")
    if len(parts) != 5 or not all(parts) or parts[4] not in TOPICS:
        raise MessageError("topic is not <interface>/<major>/<manufacturer>/<serial>/<topic>")
    return TopicAddress(*parts)


# --------------------------------------------------------------------------- headers


def iso_timestamp(moment: datetime | None = None) -> str:
    """ISO 8601 in UTC with milliseconds and ``Z``, e.g. ``2024-05-01T08:00:00.000Z``."""
    moment = moment or datetime.now(UTC)
    return moment.astimezone(UTC).isoformat(timespec="milliseconds").replace("+00:00", "Z")


class HeaderFactory:
    """Header fields for one sender; ``headerId`` counts up per topic from 0."""

    def __init__(self, *, manufacturer: str, serial: str,
                 clock: Callable[[], datetime] | None = None) -> None:
        self.manufacturer = manufacturer
        self.serial = serial
        self._clock = clock or (lambda: datetime.now(UTC))
        self._counters: dict[str, int] = {}
        #: The protocol version in the headers (see :func:`answer_version`).
        self.version = VERSION

    def header(self, topic: str) -> dict[str, Any]:
        """The next header of ``topic``."""
        n = self._counters.get(topic, 0)
        self._counters[topic] = n + 1
        return {"headerId": n, "timestamp": iso_timestamp(self._clock()),
                "version": self.version, "manufacturer": self.manufacturer,
                "serialNumber": self.serial}

    def topic(self, topic: str, *, interface: str = INTERFACE_NAME,
              major: str = MAJOR_VERSION) -> str:
        """This sender's topic ``topic``."""
        return topic_for(self.serial, topic, manufacturer=self.manufacturer,
                         interface=interface, major=major)


def answer_version(theirs: str) -> str:
    """The version to answer a master that speaks ``theirs`` in: a 2.0.x master gets 2.0.0
    (its schema knows no 2.1 field the robot would need; ``state.maps`` is left out), any
    other 2.x master 2.1.0 (a newer minor version reads 2.1 messages)."""
    return "2.0.0" if theirs.startswith("2.0.") else VERSION


# --------------------------------------------------------------------------- builders


def _parameters(values: Mapping[str, Any]) -> list[dict[str, Any]]:
    out = []
    for key, value in values.items():
        if value is None:
            continue
        if isinstance(value, float) and not math.isfinite(value):
            continue
        out.append({"key": str(key), "value": value})
    return out


def vda_action(action_type: str, action_id: str, *, blocking: str = "HARD",
               parameters: Mapping[str, Any] | None = None,
               description: str | None = None) -> dict[str, Any]:
    """One VDA 5050 action object."""
    out: dict[str, Any] = {"actionType": action_type, "actionId": action_id,
                           "blockingType": blocking}
    if description:
        out["actionDescription"] = description
    if parameters:
        out["actionParameters"] = _parameters(parameters)
    return out


def action_to_vda(action: Action, action_id: str) -> dict[str, Any]:
    """A local-planner :class:`Action` as a VDA 5050 action; the code goes in ``code``."""
    action_type, blocking = ACTION_TYPES[action.kind]
    params = dict(action.public())
    params.pop("action", None)
    if action.kind in (ActionKind.SELECT_FLOOR, ActionKind.CALL_ELEVATOR):
        params.setdefault("elevator", action.corridor)
    if action.code is not None and action_type in CODED_ACTIONS:
        params["code"] = action.code.reveal()
    return vda_action(action_type, action_id, blocking=blocking, parameters=params,
                      description=action.target)


@dataclass(frozen=True)
class OrderStop:
    """Where an order ends a route: ``action`` is ``pick``, ``drop`` or ``startCharging``."""

    action: str
    place: str
    job: str | None = None
    x_m: float = 0.0
    y_m: float = 0.0
    floor: int = 0
    action_id: str | None = None


def map_id(floor: int) -> str:
    """The VDA 5050 ``mapId`` of a building level."""
    return f"level{floor}"


def floor_of_map(map_name: str) -> int | None:
    """The level of a ``mapId`` made by :func:`map_id`, ``None`` for another map."""
    if map_name.startswith("level") and map_name[5:].isdigit():
        return int(map_name[5:])
    return None


def build_order(
    header: HeaderFactory,
    *,
    order_id: str,
    segments: Sequence[tuple[Route | None, OrderStop]],
    position_of: Callable[[int, float], tuple[float, float]] | None = None,
    start: tuple[float, float, int] | None = None,
    order_update_id: int = 0,
) -> dict[str, Any]:
    """An ``order``: nodes and edges along the routes, actions at their places.

    ``segments`` are ``(route, stop)`` pairs driven one after the other (``route`` ``None``
    when no route was planned: the stop is then a single node). Each route's legs give a
    node at each corridor entry and exit and at each local-planner action (door, elevator,
    drive mode, stop); ``position_of(corridor, along_m)`` turns a corridor position into
    global ``(x, y)``. ``start`` is the robot's position ``(x, y, floor)`` (first node).
    Sequence ids: nodes even from 0, edges odd in between.
    """
    nodes: list[dict[str, Any]] = []
    counter = iter(range(1_000_000))

    def add_node(x: float, y: float, floor: int, label: str,
                 actions: list[dict[str, Any]]) -> None:
        if nodes:
            last = nodes[-1]
            pos = last["nodePosition"]
            if (pos["mapId"] == map_id(floor) and abs(pos["x"] - x) < 1e-3
                    and abs(pos["y"] - y) < 1e-3):
                last["actions"].extend(actions)
                return
        nodes.append({"nodeId": f"{order_id}-n{len(nodes)}", "sequenceId": 2 * len(nodes),
                      "nodeDescription": label, "released": True,
                      "nodePosition": {"x": round(float(x), 3), "y": round(float(y), 3),
                                       "mapId": map_id(floor)},
                      "actions": actions})

    def action_id() -> str:
        return f"{order_id}-a{next(counter)}"

    if start is not None:
        add_node(start[0], start[1], start[2], "start", [])
    for route, stop in segments:
        if route is not None and position_of is not None:
            pending = list(route.actions)
            for leg in route.legs:
                elevator = leg.to_floor is not None
                x, y = position_of(leg.corridor, leg.from_m)
                add_node(x, y, leg.floor, f"corridor {leg.corridor}", [])
                arrived = False  # in a car: the actions after selectFloor are upstairs
                while pending and pending[0].corridor == leg.corridor:
                    act = pending.pop(0)
                    floor = leg.to_floor if (elevator and arrived) else leg.floor
                    if elevator and act.kind is ActionKind.SELECT_FLOOR:
                        arrived = True
                    ax, ay = position_of(act.corridor, act.at_m)
                    add_node(ax, ay, floor, f"corridor {act.corridor}",
                             [action_to_vda(act, action_id())])
                end_floor = leg.to_floor if elevator and leg.to_floor is not None else leg.floor
                x, y = position_of(leg.corridor, leg.to_m)
                add_node(x, y, end_floor, f"corridor {leg.corridor}", [])
            for act in pending:  # actions of corridors not among the legs (none expected)
                ax, ay = position_of(act.corridor, act.at_m)
                add_node(ax, ay, stop.floor, f"corridor {act.corridor}",
                         [action_to_vda(act, action_id())])
        params: dict[str, Any] = {"place": stop.place}
        if stop.job is not None:
            params["job"] = stop.job
        add_node(stop.x_m, stop.y_m, stop.floor, stop.place,
                 [vda_action(stop.action, stop.action_id or action_id(), blocking="HARD",
                             parameters=params)])
    edges = []
    for i in range(1, len(nodes)):
        a, b = nodes[i - 1], nodes[i]
        pa, pb = a["nodePosition"], b["nodePosition"]
        edge: dict[str, Any] = {
            "edgeId": f"{order_id}-e{i - 1}", "sequenceId": 2 * i - 1, "released": True,
            "startNodeId": a["nodeId"], "endNodeId": b["nodeId"], "actions": []}
        if pa["mapId"] == pb["mapId"]:
            edge["length"] = round(math.hypot(pb["x"] - pa["x"], pb["y"] - pa["y"]), 3)
        else:
            edge["edgeDescription"] = "elevator ride"
        edges.append(edge)
    return {**header.header("order"), "orderId": order_id, "orderUpdateId": order_update_id,
            "nodes": nodes, "edges": edges}


def build_instant_actions(header: HeaderFactory, actions: Iterable[tuple[str, str]]
                          ) -> dict[str, Any]:
    """``instantActions`` of ``(actionType, actionId)`` pairs (cancelOrder, startPause, ...)."""
    out = []
    for action_type, action_id in actions:
        if action_type not in INSTANT_ACTIONS:
            raise MessageError(f"unknown instant action {action_type!r}; known: "
                               f"{', '.join(INSTANT_ACTIONS)}")
        out.append(vda_action(action_type, action_id, blocking="HARD"))
    return {**header.header("instantActions"), "actions": out}


def build_connection(header: HeaderFactory, state: str) -> dict[str, Any]:
    """A ``connection`` message (ONLINE, OFFLINE or CONNECTIONBROKEN)."""
    if state not in CONNECTION_STATES:
        raise MessageError(f"unknown connection state {state!r}")
    return {**header.header("connection"), "connectionState": state}


@dataclass
class RobotStateReport:
    """What a robot reports in a ``state`` message (built by :func:`build_state`)."""

    order_id: str = ""
    order_update_id: int = 0
    last_node_id: str = ""
    last_node_sequence_id: int = 0
    driving: bool = False
    paused: bool = False
    x_m: float | None = None
    y_m: float | None = None
    yaw_rad: float = 0.0
    floor: int = 0
    battery_charge: float = 100.0
    charging: bool = False
    node_states: list[dict[str, Any]] = field(default_factory=list)
    edge_states: list[dict[str, Any]] = field(default_factory=list)
    action_states: list[dict[str, Any]] = field(default_factory=list)
    errors: list[dict[str, Any]] = field(default_factory=list)
    velocity_mps: float = 0.0
    #: ``False`` while the robot does not know where it is (layer III lost); the position
    #: is then the last known one.
    position_initialized: bool = True
    #: What is on board: ``loads`` entries (``None``: the robot cannot tell).
    loads: list[dict[str, Any]] | None = None
    information: list[dict[str, Any]] = field(default_factory=list)
    #: The maps on board (``state.maps``): one per building level, see :func:`level_maps`.
    maps: list[dict[str, Any]] = field(default_factory=list)


def level_maps(levels: int, version: str) -> list[dict[str, Any]]:
    """``state.maps`` of a robot that knows a building of ``levels`` levels: map
    ``level<N>`` per level (the ``mapId`` of every position and node), all ENABLED, at
    ``version`` (the building's own version)."""
    return [{"mapId": map_id(level), "mapVersion": version,
             "mapStatus": "ENABLED"} for level in range(levels)]


def node_states(nodes: Iterable[OrderNode]) -> list[dict[str, Any]]:
    """The ``nodeStates`` entries of ``nodes`` (the order's nodes still ahead)."""
    return [{"nodeId": n.node_id, "sequenceId": n.sequence_id, "released": n.released}
            for n in nodes]


def action_states(states: Mapping[str, Sequence[str]]) -> list[dict[str, Any]]:
    """The ``actionStates`` entries of ``{actionId: (actionType, actionStatus)}``."""
    return [{"actionId": aid, "actionType": kind, "actionStatus": status}
            for aid, (kind, status) in states.items()]


def _position(report: RobotStateReport) -> dict[str, Any]:
    yaw = math.atan2(math.sin(report.yaw_rad), math.cos(report.yaw_rad))
    known = report.x_m is not None and report.position_initialized
    return {"x": float(report.x_m or 0.0), "y": float(report.y_m or 0.0), "theta": yaw,
            "mapId": map_id(report.floor), "positionInitialized": known,
            "localizationScore": 1.0 if known else 0.0}


def build_state(header: HeaderFactory, report: RobotStateReport) -> dict[str, Any]:
    """A ``state`` message from ``report``."""
    out: dict[str, Any] = {
        **header.header("state"),
        "orderId": report.order_id, "orderUpdateId": report.order_update_id,
        "lastNodeId": report.last_node_id, "lastNodeSequenceId": report.last_node_sequence_id,
        "nodeStates": report.node_states, "edgeStates": report.edge_states,
        "driving": report.driving, "paused": report.paused,
        "actionStates": report.action_states,
        "batteryState": {"batteryCharge": float(report.battery_charge),
                         "charging": report.charging},
        "operatingMode": "AUTOMATIC", "errors": report.errors,
        "safetyState": {"eStop": "NONE", "fieldViolation": False},
        "velocity": {"vx": float(report.velocity_mps), "vy": 0.0, "omega": 0.0},
    }
    if report.x_m is not None:
        out["agvPosition"] = _position(report)
    if report.loads is not None:
        out["loads"] = report.loads
    if report.information:
        out["information"] = report.information
    if report.maps:
        out["maps"] = report.maps
    return out


def build_visualization(header: HeaderFactory, report: RobotStateReport) -> dict[str, Any]:
    """A ``visualization`` message (position and velocity only)."""
    out: dict[str, Any] = {**header.header("visualization"),
                           "velocity": {"vx": float(report.velocity_mps), "vy": 0.0,
                                        "omega": 0.0}}
    if report.x_m is not None:
        out["agvPosition"] = _position(report)
    return out


# --------------------------------------------------------------------------- the checker


class _Spec:
    """A rule of the checker: :meth:`ok` answers fast (no messages built; every valid
    message takes only this path), :meth:`check` names the first problem's JSON path."""

    def ok(self, value: Any) -> bool:
        raise NotImplementedError

    def check(self, value: Any, path: str) -> None:
        raise NotImplementedError


class _Type(_Spec):
    def __init__(self, kind: str, *, minimum: float | None = None,
                 maximum: float | None = None) -> None:
        self.kind, self.minimum, self.maximum = kind, minimum, maximum

    def ok(self, value: Any) -> bool:
        kind = self.kind
        if kind == "string":
            return isinstance(value, str)
        if kind == "boolean":
            return isinstance(value, bool)
        if isinstance(value, bool) or not isinstance(value, int | float):
            return False
        if kind == "integer" and not isinstance(value, int):
            return False
        if kind == "number" and not math.isfinite(value):
            return False
        return ((self.minimum is None or value >= self.minimum)
                and (self.maximum is None or value <= self.maximum))

    def check(self, value: Any, path: str) -> None:
        ok = {
            "string": isinstance(value, str),
            "boolean": isinstance(value, bool),
            "integer": isinstance(value, int) and not isinstance(value, bool),
            "number": isinstance(value, int | float) and not isinstance(value, bool)
            and math.isfinite(value),
        }[self.kind]
        if not ok:
            raise MessageError(f"{path}: expected {self.kind}")
        if self.minimum is not None and value < self.minimum:
            raise MessageError(f"{path}: below the minimum {self.minimum}")
        if self.maximum is not None and value > self.maximum:
            raise MessageError(f"{path}: above the maximum {self.maximum}")


class _DateTime(_Spec):
    def ok(self, value: Any) -> bool:
        try:
            self.check(value, "")
        except MessageError:
            return False
        return True

    def check(self, value: Any, path: str) -> None:
        if not isinstance(value, str):
            raise MessageError(f"{path}: expected an ISO 8601 date-time string")
        try:
            parsed = datetime.fromisoformat(value)
        except ValueError:
            raise MessageError(f"{path}: not an ISO 8601 date-time") from None
        if parsed.tzinfo is None or "T" not in value.upper():
            raise MessageError(f"{path}: an ISO 8601 date-time needs a time zone")


class _Enum(_Spec):
    def __init__(self, *values: str) -> None:
        self.values = values

    def ok(self, value: Any) -> bool:
        return value in self.values

    def check(self, value: Any, path: str) -> None:
        if value not in self.values:
            raise MessageError(f"{path}: not one of {', '.join(self.values)}")


class _Any(_Spec):
    def __init__(self, *kinds: type) -> None:
        self.kinds = kinds

    def ok(self, value: Any) -> bool:
        return value is not None and isinstance(value, self.kinds)

    def check(self, value: Any, path: str) -> None:
        if value is None or not isinstance(value, self.kinds):
            raise MessageError(f"{path}: expected array, boolean, number, string or object")


class _Array(_Spec):
    def __init__(self, items: _Spec) -> None:
        self.items = items

    def ok(self, value: Any) -> bool:
        if not isinstance(value, list):
            return False
        items = self.items
        return all(items.ok(item) for item in value)

    def check(self, value: Any, path: str) -> None:
        if not isinstance(value, list):
            raise MessageError(f"{path}: expected an array")
        for i, item in enumerate(value):
            self.items.check(item, f"{path}[{i}]")


class _Object(_Spec):
    def __init__(self, properties: Mapping[str, _Spec], required: Iterable[str] = ()) -> None:
        self.properties, self.required = properties, tuple(required)

    def ok(self, value: Any) -> bool:
        if not isinstance(value, dict):
            return False
        for key in self.required:
            if key not in value:
                return False
        for key, spec in self.properties.items():
            if key in value and not spec.ok(value[key]):
                return False
        return True

    def check(self, value: Any, path: str) -> None:
        if not isinstance(value, dict):
            raise MessageError(f"{path or 'message'}: expected an object")
        for key in self.required:
            if key not in value:
                raise MessageError(f"{path + '.' if path else ''}{key}: required")
        for key, spec in self.properties.items():
            if key in value:
                spec.check(value[key], f"{path + '.' if path else ''}{key}")


_STR, _INT, _NUM, _BOOL = _Type("string"), _Type("integer"), _Type("number"), _Type("boolean")
_UINT = _Type("integer", minimum=0)
_UINT32 = _Type("integer", minimum=0, maximum=2**32 - 1)
_PI = 3.14159265359
# headerId is a uint32 in the document (2.1, 6.4), although most schemas allow any integer
_HEADER: dict[str, _Spec] = {"headerId": _UINT32, "timestamp": _DateTime(), "version": _STR,
                             "manufacturer": _STR, "serialNumber": _STR}
_HEADER_REQUIRED = tuple(_HEADER)
_ACTION = _Object({
    "actionType": _STR, "actionId": _STR, "actionDescription": _STR,
    "blockingType": _Enum(*BLOCKING_TYPES),
    "actionParameters": _Array(_Object({"key": _STR,
                                        "value": _Any(list, bool, int, float, str, dict)},
                                       ("key", "value"))),
}, ("actionId", "actionType", "blockingType"))
_POSITION = _Object({"x": _NUM, "y": _NUM, "theta": _NUM, "mapId": _STR,
                     "mapDescription": _STR, "positionInitialized": _BOOL,
                     "localizationScore": _Type("number", minimum=0.0, maximum=1.0),
                     "deviationRange": _NUM},
                    ("x", "y", "theta", "mapId", "positionInitialized"))
_VELOCITY = _Object({"vx": _NUM, "vy": _NUM, "omega": _NUM})
_TRAJECTORY = _Object({"degree": _Type("integer", minimum=1),
                       "knotVector": _Array(_Type("number", minimum=0, maximum=1)),
                       "controlPoints": _Array(_Object({"x": _NUM, "y": _NUM,
                                                        "weight": _Type("number", minimum=0)},
                                                       ("x", "y")))},
                      ("degree", "knotVector", "controlPoints"))
_REFERENCES = _Array(_Object({"referenceKey": _STR, "referenceValue": _STR},
                             ("referenceKey", "referenceValue")))

SPECS: dict[str, _Object] = {
    "order": _Object({
        **_HEADER, "orderId": _STR, "orderUpdateId": _UINT, "zoneSetId": _STR,
        "nodes": _Array(_Object({
            "nodeId": _STR, "sequenceId": _UINT, "nodeDescription": _STR, "released": _BOOL,
            "nodePosition": _Object({
                "x": _NUM, "y": _NUM, "theta": _Type("number", minimum=-_PI, maximum=_PI),
                "allowedDeviationXY": _Type("number", minimum=0),
                "allowedDeviationTheta": _Type("number", minimum=-3.141592654,
                                               maximum=3.141592654),
                "mapId": _STR, "mapDescription": _STR}, ("x", "y", "mapId")),
            "actions": _Array(_ACTION)}, ("nodeId", "sequenceId", "released", "actions"))),
        "edges": _Array(_Object({
            "edgeId": _STR, "sequenceId": _UINT, "edgeDescription": _STR, "released": _BOOL,
            "startNodeId": _STR, "endNodeId": _STR, "maxSpeed": _NUM, "maxHeight": _NUM,
            "minHeight": _NUM, "orientation": _Type("number", minimum=-_PI, maximum=_PI),
            "orientationType": _STR, "direction": _STR, "rotationAllowed": _BOOL,
            "maxRotationSpeed": _NUM, "length": _NUM, "trajectory": _TRAJECTORY,
            "actions": _Array(_ACTION)},
            ("edgeId", "sequenceId", "released", "startNodeId", "endNodeId", "actions"))),
    }, (*_HEADER_REQUIRED, "orderId", "orderUpdateId", "nodes", "edges")),
    "state": _Object({
        **_HEADER, "orderId": _STR, "orderUpdateId": _INT, "zoneSetId": _STR,
        "lastNodeId": _STR, "lastNodeSequenceId": _INT, "driving": _BOOL, "paused": _BOOL,
        "newBaseRequest": _BOOL, "distanceSinceLastNode": _NUM,
        "operatingMode": _Enum(*OPERATING_MODES),
        "nodeStates": _Array(_Object({"nodeId": _STR, "sequenceId": _INT,
                                      "nodeDescription": _STR, "released": _BOOL,
                                      "nodePosition": _Object({"x": _NUM, "y": _NUM,
                                                               "theta": _NUM, "mapId": _STR},
                                                              ("x", "y", "mapId"))},
                                     ("nodeId", "sequenceId", "released"))),
        "edgeStates": _Array(_Object({"edgeId": _STR, "sequenceId": _INT,
                                      "edgeDescription": _STR, "released": _BOOL,
                                      "trajectory": _TRAJECTORY},
                                     ("edgeId", "sequenceId", "released"))),
        "agvPosition": _POSITION, "velocity": _VELOCITY,
        "actionStates": _Array(_Object({"actionId": _STR, "actionType": _STR,
                                        "actionDescription": _STR,
                                        "actionStatus": _Enum(*ACTION_STATUSES),
                                        "resultDescription": _STR},
                                       ("actionId", "actionStatus"))),
        "batteryState": _Object({"batteryCharge": _NUM, "batteryVoltage": _NUM,
                                 "batteryHealth": _Type("number", minimum=0, maximum=100),
                                 "charging": _BOOL, "reach": _Type("number", minimum=0)},
                                ("batteryCharge", "charging")),
        "errors": _Array(_Object({"errorType": _STR, "errorReferences": _REFERENCES,
                                  "errorDescription": _STR, "errorHint": _STR,
                                  "errorLevel": _Enum("WARNING", "FATAL")},
                                 ("errorType", "errorLevel"))),
        "information": _Array(_Object({"infoType": _STR, "infoReferences": _REFERENCES,
                                       "infoDescription": _STR,
                                       "infoLevel": _Enum("INFO", "DEBUG")},
                                      ("infoType", "infoLevel"))),
        "safetyState": _Object({"eStop": _Enum("AUTOACK", "MANUAL", "REMOTE", "NONE"),
                                "fieldViolation": _BOOL}, ("eStop", "fieldViolation")),
        "loads": _Array(_Object({"loadId": _STR, "loadType": _STR, "loadPosition": _STR,
                                 "weight": _Type("number", minimum=0)})),
        "maps": _Array(_Object({"mapId": _STR, "mapVersion": _STR, "mapDescription": _STR,
                                "mapStatus": _Enum("ENABLED", "DISABLED")},
                               ("mapId", "mapVersion", "mapStatus"))),
    }, (*_HEADER_REQUIRED, "orderId", "orderUpdateId", "lastNodeId", "lastNodeSequenceId",
        "nodeStates", "edgeStates", "driving", "actionStates", "batteryState",
        "operatingMode", "errors", "safetyState")),
    "instantActions": _Object({**_HEADER, "actions": _Array(_ACTION)},
                              (*_HEADER_REQUIRED, "actions")),
    "connection": _Object({**_HEADER, "connectionState": _Enum(*CONNECTION_STATES)},
                          (*_HEADER_REQUIRED, "connectionState")),
    # the official factsheet schema does not require headerId and timestamp
    "factsheet": _Object({
        **_HEADER, "typeSpecification": _Object({}), "physicalParameters": _Object({}),
        "protocolLimits": _Object({}), "agvGeometry": _Object({}),
        "loadSpecification": _Object({}),
        "protocolFeatures": _Object({
            "optionalParameters": _Array(_Object({"parameter": _STR, "support": _STR},
                                                 ("parameter", "support"))),
            "agvActions": _Array(_Object({"actionType": _STR,
                                          "actionScopes": _Array(_Enum("INSTANT", "NODE",
                                                                       "EDGE"))},
                                         ("actionType", "actionScopes")))},
            ("optionalParameters", "agvActions"))},
        ("version", "manufacturer", "serialNumber", "typeSpecification", "physicalParameters",
         "protocolLimits", "protocolFeatures", "agvGeometry", "loadSpecification")),
    # the official visualization schema requires nothing; we require the header
    "visualization": _Object({**_HEADER, "agvPosition": _POSITION, "velocity": _VELOCITY},
                             _HEADER_REQUIRED),
}


def validate(topic: str, message: Any) -> None:
    """Raise MessageError unless ``message`` is a valid VDA 5050 ``topic`` message.

    Checks what the official schema checks (required keys, types, enums, ranges), plus the
    header on every topic and the protocol version's major number.
    """
    spec = SPECS.get(topic)
    if spec is None:
        raise MessageError(f"no parser for VDA 5050 topic {topic!r}")
    if not spec.ok(message):
        spec.check(message, "")  # names the problem
        raise MessageError("message: not valid")  # (the two passes agree; never reached)
    if not str(message["version"]).startswith(VERSION.split(".")[0] + "."):
        raise MessageError("version: not a 2.x protocol version")


# --------------------------------------------------------------------------- parsed forms


@dataclass(frozen=True)
class RobotState:
    """A parsed ``state`` message: what the server tracks of a robot."""

    serial: str
    manufacturer: str
    header_id: int
    timestamp: str
    order_id: str
    last_node_id: str
    driving: bool
    paused: bool
    battery_charge: float
    charging: bool
    x_m: float | None
    y_m: float | None
    yaw_rad: float
    floor: int | None
    errors: tuple[tuple[str, str, str], ...]
    action_states: tuple[tuple[str, str, str], ...]
    nodes_left: int
    #: ``agvPosition.positionInitialized`` (False: the robot is lost, or reports none).
    position_initialized: bool = False
    #: An ``agvPosition`` is reported at all (with ``position_initialized`` False: lost).
    position_reported: bool = False
    #: ``(loadId, loadType)`` of each load on board; ``None`` when the robot cannot tell.
    loads: tuple[tuple[str, str], ...] | None = None
    #: Each error's references as a dict, in the order of ``errors``.
    error_references: tuple[dict[str, str], ...] = ()
    #: ``(infoType, infoDescription, references)`` of each information entry.
    information: tuple[tuple[str, str, dict[str, str]], ...] = ()
    #: ``resultDescription`` per action id (where given).
    action_results: dict[str, str] = field(default_factory=dict)

    @property
    def fatal(self) -> bool:
        """A FATAL error is reported (the robot cannot go on)."""
        return any(level == "FATAL" for _, level, _ in self.errors)


def parse_state(message: Mapping[str, Any]) -> RobotState:
    """Validate and parse a ``state`` message."""
    validate("state", message)
    pos = message.get("agvPosition")
    have = pos is not None and pos["positionInitialized"]
    return RobotState(
        serial=message["serialNumber"], manufacturer=message["manufacturer"],
        header_id=message["headerId"], timestamp=message["timestamp"],
        order_id=message["orderId"], last_node_id=message["lastNodeId"],
        driving=message["driving"], paused=bool(message.get("paused", False)),
        battery_charge=float(message["batteryState"]["batteryCharge"]),
        charging=message["batteryState"]["charging"],
        x_m=float(pos["x"]) if have else None, y_m=float(pos["y"]) if have else None,
        yaw_rad=float(pos["theta"]) if have else 0.0,
        floor=floor_of_map(pos["mapId"]) if have else None,
        errors=tuple((e["errorType"], e["errorLevel"], e.get("errorDescription", ""))
                     for e in message["errors"]),
        action_states=tuple((a["actionId"], a.get("actionType", ""), a["actionStatus"])
                            for a in message["actionStates"]),
        nodes_left=len(message["nodeStates"]),
        position_initialized=bool(have), position_reported=pos is not None,
        loads=(tuple((str(x.get("loadId", "")), str(x.get("loadType", "")))
                     for x in message["loads"]) if "loads" in message else None),
        error_references=tuple(_references(e.get("errorReferences", ()))
                               for e in message["errors"]),
        information=tuple((i["infoType"], str(i.get("infoDescription", "")),
                           _references(i.get("infoReferences", ())))
                          for i in message.get("information", ())),
        action_results={a["actionId"]: a["resultDescription"]
                        for a in message["actionStates"] if "resultDescription" in a},
    )


def _references(items: Iterable[Mapping[str, Any]]) -> dict[str, str]:
    return {str(r["referenceKey"]): str(r["referenceValue"]) for r in items}


@dataclass(frozen=True)
class OrderAction:
    """One action of a parsed order; ``code`` is a :class:`Secret` (never printed)."""

    action_id: str
    action_type: str
    blocking: str
    parameters: Mapping[str, Any]
    code: Secret | None = field(default=None, repr=False)
    #: A ``runMission`` action's ``codes`` parameter, kept out of ``parameters`` (and out
    #: of every repr) because it holds door and elevator codes.
    codes: Any = field(default=None, repr=False)


@dataclass(frozen=True)
class OrderNode:
    """One node of a parsed order."""

    node_id: str
    sequence_id: int
    x_m: float
    y_m: float
    floor: int | None
    actions: tuple[OrderAction, ...]
    #: Part of the base (the robot may drive to it), else of the horizon (a preview).
    released: bool = True
    #: How near the robot must come to count the node traversed (``None``: its own rule).
    allowed_deviation_xy_m: float | None = None


@dataclass(frozen=True)
class OrderEdge:
    """One edge of a parsed order."""

    edge_id: str
    sequence_id: int
    released: bool = True


@dataclass(frozen=True)
class Order:
    """A parsed ``order``: nodes and edges in sequence order."""

    order_id: str
    order_update_id: int
    serial: str
    nodes: tuple[OrderNode, ...]
    edges: tuple[OrderEdge, ...] = ()
    #: The protocol version of the master that sent it (its header's ``version``).
    version: str = VERSION

    @property
    def base_end(self) -> int:
        """Index of the decision point: the last released node (the base's end)."""
        return max((i for i, n in enumerate(self.nodes) if n.released), default=-1)


def _order_action(raw: Mapping[str, Any]) -> OrderAction:
    params = {p["key"]: p["value"] for p in raw.get("actionParameters", [])}
    code = params.pop("code", None)
    if code is not None and not isinstance(code, str):
        raise MessageError("actionParameters.code: expected string")
    codes = params.pop("codes", None)
    return OrderAction(raw["actionId"], raw["actionType"], raw["blockingType"], params,
                       Secret(code) if code is not None else None, codes)


def parse_order(message: Mapping[str, Any]) -> Order:
    """Validate and parse an ``order``; codes become :class:`Secret` s.

    Beyond the schema, the rules of VDA 5050 2.1, 6.6.1 (a ``validationError``): at least
    one node, one edge fewer than nodes, the first node released, an edge released only
    between released nodes, and nothing released after the first node or edge that is
    not. A node without ``nodePosition`` is valid but not runnable by Ariadne's robots
    (an ``orderError`` naming the node).
    """
    validate("order", message)
    order_ref = [("orderId", str(message["orderId"]))]
    raw_nodes = sorted(message["nodes"], key=lambda n: n["sequenceId"])
    raw_edges = sorted(message["edges"], key=lambda e: e["sequenceId"])
    if not raw_nodes:
        raise MessageError("nodes: an order needs at least one node", references=order_ref)
    if len(raw_edges) != len(raw_nodes) - 1:
        raise MessageError(f"edges: {len(raw_edges)} edges for {len(raw_nodes)} nodes (one "
                           "fewer than nodes)", references=order_ref)
    if not raw_nodes[0]["released"]:
        raise MessageError("nodes[0].released: the first node must be released",
                           references=order_ref)
    released = {n["nodeId"] for n in raw_nodes if n["released"]}
    horizon = False
    for item in sorted(raw_nodes + raw_edges, key=lambda x: x["sequenceId"]):
        key = "nodeId" if "nodeId" in item else "edgeId"
        if item["released"] and horizon:
            raise MessageError(f"{key} {item[key]!r} is released after the horizon began",
                               references=[*order_ref, (key, str(item[key]))])
        horizon = horizon or not item["released"]
        if (key == "edgeId" and item["released"]
                and not {item["startNodeId"], item["endNodeId"]} <= released):
            raise MessageError(f"edge {item['edgeId']!r} is released between unreleased "
                               "nodes", references=[*order_ref, ("edgeId", str(item["edgeId"]))])
    nodes = []
    for raw in raw_nodes:
        pos = raw.get("nodePosition")
        if pos is None:
            raise MessageError(f"node {raw['nodeId']!r} has no nodePosition, which "
                               "Ariadne's robots need", error_type="orderError",
                               references=[*order_ref, ("nodeId", str(raw["nodeId"]))])
        deviation = pos.get("allowedDeviationXY")
        nodes.append(OrderNode(raw["nodeId"], raw["sequenceId"], float(pos["x"]),
                               float(pos["y"]), floor_of_map(pos["mapId"]),
                               tuple(_order_action(a) for a in raw["actions"]),
                               released=bool(raw["released"]),
                               allowed_deviation_xy_m=float(deviation)
                               if deviation is not None else None))
    edges = tuple(OrderEdge(e["edgeId"], e["sequenceId"], bool(e["released"]))
                  for e in raw_edges)
    return Order(message["orderId"], message["orderUpdateId"], message["serialNumber"],
                 tuple(nodes), edges, str(message["version"]))


def parse_instant_actions(message: Mapping[str, Any]) -> list[tuple[str, str]]:
    """Validate ``instantActions``; ``(actionType, actionId)`` pairs."""
    validate("instantActions", message)
    return [(a["actionType"], a["actionId"]) for a in message["actions"]]


def parse_connection(message: Mapping[str, Any]) -> tuple[str, str]:
    """Validate ``connection``; ``(serialNumber, connectionState)``."""
    validate("connection", message)
    return message["serialNumber"], message["connectionState"]


def parse_message(topic: str, message: Any) -> Any:
    """Validate and parse a message of ``topic`` (the last part of its MQTT topic)."""
    parsers: dict[str, Callable[[Any], Any]] = {
        "state": parse_state, "order": parse_order, "instantActions": parse_instant_actions,
        "connection": parse_connection,
    }
    if topic in parsers:
        return parsers[topic](message)
    validate(topic, message)
    return message

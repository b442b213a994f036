"""Scenario files: what a simulation runs (building, robots, jobs, faults, duration, seed).

A scenario is YAML, composed by :func:`executive.yamlfile.compose_yaml` so that every value
keeps its line and column; every mistake is a :class:`~executive.errors.ConfigError`
``FILE:LINE:COL: message``, all of a file reported at once (:class:`ConfigErrors`), and
unknown keys are rejected with the closest known name. Paths are relative to the scenario
file. Times are ``HH:MM[:SS]`` or seconds (of the day for ``start`` and ``at``, a span for
``duration`` and ``every``)::

    name: working_day
    building: ../../buildings/robobench
    seed: 7
    start: "07:30"
    duration: "10:00"
    scheduler: shortest-remain          # a job_scheduler plugin
    robots:
      count: 3
      names: [r1, r2, r3]               # optional (default r1..rN)
      start: [charger, post, kitchen]   # optional: one place or one per robot
      battery: 1.0                      # optional: one fraction or one per robot
    people_per_floor: 4
    jobs: [jobs/morning_mail.yaml]      # JOBS.yaml files (executive.jobs format)
    on_demand:                          # jobs that arrive during the day
      - name: coffee
        pickup: kitchen
        deliver_to: [C2-T11, C2-T12]
        every: "00:20"                  # mean interval (Poisson arrivals from the seed)
        from: "09:00"
        until: "16:00"
        window: "00:30"                 # delivery window after the request
    patrol:                             # a night patrol: checkpoints visited in rounds
      checkpoints: [C2-T11, post]
      rounds: 3
      every: "01:00"
    faults:
      - {at: "10:00", kind: elevator_stuck, elevator: 30, duration: "00:10"}
    delivery_mission: ../deliver.yaml   # the mission of every job (default: the shipped one)
    schedule: ../schedules/weekday.yaml # a schedule: its entries fire on the simulated clock
    missions:                           # mission runs: at times, or requested on demand
      - {mission: ../night_patrol.yaml, at: "22:00", parameters: {rounds: 1}}
      - {mission: ../coffee_round.yaml, on_demand: {every: "01:00", from: "10:00",
         until: "15:00"}}

Fault kinds and their keys are in :data:`FAULT_KEYS`.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from executive.errors import ConfigError, ConfigErrors
from executive.jobs import parse_time_s
from executive.paths import is_dir, is_file
from executive.yamlfile import compose_yaml

TOP_KEYS = ("name", "description", "building", "seed", "start", "duration", "scheduler",
            "scan_rate_hz", "robots", "people_per_floor", "jobs", "schedule", "on_demand",
            "patrol", "faults", "missions", "delivery_mission")
REQUIRED = ("building", "duration")
ROBOT_KEYS = ("count", "names", "start", "battery")
ON_DEMAND_KEYS = ("name", "pickup", "deliver_to", "every", "from", "until", "window",
                  "payload_kg", "priority")
PATROL_KEYS = ("checkpoints", "rounds", "every", "start", "mission")
MISSION_KEYS = ("mission", "at", "on_demand", "parameters", "id")
DEMAND_KEYS = ("every", "from", "until")

#: Fault kinds with their own keys (besides ``at``, ``kind`` and ``duration``).
FAULT_KEYS: dict[str, tuple[str, ...]] = {
    "elevator_stuck": ("elevator",),
    "elevator_out_of_service": ("elevator",),
    "door_jammed": ("door",),
    "scanner_silent": ("robot", "laser"),
    "scanner_noisy": ("robot", "laser", "noise_m"),
    "corridor_blocked": ("corridor", "along_m", "by"),
    "battery_drained": ("robot", "to"),
    "robot_dies": ("robot",),
    "door_left_open": ("room",),
    "nobody_at": ("place",),
}
FAULT_COMMON = ("at", "kind", "duration")


@dataclass(frozen=True)
class RobotsSpec:
    """The fleet: names, start places (``"charger"`` = the charging station), batteries."""

    names: tuple[str, ...]
    starts: tuple[str, ...]
    batteries: tuple[float, ...]


@dataclass(frozen=True)
class OnDemand:
    """A stream of on-demand jobs (e.g. coffee) with Poisson arrivals."""

    name: str
    pickup: str
    deliver_to: tuple[str, ...]
    every_s: float
    from_s: float
    until_s: float
    window_s: float = 1800.0
    payload_kg: float = 0.5
    priority: int = 1


@dataclass(frozen=True)
class PatrolSpec:
    """A patrol: ``checkpoints`` visited ``rounds`` times, a round every ``every_s``; each
    round is a run of ``mission`` (default: the shipped ``night_patrol.yaml``) with the
    checkpoints as its ``waypoints``."""

    checkpoints: tuple[str, ...]
    rounds: int = 1
    every_s: float = 3600.0
    start_s: float | None = None
    mission: Path | None = None


@dataclass(frozen=True)
class MissionEntry:
    """A mission the scenario runs: at fixed times of day (``at_s``), or on demand
    (``every_s`` mean interval between ``from_s`` and ``until_s``, Poisson from the seed),
    with ``parameters``. ``id`` names the requests (``<id>-HHMM``, ``<id>-<n>``)."""

    mission: Path
    at_s: tuple[float, ...] = ()
    every_s: float | None = None
    from_s: float = 0.0
    until_s: float = 0.0
    parameters: dict[str, Any] = field(default_factory=dict)
    id: str = ""
    line: int = 0


@dataclass(frozen=True)
class FaultSpec:
    """One fault to inject at ``at_s`` for ``duration_s`` (``inf``: until the end).

    ``params`` holds the kind's own keys (see :data:`FAULT_KEYS`); ``line`` is the source
    line of the entry, for messages.
    """

    kind: str
    at_s: float
    duration_s: float
    params: dict[str, Any] = field(default_factory=dict)
    line: int = 0

    @property
    def until_s(self) -> float:
        """When the fault ends by itself."""
        return self.at_s + self.duration_s


@dataclass(frozen=True)
class Scenario:
    """A parsed scenario (see the module docstring); paths are resolved."""

    name: str
    path: Path
    building: Path
    duration_s: float
    seed: int = 0
    start_s: float = 0.0
    description: str = ""
    scheduler: str = "shortest-remain"
    scan_rate_hz: float = 16.0
    robots: RobotsSpec = field(default_factory=lambda: RobotsSpec(("r1",), ("charger",), (1.0,)))
    people_per_floor: int = 3
    jobs: tuple[Path, ...] = ()
    schedule: Path | None = None
    on_demand: tuple[OnDemand, ...] = ()
    patrol: PatrolSpec | None = None
    faults: tuple[FaultSpec, ...] = ()
    missions: tuple[MissionEntry, ...] = ()
    delivery_mission: Path | None = None
    lines: dict[str, tuple[int, int]] = field(default_factory=dict, compare=False, repr=False)

    def where(self, key: str) -> dict[str, Any]:
        """``path``/``line``/``column`` of a top-level key's value, for a ConfigError."""
        line, column = self.lines.get(key, (None, None))
        return {"path": self.path, "line": line, "column": column}

    @property
    def end_s(self) -> float:
        """The time of day the simulation stops."""
        return self.start_s + self.duration_s

    def with_seed(self, seed: int) -> Scenario:
        """This scenario with another seed."""
        from dataclasses import replace

        return replace(self, seed=seed)


# --------------------------------------------------------------------------- loading


def load_scenario(path: str | Path) -> Scenario:
    """Read and check a scenario file; raise :class:`ConfigErrors` listing every problem."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as error:
        raise ConfigError(f"cannot read scenario: {error.strerror}", path=path) from None
    return parse_scenario(data, path=path)


class _Reader:
    """Collects errors while walking composed YAML nodes."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.errors: list[ConfigError] = []

    def err(self, node: yaml.Node, message: str) -> None:
        self.errors.append(ConfigError(message, path=self.path, line=node.start_mark.line + 1,
                                       column=node.start_mark.column + 1))

    def mapping(self, node: yaml.Node, keys: tuple[str, ...], what: str
                ) -> dict[str, yaml.Node] | None:
        if not isinstance(node, yaml.MappingNode):
            self.err(node, f"{what} must be a mapping")
            return None
        out: dict[str, yaml.Node] = {}
        for key_node, value in node.value:
            key = key_node.value if isinstance(key_node, yaml.ScalarNode) else None
            if key is None:
                self.err(key_node, f"{what} keys must be plain names")
                continue
            if key not in keys:
                close = difflib.get_close_matches(key, keys, n=1)
                hint = f"; did you mean {close[0]!r}?" if close else f" (known: {', '.join(keys)})"
                self.err(key_node, f"unknown {what} key {key!r}{hint}")
                continue
            if key in out:
                self.err(key_node, f"{what} key {key!r} given twice")
                continue
            out[key] = value
        return out

    def text(self, node: yaml.Node, what: str) -> str | None:
        if not isinstance(node, yaml.ScalarNode) or not str(node.value).strip():
            self.err(node, f"{what} must be a non-empty text")
            return None
        return str(node.value).strip()

    def texts(self, node: yaml.Node, what: str) -> list[str] | None:
        if isinstance(node, yaml.ScalarNode):
            one = self.text(node, what)
            return None if one is None else [one]
        if not isinstance(node, yaml.SequenceNode) or not node.value:
            self.err(node, f"{what} must be a name or a non-empty list of names")
            return None
        out = [self.text(n, what) for n in node.value]
        return None if any(o is None for o in out) else [o for o in out if o is not None]

    def number(self, node: yaml.Node, what: str, *, low: float | None = None,
               high: float | None = None, integer: bool = False) -> float | None:
        raw = node.value if isinstance(node, yaml.ScalarNode) else None
        try:
            value = float(int(raw)) if integer else float(raw)  # type: ignore[arg-type]
        except (TypeError, ValueError):
            kind = "an integer" if integer else "a number"
            self.err(node, f"{what} must be {kind}")
            return None
        except OverflowError:  # an integer of hundreds of digits: no float holds it
            self.err(node, f"{what} is far too large")
            return None
        if not math.isfinite(value) or (low is not None and value < low) or (
                high is not None and value > high):
            lo = "-inf" if low is None else low
            hi = "inf" if high is None else high
            bounds = f"[{lo}, {hi}]"
            self.err(node, f"{what} {raw} is outside {bounds}")
            return None
        return value

    def time(self, node: yaml.Node, what: str, *, span: bool = False) -> float | None:
        raw = node.value if isinstance(node, yaml.ScalarNode) else None
        if raw is None:
            self.err(node, f"{what} must be HH:MM[:SS] or seconds")
            return None
        try:
            value = parse_time_s(str(raw))
        except ValueError as error:
            self.err(node, f"{what}: {error}")
            return None
        if span and value <= 0:
            self.err(node, f"{what} must be longer than 0 s")
            return None
        return value

    def file(self, node: yaml.Node, what: str, *, folder: bool = False) -> Path | None:
        text = self.text(node, what)
        if text is None:
            return None
        try:
            target = (self.path.parent / text).resolve()
        except (OSError, ValueError):  # a name the system refuses: a path that is not there
            target = self.path.parent / text
        ok = is_dir(target) if folder else is_file(target)
        if folder and not ok and is_file(target.with_suffix(".sdb")):
            ok = True
        if not ok:
            self.err(node, f"{what} {text!r} does not exist (looked for {target})")
            return None
        return target


def parse_scenario(text: str | bytes, *, path: str | Path = "<scenario>") -> Scenario:
    """Parse scenario text or bytes (see the module docstring); ``path`` anchors relative
    paths."""
    path = Path(path)
    root = compose_yaml(text, source=str(path))
    if root is None:
        raise ConfigError("the scenario is empty", path=path, line=1)
    r = _Reader(path)
    top = r.mapping(root, TOP_KEYS, "scenario")
    if top is None:
        raise ConfigErrors(r.errors)
    for key in REQUIRED:
        if key not in top:
            r.err(root, f"scenario is missing {key!r}")
    fields: dict[str, Any] = {"name": path.stem, "path": path, "lines": {
        key: (node.start_mark.line + 1, node.start_mark.column + 1) for key, node in top.items()}}
    simple: dict[str, Callable[[yaml.Node], Any]] = {
        "name": lambda n: r.text(n, "name"),
        "description": lambda n: r.text(n, "description"),
        "building": lambda n: r.file(n, "building", folder=True),
        "seed": lambda n: _int(r.number(n, "seed", low=0, integer=True)),
        "start": lambda n: r.time(n, "start"),
        "duration": lambda n: r.time(n, "duration", span=True),
        "scheduler": lambda n: r.text(n, "scheduler"),
        "scan_rate_hz": lambda n: r.number(n, "scan_rate_hz", low=1.0, high=100.0),
        "people_per_floor": lambda n: _int(r.number(n, "people_per_floor", low=0, high=200,
                                                    integer=True)),
        "schedule": lambda n: r.file(n, "schedule"),
        "delivery_mission": lambda n: r.file(n, "delivery_mission"),
    }
    names = {"start": "start_s", "duration": "duration_s"}
    for key, read in simple.items():
        if key in top:
            value = read(top[key])
            if value is not None:
                fields[names.get(key, key)] = value
    if "jobs" in top:
        node = top["jobs"]
        items = node.value if isinstance(node, yaml.SequenceNode) else [node]
        files = [r.file(n, "jobs file") for n in items]
        fields["jobs"] = tuple(f for f in files if f is not None)
    robots = _robots(r, top.get("robots"))
    if robots is not None:
        fields["robots"] = robots
    if "on_demand" in top:
        fields["on_demand"] = tuple(_on_demand(r, top["on_demand"]))
    if "patrol" in top:
        fields["patrol"] = _patrol(r, top["patrol"])
    if "faults" in top:
        fields["faults"] = tuple(_faults(r, top["faults"], fields.get("robots")))
    if "missions" in top:
        fields["missions"] = tuple(_missions(r, top["missions"]))
    if r.errors:
        raise ConfigErrors(r.errors)
    return Scenario(**fields)


def _int(value: float | None) -> int | None:
    return None if value is None else int(value)


def _robots(r: _Reader, node: yaml.Node | None) -> RobotsSpec | None:
    if node is None:
        return None
    m = r.mapping(node, ROBOT_KEYS, "robots")
    if m is None:
        return None
    count = 1
    if "count" in m:
        value = r.number(m["count"], "robots count", low=1, high=50, integer=True)
        count = int(value) if value is not None else 1
    names = [f"r{i + 1}" for i in range(count)]
    if "names" in m:
        given = r.texts(m["names"], "robot name")
        if given is not None:
            if len(given) != count:
                r.err(m["names"], f"{len(given)} robot names for a count of {count}")
            elif len(set(given)) != len(given):
                r.err(m["names"], "robot names must be unique")
            else:
                names = given
    starts = ["charger"] * count
    if "start" in m:
        given = r.texts(m["start"], "robot start place")
        if given is not None:
            if len(given) == 1:
                starts = given * count
            elif len(given) != count:
                r.err(m["start"], f"{len(given)} start places for a count of {count}")
            else:
                starts = given
    batteries = [1.0] * count
    if "battery" in m:
        node_b = m["battery"]
        items = node_b.value if isinstance(node_b, yaml.SequenceNode) else [node_b]
        values = [r.number(n, "battery", low=0.0, high=1.0) for n in items]
        if all(v is not None for v in values):
            if len(values) == 1:
                batteries = [float(values[0])] * count  # type: ignore[arg-type]
            elif len(values) != count:
                r.err(node_b, f"{len(values)} battery levels for a count of {count}")
            else:
                batteries = [float(v) for v in values]  # type: ignore[arg-type]
    return RobotsSpec(tuple(names), tuple(starts), tuple(batteries))


def _on_demand(r: _Reader, node: yaml.Node) -> list[OnDemand]:
    if not isinstance(node, yaml.SequenceNode):
        r.err(node, "on_demand must be a list of job streams")
        return []
    out: list[OnDemand] = []
    for item in node.value:
        m = r.mapping(item, ON_DEMAND_KEYS, "on_demand")
        if m is None:
            continue
        missing = [k for k in ("name", "pickup", "deliver_to", "every", "from", "until")
                   if k not in m]
        if missing:
            r.err(item, f"on_demand stream is missing {', '.join(repr(k) for k in missing)}")
            continue
        values: dict[str, Any] = {
            "name": r.text(m["name"], "on_demand name"),
            "pickup": r.text(m["pickup"], "on_demand pickup"),
            "deliver_to": r.texts(m["deliver_to"], "on_demand deliver_to"),
            "every_s": r.time(m["every"], "on_demand every", span=True),
            "from_s": r.time(m["from"], "on_demand from"),
            "until_s": r.time(m["until"], "on_demand until"),
        }
        if "window" in m:
            values["window_s"] = r.time(m["window"], "on_demand window", span=True)
        if "payload_kg" in m:
            values["payload_kg"] = r.number(m["payload_kg"], "payload_kg", low=0.0, high=200.0)
        if "priority" in m:
            values["priority"] = _int(r.number(m["priority"], "priority", integer=True))
        if any(v is None for v in values.values()):
            continue
        if values["until_s"] <= values["from_s"]:
            r.err(m["until"], "on_demand until must be after from")
            continue
        values["deliver_to"] = tuple(values["deliver_to"])
        out.append(OnDemand(**values))
    return out


def _patrol(r: _Reader, node: yaml.Node) -> PatrolSpec | None:
    m = r.mapping(node, PATROL_KEYS, "patrol")
    if m is None:
        return None
    if "checkpoints" not in m:
        r.err(node, "patrol is missing 'checkpoints'")
        return None
    checkpoints = r.texts(m["checkpoints"], "patrol checkpoint")
    values: dict[str, Any] = {}
    if "rounds" in m:
        values["rounds"] = _int(r.number(m["rounds"], "patrol rounds", low=1, high=1000,
                                         integer=True))
    if "every" in m:
        values["every_s"] = r.time(m["every"], "patrol every", span=True)
    if "start" in m:
        values["start_s"] = r.time(m["start"], "patrol start")
    if "mission" in m:
        values["mission"] = r.file(m["mission"], "patrol mission")
    if checkpoints is None or any(v is None for v in values.values()):
        return None
    return PatrolSpec(checkpoints=tuple(checkpoints), **values)


def _missions(r: _Reader, node: yaml.Node) -> list[MissionEntry]:
    """``missions:``: ``{mission: FILE, at: TIME | [TIME, ...], parameters: {...}}`` or
    ``{mission: FILE, on_demand: {every, from, until}, parameters: {...}}``."""
    if not isinstance(node, yaml.SequenceNode):
        r.err(node, "missions must be a list of {mission: FILE, at: ... | on_demand: ...}")
        return []
    out: list[MissionEntry] = []
    for item in node.value:
        m = r.mapping(item, MISSION_KEYS, "missions entry")
        if m is None:
            continue
        if "mission" not in m:
            r.err(item, "a missions entry needs 'mission:' (a mission file)")
            continue
        path = r.file(m["mission"], "mission")
        if ("at" in m) == ("on_demand" in m):
            r.err(item, "a missions entry needs either 'at:' (times of day) or 'on_demand:' "
                        "({every, from, until})")
            continue
        values: dict[str, Any] = {"line": item.start_mark.line + 1}
        ok = path is not None
        if "at" in m:
            at = m["at"]
            items = at.value if isinstance(at, yaml.SequenceNode) else [at]
            times = [r.time(n, "mission at") for n in items]
            if not times or any(t is None for t in times):
                ok = False
            else:
                values["at_s"] = tuple(float(t) for t in times)  # type: ignore[arg-type]
        else:
            d = r.mapping(m["on_demand"], DEMAND_KEYS, "on_demand")
            if d is None or any(k not in d for k in DEMAND_KEYS):
                r.err(m["on_demand"], "on_demand needs every, from and until")
                ok = False
            else:
                every = r.time(d["every"], "on_demand every", span=True)
                lo, hi = r.time(d["from"], "on_demand from"), r.time(d["until"], "on_demand until")
                if every is None or lo is None or hi is None:
                    ok = False
                elif hi <= lo:
                    r.err(d["until"], "on_demand until must be after from")
                    ok = False
                else:
                    values.update(every_s=every, from_s=lo, until_s=hi)
        if "parameters" in m:
            params = _plain(m["parameters"])
            if not isinstance(params, dict) or not all(isinstance(k, str) for k in params):
                r.err(m["parameters"], "mission parameters must be a mapping of names")
                ok = False
            else:
                values["parameters"] = params
        if "id" in m:
            given = r.text(m["id"], "mission id")
            if given is None:
                ok = False
            else:
                values["id"] = given
        if ok:
            assert path is not None
            values.setdefault("id", path.stem)
            out.append(MissionEntry(mission=path, **values))
    return out


def _plain(node: yaml.Node) -> Any:
    """A composed YAML node as plain data (the safe constructor: no tags, no code)."""
    return yaml.SafeLoader("").construct_object(node, deep=True)


def _faults(r: _Reader, node: yaml.Node, robots: RobotsSpec | None) -> list[FaultSpec]:
    if not isinstance(node, yaml.SequenceNode):
        r.err(node, "faults must be a list")
        return []
    robot_names = set(robots.names) if robots else {"r1"}
    out: list[FaultSpec] = []
    all_keys = tuple(sorted({k for keys in FAULT_KEYS.values() for k in keys} | set(FAULT_COMMON)))
    for item in node.value:
        m = r.mapping(item, all_keys, "fault")
        if m is None:
            continue
        if "kind" not in m or "at" not in m:
            r.err(item, "a fault needs 'at' and 'kind'")
            continue
        kind = r.text(m["kind"], "fault kind")
        if kind is None:
            continue
        if kind not in FAULT_KEYS:
            close = difflib.get_close_matches(kind, list(FAULT_KEYS), n=1)
            hint = f"; did you mean {close[0]!r}?" if close else \
                f" (known: {', '.join(FAULT_KEYS)})"
            r.err(m["kind"], f"unknown fault kind {kind!r}{hint}")
            continue
        allowed = FAULT_KEYS[kind] + FAULT_COMMON
        bad = [k for k in m if k not in allowed]
        for key in bad:
            key_node = next(kn for kn, v in item.value if kn.value == key)
            r.err(key_node, f"fault {kind} has no key {key!r} (keys: {', '.join(allowed)})")
        at = r.time(m["at"], "fault at")
        duration = math.inf
        if "duration" in m:
            duration = r.time(m["duration"], "fault duration", span=True) or math.inf
        params: dict[str, Any] = {}
        ok = not bad and at is not None
        for key in FAULT_KEYS[kind]:
            value_node = m.get(key)
            optional = key in ("laser", "noise_m", "along_m", "by", "to")
            if value_node is None:
                if not optional:
                    r.err(item, f"fault {kind} needs {key!r}")
                    ok = False
                continue
            value = _fault_value(r, key, value_node, robot_names)
            if value is None:
                ok = False
            params[key] = value
        if ok:
            out.append(FaultSpec(kind, float(at), float(duration), params,  # type: ignore[arg-type]
                                 item.start_mark.line + 1))
    return out


def _fault_value(r: _Reader, key: str, node: yaml.Node, robot_names: set[str]) -> Any:
    if key in ("elevator", "door", "corridor"):
        return _int(r.number(node, key, low=0, integer=True))
    if key in ("room", "place"):
        return r.text(node, key)
    if key == "robot":
        name = r.text(node, "robot")
        if name is not None and name not in robot_names:
            r.err(node, f"no robot {name!r} in this scenario (robots: "
                        f"{', '.join(sorted(robot_names))})")
            return None
        return name
    if key == "laser":
        name = r.text(node, "laser")
        if name not in ("front", "rear", "both"):
            r.err(node, "laser must be front, rear or both")
            return None
        return name
    if key == "by":
        name = r.text(node, "by")
        if name not in ("person", "trolley"):
            r.err(node, "a corridor is blocked by a person or a trolley")
            return None
        return name
    if key == "noise_m":
        return r.number(node, "noise_m", low=0.0, high=5.0)
    if key == "along_m":
        return r.number(node, "along_m", low=0.0)
    if key == "to":
        return r.number(node, "battery to", low=0.0, high=1.0)
    return None  # pragma: no cover - FAULT_KEYS and this function agree


def default_scenario_path() -> Path:
    """The shipped default scenario (``missions/scenarios/working_day.yaml``)."""
    return Path(__file__).resolve().parents[2] / "missions" / "scenarios" / "working_day.yaml"

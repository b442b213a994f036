"""Schedules: which mission runs when, with which parameters (cron-like times).

A schedule file (``missions/schedules/*.yaml``)::

    name: weekday
    description: mail twice a day, coffee on demand, night patrol every two hours
    entries:
      - mission: ../mail_delivery.yaml     # relative to this file
        at: "0 9,14 * * 1-5"               # cron: minute hour day-of-month month weekday
        parameters: {recipients: ["Müller", "C2-T12"]}
      - mission: ../coffee_round.yaml
        on_demand: true                    # started by a request, not the clock

Cron fields accept ``*``, numbers, ranges ``a-b``, steps ``*/n`` / ``a-b/n`` and comma lists;
weekday 0 or 7 is Sunday. Every entry's mission is loaded and its parameters are checked;
every problem is reported as ``FILE:LINE:COL: message``.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from yaml.nodes import MappingNode, ScalarNode, SequenceNode

from executive.errors import ConfigError, ConfigErrors, SourceLocation
from executive.missions.loader import _FileLoader, unique_errors
from executive.missions.model import PARAMETER_TYPES
from executive.missions.registry import BehaviourRegistry, check_value
from executive.paths import is_file
from executive.yamlfile import read_yaml_file

CRON_FIELDS = (("minute", 0, 59), ("hour", 0, 23), ("day of month", 1, 31), ("month", 1, 12),
               ("weekday", 0, 7))
_PART = re.compile(r"^(\*|\d+(?:-\d+)?)(?:/(\d+))?$")


@dataclass(frozen=True)
class CronSpec:
    """A parsed five-field cron expression as sets of allowed values."""

    text: str
    minutes: frozenset[int]
    hours: frozenset[int]
    days: frozenset[int]
    months: frozenset[int]
    weekdays: frozenset[int]  # 0 = Sunday

    def matches(self, *, minute: int, hour: int, day: int, month: int, weekday: int) -> bool:
        """Whether the expression fires at that minute (weekday 0 = Sunday)."""
        return (minute in self.minutes and hour in self.hours and day in self.days
                and month in self.months and weekday % 7 in self.weekdays)

    def times_of_day_s(self) -> list[float]:
        """Seconds after midnight at which it fires on a matching day, sorted."""
        return sorted(h * 3600.0 + m * 60.0 for h in self.hours for m in self.minutes)


def parse_cron(text: str) -> CronSpec:
    """Parse ``text``; ValueError naming the bad field."""
    parts = text.split()
    if len(parts) != 5:
        raise ValueError(f"cron time {text!r} needs 5 fields (minute hour day month weekday), "
                         f"has {len(parts)}")
    sets: list[frozenset[int]] = []
    for part, (what, lo, hi) in zip(parts, CRON_FIELDS, strict=True):
        values: set[int] = set()
        for item in part.split(","):
            match = _PART.match(item)
            if not match:
                raise ValueError(f"bad cron {what} {item!r}")
            base, step = match.group(1), int(match.group(2) or 1)
            if step < 1:
                raise ValueError(f"cron {what} step must be >= 1")
            if base == "*":
                a, b = lo, hi
            elif "-" in base:
                a, b = (int(x) for x in base.split("-"))
            else:
                a = b = int(base)
            if not (lo <= a <= hi and lo <= b <= hi and a <= b):
                raise ValueError(f"cron {what} {item!r} is outside {lo}-{hi}")
            values.update(range(a, b + 1, step))
        if what == "weekday" and 7 in values:
            values = (values - {7}) | {0}
        sets.append(frozenset(values))
    return CronSpec(text, *sets)


@dataclass(frozen=True)
class ScheduleEntry:
    """One entry: a mission file, when it runs (``at`` or on demand), its parameters.

    ``parameter_locations`` is where each given parameter's value is written in the
    schedule file.
    """

    mission: str
    at: CronSpec | None
    on_demand: bool
    parameters: dict[str, Any] = field(default_factory=dict)
    line: int = 0
    parameter_locations: dict[str, SourceLocation] = field(default_factory=dict,
                                                           compare=False, repr=False)


@dataclass(frozen=True)
class Schedule:
    """A loaded schedule."""

    name: str
    description: str
    entries: tuple[ScheduleEntry, ...]
    path: str


def is_schedule(path: str | Path) -> bool:
    """Whether the YAML file at ``path`` is a schedule (it has a top-level ``entries:``)."""
    try:
        data = Path(path).read_bytes()
    except OSError:
        return False
    return re.search(rb"^entries\s*:", data, re.MULTILINE) is not None


def _load(path: Path, registry: BehaviourRegistry, errors: list[ConfigError]) -> Schedule | None:
    loader = _FileLoader(registry, errors)
    shown = str(path)
    try:
        root = read_yaml_file(path, shown=shown)
    except OSError as exc:
        errors.append(ConfigError(f"cannot read schedule: {exc.strerror}", path=shown))
        return None
    except ConfigError as exc:
        errors.append(exc)
        return None
    if root is None:  # tags were refused when composing (executive.yamlfile)
        errors.append(ConfigError("schedule file is empty", path=shown, line=1, column=1))
        return None
    top = loader.mapping(shown, root, "a schedule file")
    for key, (k_node, _) in top.items():
        if key not in ("name", "description", "entries"):
            loader.err(shown, k_node, f"unknown schedule key {key!r}; known: name, "
                       "description, entries")
    name = loader._top_string(shown, root, top, "name", required=True)
    description = loader._top_string(shown, root, top, "description", required=False) or ""
    entries: list[ScheduleEntry] = []
    if "entries" not in top or not isinstance(top["entries"][1], SequenceNode):
        loader.err(shown, top["entries"][1] if "entries" in top else root,
                   "schedule needs 'entries:', a list")
        return None
    for item in top["entries"][1].value:
        keys = loader.mapping(shown, item, "a schedule entry")
        if not keys:
            continue
        for key, (k_node, _) in keys.items():
            if key not in ("mission", "at", "on_demand", "parameters"):
                loader.err(shown, k_node, f"unknown entry key {key!r}; known: mission, at, "
                           "on_demand, parameters")
        if "mission" not in keys:
            loader.err(shown, item, "schedule entry has no 'mission:'")
            continue
        target_node = keys["mission"][1]
        target = loader.plain(target_node)
        full = (path.parent / str(target)).resolve()
        if not isinstance(target, str) or not is_file(full):
            loader.err(shown, target_node, f"mission file {target!r} does not exist")
            continue
        before = len(errors)
        mission = loader.load(full, shown=os.path.normpath(Path(shown).parent / target))
        if mission is None or len(errors) > before:
            continue
        at = None
        on_demand = False
        if "on_demand" in keys:
            on_demand = loader.plain(keys["on_demand"][1])
            if not isinstance(on_demand, bool):
                loader.err(shown, keys["on_demand"][1], "on_demand must be true or false, "
                           f"got {on_demand!r}")
                continue
        if "at" in keys:
            try:
                at = parse_cron(str(loader.plain(keys["at"][1])))
            except ValueError as exc:
                loader.err(shown, keys["at"][1], str(exc))
                continue
        if (at is None) == (not on_demand):
            loader.err(shown, item, "schedule entry needs either 'at:' (cron) or "
                       "'on_demand: true'")
            continue
        params: dict[str, Any] = {}
        where: dict[str, SourceLocation] = {}
        if "parameters" in keys:
            given = keys["parameters"][1]
            if isinstance(given, MappingNode):
                for pname, (k_node, v_node) in loader.mapping(shown, given, "parameters").items():
                    decl = mission.parameters.get(pname)
                    if decl is None:
                        loader.err(shown, k_node, f"mission {mission.name!r} has no parameter "
                                   f"{pname!r}")
                        continue
                    value = loader.plain(v_node)
                    why = check_value(value, PARAMETER_TYPES[decl.type])
                    if why is not None:
                        loader.err(shown, v_node, f"parameter {pname!r}: {why}")
                        continue
                    params[pname] = value
                    where[pname] = SourceLocation(shown, v_node.start_mark.line + 1,
                                                  v_node.start_mark.column + 1)
            elif not (isinstance(given, ScalarNode) and loader.plain(given) is None):
                loader.err(shown, given, "entry parameters must be a mapping")
        entries.append(ScheduleEntry(str(target), at, on_demand, params,
                                     item.start_mark.line + 1, where))
    if name is None:
        return None
    return Schedule(name, description, tuple(entries), shown)


def check_schedule(path: str | Path, *, registry: BehaviourRegistry | None = None
                   ) -> list[ConfigError]:
    """Every problem of the schedule at ``path`` (and of the missions it names)."""
    errors: list[ConfigError] = []
    _load(Path(path), registry or BehaviourRegistry.from_catalog(), errors)
    return unique_errors(errors)


def load_schedule(path: str | Path, *, registry: BehaviourRegistry | None = None) -> Schedule:
    """Load a schedule; ConfigErrors listing every problem."""
    errors: list[ConfigError] = []
    schedule = _load(Path(path), registry or BehaviourRegistry.from_catalog(), errors)
    if errors or schedule is None:
        raise ConfigErrors(errors or [ConfigError("invalid schedule", path=str(path))])
    return schedule

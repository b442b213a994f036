"""Builds the pluggy plugin manager and the catalog of named plugin classes.

Plugins are found through the entry-point group ``ariadne`` (built-in plugins included: they
are listed in Ariadne's own ``pyproject.toml`` exactly like a third party's). Each
``register_*`` hook result is collected into a registry per kind that rejects a name claimed
twice, naming both distributions.
"""

from __future__ import annotations

import importlib
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from importlib.metadata import entry_points
from types import ModuleType
from typing import Any, TypeVar

import pluggy
import structlog

from executive import hookspecs, interfaces
from executive.errors import PluginError

log = structlog.get_logger()

ENTRY_POINT_GROUP = "ariadne"
UNKNOWN_DISTRIBUTION = "<not installed>"

T = TypeVar("T")


@dataclass(frozen=True)
class PluginKind:
    """One kind of plugin: its registration hook, base class and architecture layer."""

    kind: str
    hook: str
    base: type
    layer: str


KINDS: tuple[PluginKind, ...] = (
    PluginKind("sensor", "register_sensors", interfaces.Sensor, "I"),
    PluginKind(
        "feature_extractor", "register_feature_extractors", interfaces.FeatureExtractor, "II"
    ),
    PluginKind("matcher", "register_matchers", interfaces.Matcher, "III"),
    PluginKind("job_scheduler", "register_job_schedulers", interfaces.JobScheduler, "IV"),
    PluginKind("route_planner", "register_route_planners", interfaces.RoutePlanner, "IV"),
    PluginKind("local_planner", "register_local_planners", interfaces.LocalPlanner, "IV"),
    PluginKind("exporter", "register_exporters", interfaces.Exporter, "V"),
    PluginKind("behaviour", "register_behaviours", interfaces.BehaviourType, "executive"),
    PluginKind("drive", "register_drives", interfaces.Drive, "executive"),
    PluginKind("device", "register_devices", interfaces.Device, "executive"),
    PluginKind(
        "world_component", "register_world_components", interfaces.WorldComponent, "simulation"
    ),
    PluginKind("benchmark", "register_benchmarks", interfaces.Benchmark, "tools"),
)
KINDS_BY_NAME = {k.kind: k for k in KINDS}


@dataclass(frozen=True)
class PluginEntry:
    """A registered plugin class with where it came from."""

    layer: str
    kind: str
    name: str
    distribution: str
    module: str
    cls: type

    def as_json(self) -> dict[str, str]:
        """The entry as listed by ``ariadne plugins --json``."""
        return {
            "layer": self.layer,
            "kind": self.kind,
            "name": self.name,
            "distribution": self.distribution,
            "module": self.module,
        }


class Registry:
    """Named plugin classes of one kind; a second claim of a name is an error."""

    def __init__(self, kind: PluginKind) -> None:
        self.kind = kind
        self._entries: dict[str, PluginEntry] = {}

    def add(self, entry: PluginEntry) -> None:
        """Add ``entry``; raise PluginError if its name is taken or its class is wrong."""
        if not (isinstance(entry.cls, type) and issubclass(entry.cls, self.kind.base)):
            raise PluginError(
                f"{entry.distribution} ({entry.module}) returned {entry.cls!r} from "
                f"{self.kind.hook}, which is not a {self.kind.base.__name__} subclass"
            )
        if not entry.name or not entry.name.replace("_", "").replace("-", "").isalnum():
            raise PluginError(
                f"{entry.distribution} ({entry.module}) registers {entry.cls.__name__} "
                f"with an invalid {self.kind.kind} name {entry.name!r}"
            )
        old = self._entries.get(entry.name)
        if old is not None and old.cls is not entry.cls:
            raise PluginError(
                f"{self.kind.kind} name {entry.name!r} is claimed by both "
                f"{old.distribution} ({old.module}) and {entry.distribution} ({entry.module})"
            )
        self._entries[entry.name] = entry

    def get(self, name: str) -> type:
        """Return the class registered as ``name``; PluginError lists the known names."""
        try:
            return self._entries[name].cls
        except KeyError:
            known = ", ".join(sorted(self._entries)) or "none"
            raise PluginError(f"unknown {self.kind.kind} {name!r}; known: {known}") from None

    def names(self) -> list[str]:
        """Registered names, sorted."""
        return sorted(self._entries)

    def entries(self) -> list[PluginEntry]:
        """Registered entries, sorted by name."""
        return [self._entries[n] for n in self.names()]

    def __contains__(self, name: object) -> bool:
        return name in self._entries


class PluginCatalog:
    """All registries, built from one plugin manager."""

    def __init__(self, manager: pluggy.PluginManager, distributions: dict[str, str]) -> None:
        self.manager = manager
        self.registries = {k.kind: Registry(k) for k in KINDS}
        for kind in KINDS:
            hook = getattr(manager.hook, kind.hook)
            for impl in hook.get_hookimpls():
                dist = distributions.get(impl.plugin_name, UNKNOWN_DISTRIBUTION)
                module = getattr(impl.plugin, "__name__", impl.plugin_name)
                classes = impl.function() or []
                for cls in classes:
                    name = getattr(cls, "name", "")
                    self.registries[kind.kind].add(
                        PluginEntry(kind.layer, kind.kind, name, dist, module, cls)
                    )

    def registry(self, kind: str) -> Registry:
        """The registry of ``kind`` (a :data:`KINDS` name such as ``"sensor"``)."""
        return self.registries[kind]

    def get(self, kind: str, name: str) -> type:
        """The class registered under ``name`` for ``kind``."""
        return self.registries[kind].get(name)

    def entries(self) -> Iterator[PluginEntry]:
        """Every registered plugin class, by layer order then name."""
        for kind in KINDS:
            yield from self.registries[kind.kind].entries()


def build_plugin_manager(
    extra_plugins: Iterable[tuple[str, Any]] = (),
    *,
    load_entry_points: bool = True,
) -> tuple[pluggy.PluginManager, dict[str, str]]:
    """Create the manager, load the ``ariadne`` entry points and ``extra_plugins``.

    Returns the manager and a map from plugin name to distribution name. Raises PluginError
    when an entry point cannot be imported, when two distributions claim one plugin name,
    or when a plugin implements a hook that does not exist (``check_pending``).
    """
    manager = pluggy.PluginManager(hookspecs.PROJECT)
    manager.add_hookspecs(hookspecs)
    distributions: dict[str, str] = {}
    modules: dict[str, str] = {}
    if load_entry_points:
        for ep in entry_points(group=ENTRY_POINT_GROUP):
            dist = ep.dist.name if ep.dist is not None else UNKNOWN_DISTRIBUTION
            if ep.name in distributions:
                if modules[ep.name] == ep.value:
                    continue  # the same distribution seen twice on sys.path
                raise PluginError(
                    f"plugin {ep.name!r} is claimed by both {distributions[ep.name]} "
                    f"({modules[ep.name]}) and {dist} ({ep.value})"
                )
            try:
                plugin = ep.load()
            except Exception as exc:  # an import error in a third-party plugin
                raise PluginError(
                    f"cannot load plugin {ep.name!r} ({ep.value}) of {dist}: "
                    f"{type(exc).__name__}: {exc}"
                ) from exc
            _register(manager, plugin, ep.name, dist)
            distributions[ep.name] = dist
            modules[ep.name] = ep.value
    for name, plugin in extra_plugins:
        if isinstance(plugin, str):
            plugin = importlib.import_module(plugin)
        _register(manager, plugin, name, UNKNOWN_DISTRIBUTION)
        distributions[name] = UNKNOWN_DISTRIBUTION
    try:
        manager.check_pending()
    except pluggy.PluginValidationError as exc:
        raise PluginError(f"plugin {exc.plugin!r} implements an unknown hook: {exc}") from exc
    return manager, distributions


def _register(
    manager: pluggy.PluginManager, plugin: ModuleType | Any, name: str, dist: str
) -> None:
    try:
        manager.register(plugin, name=name)
    except pluggy.PluginValidationError as exc:
        raise PluginError(f"plugin {name!r} of {dist} is invalid: {exc}") from exc
    except ValueError as exc:
        raise PluginError(f"plugin {name!r} of {dist} cannot be registered: {exc}") from exc
    log.debug("plugin_registered", layer="executive", plugin=name, distribution=dist)


_catalog: PluginCatalog | None = None


def load_catalog(*, refresh: bool = False) -> PluginCatalog:
    """Return the process-wide catalog of installed plugins, building it on first use."""
    global _catalog
    if _catalog is None or refresh:
        manager, distributions = build_plugin_manager()
        _catalog = PluginCatalog(manager, distributions)
    return _catalog


def make_catalog(
    extra_plugins: Iterable[tuple[str, Any]] = (), *, load_entry_points: bool = True
) -> PluginCatalog:
    """Build a fresh catalog (tests, embedding) with optional extra plugins."""
    manager, distributions = build_plugin_manager(
        extra_plugins, load_entry_points=load_entry_points
    )
    return PluginCatalog(manager, distributions)


def create(kind: str, name: str, /, **options: Any) -> Any:
    """Instantiate the plugin ``name`` of ``kind`` from the installed catalog."""
    return load_catalog().get(kind, name)(**options)

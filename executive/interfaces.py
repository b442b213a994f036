"""Base classes of the plugin kinds.

A plugin adds classes derived from these; the registries accept only subclasses of the base
of their kind, each carrying a unique snake-case ``name``. The methods here are the whole
contract between the executive and a plugin of that kind.
"""

from __future__ import annotations

import abc
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar

from executive.datatypes import (
    Features,
    Job,
    MotionCommand,
    PoseCorrection,
    ProcessedScan,
    Route,
    Scan,
    SensorMetadata,
)

if TYPE_CHECKING:
    from executive.spatialdb.model import Building


class Plugin:
    """Common root: every plugin class has a registered ``name`` and a one-line summary.

    The summary is the first line of the class docstring unless ``summary`` is set.
    """

    name: ClassVar[str] = ""
    summary: ClassVar[str] = ""

    @classmethod
    def describe(cls) -> str:
        """One-line description: ``summary`` or the first docstring line."""
        if cls.summary:
            return cls.summary
        doc = (cls.__doc__ or "").strip()
        return doc.splitlines()[0] if doc else ""


# --------------------------------------------------------------------------- layer I


class Sensor(Plugin, abc.ABC):
    """Layer I source of scans: a real scanner, a simulated laser or a log replay.

    Lifecycle: construct with keyword options, :meth:`open`, iterate :meth:`scans`,
    :meth:`close` (or use it as a context manager). A sensor that stops delivering raises
    :class:`executive.errors.SensorError` from :meth:`scans` after its timeout.
    """

    @property
    @abc.abstractmethod
    def metadata(self) -> SensorMetadata:
        """Field of view, angular resolution, max range, rate, units."""

    @abc.abstractmethod
    def open(self) -> None:
        """Acquire the device, file or world; idempotent."""

    @abc.abstractmethod
    def close(self) -> None:
        """Release what :meth:`open` acquired; idempotent."""

    @abc.abstractmethod
    def scans(self) -> Iterator[Scan]:
        """Yield scans as they arrive."""

    def __enter__(self) -> Sensor:
        self.open()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


# --------------------------------------------------------------------------- layer II


class FeatureExtractor(Plugin, abc.ABC):
    """Layer II: turns a data-layer scan into corridor features."""

    @abc.abstractmethod
    def extract(self, scan: ProcessedScan, *, previous: Features | None = None) -> Features:
        """Return the features of ``scan``; ``previous`` is the last result on this stream.

        Never raises for a valid scan: degenerate input gives ``Features(corridor=False,
        reason=...)``.
        """


# --------------------------------------------------------------------------- layer III


class Matcher(Plugin, abc.ABC):
    """Layer III: compares observed features with what the world model expects."""

    @abc.abstractmethod
    def match(self, observed: Sequence[Features], expected: Features) -> PoseCorrection:
        """Return the matches, contradictions and the pose correction they imply."""


# --------------------------------------------------------------------------- layer IV


class JobScheduler(Plugin, abc.ABC):
    """Layer IV, top level: assigns pickup-and-delivery jobs to robots."""

    @abc.abstractmethod
    def schedule(self, jobs: Sequence[Job], robots: Sequence[Any], *, context: Any) -> Any:
        """Return an assignment of jobs to robots with unassigned jobs and their reasons."""


class RoutePlanner(Plugin, abc.ABC):
    """Layer IV, middle level: finds a route over the corridor graph."""

    @abc.abstractmethod
    def plan(self, topology: Any, start: Any, goal: Any) -> Route:
        """Return a route from ``start`` to ``goal``; raise PlanningError if none exists."""


class LocalPlanner(Plugin, abc.ABC):
    """Layer IV, lowest level: the actions and codes along each corridor of a route."""

    @abc.abstractmethod
    def actions(self, building: Building, route: Route) -> Route:
        """Return ``route`` with its per-corridor action list filled in."""


# --------------------------------------------------------------------------- layer V


class Exporter(Plugin, abc.ABC):
    """Layer V: writes a representation of a building (and optionally robot paths).

    ``name`` is the format name used on the command line (``--format NAME``). Exports never
    contain door or elevator codes.
    """

    suffix: ClassVar[str] = ""

    @abc.abstractmethod
    def export(
        self, building: Building, out_dir: Path, *, overlays: Mapping[str, Any] | None = None
    ) -> list[Path]:
        """Write the export into ``out_dir`` (created if missing); return the files written.

        ``overlays`` may carry extra layers to draw (robot paths, incidents) by key.
        """


# --------------------------------------------------------------------------- executive


class BehaviourType(Plugin):
    """A mission leaf behaviour type: declares its parameters and builds a py_trees node.

    The mission loader defines the concrete protocol (parameters dataclass, ``build``).
    """


class Drive(Plugin, abc.ABC):
    """Where motion commands go: a simulated base, a serial motor controller."""

    @abc.abstractmethod
    def send(self, command: MotionCommand) -> None:
        """Apply ``command`` (non-blocking)."""


class Device(Plugin, abc.ABC):
    """A building device: an automatic door, an elevator, a charging station."""

    kind: ClassVar[str] = ""  # "door", "elevator" or "charger"


class WorldComponent(Plugin, abc.ABC):
    """A part of the simulated world (people, batteries, the clock's listeners)."""

    @abc.abstractmethod
    def step(self, now_s: float, dt_s: float) -> None:
        """Advance the component to ``now_s``."""


class Benchmark(Plugin, abc.ABC):
    """A benchmark run by ``ariadne bench NAME``; prints and returns named figures."""

    @abc.abstractmethod
    def run(self, *, quick: bool = False) -> dict[str, float]:
        """Measure the real code path and return ``{figure_key: number}``.

        ``quick`` makes a smaller run for smoke tests; the figures are then not the
        reported ones.
        """

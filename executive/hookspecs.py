"""Every extension point of Ariadne, declared with pluggy.

This module is the plugin manual. A plugin is a module (or object) with functions marked
``@hookimpl`` whose names match the specifications below; it is found through the
entry-point group ``ariadne``::

    # pyproject.toml of a third-party package
    [project.entry-points.ariadne]
    acme_lidar = "acme_lidar.plugin"

    # acme_lidar/plugin.py
    from executive.hookspecs import hookimpl

    @hookimpl
    def register_sensors():
        return [AcmeLidarSensor]

Every ``register_<plural>`` hook is called once, when the plugin catalog is built (the first
time a command needs plugins), with no arguments, and returns a list of classes derived from
the base class of that kind (:mod:`executive.interfaces`). Each class carries a unique
snake-case ``name``; the catalog rejects a name claimed twice, naming both distributions.
Selection is by name (in YAML or on the command line), never by registration order. Hooks
are called with keyword arguments; a specification grows by gaining arguments, never by
renaming.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import pluggy

if TYPE_CHECKING:
    from executive.interfaces import (
        BehaviourType,
        Benchmark,
        Device,
        Drive,
        Exporter,
        FeatureExtractor,
        JobScheduler,
        LocalPlanner,
        Matcher,
        RoutePlanner,
        Sensor,
        WorldComponent,
    )

PROJECT = "ariadne"

hookspec = pluggy.HookspecMarker(PROJECT)
hookimpl = pluggy.HookimplMarker(PROJECT)


# =========================================================================== layer I: data


@hookspec
def register_sensors() -> list[type[Sensor]]:
    """Register layer I sensor classes (scanners, simulated lasers, log replays).

    Returns a list of :class:`executive.interfaces.Sensor` subclasses. Called once when the
    catalog is built. Implement it to add a scanner protocol (for example the Schmersal
    LSS 300) without touching the executive.

    Example::

        @hookimpl
        def register_sensors():
            return [SickLmsSensor]
    """


# ======================================================================= layer II: features


@hookspec
def register_feature_extractors() -> list[type[FeatureExtractor]]:
    """Register layer II feature extractor classes (ROCO, line extraction, ...).

    Returns a list of :class:`executive.interfaces.FeatureExtractor` subclasses. Called
    once when the catalog is built; several extractors may run in one cycle.

    Example::

        @hookimpl
        def register_feature_extractors():
            return [RocoExtractor]
    """


# ======================================================================= layer III: fusion


@hookspec
def register_matchers() -> list[type[Matcher]]:
    """Register layer III matcher classes (features against the world model).

    Returns a list of :class:`executive.interfaces.Matcher` subclasses. Called once when
    the catalog is built.

    Example::

        @hookimpl
        def register_matchers():
            return [FuzzyMatcher]
    """


# ==================================================================== layer IV: reasoning


@hookspec
def register_job_schedulers() -> list[type[JobScheduler]]:
    """Register job scheduler classes (pickup and delivery with time windows).

    Returns a list of :class:`executive.interfaces.JobScheduler` subclasses, selected by
    ``--scheduler NAME``. Called once when the catalog is built.

    Example::

        @hookimpl
        def register_job_schedulers():
            return [ShortestRemainScheduler]
    """


@hookspec
def register_route_planners() -> list[type[RoutePlanner]]:
    """Register route planner classes (graph search over the corridor topology).

    Returns a list of :class:`executive.interfaces.RoutePlanner` subclasses. Called once
    when the catalog is built.

    Example::

        @hookimpl
        def register_route_planners():
            return [BreadthFirstRoutePlanner, TimeWeightedRoutePlanner]
    """


@hookspec
def register_local_planners() -> list[type[LocalPlanner]]:
    """Register local planner classes (actions and codes along each corridor).

    Returns a list of :class:`executive.interfaces.LocalPlanner` subclasses. Called once
    when the catalog is built.

    Example::

        @hookimpl
        def register_local_planners():
            return [CorridorLocalPlanner]
    """


# ================================================================= layer V: visualization


@hookspec
def register_exporters() -> list[type[Exporter]]:
    """Register exporter / visualizer classes (gnuplot, SVG, PNG, VRML97, ...).

    Returns a list of :class:`executive.interfaces.Exporter` subclasses; each ``name`` is a
    format accepted by ``ariadne building export --format NAME``. Called once when the
    catalog is built. Exporters must never write a door or elevator code.

    Example::

        @hookimpl
        def register_exporters():
            return [GnuplotExporter]
    """


# ============================================================================ executive


@hookspec
def register_behaviours() -> list[type[BehaviourType]]:
    """Register mission leaf behaviour types usable as ``type:`` in mission YAML.

    Returns a list of :class:`executive.interfaces.BehaviourType` subclasses. Called once
    when the catalog is built; a plugin adds a behaviour without core edits.

    Example::

        @hookimpl
        def register_behaviours():
            return [WaterPlantsAction]
    """


@hookspec
def register_drives() -> list[type[Drive]]:
    """Register drives: where motion commands go (simulated base, serial motor controller).

    Returns a list of :class:`executive.interfaces.Drive` subclasses. Called once when the
    catalog is built.

    Example::

        @hookimpl
        def register_drives():
            return [SimulatedDiffDrive]
    """


@hookspec
def register_devices() -> list[type[Device]]:
    """Register building devices: automatic doors, elevators, charging stations.

    Returns a list of :class:`executive.interfaces.Device` subclasses, simulated or on the
    network. Called once when the catalog is built.

    Example::

        @hookimpl
        def register_devices():
            return [MqttDoorController]
    """


@hookspec
def register_world_components() -> list[type[WorldComponent]]:
    """Register simulated world components (people, elevators in simulation, batteries).

    Returns a list of :class:`executive.interfaces.WorldComponent` subclasses. Called once
    when the catalog is built.

    Example::

        @hookimpl
        def register_world_components():
            return [WalkingPeople]
    """


@hookspec
def register_benchmarks() -> list[type[Benchmark]]:
    """Register benchmarks run by ``ariadne bench NAME``.

    Returns a list of :class:`executive.interfaces.Benchmark` subclasses whose ``name`` is
    the benchmark name. Called once when the catalog is built.

    Example::

        @hookimpl
        def register_benchmarks():
            return [BuildingBenchmark]
    """

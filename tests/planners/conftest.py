"""Fixtures for layer IV tests: robobench, its topology and a planning context."""

from __future__ import annotations

import logging
from pathlib import Path

import pytest
import structlog

from executive.jobs import PlanningContext
from executive.spatialdb import Building, Topology, load_building
from executive.traveltime import TravelGraph

ROOT = Path(__file__).resolve().parents[2]
JOBS = ROOT / "tests" / "data" / "jobs"


@pytest.fixture(autouse=True, scope="session")
def _quiet_logs() -> None:
    structlog.configure(wrapper_class=structlog.make_filtering_bound_logger(logging.WARNING))


@pytest.fixture(scope="session")
def robobench() -> Building:
    """The shipped robobench building with its persons table."""
    return load_building(ROOT / "buildings" / "robobench", check=False)


@pytest.fixture(scope="session")
def topology(robobench: Building) -> Topology:
    """Robobench's corridor graph."""
    return Topology.from_building(robobench)


@pytest.fixture(scope="session")
def context(robobench: Building, topology: Topology) -> PlanningContext:
    """A planning context on robobench."""
    return PlanningContext(robobench, TravelGraph(topology))

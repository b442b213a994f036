"""Shared paths and fixtures of the spatial-database tests."""

from __future__ import annotations

from pathlib import Path

import pytest

from executive.spatialdb import Building, load_building

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT / "tests" / "data" / "buildings"
BAD = DATA / "bad"
FIG3 = DATA / "fig3.sdb"
ROBOBENCH = ROOT / "buildings" / "robobench"
TINY = ROOT / "buildings" / "tiny"


@pytest.fixture(scope="session")
def robobench() -> Building:
    """The shipped ROBO-BENCH, loaded and checked."""
    return load_building(ROBOBENCH)


@pytest.fixture(scope="session")
def tiny() -> Building:
    """The shipped tiny building, loaded and checked."""
    return load_building(TINY)

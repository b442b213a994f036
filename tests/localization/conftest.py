"""Fixtures of the layer III tests: robobench and its virtual sensor."""

from __future__ import annotations

from pathlib import Path

import pytest

from executive.localization.virtual_sensor import VirtualSensor
from executive.spatialdb import Building, load_building

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def robobench() -> Building:
    """The shipped robobench building."""
    return load_building(ROOT / "buildings" / "robobench")


@pytest.fixture(scope="session")
def vs(robobench: Building) -> VirtualSensor:
    """A virtual sensor over robobench (tables cached across tests)."""
    return VirtualSensor(robobench)

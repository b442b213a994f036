"""Fixtures of the data-layer tests: fixture paths, log capture, the shared laser logs."""

from __future__ import annotations

import io
from pathlib import Path

import pytest

from executive.logs import configure_logging

HERE = Path(__file__).resolve()
DATA = HERE.parents[1] / "data"
LASER_DIR = HERE.parents[2].parent / "shared" / "data" / "laser"


@pytest.fixture(autouse=True)
def _quiet_logs() -> None:
    """Keep structlog output off stdout so CLI JSON stays parseable."""
    configure_logging(level="warning", stream=io.StringIO())


@pytest.fixture
def laser_dir() -> Path:
    """The shared real laser logs; skip with a clear message when absent."""
    if not LASER_DIR.is_dir():
        pytest.skip(f"shared laser logs not found at {LASER_DIR}")
    return LASER_DIR

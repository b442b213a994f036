"""Shared fixtures: the repository paths, the shared data folder, running the CLI."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import settings

# No deadline on property tests: speed is measured by the benchmarks, not by tests, and a
# first example that loads numba or compiles a kernel on a busy 2-core machine took more
# than hypothesis's 200 ms and failed a test of something else.
settings.register_profile("ariadne", deadline=None)
settings.load_profile("ariadne")

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data"
SHARED = ROOT.parent / "shared"
BUILDINGS = ROOT / "buildings"


def run_ariadne(
    *args: str, env: dict[str, str] | None = None, cwd: Path | None = None, timeout: float = 120
) -> subprocess.CompletedProcess[str]:
    """Run ``ariadne ARGS`` in a subprocess (the real entry point) and capture its output."""
    full_env = dict(os.environ)
    full_env.update(env or {})
    return subprocess.run(
        [sys.executable, "-m", "executive", *args],
        capture_output=True,
        text=True,
        env=full_env,
        cwd=cwd or ROOT,
        timeout=timeout,
    )


@pytest.fixture
def shared_dir() -> Path:
    """The read-only ``shared`` folder beside the checkout; skip when absent."""
    if not SHARED.is_dir():
        pytest.skip(f"shared data folder {SHARED} is absent")
    return SHARED


@pytest.fixture(autouse=True)
def _test_logging():
    """Every test starts with all log levels on stderr (never stdout, where JSON goes).

    An in-process CLI run reconfigures structlog; this undoes it for the next test.
    """
    from executive.logs import close_logging, configure_logging

    configure_logging(level="debug")
    yield
    close_logging()

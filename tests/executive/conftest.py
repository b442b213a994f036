"""Fixtures for the executive tests (shared with the mission tests)."""

from __future__ import annotations

from tests.missions.conftest import registry  # noqa: F401  (the fixture)

"""Layer III stand-in: the dead-reckoning matcher, which trusts odometry and corrects nothing.

Until the fuzzy matcher lands, the executive runs this one behind the same ``Matcher`` hook,
so layer III's slot in the cycle (and its blackboard key) exists from the start.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import ClassVar

from executive.datatypes import Features, PoseCorrection
from executive.hookspecs import hookimpl
from executive.interfaces import Matcher


class DeadReckoningMatcher(Matcher):
    """Dead reckoning passed through: no matches, no contradictions, no pose correction."""

    name: ClassVar[str] = "dead_reckoning"

    def match(self, observed: Sequence[Features], expected: Features) -> PoseCorrection:
        """An empty correction with zero confidence, whatever was observed."""
        return PoseCorrection()


@hookimpl
def register_matchers() -> list[type[Matcher]]:
    """The dead-reckoning matcher."""
    return [DeadReckoningMatcher]

"""Turning at corridor junctions: out of a side corridor into a crossing one, no wall touched.

Corridor 3 (east-west, floor 0) ends in the side wall of corridor 4 (north-south): a
T-junction. A robot keeping right in corridor 3 arrives 0.5 m off the inner corner of a
right turn; turning there swung its body into the corner (seen on the default day).
"""

from __future__ import annotations

import math

import pytest

from executive.datatypes import Pose
from tests.simulation.test_traffic import drive_robots
from tests.simulation.test_world import building  # noqa: F401


@pytest.mark.parametrize(("start", "goal"), [
    ("C1-T15", "C3-T13"),  # east along corridor 3, right turn: south down corridor 4
    ("C1-T15", "C3-T18"),  # east along corridor 3, left turn: north up corridor 4
    # on the keep-right line (0.5 m off the right wall), 1.5 m and 0.3 m before the end of
    # corridor 3: turning right from there used to cut the corner
    (Pose(25.5, -11.48, 0.0, 0), "C3-T14"),
    (Pose(26.7, -11.48, 0.0, 0), "C3-T13"),
])
def test_a_robot_turns_out_of_a_side_corridor_without_touching_the_corner(
        building, executive_catalog, start, goal) -> None:  # type: ignore[no-untyped-def]  # noqa: F811
    seen: set[int] = set()

    def watch(agents):  # type: ignore[no-untyped-def]  # noqa: ANN001, ANN202
        corridor = agents[0].context.state.corridor
        if corridor is not None:
            seen.add(corridor)

    outcomes = drive_robots(building, executive_catalog, (start,), (goal,), yaws=(0.0,),
                            on_step=watch, seconds=120.0)
    assert outcomes == {"r1": "delivered"}, outcomes  # and no collision (drive_robots)
    assert {3, 4} <= seen


def test_a_robot_turns_into_a_side_corridor_without_touching_the_corner(
        building, executive_catalog) -> None:  # type: ignore[no-untyped-def]  # noqa: F811
    """The other way: down corridor 4 and right, into corridor 3."""
    outcomes = drive_robots(building, executive_catalog, ("C3-T13",), ("C1-T16",),
                            yaws=(-math.pi / 2.0,), seconds=120.0)
    assert outcomes == {"r1": "delivered"}, outcomes

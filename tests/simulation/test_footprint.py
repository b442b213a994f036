"""The robot's body against the walls: the footprint test and the stalled base."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from executive.datatypes import MotionCommand, Pose
from executive.simclock import SimClock
from executive.simulation.world import BODY_LENGTH_M, BODY_WIDTH_M, footprint_depth
from tests.simulation.test_world import DT, building, make_world, run  # noqa: F401

coord = st.floats(-3.0, 3.0, allow_nan=False)


def _inside_by_sampling(segment: np.ndarray, pose: Pose) -> bool:
    """Whether a dense sampling of the segment has a point inside the body rectangle."""
    t = np.linspace(0.0, 1.0, 4001)
    x = segment[0] + t * (segment[2] - segment[0]) - pose.x_m
    y = segment[1] + t * (segment[3] - segment[1]) - pose.y_m
    c, s = math.cos(pose.yaw_rad), math.sin(pose.yaw_rad)
    u, v = x * c + y * s, -x * s + y * c
    inside = (np.abs(u) < BODY_LENGTH_M / 2 - 1e-3) & (np.abs(v) < BODY_WIDTH_M / 2 - 1e-3)
    return bool(inside.any())


@settings(max_examples=300, deadline=None)
@given(coord, coord, coord, coord, coord, coord, st.floats(-math.pi, math.pi))
def test_depth_is_positive_exactly_when_the_segment_enters_the_body(
        x0: float, y0: float, x1: float, y1: float, px: float, py: float, yaw: float) -> None:
    segment = np.array([x0, y0, x1, y1])
    pose = Pose(px, py, yaw, 0)
    depth = footprint_depth(segment[None, :], pose)
    if _inside_by_sampling(segment, pose):
        assert depth > 0.0
    if depth > 2e-3:  # clearly inside: the sampling sees it too
        assert _inside_by_sampling(segment, pose)
    assert depth <= BODY_WIDTH_M / 2 + 1e-9


@settings(max_examples=100, deadline=None)
@given(coord, coord, coord, coord, st.floats(-math.pi, math.pi), coord, coord)
def test_depth_does_not_depend_on_where_the_room_is(x0: float, y0: float, x1: float, y1: float,
                                                    turn: float, dx: float, dy: float) -> None:
    pose = Pose(0.1, -0.2, 0.3, 0)
    segment = np.array([[x0, y0, x1, y1]])
    c, s = math.cos(turn), math.sin(turn)

    def move(x: float, y: float) -> tuple[float, float]:
        return x * c - y * s + dx, x * s + y * c + dy

    a, b = move(x0, y0), move(x1, y1)
    p = move(pose.x_m, pose.y_m)
    moved = footprint_depth(np.array([[*a, *b]]), Pose(p[0], p[1], pose.yaw_rad + turn, 0))
    assert moved == pytest.approx(footprint_depth(segment, pose), abs=1e-9)


def test_a_wall_through_the_middle_is_half_the_width_deep() -> None:
    wall = np.array([[-5.0, 0.0, 5.0, 0.0]])
    assert footprint_depth(wall, Pose(0.0, 0.0, 0.0, 0)) == pytest.approx(BODY_WIDTH_M / 2)
    assert footprint_depth(wall, Pose(0.0, 0.31, 0.0, 0)) == 0.0
    assert footprint_depth(wall, Pose(0.0, 0.25, 0.0, 0)) == pytest.approx(0.05)
    assert footprint_depth(np.zeros((0, 4)), Pose()) == 0.0


def test_the_base_stalls_at_the_wall_and_the_encoders_stop(building, sim_catalog) -> None:  # type: ignore[no-untyped-def]  # noqa: F811
    world = make_world(building, sim_catalog, people=0)
    robot = world.robots["r1"]
    c = building.corridor(0)
    x, y = c.to_global(2.0, 0.0)
    robot.drive.place(Pose(x, y, c.orientation_rad - math.pi / 2, 0))
    robot.drive.send(MotionCommand(0.5, 0.0))  # straight into the right wall
    clock = SimClock()
    run(world, clock, 4.0)
    assert robot.in_contact and robot.collisions == 1
    walls = world._walls[0]
    assert footprint_depth(walls, robot.pose) == 0.0  # the body never entered the wall
    odometry, distance = robot.drive.odometry, robot.drive.distance_m
    run(world, clock, 2.0)  # pushing on: nothing moves, the encoders do not count
    assert robot.drive.odometry == odometry and robot.drive.distance_m == distance
    robot.drive.send(MotionCommand(-0.2, 0.0))  # backing out is allowed
    run(world, clock, 1.0)
    assert robot.drive.distance_m > distance and not robot.in_contact


def test_a_robot_does_not_drive_through_another(building, sim_catalog) -> None:  # type: ignore[no-untyped-def]  # noqa: F811
    """Robots' bodies are walls to each other: a robot driving into a standing one stalls
    at the contact, its bumper pressed, and the contact is counted."""
    from executive.simulation.world import World, body_segments

    robots = {"r1": (Pose(-0.0, -14.0, -math.pi / 2.0, 0), 1.0),
              "r2": (Pose(0.0, -15.5, math.pi / 2.0, 0), 1.0)}  # facing, 1.5 m apart
    world = World(building=building, robots=robots, seed=1, catalog=sim_catalog,
                  people_per_floor=0)
    world.robots["r1"].drive.send(MotionCommand(0.3, 0.0))  # straight at r2
    run(world, SimClock(), 6.0)
    r1, r2 = world.robots["r1"], world.robots["r2"]
    assert r1.collisions == 1 and r1.in_contact
    assert footprint_depth(body_segments(r2.drive.pose), r1.drive.pose) < 0.05
    assert abs(r1.drive.pose.y_m - r2.drive.pose.y_m) > 0.75  # 0.8 m bodies, end to end

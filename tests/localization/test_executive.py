"""Layer III in the executive cycle: the ``fuzzy`` matcher makes the executive hold a Localizer."""

from __future__ import annotations

import math

import py_trees
import pytest

from executive.context import FakeClock, FakeDeviceBus, RobotContext, RobotState
from executive.cycle import Executive
from executive.datatypes import Pose
from executive.localization.localizer import Estimate
from executive.localization.ride import RideSimulator, true_poses
from executive.spatialdb import Building


def _executive(building: Building, state: RobotState, *, matcher: str, namespace: str
               ) -> Executive:
    clock = FakeClock(0.0)
    context = RobotContext(clock=clock, devices=FakeDeviceBus(clock), building=building,
                           robot=namespace.strip("/"), state=state)
    return Executive(context=context, tree=py_trees.behaviours.Success(name="idle"),
                     matcher=matcher, namespace=namespace)


def _drive(executive: Executive, building: Building, corridor: int, a0: float, a1: float,
           *, seed: int) -> list[tuple[Pose, Pose]]:
    """Drive ``corridor`` from ``a0`` to ``a1`` (simulated lasers at the truth, encoders)."""
    c = building.corridor(corridor)
    floor = building.level_of(c)
    wps = [(*c.to_global(a0, -0.2), floor), (*c.to_global(a1, -0.2), floor)]
    sim = RideSimulator(building, noise_std_m=0.02, seed=seed)
    out = []
    for step in sim.steps(true_poses(wps, seed=seed)):
        executive.step(step.scans, step.stamp_s)
        out.append((executive.context.state.pose, step.truth))
    return out


def test_fuzzy_executive_corrects_a_wrong_start_and_writes_the_estimate(robobench) -> None:
    c = robobench.corridor(0)
    wrong = Pose(*c.to_global(1.4, -0.2), c.orientation_rad, 0)  # the truth is at 1.0 m
    state = RobotState(pose=wrong, corridor=0, along_m=1.4, lateral_m=-0.2, floor=0)
    executive = _executive(robobench, state, matcher="fuzzy", namespace="/loc_exec_a")
    assert executive.localizer is not None
    out = _drive(executive, robobench, 0, 1.0, 11.0, seed=3)
    pose, truth = out[-1]
    assert math.hypot(pose.x_m - truth.x_m, pose.y_m - truth.y_m) < 0.1
    assert executive.localizer.corrections >= 3
    bb = executive.blackboard
    estimate = bb.get("localization")
    assert isinstance(estimate, Estimate) and not estimate.lost
    assert bb.get("pose") == state.pose == estimate.pose
    assert bb.get("corridor") == state.corridor == 0
    true_along = executive.localizer.vs.corridor_map(0).to_local(truth.x_m, truth.y_m)[0]
    assert bb.get("along_m") == pytest.approx(true_along, abs=0.1)
    assert bb.get("lateral_m") == state.lateral_m
    assert bb.get("floor") == 0


def test_kidnapped_executive_finds_its_corridor(robobench) -> None:
    state = RobotState(floor=0)  # pose unknown: no corridor
    executive = _executive(robobench, state, matcher="fuzzy", namespace="/loc_exec_b")
    out = _drive(executive, robobench, 4, 3.0, 12.0, seed=5)
    pose, truth = out[-1]
    assert not state.lost and state.corridor == 4
    assert math.hypot(pose.x_m - truth.x_m, pose.y_m - truth.y_m) < 0.3


def test_dead_reckoning_executive_keeps_the_callers_pose(robobench) -> None:
    c = robobench.corridor(0)
    start = Pose(*c.to_global(2.0, 0.0), c.orientation_rad, 0)
    state = RobotState(pose=start, corridor=0, along_m=2.0, floor=0)
    executive = _executive(robobench, state, matcher="dead_reckoning", namespace="/loc_exec_c")
    assert executive.localizer is None
    _drive(executive, robobench, 0, 2.0, 3.0, seed=1)
    assert state.pose == start and state.along_m == 2.0
    assert executive.blackboard.get("localization") is None
    with pytest.raises(ValueError):
        executive.relocalize()

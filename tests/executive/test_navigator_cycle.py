"""The fuzzy navigator's limits and one executive cycle on robobench."""

from __future__ import annotations

import math

import pytest

from executive.cycle import BLACKBOARD_KEYS
from executive.datatypes import Advice, Features, FuzzyStateVariable, ZoneState, ZoneVerdict
from executive.navigator import MAX_SPEED_MPS, FuzzyNavigator

CORRIDOR = Features(stamp_s=0.0, extractor="t", corridor=True, width_m=2.0,
                    navigation_orientation_rad=0.0, right_wall_m=0.5, left_wall_m=1.5)


def _verdict(state: ZoneState, limit: float) -> ZoneVerdict:
    return ZoneVerdict(state, 1.0, 0.2, limit, 361)


def test_free_corridor_full_speed_straight() -> None:
    cmd = FuzzyNavigator().command(CORRIDOR, _verdict(ZoneState.FREE, 0.8), distance_to_go_m=20)
    assert cmd.v_mps == MAX_SPEED_MPS and abs(cmd.omega_radps) < 1e-9


def test_warning_slows_protection_stops() -> None:
    nav = FuzzyNavigator()
    warn = nav.command(CORRIDOR, _verdict(ZoneState.WARNING, 0.3), distance_to_go_m=20)
    assert warn.v_mps <= 0.3
    stop = nav.command(CORRIDOR, _verdict(ZoneState.PROTECTION, 0.0), distance_to_go_m=20)
    assert stop.v_mps == 0.0 and stop.omega_radps == 0.0 and stop.mode == "stopped"


def test_keep_right_and_slow_advice() -> None:
    far = Features(**{**CORRIDOR.__dict__, "right_wall_m": 1.2})
    cmd = FuzzyNavigator().command(far, None, distance_to_go_m=20)
    assert cmd.omega_radps < 0  # turn right, back to 0.5 m
    slow = FuzzyNavigator().command(CORRIDOR, None, distance_to_go_m=20,
                                    advice=(FuzzyStateVariable(Advice.SLOW, 1.0),))
    assert math.isclose(slow.v_mps, MAX_SPEED_MPS / 2)


def test_pid_follows_navigation_orientation() -> None:
    left = Features(**{**CORRIDOR.__dict__, "navigation_orientation_rad": 0.3})
    assert FuzzyNavigator().command(left, None, distance_to_go_m=20).omega_radps > 0


def test_one_cycle_fills_the_blackboard() -> None:
    from plugins.benchmarks.executive import CYCLE_S, make_executive

    executive, scans, clock = make_executive(scans=4)
    seen = []
    for scan in scans:
        command = executive.step([scan], clock.advance(CYCLE_S))
        seen.append(executive.blackboard.get("features").corridor)
    storage = executive.blackboard
    for key in BLACKBOARD_KEYS:
        assert storage.exists(key), key
    assert any(seen), "ROCO's features (layer II) never reached the blackboard with a corridor"
    assert executive.status.value == "RUNNING"  # the night patrol is under way
    assert executive.context.target.active and command.v_mps > 0


def test_simpful_rule_bases_hold_their_shoulders_beyond_the_universe() -> None:
    from executive.navigator import speed_rules, steer_rules

    speed, steer = speed_rules(), steer_rules()
    assert speed.infer((1000.0, 0.0, 1000.0)) == pytest.approx(0.8)  # all far: full speed
    assert speed.infer((0.1, 0.0, 1000.0)) == pytest.approx(0.0)  # obstacle near: stop
    assert speed.infer((1000.0, 0.0, 1.0)) == pytest.approx(0.35)  # half near, half mid
    assert steer.infer((100.0, 0.0, 1000.0)) == pytest.approx(-0.25)  # far from the wall
    assert steer.infer((-100.0, 0.0, 1000.0)) == pytest.approx(0.25)
    assert steer.infer((0.0, 1.0, 0.2)) == pytest.approx(-0.6)  # near on the left
    assert steer.infer((0.0, 0.0, 0.2)) == 0.0  # no rule fires: 0


def test_target_behind_turns_on_the_spot_slowly() -> None:
    cmd = FuzzyNavigator().command(CORRIDOR, _verdict(ZoneState.FREE, 0.8),
                                   distance_to_go_m=-5.0, heading_error_rad=3.0)
    assert cmd.v_mps == 0.0 and cmd.mode == "turning"
    assert 0.0 < cmd.omega_radps <= 0.5  # left, towards the target's direction
    right = FuzzyNavigator().command(CORRIDOR, None, distance_to_go_m=-5.0,
                                     heading_error_rad=-2.0)
    assert right.v_mps == 0.0 and right.omega_radps < 0.0
    unknown = FuzzyNavigator().command(CORRIDOR, None, distance_to_go_m=-5.0)
    assert unknown.v_mps == 0.0 and unknown.omega_radps != 0.0  # behind: turn round
    stop = FuzzyNavigator().command(CORRIDOR, _verdict(ZoneState.PROTECTION, 0.0),
                                    distance_to_go_m=-5.0, heading_error_rad=3.0)
    assert stop.v_mps == 0.0 and stop.omega_radps == 0.0  # not in the protection zone


def test_target_just_behind_is_reached_backing_up() -> None:
    cmd = FuzzyNavigator().command(CORRIDOR, None, distance_to_go_m=-0.8,
                                   heading_error_rad=math.pi)
    assert -0.2 < cmd.v_mps < 0.0 and cmd.omega_radps == 0.0 and cmd.mode == "reversing"


def test_a_target_direction_off_the_walls_in_view_wins() -> None:
    # at a junction the walls in view are the old corridor's: steer by the target's direction
    cmd = FuzzyNavigator().command(CORRIDOR, None, distance_to_go_m=5.0, heading_error_rad=0.5)
    assert cmd.omega_radps > 0.3 and cmd.v_mps > 0.0
    same = FuzzyNavigator().command(CORRIDOR, None, distance_to_go_m=5.0,
                                    heading_error_rad=0.1)
    assert abs(same.omega_radps) < 0.05  # agreeing: the walls (ROCO's orientation) rule


def _guided(corridor: int, along_m: float, yaw_rad: float, pose_xy: tuple[float, float]):  # type: ignore[no-untyped-def]
    import py_trees

    from executive.context import FakeClock, FakeDeviceBus, RobotContext
    from executive.cycle import Executive
    from executive.datatypes import Pose
    from executive.spatialdb import load_building
    from tests.conftest import BUILDINGS

    clock = FakeClock()
    ctx = RobotContext(clock=clock, devices=FakeDeviceBus(clock),
                       building=load_building(BUILDINGS / "robobench"))
    ctx.state.corridor, ctx.state.along_m = corridor, along_m
    ctx.state.pose = Pose(pose_xy[0], pose_xy[1], yaw_rad, 0)
    executive = Executive(context=ctx, tree=py_trees.behaviours.Success(name="idle"),
                          extractor=object(), matcher=object())
    return executive, ctx


def test_guidance_gives_the_target_direction_relative_to_the_heading() -> None:
    # robobench corridor 1 runs east (yaw 0) from x = 1.03; the robot faces east at 4.8 m
    executive, ctx = _guided(1, 4.8, 0.0, (5.83, -10.95))
    ctx.drive_to(1, 8.0)
    ahead, error = executive.guidance()
    assert math.isclose(ahead, 3.2) and error is not None and abs(error) < 1e-9
    ctx.drive_to(1, 0.0)
    behind, error = executive.guidance()
    assert math.isclose(behind, -4.8) and error is not None and abs(abs(error) - math.pi) < 1e-9


def test_guidance_turns_into_the_next_corridor_at_the_junction() -> None:
    # corridor 1 starts at corridor 0's left wall; corridor 0 runs south (yaw -pi/2)
    executive, ctx = _guided(1, 0.2, math.pi, (1.23, -10.95))
    ctx.drive_to(0, 8.41)  # north (y = -8.41): turn right from facing west
    _, error = executive.guidance()
    assert error is not None and -math.pi / 2 < error < -0.3
    ctx.drive_to(0, 14.0)  # south: turn left
    _, error = executive.guidance()
    assert error is not None and 0.3 < error < math.pi / 2
    far, ctx = _guided(1, 6.0, math.pi, (7.03, -10.95))
    ctx.drive_to(0, 8.41)  # far from the branch: first along corridor 1 to it
    distance, error = far.guidance()
    assert distance > 0 and error is not None and abs(error) < 1e-9


def test_the_line_tracking_mode_ends_with_the_line() -> None:
    from plugins.benchmarks.executive import CYCLE_S, make_executive

    executive, scans, clock = make_executive(scans=2)
    drive = executive.context.machines.drive
    drive.force("line_tracking")
    executive.context.state.line_seen = False
    executive.step([scans[0]], clock.advance(CYCLE_S))
    assert drive.state != "line_tracking"


def test_the_catalog_route_planner_plans_from_the_robots_corridor_position() -> None:
    from executive.context import catalog_route_planner

    executive, ctx = _guided(1, 4.8, 0.0, (5.83, -10.95))
    assert ctx.building is not None
    from executive.spatialdb import Topology

    ctx.topology = Topology.from_building(ctx.building)
    route = catalog_route_planner()(ctx, ctx.find_place("C2-T12"))
    assert route.legs[0].corridor == 1 and math.isclose(route.legs[0].from_m, 4.8)
    assert route.legs[-1].corridor == 0


def test_a_target_just_behind_with_something_behind_the_robot_turns_round_to_it() -> None:
    """Backing to a target less than REVERSE_M behind is refused when something stands
    right behind the body; then the robot turns round on the spot to face the target
    (once it stood still for good, waiting for a rear that never cleared), unless it must
    not turn (backing out of a cabin) or has no room to."""
    from types import SimpleNamespace

    import numpy as np

    from executive.cycle import _guarded
    from executive.datatypes import MotionCommand

    back = MotionCommand(-0.15, 0.0, 1.0, "reversing")
    behind = SimpleNamespace(x_m=np.array([-0.6, 3.0]), y_m=np.array([0.0, 0.0]))
    turned = _guarded(back, behind, False, -2.8)
    assert turned.mode == "turning" and turned.v_mps == 0.0 and turned.omega_radps < 0.0
    assert _guarded(back, behind, False, 2.8).omega_radps > 0.0
    assert _guarded(back, behind, False, 2.8, may_turn_round=False).mode == "stopped"
    boxed = SimpleNamespace(x_m=np.array([-0.6, 0.0]), y_m=np.array([0.0, 0.45]))
    assert _guarded(back, boxed, False, 2.8).mode == "stopped"
    clear = SimpleNamespace(x_m=np.array([3.0]), y_m=np.array([0.0]))
    assert _guarded(back, clear, False, 2.8) == back

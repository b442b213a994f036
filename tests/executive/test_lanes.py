"""Lane keeping and passing (executive.navigator.pass_lane) and where an advice holds."""

from __future__ import annotations

import math

from hypothesis import given
from hypothesis import strategies as st

from executive.cycle import active_advice
from executive.datatypes import Advice, Features, FuzzyStateVariable, Obstacle
from executive.navigator import (
    CREEP_MPS,
    HALF_WIDTH_M,
    LANE_WALL_M,
    PASS_GAP_M,
    PASS_WAIT_S,
    FuzzyNavigator,
    pass_lane,
)


def _corridor(right_m: float = 1.0, width_m: float = 2.06, wall_rad: float = 0.0,
              obstacles: tuple[Obstacle, ...] = ()) -> Features:
    return Features(stamp_s=0.0, extractor="t", corridor=True, width_m=width_m,
                    wall_orientation_rad=wall_rad, navigation_orientation_rad=wall_rad,
                    right_wall_m=right_m, left_wall_m=width_m - right_m, obstacles=obstacles)


def test_an_empty_corridor_is_driven_on_the_keep_right_line() -> None:
    lane = pass_lane(_corridor(right_m=1.03), 0.5)
    assert lane is not None and lane.lane_m == 0.5 and not lane.passing
    assert lane.obstacle_m == math.inf


def test_an_oncoming_robot_on_its_own_lane_does_not_stop_us() -> None:
    # we are on our keep-right line; the other robot on its own, 1.56 m off our right wall
    other = Obstacle(x_m=3.0, y_m=1.06, extent_m=0.6)
    lane = pass_lane(_corridor(right_m=0.5, obstacles=(other,)), 0.5)
    assert lane is not None and lane.lane_m == 0.5 and lane.obstacle_m == math.inf
    cmd = FuzzyNavigator().command(_corridor(right_m=0.5, obstacles=(other,)), None,
                                   distance_to_go_m=20)
    assert cmd.v_mps > 0.5


def test_a_robot_standing_in_the_lane_is_passed_on_the_free_side() -> None:
    standing = Obstacle(x_m=2.5, y_m=0.0, extent_m=0.6)  # right in front, on the lane
    features = _corridor(right_m=0.5, obstacles=(standing,))
    waiting = pass_lane(features, 0.5, may_pass=False)
    assert waiting is not None and waiting.blocked and not waiting.passing
    assert waiting.lane_m == 0.5 and waiting.obstacle_m == 2.5
    lane = pass_lane(features, 0.5)
    assert lane is not None and lane.passing and lane.obstacle_m == math.inf
    assert math.isclose(lane.lane_m, 0.5 + 0.3 + HALF_WIDTH_M + PASS_GAP_M)


def test_the_navigator_waits_on_its_lane_then_passes() -> None:
    near = _corridor(right_m=0.5, obstacles=(Obstacle(x_m=0.9, y_m=0.0, extent_m=0.6),))
    nav = FuzzyNavigator()
    first = nav.command(near, None, distance_to_go_m=20, now_s=0.0)
    assert first.mode == "waiting" and first.v_mps == 0.0
    assert nav.command(near, None, distance_to_go_m=20, now_s=PASS_WAIT_S - 0.5).mode == "waiting"
    passing = nav.command(near, None, distance_to_go_m=20, now_s=PASS_WAIT_S + 0.1)
    assert passing.mode == "autonomous" and passing.omega_radps > 0.2  # swings out left


def test_moving_over_in_front_of_an_oncoming_robot_creeps() -> None:
    # on the wrong side, a robot coming head-on: move over to the right, slowly
    features = _corridor(right_m=1.5, obstacles=(Obstacle(x_m=2.0, y_m=0.0, extent_m=0.6),))
    lane = pass_lane(features, 0.5)
    assert lane is not None and lane.lane_m == 0.5 and not lane.blocked
    assert lane.sweep_m == 2.0 and lane.obstacle_m == math.inf
    cmd = FuzzyNavigator().command(features, None, distance_to_go_m=20)
    assert 0.0 < cmd.v_mps <= CREEP_MPS and cmd.omega_radps < -0.2


def test_no_room_to_pass_keeps_the_lane_and_stops_before_the_obstacle() -> None:
    person = Obstacle(x_m=0.55, y_m=0.5, extent_m=0.5)  # in the middle of the corridor
    features = _corridor(right_m=0.5, obstacles=(person,))
    lane = pass_lane(features, 0.5)  # may pass, but there is no room on either side
    assert lane is not None and lane.lane_m == 0.5 and lane.obstacle_m == 0.55
    cmd = FuzzyNavigator().command(features, None, distance_to_go_m=20)
    assert cmd.v_mps == 0.0


@given(right_m=st.floats(0.3, 1.8), wall=st.floats(-0.5, 0.5),
       obstacles=st.lists(st.tuples(st.floats(-0.2, 6.0), st.floats(-2.0, 2.0),
                                    st.floats(0.1, 1.2)), max_size=5))
def test_the_lane_is_free_and_inside_the_walls(right_m: float, wall: float,
                                               obstacles: list[tuple[float, float, float]]) -> None:
    features = _corridor(right_m=right_m, wall_rad=wall,
                         obstacles=tuple(Obstacle(x, y, e) for x, y, e in obstacles))
    lane = pass_lane(features, 0.5)
    assert lane is not None
    assert LANE_WALL_M - 1e-9 <= lane.lane_m <= features.width_m - LANE_WALL_M + 1e-9
    if lane.passing:
        c, s = math.cos(wall), math.sin(wall)
        for x, y, e in obstacles:
            ahead = x * c + y * s
            if -HALF_WIDTH_M < ahead < 5.0:
                offset = right_m - x * s + y * c
                assert abs(lane.lane_m - offset) >= e / 2 + HALF_WIDTH_M + PASS_GAP_M - 1e-9


def test_no_walls_no_lane() -> None:
    assert pass_lane(Features(stamp_s=0.0, extractor="t", corridor=False), 0.5) is None


def test_an_advice_holds_on_its_stretch_of_its_corridor_only() -> None:
    centred = FuzzyStateVariable(Advice.CENTRE, 0.9, at_m=7.5, corridor=0, until_m=10.5)
    backwards = FuzzyStateVariable(Advice.SLOW, 0.6, at_m=9.0, corridor=0, until_m=6.0)
    everywhere = FuzzyStateVariable(Advice.CENTRE, 1.0, corridor=2)
    at_goal = FuzzyStateVariable(Advice.STOP_AT, 1.0, at_m=19.0, corridor=0)
    advice = (centred, backwards, everywhere, at_goal)
    assert active_advice(advice, 0, 5.0) == ()
    assert active_advice(advice, 0, 8.0) == (centred, backwards)
    assert active_advice(advice, 0, 18.5) == (at_goal,)
    assert active_advice(advice, 2, 8.0) == (everywhere,)


def test_with_no_lane_free_the_wait_ends_and_the_robot_counts_as_blocked() -> None:
    person = Obstacle(x_m=0.9, y_m=0.5, extent_m=0.5)  # in the middle: no room either side
    features = _corridor(right_m=0.5, obstacles=(person,))
    nav = FuzzyNavigator()
    assert nav.command(features, None, distance_to_go_m=20, now_s=0.0).mode == "waiting"
    late = nav.command(features, None, distance_to_go_m=20, now_s=PASS_WAIT_S + 0.1)
    assert late.mode == "autonomous" and late.v_mps < 0.2  # the cycle's stall detection

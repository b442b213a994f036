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

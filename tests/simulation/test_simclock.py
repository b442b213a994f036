"""The simulation clock and the wall clock share one interface; pacing is tested with a
fake wall clock (no real sleeps)."""

from __future__ import annotations

import pytest

from executive.simclock import Clock, SimClock, WallClock


class FakeWall:
    def __init__(self) -> None:
        self.t = 100.0
        self.slept: list[float] = []

    def __call__(self) -> float:
        return self.t

    def sleep(self, dt: float) -> None:
        self.slept.append(dt)
        self.t += dt


def test_sim_clock_moves_only_when_advanced() -> None:
    clock = SimClock(start_s=27000.0)
    assert clock.now_s() == 27000.0
    clock.advance(0.0625)
    clock.advance(0.0625)
    assert clock.now_s() == pytest.approx(27000.125)
    assert clock.elapsed_s == pytest.approx(0.125)
    assert clock.ticks == 2
    assert clock.sleep_until(27010.0) == 27010.0
    assert clock.sleep_until(1.0) == 27010.0  # never backwards


def test_sim_clock_refuses_negative_steps() -> None:
    with pytest.raises(ValueError):
        SimClock().advance(-1.0)
    with pytest.raises(ValueError):
        SimClock(speed=0.0)


def test_fast_clock_never_sleeps() -> None:
    wall = FakeWall()
    clock = SimClock(wall=wall, sleep=wall.sleep)
    for _ in range(100):
        clock.advance(1.0)
    assert wall.slept == []


def test_speed_factor_paces_against_the_wall_clock() -> None:
    wall = FakeWall()
    clock = SimClock(speed=10.0, wall=wall, sleep=wall.sleep)
    clock.advance(5.0)  # 5 s simulated at 10x: due 0.5 s after the start
    assert sum(wall.slept) == pytest.approx(0.5)
    wall.t += 2.0  # the CPU was slow: no sleep needed now
    clock.advance(5.0)
    assert sum(wall.slept) == pytest.approx(0.5)


def test_wall_clock_has_the_same_interface() -> None:
    now = [3600.0]
    slept: list[float] = []

    def sleep(dt: float) -> None:
        slept.append(dt)
        now[0] += dt

    clock = WallClock(now=lambda: now[0], sleep=sleep)
    assert isinstance(clock, Clock) and isinstance(SimClock(), Clock)
    assert clock.advance(2.0) == 3602.0
    assert clock.sleep_until(3610.0) == 3610.0
    assert slept == [2.0, 8.0]

"""The navigator's own Sugeno evaluator against simpful, the reference implementation."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from executive.navigator import (
    HEADING_TERMS,
    OBSTACLE_TERMS,
    SIDE_TERMS,
    TARGET_TERMS,
    WALL_TERMS,
    SugenoRules,
    speed_rules,
    steer_rules,
)

SPEED, STEER = speed_rules(), steer_rules()

#: Term corners of every input (where a membership changes slope) and their neighbours.
CORNERS = sorted({v for terms in (OBSTACLE_TERMS, HEADING_TERMS, TARGET_TERMS, WALL_TERMS,
                                  SIDE_TERMS) for term in terms for v in term
                  if math.isfinite(v)} | {0.0, 50.0, math.pi, -10.0, 10.0, -1.0, 1.0})


def _value(low: float, high: float) -> st.SearchStrategy[float]:
    """Inputs inside and beyond the universe, with the corners drawn often."""
    span = high - low
    return st.one_of(
        st.floats(low - span, high + span, allow_nan=False),
        st.sampled_from(CORNERS),
        st.sampled_from(CORNERS).map(lambda v: math.nextafter(v, math.inf)),
        st.sampled_from(CORNERS).map(lambda v: math.nextafter(v, -math.inf)),
        st.sampled_from([math.inf, -math.inf]),
    )


@settings(max_examples=200, deadline=None)
@given(_value(0.0, 50.0), _value(0.0, math.pi), _value(0.0, 50.0))
def test_speed_rules_equal_simpful(obstacle: float, heading: float, target: float) -> None:
    values = (obstacle, heading, target)
    assert abs(SPEED.infer(values) - SPEED.infer_simpful(values)) < 1e-12


@settings(max_examples=200, deadline=None)
@given(_value(-10.0, 10.0), _value(-1.0, 1.0), _value(0.0, 50.0))
def test_steer_rules_equal_simpful(wall: float, side: float, obstacle: float) -> None:
    values = (wall, side, obstacle)
    assert abs(STEER.infer(values) - STEER.infer_simpful(values)) < 1e-12


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(st.floats(-5.0, 5.0), st.floats(0.0, 3.0), st.floats(0.0, 3.0),
                          st.floats(0.0, 3.0)), min_size=1, max_size=4),
       st.lists(st.tuples(st.integers(-1, 3), st.integers(-1, 3), st.floats(-2.0, 2.0)),
                min_size=1, max_size=8),
       st.floats(-8.0, 8.0), st.floats(-8.0, 8.0))
def test_any_trapezoid_rule_base_equals_simpful(
    shapes: list[tuple[float, float, float, float]],
    rows: list[tuple[int, int, float]], x: float, y: float,
) -> None:
    """Random trapezoids (a <= b <= c <= d, some with vertical sides) and random rules."""
    terms = [(a, a + w1, a + w1 + w2, a + w1 + w2 + w3) for a, w1, w2, w3 in shapes]
    terms = [tuple(round(v, 1) if k % 2 else v for k, v in enumerate(t)) for t in terms]
    terms = [tuple(sorted(t)) for t in terms]
    n = len(terms)
    rules = [((i % (n + 1) - 1 if i >= 0 else -1, j % (n + 1) - 1 if j >= 0 else -1), out)
             for i, j, out in rows]
    rules = [(ante, out) for ante, out in rules if max(ante) >= 0]
    if not rules:
        return
    base = SugenoRules([("x", terms, -6.0, 6.0), ("y", terms, -6.0, 6.0)], rules,
                       output="out")
    assert abs(base.infer((x, y)) - base.infer_simpful((x, y))) < 1e-12


def test_no_rule_firing_gives_zero_in_both() -> None:
    assert STEER.infer((0.0, 0.0, 0.2)) == STEER.infer_simpful((0.0, 0.0, 0.2)) == 0.0


@pytest.mark.parametrize("values", [(1000.0, 0.0, 1000.0), (0.1, 0.0, 1000.0),
                                    (1000.0, 0.0, 1.0), (1.0, 0.3, 4.0)])
def test_the_shoulders_agree_beyond_the_universe(values: tuple[float, float, float]) -> None:
    assert SPEED.infer(values) == SPEED.infer_simpful(values)

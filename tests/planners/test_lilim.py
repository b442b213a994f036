"""The Li & Lim reader: parse, round trip, errors with lines, scheduling an instance."""

from __future__ import annotations

import pytest

from executive.errors import ConfigError
from plugins.planners.lilim import parse_lilim, write_lilim
from plugins.planners.shortest_remain import ShortestRemainScheduler

# A tiny instance in the Li & Lim layout: depot, two pickup/delivery pairs.
TEXT = """2\t200\t1
0\t40\t50\t0\t0\t1236\t0\t0\t0
1\t45\t68\t10\t0\t1127\t90\t0\t3
2\t45\t70\t20\t0\t1125\t90\t0\t4
3\t42\t66\t-10\t0\t1129\t90\t1\t0
4\t42\t68\t-20\t0\t1200\t90\t2\t0
"""


def test_parse_and_round_trip() -> None:
    instance = parse_lilim(TEXT, name="tiny")
    assert (instance.vehicles, instance.capacity, instance.speed) == (2, 200, 1)
    assert instance.pairs == ((1, 3), (2, 4))
    assert parse_lilim(write_lilim(instance), name="tiny") == instance


def test_instance_schedules_with_shortest_remain() -> None:
    problem = parse_lilim(TEXT).to_problem()
    assert problem.service_s == 90
    schedule = ShortestRemainScheduler().solve(problem)
    assert schedule.assigned_ids() == {"1-3", "2-4"}
    assert schedule.travel_s > 0


@pytest.mark.parametrize(("text", "line", "message"), [
    ("2 200\n", 1, "first line must be"),
    ("2 200 1\n0 40 50 0 0 1236 0 0\n", 2, "9 fields"),
    ("2 200 1\n0 40 50 0 0 1236 0 0 0\n1 45 68 10 0 1127 90 0 2\n2 4 6 -10 0 9 90 0 0\n", 3,
     "does not name it back"),
    ("2 200 1\n0 40 50 0 9 5 0 0 0\n", 2, "window ends before"),
])
def test_bad_lines_are_located(text: str, line: int, message: str) -> None:
    with pytest.raises(ConfigError) as info:
        parse_lilim(text, path="x.txt")
    assert str(info.value).startswith(f"x.txt:{line}: ")
    assert message in str(info.value)

"""JOBS.yaml: the good file, one file per bad case with its exact location, time parsing."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from executive.datatypes import Job
from executive.errors import ConfigError, ConfigErrors
from executive.jobs import format_time, jobs_to_yaml, load_jobs, parse_jobs, parse_time_s

from .conftest import JOBS

BAD = sorted((JOBS / "bad").glob("*.yaml"))


def test_good_file_loads_every_field() -> None:
    jobs = load_jobs(JOBS / "good.yaml")
    assert [j.id for j in jobs] == ["J1", "J2", "3"]
    j1, j2, j3 = jobs
    assert j1.pickup == "post" and j1.delivery == "Müller, Anna"
    assert j1.pickup_window_s == (8 * 3600, 8.5 * 3600)
    assert j1.priority == 1 and j1.payload_kg == 0.4
    assert j2.pickup_window_s == (30600, 32400)
    assert j2.delivery_window_s == (8.5 * 3600, 10 * 3600 + 30)
    assert j2.source == "web"
    assert j3.pickup_window_s == (0.0, math.inf)


@pytest.mark.parametrize("path", BAD, ids=[p.stem for p in BAD])
def test_bad_file_reports_file_line_column(path: Path) -> None:
    expect = path.read_text(encoding="utf-8").splitlines()[0].removeprefix("# expect ")
    with pytest.raises((ConfigError, ConfigErrors)) as info:
        load_jobs(path)
    first = str(info.value).splitlines()[0]
    assert first.startswith(f"{path}:{expect}"), first


def test_all_problems_of_a_file_at_once() -> None:
    text = "- id: a\n  pickup: x\n  colour: red\n- id: b\n  delivery: y\n  pickup: z\n  prio: 1\n"
    with pytest.raises(ConfigErrors) as info:
        parse_jobs(text, path="j.yaml")
    lines = str(info.value).splitlines()
    assert [line.split(": ", 1)[0] for line in lines] == ["j.yaml:3:3", "j.yaml:1:3", "j.yaml:7:3"]


def test_unquoted_sexagesimal_time_is_read_as_clock() -> None:
    # YAML 1.1 would read 10:30 as the integer 630; the loader keeps the clock meaning.
    jobs = parse_jobs("- id: a\n  pickup: x\n  delivery: y\n  pickup_window: [10:30, 11:00]\n")
    assert jobs[0].pickup_window_s == (10.5 * 3600, 11 * 3600)


@given(st.integers(0, 23), st.integers(0, 59), st.integers(0, 59))
def test_clock_times_round_trip(h: int, m: int, s: int) -> None:
    seconds = parse_time_s(f"{h:02d}:{m:02d}:{s:02d}")
    assert seconds == h * 3600 + m * 60 + s
    assert format_time(seconds) == f"{h:02d}:{m:02d}:{s:02d}"


@given(st.floats(0, 1e6, allow_nan=False))
def test_seconds_parse(value: float) -> None:
    assert parse_time_s(repr(value)) == pytest.approx(value)


@given(st.lists(st.tuples(st.integers(0, 80000), st.integers(0, 5000), st.integers(-3, 3),
                          st.floats(0, 50, allow_nan=False)), min_size=1, max_size=8))
def test_yaml_round_trip(rows: list[tuple[int, int, int, float]]) -> None:
    jobs = [Job(id=f"j{i}", pickup="post", delivery="Müller, Anna",
                pickup_window_s=(a, a + w), delivery_window_s=(a, a + 2 * w), priority=p,
                payload_kg=round(kg, 3))
            for i, (a, w, p, kg) in enumerate(rows)]
    back = parse_jobs(jobs_to_yaml(jobs))
    assert [(j.id, j.pickup_window_s, j.delivery_window_s, j.priority, j.payload_kg)
            for j in back] == [(j.id, j.pickup_window_s, j.delivery_window_s, j.priority,
                                j.payload_kg) for j in jobs]

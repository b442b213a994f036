"""The job book: every transition recorded, illegal ones refused, no job ever lost."""

from __future__ import annotations

import contextlib

import pytest
from hypothesis import given
from hypothesis import strategies as st

from executive.datatypes import Job, JobState
from executive.errors import PlanningError
from executive.jobs import JobBook


def test_lifecycle_is_recorded() -> None:
    book = JobBook()
    book.submit(Job(id="J1", pickup="post", delivery="kitchen"), at_s=10)
    book.transition("J1", JobState.ASSIGNED, at_s=20, robot="r1")
    book.transition("J1", JobState.PICKED_UP, at_s=30)
    book.transition("J1", JobState.DELIVERED, at_s=40)
    history = book.history("J1")
    assert [(t.source, t.dest) for t in history] == [
        (None, JobState.QUEUED), (JobState.QUEUED, JobState.ASSIGNED),
        (JobState.ASSIGNED, JobState.PICKED_UP), (JobState.PICKED_UP, JobState.DELIVERED)]
    assert book.get("J1").robot == "r1"
    assert book.counts()["delivered"] == 1


def test_illegal_transitions_are_refused_and_change_nothing() -> None:
    book = JobBook()
    book.submit(Job(id="J1", pickup="post", delivery="kitchen"))
    with pytest.raises(PlanningError, match="cannot go from queued to delivered"):
        book.transition("J1", JobState.DELIVERED, at_s=1)
    with pytest.raises(PlanningError, match="needs a reason"):
        book.transition("J1", JobState.FAILED, at_s=1)
    assert book.get("J1").state is JobState.QUEUED
    assert len(book.history("J1")) == 1
    with pytest.raises(PlanningError, match="already in the book"):
        book.submit(Job(id="J1", pickup="a", delivery="b"))


def test_hand_over_keeps_the_job() -> None:
    book = JobBook()
    book.submit(Job(id="J1", pickup="post", delivery="kitchen"))
    book.transition("J1", JobState.ASSIGNED, at_s=1, robot="r1")
    book.transition("J1", JobState.PICKED_UP, at_s=2)
    book.transition("J1", JobState.ASSIGNED, at_s=3, reason="handed over")
    book.transition("J1", JobState.ASSIGNED, at_s=4, robot="r2")
    book.transition("J1", JobState.PICKED_UP, at_s=5)
    book.transition("J1", JobState.DELIVERED, at_s=6)
    assert book.get("J1").robot == "r2"


@given(st.lists(st.sampled_from(list(JobState)), max_size=30))
def test_random_transitions_never_lose_a_job(steps: list[JobState]) -> None:
    book = JobBook()
    for i in range(3):
        book.submit(Job(id=f"J{i}", pickup="a", delivery="b"))
    for k, dest in enumerate(steps):
        job = f"J{k % 3}"
        with contextlib.suppress(PlanningError):
            book.transition(job, dest, at_s=k, robot="r1", reason="because")
    assert len(book) == 3
    assert sum(book.counts().values()) == 3
    for i in range(3):
        assert book.history(f"J{i}")[-1].dest is book.get(f"J{i}").state

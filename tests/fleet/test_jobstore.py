"""The SQLite job store: transitions and history, idempotency, surviving kill -9."""

from __future__ import annotations

import signal
import subprocess
import sys
import textwrap

import pytest

from executive.datatypes import JobState
from executive.errors import PlanningError
from executive.fleet.jobstore import JobStore


def test_every_transition_is_recorded(tmp_path):
    store = JobStore(tmp_path / "jobs.db")
    job, created = store.submit(pickup="post", delivery="C2-T12")
    assert created and job.state is JobState.QUEUED
    store.transition(job.id, JobState.ASSIGNED, robot="r1")
    store.transition(job.id, JobState.PICKED_UP)
    store.transition(job.id, JobState.ASSIGNED, reason="handed over", handover_place="C2-T15")
    assert store.handover_place(job.id) == "C2-T15"
    store.transition(job.id, JobState.ASSIGNED, robot="r2")
    store.transition(job.id, JobState.PICKED_UP)
    assert store.handover_place(job.id) is None
    store.transition(job.id, JobState.DELIVERED)
    assert [(a, b, r) for a, b, r, _ in store.history(job.id)] == [
        (None, "queued", None), ("queued", "assigned", "r1"), ("assigned", "picked_up", "r1"),
        ("picked_up", "assigned", None), ("assigned", "assigned", "r2"),
        ("assigned", "picked_up", "r2"), ("picked_up", "delivered", "r2")]
    with pytest.raises(PlanningError):
        store.transition(job.id, JobState.QUEUED)
    assert store.get(job.id).state is JobState.DELIVERED
    assert store.counts()["delivered"] == 1


def test_failure_needs_a_reason_and_illegal_moves_change_nothing(tmp_path):
    store = JobStore(tmp_path / "jobs.db")
    job, _ = store.submit(pickup="post", delivery="C2-T12")
    with pytest.raises(PlanningError):
        store.transition(job.id, JobState.FAILED)
    with pytest.raises(PlanningError):
        store.transition(job.id, JobState.DELIVERED)
    assert len(store.history(job.id)) == 1


def test_idempotency_key_returns_the_first_job(tmp_path):
    store = JobStore(tmp_path / "jobs.db")
    a, created_a = store.submit(pickup="post", delivery="C2-T12", idempotency_key="k1")
    b, created_b = store.submit(pickup="kitchen", delivery="C2-T15", idempotency_key="k1")
    c, created_c = store.submit(pickup="post", delivery="C2-T12", idempotency_key="k2")
    assert (created_a, created_b, created_c) == (True, False, True)
    assert b.id == a.id and b.pickup == "post" and c.id != a.id
    assert len(store) == 2


def test_wal_mode_and_full_sync(tmp_path):
    store = JobStore(tmp_path / "jobs.db")
    assert store._db.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    assert store._db.execute("PRAGMA synchronous").fetchone()[0] == 2  # FULL


WRITER = textwrap.dedent("""
    import sys
    from executive.datatypes import JobState
    from executive.fleet.jobstore import JobStore
    store = JobStore(sys.argv[1])
    n = 0
    while True:
        job, _ = store.submit(pickup="post", delivery="C2-T12", idempotency_key=f"k{n}")
        if n % 3 == 0:
            store.transition(job.id, JobState.ASSIGNED, robot="r1")
        print(job.id, "assigned" if n % 3 == 0 else "queued", flush=True)
        n += 1
""")


def test_everything_committed_survives_kill_9(tmp_path):
    db = tmp_path / "jobs.db"
    proc = subprocess.Popen([sys.executable, "-c", WRITER, str(db)], stdout=subprocess.PIPE,
                            text=True)
    reported = []
    assert proc.stdout is not None
    for line in proc.stdout:
        parts = line.split()
        if len(parts) != 2 or not parts[0].startswith("J"):
            continue  # a log line
        reported.append(parts)
        if len(reported) >= 60:
            break
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    store = JobStore(db)
    for job_id, state in reported:  # printed only after the commit
        assert store.get(job_id).state == state
    assert len(store) >= len(reported)
    assert store.jobs(JobState.ASSIGNED)

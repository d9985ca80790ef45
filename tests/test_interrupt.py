"""The cooperative Ctrl-C scopes (compiler/interrupt.py), with real SIGINTs sent to this process."""

from __future__ import annotations

import contextlib
import os
import signal
import time

import pytest
from routec.compiler.interrupt import interruptible, request_stop, stop_requested

pytestmark = pytest.mark.skipif(os.name != "posix", reason="sends SIGINT to itself")


def _ctrl_c() -> None:
    os.kill(os.getpid(), signal.SIGINT)
    time.sleep(0.05)  # the Python-level handler runs at the next bytecode boundary


def test_the_first_ctrl_c_requests_a_stop_and_the_second_raises():
    """Tests that a scope turns the first SIGINT into a stop request, lets the second one raise, and
    restores the handler it found (SIG_IGN when run in the background, as CI does)."""
    before = signal.getsignal(signal.SIGINT)
    with pytest.raises(KeyboardInterrupt), interruptible() as scope:
        _ctrl_c()
        assert stop_requested() and scope.signalled
        _ctrl_c()
    assert not stop_requested() and signal.getsignal(signal.SIGINT) is before


def test_a_ctrl_c_after_the_work_is_still_reported_by_the_scope():
    """Tests that a SIGINT after the scope's last stop_requested() poll is in what the scope yields."""
    with interruptible() as scope:
        assert not stop_requested()
        _ctrl_c()
    assert scope.stopped and scope.signalled and not stop_requested()


def test_a_watchdogs_stop_ends_only_its_own_scope():
    """Tests that request_stop inside a nested scope stops that scope only; the next starts clear."""
    with interruptible() as batch:
        with interruptible() as first:
            request_stop()
        with interruptible() as second:
            pass
    assert first.stopped and not second.stopped and not batch.signalled and not batch.stopped


def test_a_ctrl_c_in_a_nested_scope_stops_the_scopes_around_it():
    """Tests that a SIGINT during one solve of a batch keeps the stop set for the batch and the solves after it."""
    with interruptible() as batch:
        with interruptible() as first:
            _ctrl_c()
        with interruptible() as second:
            assert stop_requested()  # the next solve stops at once
    assert first.signalled and second.stopped and batch.signalled


@pytest.mark.parametrize("started_with", ["default handler", "SIGINT ignored"])
def test_a_ctrl_c_between_batch_solves_stops_the_batch(started_with):
    """Tests that a SIGINT between two solves of a batch stops it after that row: when the handler
    found raises KeyboardInterrupt in code that swallows it (as a finalizer does), and when the
    process started with SIGINT ignored (a background job of a non-interactive shell, as CI runs
    the tests), where the handler restored between solves used to drop it."""
    import numpy as np
    from routec.compiler.instance import Instance

    from routec.batch.runner import BatchInterrupted, run_tasks
    from routec.benchtable import plan_bench

    if started_with == "SIGINT ignored":
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    ii, jj = np.nonzero(~np.eye(6, dtype=bool))
    inst = Instance("tiny", tuple(f"v{k}" for k in range(6)), False, ii, jj, 1.0 + (ii * jj % 5))
    plan = plan_bench([("tiny", inst)], ["exact"], runs=6, time_limit=5.0)
    rows = []

    def between_solves(result):
        rows.append(result.row)
        if len(rows) == 2:
            with contextlib.suppress(KeyboardInterrupt):  # what a finalizer does with an exception it raises
                _ctrl_c()

    try:
        with pytest.raises(BatchInterrupted) as stopped:
            run_tasks(plan.tasks, plan.instances, between_solves)
    finally:
        if started_with == "SIGINT ignored":
            signal.signal(signal.SIGINT, previous)
    assert len(rows) == 2 and stopped.value.outcome.completed == 2


def test_a_ctrl_c_while_a_row_is_verified_keeps_that_row_and_stops(monkeypatch):
    """Tests that a SIGINT landing after a solve ran to its limit (while its answer is verified) keeps
    that whole row and stops the batch before the next solve, instead of dropping a finished run."""
    import numpy as np
    from routec.compiler import solving
    from routec.compiler.instance import Instance

    from routec.batch.runner import BatchInterrupted, run_tasks
    from routec.benchtable import plan_bench

    verified = []
    real_verify = solving.verify

    def verify_then_ctrl_c(*args, **kwargs):
        verified.append(1)
        if len(verified) == 2:
            _ctrl_c()
        return real_verify(*args, **kwargs)

    monkeypatch.setattr(solving, "verify", verify_then_ctrl_c)
    ii, jj = np.nonzero(~np.eye(6, dtype=bool))
    inst = Instance("tiny", tuple(f"v{k}" for k in range(6)), False, ii, jj, 1.0 + (ii * jj % 5))
    plan = plan_bench([("tiny", inst)], ["exact"], runs=6, time_limit=5.0)
    rows = []
    with pytest.raises(BatchInterrupted) as stopped:
        run_tasks(plan.tasks, plan.instances, lambda result: rows.append(result.row))
    assert len(verified) == 2 and len(rows) == 2 and stopped.value.outcome.completed == 2
    assert all(row["status"] == "optimal" for row in rows)

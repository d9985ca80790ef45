"""Tests that the shared HiGHS interrupt (backends/highs.py) stops a running MIP: at a deadline
the solve's own time limit is far from, at Ctrl-C (the cooperative flag of compiler/interrupt.py),
and at the last interrupt check before a deadline (PollDeadline)."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest
from routec.backends.highs import PollDeadline, interrupt_when, new_highs, stop_on_request
from routec.compiler.interrupt import interruptible, request_stop

highspy = pytest.importorskip("highspy")


def hard_knapsack():
    """A random multi-knapsack HiGHS does not solve in a minute, with a 600 s time limit."""
    rng = np.random.default_rng(0)
    n = 3000
    h = new_highs()
    h.addVars(n, np.zeros(n), np.ones(n))
    h.changeColsCost(n, np.arange(n, dtype=np.int32), -rng.random(n))
    for _ in range(300):
        idx = rng.choice(n, 300, replace=False).astype(np.int32)
        h.addRow(-np.inf, 50.0, len(idx), idx, rng.random(300))
    h.changeColsIntegrality(n, np.arange(n, dtype=np.int32), np.full(n, highspy.HighsVarType.kInteger))
    h.setOptionValue("time_limit", 600.0)
    return h


def test_a_deadline_interrupts_a_running_mip():
    """Tests that a deadline condition stops a HiGHS MIP whose own time limit is far away."""
    h = hard_knapsack()
    t0 = time.perf_counter()
    interrupt_when(h, lambda: time.perf_counter() >= t0 + 0.5)
    h.run()
    assert h.getModelStatus() == highspy.HighsModelStatus.kInterrupt
    assert time.perf_counter() - t0 < 10


def test_ctrl_c_interrupts_a_running_mip():
    """Tests that the first Ctrl-C (request_stop) stops a running HiGHS MIP, which keeps its best point."""
    h = hard_knapsack()
    stop_on_request(h)
    timer = threading.Timer(0.5, request_stop)
    t0 = time.perf_counter()
    with interruptible():
        timer.start()
        h.run()
    timer.join()
    assert h.getModelStatus() == highspy.HighsModelStatus.kInterrupt
    assert time.perf_counter() - t0 < 10
    assert h.getInfo().primal_solution_status == 2  # a feasible point found before the stop


def test_no_condition_no_interrupt():
    """Tests that a condition that stays false leaves a small MIP to finish at its optimum."""
    h = new_highs()
    h.addVars(2, np.zeros(2), np.full(2, 3.0))
    h.changeColsCost(2, np.arange(2, dtype=np.int32), np.array([-1.0, -2.0]))
    h.addRow(-np.inf, 4.0, 2, np.arange(2, dtype=np.int32), np.ones(2))
    h.changeColsIntegrality(2, np.arange(2, dtype=np.int32), np.full(2, highspy.HighsVarType.kInteger))
    interrupt_when(h, lambda: False)
    stop_on_request(h)
    h.run()
    assert h.getModelStatus() == highspy.HighsModelStatus.kOptimal
    assert h.getInfo().objective_function_value == pytest.approx(-7.0)


class FakeEvent:
    def __init__(self):
        self.interrupted = False

    def interrupt(self):
        self.interrupted = True


def test_poll_deadline_stops_when_the_next_check_would_be_late(monkeypatch):
    """Tests that PollDeadline interrupts at the check after which the longest of the last three
    gaps would pass the deadline, and not before: checks at 1, 2, 6 s (gaps 1, 1, 4) for a 10 s
    deadline go on (6 + 4 = 10 is not past it); the check at 7 s stops (7 + 4 > 10)."""
    from routec.backends import highs

    now = [0.0]
    monkeypatch.setattr(highs.time, "perf_counter", lambda: now[0])

    class Hook:
        def __iadd__(self, fn):
            self.fn = fn
            return self

    class FakeHighs:
        cbMipInterrupt = Hook()

    h = FakeHighs()
    clock = PollDeadline(h, 10.0)
    for t, stops in ((1.0, False), (2.0, False), (6.0, False), (7.0, True)):
        now[0] = t
        event = FakeEvent()
        h.cbMipInterrupt.fn(event)
        assert event.interrupted is stops and clock.fired is stops, t
    clock.arm()  # a new solve: the gaps carry over, the verdict does not
    assert clock.fired is False and clock.gaps == [1.0, 1.0, 4.0, 1.0]


def test_poll_deadline_interrupts_a_real_mip_at_a_check():
    """Tests that PollDeadline's interrupt reaches HiGHS: a MIP whose deadline has already come
    stops at its first MIP check with status Interrupt, though its own time limit is far away."""
    h = hard_knapsack()
    t0 = time.perf_counter()
    clock = PollDeadline(h, t0)
    h.run()
    assert h.getModelStatus() == highspy.HighsModelStatus.kInterrupt
    assert clock.fired and time.perf_counter() - t0 < 10

"""HiGHS helpers for every part of routec that builds a highspy model: a silent instance, and the
interrupt that stops a running solve.

The MIP backend (backends/mip/) and the large search's 2-matching start (search/matching.py) share
them, so that neither prints HiGHS' banner into an answer on stdout (``routec solve --json``), and
Ctrl-C or a deadline stops every one of their solves the same way.
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable

from routec.compiler.interrupt import stop_requested
from routec.compiler.threads import solver_threads

_banner_shown = False
_UNSET = "unset"
#: The thread cap in force when this process made its first HiGHS instance. HiGHS' task scheduler is
#: process-wide and keeps the thread count it started with: once it is up, every solve whose
#: ``threads`` option asks for another count fails (measured, highspy 1.16: scheduler on 2
#: threads, then ``threads=1`` or 4 → no solution; unset or 2 → fine). So a cap set later in the
#: process is not passed to HiGHS — its solves keep the first count instead of failing.
_scheduler_threads: int | None | str = _UNSET


def new_highs():
    """A silent highspy.Highs. The first one per process prints a banner on C stdout: swallow it."""
    global _banner_shown, _scheduler_threads
    import highspy

    if _banner_shown:
        h = highspy.Highs()
    else:
        sys.stdout.flush()
        saved = os.dup(1)
        try:
            with open(os.devnull, "w") as null:
                os.dup2(null.fileno(), 1)
                h = highspy.Highs()
        finally:
            os.dup2(saved, 1)
            os.close(saved)
        _banner_shown = True
    h.setOptionValue("output_flag", False)
    threads = solver_threads()
    if _scheduler_threads == _UNSET:
        _scheduler_threads = threads
    if threads is not None and threads == _scheduler_threads:
        h.setOptionValue("threads", threads)
    return h


def interrupt_when(h, condition: Callable[[], bool]) -> None:
    """Make a running HiGHS solve (simplex, IPM or MIP) of ``h`` stop at its next interrupt check
    once ``condition()`` is true.

    The callbacks run in the solving thread, so a flag set elsewhere (the SIGINT handler's) is seen
    within about a second (measured on kroA150: the longest gap between MIP checks was 1.3 s). A
    deadline belongs here too: some phases check the callbacks but not HiGHS' own time limit.
    """

    def check(event) -> None:
        if condition():
            event.interrupt()

    h.cbSimplexInterrupt += check
    h.cbIpmInterrupt += check
    h.cbMipInterrupt += check


def stop_on_request(h) -> None:
    """Ctrl-C (compiler/interrupt.py) stops a running solve of ``h``; its caller reports the best so far."""
    interrupt_when(h, stop_requested)


class PollDeadline:
    """Stops a HiGHS MIP solve at its last interrupt check before ``deadline``.

    HiGHS checks its time limit and the MIP interrupt callback at the same points: between root
    cut rounds and between nodes. On big models the root rounds run 5–15 s apart (a 2,066-viewpoint
    walk, HiGHS 1.16), so a solve given 44 s took 58. So at each check this predicts the next one,
    ``RECENT`` gaps back at the longest, and stops the solve now if that would land past
    ``deadline``: a solve ends up to one gap early rather than one gap late. The gaps are kept
    across solves of one model, whose rounds cost alike. ``arm()`` before each solve; ``fired``
    tells whether it stopped the last one.
    """

    RECENT = 3

    def __init__(self, h, deadline: float):
        self.deadline = deadline
        self.gaps: list[float] = []
        self.fired = False
        self._last = time.perf_counter()
        h.cbMipInterrupt += self._check

    def arm(self) -> None:
        self.fired = False
        self._last = time.perf_counter()

    def _check(self, event) -> None:
        now = time.perf_counter()
        self.gaps.append(now - self._last)
        self._last = now
        if now + max(self.gaps[-self.RECENT:]) > self.deadline:
            self.fired = True
            event.interrupt()

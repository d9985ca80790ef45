"""A silent HiGHS instance, for every part of routec that builds a highspy model.

The MIP backend (backends/mip/) and the large search's 2-matching start (search/matching.py) share
it, so that neither prints HiGHS' banner into an answer on stdout (``routec solve --json``).
"""

from __future__ import annotations

import os
import sys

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

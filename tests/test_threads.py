"""The process-wide cap on solver threads (compiler/threads.py) and who applies it."""

from __future__ import annotations

import pytest
from routec.compiler.threads import ENV, default_solver_threads, set_solver_threads, solver_threads


@pytest.fixture(autouse=True)
def _no_cap(monkeypatch):
    monkeypatch.setenv(ENV, "")  # recorded first, so the cap a test sets is undone after it
    monkeypatch.delenv(ENV)


def test_unset_or_unreadable_means_each_solver_default(monkeypatch):
    assert solver_threads() is None
    for text in ("", "  ", "many", "0", "-2"):
        monkeypatch.setenv(ENV, text)
        assert solver_threads() is None


def test_set_and_clear():
    set_solver_threads(3)
    assert solver_threads() == 3
    set_solver_threads(None)
    assert solver_threads() is None


def test_default_applies_only_when_unset_and_is_undone():
    with default_solver_threads(1):
        assert solver_threads() == 1
    assert solver_threads() is None
    set_solver_threads(4)
    with default_solver_threads(1):
        assert solver_threads() == 4  # a worker's own setting wins
    assert solver_threads() == 4


def test_highs_reads_the_cap(monkeypatch):
    pytest.importorskip("highspy")
    from routec.backends import highs
    from routec.backends.mip.solvers import new_highs

    monkeypatch.setattr(highs, "_scheduler_threads", highs._UNSET)  # as in a fresh process
    set_solver_threads(1)
    value = new_highs().getOptionValue("threads")
    assert (value[-1] if isinstance(value, tuple) else value) == 1  # highspy ≥ 1.12 returns (status, value)


def test_a_cap_set_after_highs_started_does_not_break_its_solves():
    """Tests that HiGHS still solves when the cap changes after this process's first HiGHS solve
    (its scheduler keeps its first thread count, and any other ``threads`` value made every later
    solve fail: mip:highs answered "unknown")."""
    pytest.importorskip("highspy")
    import time

    from routec.backends.search.matching import two_matching
    from test_search_scale import geometric_graph

    g = geometric_graph(8, 3, 0)
    assert two_matching(g, time.perf_counter() + 5) is not None
    for cap in (1, 4, None, 2):
        set_solver_threads(cap)
        assert two_matching(g, time.perf_counter() + 5) is not None, cap


def test_a_dask_chunk_runs_with_one_thread_per_solve(monkeypatch):
    from routec.batch import runner, tasks

    seen = []
    monkeypatch.setattr(runner, "execute", lambda task, inst: seen.append(solver_threads()))
    runner.execute_chunk([tasks.Task("k", tasks.RUN, "f", "exact")], {"f": None})
    assert seen == [1] and solver_threads() is None

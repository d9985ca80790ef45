"""Chained Lin–Kernighan (backends/search/lk.py): cycles kept, lengths right, kicks undone, optima."""

from __future__ import annotations

import itertools
import random
import time

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from routec.backends.search.graph import CycleGraph
from routec.backends.search.large import CHAINED_ENV, search_route
from routec.backends.search.lk import LinKernighan, chained_lk
from routec.compiler.instance import Instance, same_cost
from test_search_scale import geometric_graph


def complete_graph(n: int, seed: int, hub: bool = False) -> CycleGraph:
    """Euclidean points in a 10 × 10 square, every pair joined; ``hub``: one more node joined to all
    at cost 0 (how an open route's free ends look to the search)."""
    rng = np.random.default_rng(seed)
    pts = rng.uniform(0, 10, (n, 2))
    cost = [{v: float(np.hypot(*(pts[u] - pts[v]))) for v in range(n) if v != u} for u in range(n)]
    if hub:
        for u in range(n):
            cost[u][n] = 0.0
        cost.append({u: 0.0 for u in range(n)})
    return CycleGraph(len(cost), cost)


def graphs():
    """Sparse geometric graphs (moves must keep to the edges) and complete ones on candidate lists."""
    return st.one_of(
        st.builds(lambda n, s: geometric_graph(n, 4, s), st.integers(8, 70), st.integers(0, 10_000)),
        st.builds(lambda n, s, h: complete_graph(n, s, h).candidates(5),
                  st.integers(8, 60), st.integers(0, 10_000), st.booleans()),
    )


def start_tour(g: CycleGraph, seed: int) -> list[int]:
    """A Hamiltonian cycle of ``g`` to start from: any order of a complete graph, else Pósa's."""
    from routec.backends.search.posa import hamiltonian_cycle

    if g.lists is not None:
        order = list(range(g.size))
        random.Random(seed).shuffle(order)
        return order
    tour = hamiltonian_cycle(g, time.perf_counter() + 5, seed=seed)
    assert tour is not None
    return tour


@given(graphs(), st.integers(0, 10_000))
def test_lk_keeps_a_cycle_and_tracks_its_length(g, seed):
    """Tests that LK + Or-opt to a local optimum keeps a Hamiltonian cycle of the graph (only
    existing edges), never gets dearer, and that its running length is the cycle's cost."""
    start = start_tour(g, seed)
    lk = LinKernighan(g, start)
    lk.optimise()
    assert g.is_cycle(lk.t)
    assert same_cost(lk.length, g.tour_cost(lk.t))
    assert lk.length <= g.tour_cost(start) + 1e-9
    assert all(lk.pos[v] == i for i, v in enumerate(lk.t))


@given(graphs(), st.integers(0, 10_000))
def test_rejected_kicks_are_undone_exactly(g, seed):
    """Tests that undoing the journal after a kick and local search gives back the very same tour."""
    lk = LinKernighan(g, start_tour(g, seed))
    lk.optimise()
    lk.journal.clear()
    rng = random.Random(seed)
    for _ in range(5):
        before_t, before_len = lk.t[:], lk.length
        touched = lk.kick(rng)
        if touched is None:
            continue
        assert g.is_cycle(lk.t) and same_cost(lk.length, g.tour_cost(lk.t))
        lk.optimise(touched)
        lk.undo(0)
        assert lk.t == before_t
        assert all(lk.pos[v] == i for i, v in enumerate(lk.t))
        assert same_cost(g.tour_cost(lk.t), before_len)
        lk.length = before_len


@given(st.integers(8, 40), st.integers(0, 10_000), st.data())
def test_or_opt_insertion_makes_exactly_the_edges_it_prices(n, seed, data):
    """Tests that a segment moved between two tour neighbours (three flips) leaves p–q joined, the
    chosen end next to c, the other next to d, and every other edge of the cycle as it was."""
    g = complete_graph(n, seed)
    rng = random.Random(seed)
    tour = list(range(n))
    rng.shuffle(tour)
    lk = LinKernighan(g, tour)
    length = data.draw(st.integers(1, 3))
    forward = data.draw(st.booleans())
    nxt, prv = (lk.succ, lk.pred) if forward else (lk.pred, lk.succ)
    s1 = data.draw(st.sampled_from(tour))
    seg = [s1]
    for _ in range(length - 1):
        seg.append(nxt(seg[-1]))
    p, q = prv(s1), nxt(seg[-1])
    outside = [v for v in tour if v not in {*seg, p, q}]
    c = data.draw(st.sampled_from(outside))
    d = data.draw(st.sampled_from([v for v in (lk.succ(c), lk.pred(c)) if v in outside] or [None]))
    if d is None:
        return
    end = data.draw(st.sampled_from([s1, seg[-1]]))
    other = seg[-1] if end == s1 else s1

    def edges(t):
        return {frozenset(e) for e in zip(t, t[1:] + t[:1])}

    before = edges(lk.t)
    lk._insert(p, s1, seg[-1], q, c, d, end)
    removed = {frozenset(e) for e in ((p, s1), (seg[-1], q), (c, d))}
    added = {frozenset(e) for e in ((p, q), (c, end), (other, d))}
    assert edges(lk.t) == (before - removed) | added
    assert all(lk.pos[v] == i for i, v in enumerate(lk.t))


@given(graphs(), st.integers(0, 10_000))
def test_chained_lk_returns_its_best_cycle_costed_right(g, seed):
    """Tests that chained LK returns a Hamiltonian cycle of the graph, no dearer than its start,
    whose reported cost is its cost, and reports every improvement it returns."""
    start = start_tour(g, seed)
    seen: list[float] = []
    result = chained_lk(g, start, time.perf_counter() + 0.1, seed=seed,
                        on_improve=lambda t, c: seen.append(c))
    assert g.is_cycle(result.tour)
    assert same_cost(result.cost, g.tour_cost(result.tour))
    assert result.cost <= g.tour_cost(start) + 1e-9
    assert seen and same_cost(seen[-1], result.cost)


def brute_force(g: CycleGraph) -> float:
    n = g.size
    return min(g.tour_cost([0, *p]) for p in itertools.permutations(range(1, n)) if g.is_cycle([0, *p]))


@pytest.mark.parametrize("seed", range(6))
def test_chained_lk_reaches_the_optimum_of_small_complete_graphs(seed):
    """Tests that chained LK finds the brute-force optimum of 9-node Euclidean instances (one with
    a zero-cost hub, as an open route has)."""
    g = complete_graph(8 if seed % 2 else 9, seed, hub=bool(seed % 2))
    result = chained_lk(g, list(range(g.size)), time.perf_counter() + 0.3, seed=seed)
    assert same_cost(result.cost, brute_force(g))


def test_each_stage_beats_the_one_before_on_300_cities():
    """Tests what each stage is for, on 300 random cities (candidate lists of 8): LK's local optimum
    is cheaper than 2-opt + Or-opt's, and kicks (2 s) go below LK's local optimum."""
    from routec.backends.search.local import improve_tour

    g = complete_graph(300, 1).candidates(8)
    plain = improve_tour(g, list(range(300)), time.perf_counter() + 3).cost
    lk = LinKernighan(g, list(range(300)))
    lk.optimise()
    result = chained_lk(g, list(range(300)), time.perf_counter() + 2, seed=0)
    assert result.cost < lk.length < plain
    assert result.kicks > 100


def open_complete_instance(n: int, seed: int) -> Instance:
    rng = np.random.default_rng(seed)
    pts = rng.uniform(0, 100, (n, 2))
    ii, jj = np.nonzero(~np.eye(n, dtype=bool))
    return Instance("complete-open", tuple(f"v{k}" for k in range(n)), False, ii, jj,
                    np.hypot(*(pts[ii] - pts[jj]).T))


def test_large_search_on_an_open_complete_instance_runs_chained_lk(monkeypatch):
    """Tests that an open 450-node complete instance (free ends: a zero-cost hub) is searched by
    chained LK, gives a route, and beats the previous search (``ROUTEC_CHAINED_LK=0``) in 3 s."""
    inst = open_complete_instance(450, 5)
    result = search_route(inst, time.perf_counter() + 3.0)
    assert result.order is not None and inst.is_feasible(result.order)
    assert result.notes["kicks"] > 0 and "windows" not in result.notes
    monkeypatch.setenv(CHAINED_ENV, "0")
    before = search_route(inst, time.perf_counter() + 3.0)
    assert "kicks" not in before.notes
    assert inst.cost(result.order) < inst.cost(before.order)

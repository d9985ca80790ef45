"""Alpha-nearness candidates (backends/search/alpha.py): the tree path maxima, the Held–Karp
ascent's bound and the alpha values against brute force on small complete graphs."""

from __future__ import annotations

import itertools
import time

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from routec.backends.search.alpha import (
    _lifting,
    _one_tree,
    _path_max,
    _pool,
    alpha_candidates,
    alpha_values,
    ascent,
)


def euclid(n: int, seed: int) -> np.ndarray:
    p = np.random.default_rng(seed).random((n, 2))
    m = np.sqrt(((p[:, None] - p[None]) ** 2).sum(-1))
    np.fill_diagonal(m, np.inf)
    return m


def brute_tour(m: np.ndarray) -> float:
    n = len(m)
    return min(sum(m[a, b] for a, b in zip((0, *p), (*p, 0))) for p in itertools.permutations(range(1, n)))


@given(st.integers(2, 60), st.integers(0, 10_000))
def test_path_max_is_the_dearest_edge_on_the_tree_path(n, seed):
    """Tests that the binary-lifting path maximum equals a walk up the tree, for every pair of
    nodes of a random tree (random parents, random weights)."""
    rng = np.random.default_rng(seed)
    parent = [0] + [int(rng.integers(0, v)) for v in range(1, n)]
    w = rng.random(n)
    t, h = np.arange(1, n), np.array(parent[1:])
    depth, up, mx = _lifting(n, t, h, w[1:], root=0)

    def up_path(v):
        path = [v]
        while path[-1] != 0:
            path.append(parent[path[-1]])
        return path

    a, b = np.array(list(itertools.product(range(n), repeat=2))).T
    got = _path_max(a, b, depth, up, mx)
    for i, j, g in zip(a.tolist(), b.tolist(), got.tolist()):
        pi, pj = up_path(i), up_path(j)
        common = next(v for v in pi if v in pj)
        edges = [w[v] for v in pi[: pi.index(common)]] + [w[v] for v in pj[: pj.index(common)]]
        assert g == (max(edges) if edges else -np.inf)


@settings(deadline=None)
@given(st.integers(5, 8), st.integers(0, 10_000))
def test_the_ascent_bound_never_exceeds_the_optimal_tour(n, seed):
    """Tests that with every edge in the pool the Held–Karp ascent's bound is a lower bound: at most
    the brute-force optimal tour, and at least the plain (π = 0) minimum 1-tree."""
    m = euclid(n, seed)
    best = brute_tour(m)
    _, bound, tails, heads = ascent(m, best * 1.05, time.perf_counter() + 5, pool=n - 1)
    assert len(tails) == n * (n - 1) // 2
    plain = _one_tree(n, tails, heads, m[tails, heads])[2].sum()
    assert plain - 1e-9 <= bound <= best + 1e-9


@settings(deadline=None)
@given(st.integers(5, 9), st.integers(0, 10_000))
def test_alpha_is_the_growth_of_the_minimum_1_tree_forced_to_take_the_edge(n, seed):
    """Tests alpha against its definition by brute force: for every edge, the cheapest 1-tree that
    contains it (every spanning tree of nodes 1..n−1 plus two edges at node 0, enumerated by
    forcing the edge at weight −10⁶ and adding 10⁶ back) minus the minimum 1-tree, under penalties."""
    m = euclid(n, seed)
    tails, heads = _pool(m, n - 1)
    pi = np.random.default_rng(seed).normal(0, 0.05, n)
    alpha = alpha_values(m, pi, tails, heads)
    w = m[tails, heads] + pi[tails] + pi[heads]
    base = _one_tree(n, tails, heads, w)[2].sum()
    for e in range(len(tails)):
        forced = w.copy()
        forced[e] -= 1e6
        grown = _one_tree(n, tails, heads, forced)[2].sum() + 1e6
        assert abs(alpha[e] - (grown - base)) < 1e-7


def test_candidate_lists_are_symmetric_and_sorted_by_cost():
    """Tests the lists alpha_candidates returns on a 300-node Euclidean instance: symmetric (either
    end's pick), at least k per node, each sorted by cost as chained LK reads them."""
    m = euclid(300, 1)
    lists = alpha_candidates(m, 5, 1e9, time.perf_counter() + 10)
    assert all(len(c) >= 5 for c in lists)
    assert all(u in lists[v] for u, c in enumerate(lists) for v in c)
    assert all(lists[v] == sorted(lists[v], key=m[v].__getitem__) for v in range(300))

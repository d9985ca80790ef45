"""The near closure (compiler/reductions/revisit_closure.py above MAX_NODES): walks of more than
2,000 viewpoints for the closure backends — every tour a walk of its cost, and no proof claimed.

The tests shrink MAX_NODES (and NEAREST) so that small instances take the near closure.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given
from routec.compiler.instance import Instance, same_cost
from routec.compiler.plan import Plan
from routec.compiler.reductions import revisit_closure as rc
from routec.compiler.reductions.revisit_closure import RevisitClosure
from routec.compiler.solution import Status
from routec.compiler.solving import solve
from strategies import instances


@pytest.fixture
def near(monkeypatch):
    """Every instance of more than 2 nodes takes the near closure, keeping 2 nearest nodes."""
    monkeypatch.setattr(rc, "MAX_NODES", 2)
    monkeypatch.setattr(rc, "NEAREST", 2)


def undirected(n: int, edges: list[tuple[int, int, float]], closed: bool = True, **kw) -> Instance:
    t = [a for a, b, _ in edges] + [b for a, b, _ in edges]
    h = [b for a, b, _ in edges] + [a for a, b, _ in edges]
    c = [w for *_, w in edges] * 2
    return Instance("g", tuple(f"v{k}" for k in range(n)), closed, t, h, c, revisit=True, **kw)


def grid(side: int, seed: int) -> Instance:
    rng = np.random.default_rng(seed)
    edges = []
    for r, c in itertools.product(range(side), range(side)):
        v = r * side + c
        if c + 1 < side:
            edges.append((v, v + 1, float(rng.uniform(1, 3))))
        if r + 1 < side:
            edges.append((v, v + side, float(rng.uniform(1, 3))))
    return undirected(side * side, edges, closed=False)


def test_near_closure_keeps_each_nodes_nearest_and_every_edge(monkeypatch):
    """Tests that the near closure joins each node to its NEAREST closest nodes and to each of its
    neighbours, at shortest-path cost (the full closure's), symmetric, and nothing else."""
    inst = grid(7, 3)
    full, _ = RevisitClosure().apply(inst)
    dist = {(int(a), int(b)): float(c) for a, b, c in zip(full.tails, full.heads, full.costs)}
    monkeypatch.setattr(rc, "MAX_NODES", 10)
    monkeypatch.setattr(rc, "NEAREST", 5)
    reduced, state = RevisitClosure().apply(inst)
    assert state.predecessors is None and RevisitClosure().inexact(state)
    assert reduced.symmetric and not reduced.revisit
    arcs = {(int(a), int(b)): float(c) for a, b, c in zip(reduced.tails, reduced.heads, reduced.costs)}
    for (a, b), c in arcs.items():
        assert same_cost(c, dist[(a, b)])
    for v in range(inst.n):
        ranked = sorted((d, w) for (u, w), d in dist.items() if u == v)
        kth = ranked[4][0]
        assert {w for d, w in ranked if d < kth - 1e-9} <= {w for (u, w) in arcs if u == v}
    for a, b in zip(inst.tails.tolist(), inst.heads.tolist()):
        assert (a, b) in arcs
    assert len(arcs) < len(dist)


@given(instances(min_n=3, max_n=6, directed=False, revisit=True))
def test_near_closure_tours_are_walks_of_the_same_cost(inst):
    """Tests that every tour of the near closure inverts to a feasible walk of the instance costing
    the same, and that its best is never cheaper than the exact closure's."""
    exact_reduced, _ = RevisitClosure().apply(inst)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(rc, "MAX_NODES", 2)
        mp.setattr(rc, "NEAREST", 2)
        reduced, state = RevisitClosure().apply(inst)
        best = exact_best = float("inf")
        for order in itertools.permutations(range(inst.n)):
            order = list(order)
            if exact_reduced.is_feasible(order):
                exact_best = min(exact_best, exact_reduced.cost(order))
            if not reduced.is_feasible(order):
                continue
            plan = RevisitClosure().invert(Plan.of_route(order), state)
            assert inst.is_feasible(plan)
            assert same_cost(inst.cost(plan), reduced.cost(order))
            best = min(best, reduced.cost(order))
    assert best >= exact_best - 1e-9 or best == float("inf")


def test_a_proof_through_the_near_closure_is_not_claimed(near):
    """Tests that the exact backend's optimum of the near closure is reported feasible, without a
    bound, and says why."""
    inst = grid(3, 1)
    got = solve(inst, "exact")
    assert got.status is Status.FEASIBLE and got.bound is None
    assert "inexact" in got.info and inst.is_feasible(got.plan)
    from routec.report import solution_text

    assert "note  solved through an inexact reduction" in solution_text(got)


def test_no_tour_of_the_near_closure_is_unknown_not_infeasible(monkeypatch):
    """Tests that a near closure with no tour (a closed walk along a path graph, each node keeping
    its one nearest node: only the path's own edges) gives unknown, not infeasible — the walk
    exists, and the native walk MIP proves its optimum."""
    monkeypatch.setattr(rc, "MAX_NODES", 2)
    monkeypatch.setattr(rc, "NEAREST", 1)
    path = undirected(5, [(k, k + 1, 1.0) for k in range(4)])
    got = solve(path, "exact")
    assert got.status is Status.UNKNOWN and got.plan is None
    assert "no optimality, infeasibility or bound is claimed" in got.info["reason"]
    walk = solve(path, "mip")
    assert walk.status is Status.OPTIMAL and walk.cost == 8.0


def test_near_closure_limits(monkeypatch):
    """Tests that a directed walk above MAX_NODES, and any walk above NEAR_MAX_NODES, is refused
    with the reason, and that a symmetric one in between is taken."""
    monkeypatch.setattr(rc, "MAX_NODES", 3)
    monkeypatch.setattr(rc, "NEAR_MAX_NODES", 6)
    sym = undirected(5, [(k, (k + 1) % 5, 1.0) for k in range(5)])
    assert RevisitClosure().refusal(sym) is None
    directed = Instance("d", tuple("abcde"), True, [0, 1, 2, 3, 4], [1, 2, 3, 4, 0], [1.0] * 5, revisit=True)
    assert "symmetric costs only" in RevisitClosure().refusal(directed)
    big = undirected(7, [(k, (k + 1) % 7, 1.0) for k in range(7)])
    assert "built up to 6 nodes" in RevisitClosure().refusal(big)


@pytest.mark.parametrize("backend", ["ortools", "lkh"])
def test_a_2100_viewpoint_walk_is_solved_by_the_closure_heuristics(backend):
    """Tests that a symmetric walk above 2,000 nodes (a 46 × 46 grid, open) reaches the closure
    backends through the near closure and comes back a verified walk."""
    if backend == "lkh":
        pytest.importorskip("elkai")
    pytest.importorskip("ortools")
    inst = grid(46, 2)  # 2,116 nodes
    assert inst.n > rc.MAX_NODES
    got = solve(inst, backend, time_limit=3)
    assert got.status is Status.FEASIBLE and inst.is_feasible(got.plan)
    assert "inexact" in got.info

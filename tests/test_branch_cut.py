"""Our branch and cut (backends/mip/branch_cut.py): it proves the true optimum, keeps a valid bound
when stopped, and agrees with HiGHS' MIP rounds, which it replaces on undirected tours."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from routec.backends.mip import branch_cut, solvers
from routec.backends.mip import model as mip_model
from routec.backends.mip.branch_cut import BranchAndCut
from routec.backends.mip.incumbent import Incumbent
from routec.compiler.instance import Instance, same_cost
from routec.compiler.solution import Status
from routec.compiler.solving import solve
from strategies import brute_force, handed, instances


def _tree(inst: Instance, deadline: float | None = None, first_route: bool = False):
    """The tree run on ``inst`` as the MIP backend gets it (open routes through the dummy node)."""
    f = mip_model.build(inst, "dfj")
    best = Incumbent(f)
    if first_route:
        now = time.perf_counter()
        best.construct(search_until=now + 0.2, improve_until=now + 0.3)
    tree = BranchAndCut(f, np.asarray(f.col_lower), np.asarray(f.col_upper), best, deadline)
    return tree.run(), best


def _dense(n: int, seed: int) -> Instance:
    """Every pair of n random points in a 1000 × 1000 square, rounded Euclidean costs (TSPLIB-like)."""
    p = np.random.default_rng(seed).random((n, 2)) * 1000
    i, j = np.nonzero(~np.eye(n, dtype=bool))
    return Instance(name=f"dense{n}", names=tuple(f"v{k}" for k in range(n)), closed=True,
                    tails=i, heads=j, costs=np.rint(np.linalg.norm(p[i] - p[j], axis=1)))


@given(inst=instances(min_n=3, max_n=7, directed=False), first_route=st.booleans())
def test_the_tree_proves_the_brute_force_optimum(inst, first_route):
    """Tests that the tree ends proven with the brute-force optimum, or with no route when none exists."""
    reduced = handed(inst, "mip:highs")
    if not solvers.takes_tree(mip_model.build(reduced, "dfj")):
        return  # n = 2 closed walks (an edge taken twice) stay with the MIP rounds
    res, best = _tree(reduced, first_route=first_route)
    want = brute_force(inst)
    assert res.proven
    if want is None:
        assert best.order is None
    else:
        assert best.order is not None and same_cost(best.cost, want)


@given(inst=instances(min_n=4, max_n=7, directed=False, closed=True, density=1.0))
def test_rebuilding_the_core_and_trusting_pseudo_costs_change_nothing(inst):
    """Tests the tree with a core rebuilt at every fixing, pseudo-costs trusted at once and one LP
    round a node (so nodes are branched on while integer points with subtours keep being cut): same optimum."""
    names = ("REBUILD_SHARE", "RELIABLE", "BRANCH_CANDIDATES", "ROOT_ROUNDS", "NODE_ROUNDS")
    saved = [getattr(branch_cut, k) for k in names]
    for k, v in zip(names, (1.01, 0, 2, 1, 1)):
        setattr(branch_cut, k, v)
    try:
        res, best = _tree(inst, first_route=True)
    finally:
        for k, v in zip(names, saved):
            setattr(branch_cut, k, v)
    want = brute_force(inst)
    assert res.proven and same_cost(best.cost, want)


def test_a_stopped_tree_reports_a_bound_below_the_optimum():
    """Tests that a tree stopped early is unproven, with a bound no higher than the proven optimum."""
    inst = _dense(120, seed=3)
    full, best = _tree(inst, first_route=True)
    assert full.proven
    stopped, _ = _tree(inst, deadline=time.perf_counter() + 0.05)
    assert not stopped.proven and stopped.reason == "time limit"
    assert stopped.bound <= best.cost + 1e-6


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_tree_and_the_mip_rounds_agree(seed, monkeypatch):
    """Tests that mip:highs proves the same optimum by the tree and, with the tree off, by HiGHS' rounds."""
    inst = _dense(45, seed)
    tree = solve(inst, "mip:highs", time_limit=60)
    assert tree.info["model"] == "branch and cut"
    monkeypatch.setenv("ROUTEC_MIP_TREE_NODES", "0")  # the benchmarks' anchor: HiGHS' MIP rounds
    rounds = solve(inst, "mip:highs", time_limit=60)
    assert "model" not in rounds.info
    assert tree.status is rounds.status is Status.OPTIMAL and same_cost(tree.cost, rounds.cost)
    assert same_cost(tree.bound, tree.cost)


def test_a_sparse_graph_without_a_tour_is_proven_to_have_none():
    """Tests the tree on two triangles joined by one edge: no Hamiltonian cycle, proven without a route."""
    pairs = [(0, 1), (1, 2), (0, 2), (3, 4), (4, 5), (3, 5), (2, 3)]
    ii = [a for a, _ in pairs] + [b for _, b in pairs]
    jj = [b for _, b in pairs] + [a for a, _ in pairs]
    inst = Instance(name="bridge", names=tuple(f"v{k}" for k in range(6)), closed=True, tails=ii, heads=jj,
                    costs=[1.0] * len(ii))
    res, best = _tree(inst)
    assert res.proven and best.order is None
    got = solve(inst, "mip:highs", static_check=False)
    assert got.status is Status.INFEASIBLE


def test_the_root_dive_hands_integer_points_of_the_cut_relaxation():
    """Tests CoreLP.run_as_mip: each point it reports is integral on the degree rows (a 2-matching)."""
    from routec.backends.mip.core import CoreLP

    f = mip_model.build(_dense(30, seed=5), "dfj")
    lp = CoreLP(f, np.asarray(f.col_lower, float), np.asarray(f.col_upper, float))
    points = []
    lp.run_as_mip(time.perf_counter() + 2.0, points.append)
    assert points
    for x in points:
        assert len(mip_model.cycles(f, np.rint(x))) >= 1  # raises unless every degree is 2
        assert np.allclose(x, np.rint(x), atol=1e-6)


def test_polish_improves_a_poor_route_with_the_large_search():
    """Tests Incumbent.polish: from the identity order of 60 random points it finds a cheaper route."""
    inst = _dense(60, seed=6)
    best = Incumbent(mip_model.build(inst, "dfj"))
    assert best.offer(list(range(60)))
    before = best.cost
    assert best.polish(time.perf_counter() + 1.0)
    assert best.cost < 0.7 * before and inst.is_feasible(best.order)


def test_a_paper_part_closes_without_the_dive():
    """Tests that door106 (sparse, 106 viewpoints) is proven by the tree before the MIP dive is due."""
    from routec.dsl import load
    from routec.compiler.lower import lower

    inst = lower(load(Path(__file__).resolve().parent.parent / "examples" / "paper" / "door106.route"))
    got = solve(inst, "mip:highs")
    assert got.status is Status.OPTIMAL and got.info["model"] == "branch and cut"
    assert "dive_s" not in got.info and got.info["open_nodes"] == 0

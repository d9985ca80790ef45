"""The optional lkh backend (LKH-3 through elkai): verified routes, big-M refusals, its own evaluation."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given
from routec.backends.lkh import BIG_M, LICENCE, LkhBackend
from routec.compiler.instance import Instance, same_cost
from routec.compiler.plan import Plan
from routec.compiler.registry import get_backend
from routec.compiler.solution import Status
from routec.compiler.solving import solve
from strategies import brute_force, handed, instances

pytest.importorskip("elkai")


def ring_with_chords(n: int, seed: int = 0) -> Instance:
    """A closed sparse instance: a cycle plus random chords, Euclidean-ish costs."""
    rng = np.random.default_rng(seed)
    pairs = {(k, (k + 1) % n) for k in range(n)}
    for _ in range(n):
        a, b = rng.integers(n, size=2)
        if a != b:
            pairs.add((int(a), int(b)))
    pairs = {(min(a, b), max(a, b)) for a, b in pairs}
    ii = np.array([a for a, _ in pairs] + [b for _, b in pairs])
    jj = np.array([b for _, b in pairs] + [a for a, _ in pairs])
    costs = np.tile(rng.random(len(pairs)) * 10 + 1, 2)
    return Instance(name="ring", names=tuple(f"v{k}" for k in range(n)), closed=True,
                    tails=ii, heads=jj, costs=costs)


def test_registered_never_default_and_licence_stated():
    """Tests that lkh is a registered heuristic whose non-commercial licence is stated."""
    backend, solver = get_backend("lkh")
    assert solver == "lkh3" and not backend.exact_solvers
    assert "non-commercial" in LICENCE and backend.licence == LICENCE


@given(instances(min_n=3, max_n=7, closed=True))
def test_routes_are_verified_and_near_optimal_on_small_instances(inst):
    """Tests that every lkh answer on a small closed instance is a feasible route, optimal here."""
    best = brute_force(inst)
    result = LkhBackend().solve(inst, time_limit=2)
    if best is None:
        assert result.status is Status.UNKNOWN  # any tour LKH returns uses a big-M pair
        return
    assert result.status is Status.FEASIBLE and inst.is_feasible(result.order)
    assert inst.cost(result.order) <= best * 1.0001 + 1e-6


@given(instances(min_n=3, max_n=6))
def test_model_evaluation_matches_the_evaluator(inst):
    """Tests that the model's own weight of every route (descaled) is the evaluator's cost."""
    reduced = handed(inst, "lkh")
    backend = LkhBackend()
    model = backend.compile(reduced)
    for p in itertools.permutations(range(reduced.n)):
        order = list(p)
        ev = backend.evaluate(model, Plan.of_route(order))
        if reduced.is_feasible(order):
            assert ev.feasible and abs(ev.objective - reduced.cost(order)) <= ev.tolerance + 1e-9
        else:
            assert not ev.feasible


def test_big_m_fits_lkh_and_missing_pairs_are_big_m():
    """Tests the scaling: arcs at most 1e4, every missing pair exactly BIG_M (1e6)."""
    inst = ring_with_chords(30)
    model = LkhBackend().compile(inst)
    w = model.weights
    assert w.max() == BIG_M and BIG_M <= 1_000_000
    arcs = w[w < BIG_M]
    assert arcs.max() <= 10_000


def test_a_sparse_instance_through_the_core():
    """Tests a 200-node sparse closed problem solved through routec's core: verified, costed by it."""
    inst = ring_with_chords(200, seed=3)
    sol = solve(inst, "lkh", time_limit=10)
    assert sol.status is Status.FEASIBLE
    assert same_cost(sol.cost, inst.cost(sol.order)) and inst.is_feasible(sol.order)


def _ring(n: int) -> Instance:
    ii = np.arange(n)
    jj = (ii + 1) % n
    return Instance("big-ring", tuple(f"v{k}" for k in range(n)), True,
                    np.concatenate([ii, jj]), np.concatenate([jj, ii]), np.ones(2 * n))


@pytest.mark.parametrize("n", [50, 2001])
def test_lkh_searches_the_rest_of_the_limit_less_its_preprocessing(monkeypatch, n):
    """Tests that LKH's search limit is the rest of the limit less its estimated preprocessing (at
    least a tenth of it), and that it builds POPMUSIC candidate sets above 2,000 nodes."""
    from elkai import _elkai
    from routec.backends import lkh

    seen = []

    def solve_problem(params, text):
        seen.append(params)
        return list(range(1, n + 1))  # the ring's own tour

    monkeypatch.setattr(_elkai, "solve_problem", solve_problem)
    result = LkhBackend().solve(_ring(n), time_limit=5)
    assert result.status is Status.FEASIBLE and result.order == list(range(n))
    (params,) = seen
    fields = dict(line.split(" = ") for line in params.strip().splitlines())
    kind = "POPMUSIC" if n > lkh.ALPHA_MAX_NODES else "alpha"
    assert (fields.get("CANDIDATE_SET_TYPE") == "POPMUSIC") == (kind == "POPMUSIC") and result.info["candidates"] == kind
    assert "TOTAL_TIME_LIMIT" not in fields  # LKH would then run no trial when preprocessing uses the limit
    prep = lkh.PREP_SECONDS_PER_PAIR[kind] * n * n
    assert max(0.1 * 3, 3 - prep) <= float(fields["TIME_LIMIT"]) <= max(0.5, 5 - prep) + 1e-3  # rest: 5 s less < 2 s of compiling


def test_popmusic_candidates_find_the_only_tour_of_a_large_sparse_ring():
    """Tests a real LKH run above ALPHA_MAX_NODES (POPMUSIC candidate sets): a 2,001-node ring's one tour, verified."""
    sol = solve(_ring(2001), "lkh", time_limit=30)
    assert sol.status is Status.FEASIBLE and sol.cost == 2001 and sol.info["candidates"] == "POPMUSIC"

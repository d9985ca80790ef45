"""The directed large search (backends/search/directed.py) and the ortools path that uses it
(backends/ortools/directed.py): direction kept, lengths right, local optima, absent arcs avoided."""

from __future__ import annotations

import itertools
import random
import time

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from routec.backends.ortools.directed import DIRECTED_NODES, dense_directed_costs
from routec.backends.search import directed
from routec.backends.search.directed import (
    Or3opt,
    arc_costs,
    chained_or3opt,
    matrix_costs,
    missing_cost,
    near_symmetric,
    patched_assignment,
)

import routec


def random_matrix(n: int, seed: int, integer: bool = True) -> np.ndarray:
    rng = np.random.default_rng(seed)
    c = rng.integers(1, 50, (n, n)).astype(float) if integer else rng.uniform(0, 10, (n, n))
    np.fill_diagonal(c, np.inf)
    return c


def tour_cost(c: np.ndarray, tour: list[int]) -> float:
    return float(sum(c[a, b] for a, b in zip(tour, tour[1:] + tour[:1])))


def search_on(c: np.ndarray, tour: list[int], k: int) -> Or3opt:
    costs = matrix_costs(np.where(np.isfinite(c), c, 0.0), k)
    return Or3opt(costs.rows, tour, costs.candidates)


def is_cycle(tour: list[int], n: int) -> bool:
    return sorted(tour) == list(range(n))


def rotations_equal(a: list[int], b: list[int]) -> bool:
    k = b.index(a[0])
    return a == b[k:] + b[:k]


@given(st.integers(3, 40), st.integers(0, 10_000), st.booleans())
def test_or3opt_keeps_a_cycle_and_tracks_its_length(n, seed, integer):
    """Tests that Or-3opt to a local optimum keeps a cycle through every node, never gets dearer,
    and that its running length is the directed cycle's cost."""
    c = random_matrix(n, seed, integer)
    start = list(range(n))
    random.Random(seed).shuffle(start)
    search = search_on(c, start, 5)
    search.optimise()
    assert is_cycle(search.t, n)
    assert search.pos == [search.t.index(v) for v in range(n)]
    assert search.length == pytest.approx(tour_cost(c, search.t), rel=1e-9, abs=1e-9)
    assert tour_cost(c, search.t) <= tour_cost(c, start) + 1e-9


@given(st.integers(4, 9), st.integers(0, 10_000))
def test_with_every_candidate_no_improving_or3opt_move_is_left(n, seed):
    """Tests the gain criterion's completeness: with every arc a candidate, the local optimum has no
    improving segment exchange (remove (a, a⁺), (b, b⁺), (c, c⁺), add (a, b⁺), (b, c⁺), (c, a⁺)),
    checked by trying every triple."""
    c = random_matrix(n, seed, integer=False)
    search = search_on(c, list(range(n)), n - 1)
    search.optimise()
    t = search.t
    for i, j, k in itertools.combinations(range(n), 3):
        a, a1, b, b1, cc, c1 = t[i], t[(i + 1) % n], t[j], t[(j + 1) % n], t[k], t[(k + 1) % n]
        delta = c[a, b1] + c[b, c1] + c[cc, a1] - c[a, a1] - c[b, b1] - c[cc, c1]
        assert delta >= -1e-9, (i, j, k)


def prefix_sums(c: np.ndarray, tour: list[int]) -> tuple[np.ndarray, np.ndarray]:
    nxt = tour[1:] + tour[:1]
    return (np.concatenate([[0.0], np.cumsum([c[u, v] for u, v in zip(tour, nxt)])]),
            np.concatenate([[0.0], np.cumsum([c[v, u] for u, v in zip(tour, nxt)])]))


@given(st.integers(5, 120), st.integers(0, 10_000))
def test_the_prefix_sums_follow_every_move(n, seed):
    """Tests that the forward and backward prefix sums the reversals read stay those of the tour
    after kicks, reversals (wrapping round the list or not), block swaps and improving moves of
    every length — short windows are re-read arc by arc, long ones moved as blocks."""
    c = random_matrix(n, seed, integer=False)
    costs = matrix_costs(np.where(np.isfinite(c), c, 0.0), 6)
    search = Or3opt(costs.rows, list(range(n)), costs.candidates, in_candidates=costs.in_candidates)
    rng = random.Random(seed)
    for _ in range(40):
        move = rng.randrange(4)
        if move == 0:
            search.kick(rng)
        elif move == 1:
            search._reverse(rng.randrange(n), rng.randint(1, n - 1))
        elif move == 2:
            first = rng.randint(1, n - 1)
            start = rng.randrange(n - first)
            search._swap(start, first, rng.randint(1, n - start - first))
        else:
            search._improve_from(rng.randrange(n))
        fwd, back = prefix_sums(c, search.t)
        assert np.allclose(search.fwd, fwd) and np.allclose(search.back, back)
        assert search.pos == [search.t.index(v) for v in range(n)]


@given(st.integers(5, 10), st.integers(0, 10_000))
def test_on_symmetric_costs_no_improving_reversal_is_left(n, seed):
    """Tests the reversals' two ways in (a node's new out-arc, a node's new in-arc): with every arc
    a candidate and symmetric costs (a path costs the same either way), the local optimum has no
    improving 2-opt move, checked by trying every pair of arcs."""
    c = random_matrix(n, seed, integer=False)
    c = np.minimum(c, c.T)
    costs = matrix_costs(np.where(np.isfinite(c), c, 0.0), n - 1)
    search = Or3opt(costs.rows, list(range(n)), costs.candidates, in_candidates=costs.in_candidates)
    search.optimise()
    assert search.length == pytest.approx(tour_cost(c, search.t), abs=1e-9)
    t = search.t
    for i, j in itertools.combinations(range(n), 2):
        r, r1, b, b1 = t[i], t[(i + 1) % n], t[j], t[(j + 1) % n]
        if r1 == b or b1 == r:
            continue
        assert c[r, b] + c[r1, b1] - c[r, r1] - c[b, b1] >= -1e-9, (i, j)


def test_a_reversal_drives_the_path_backwards_at_its_true_cost():
    """Tests a directed reversal on a planted case: the optimum is the start with one path driven
    the other way (Or-3opt keeps every path's direction, so without reversals it stays put)."""
    n = 12
    c = np.full((n, n), 100.0)
    np.fill_diagonal(c, np.inf)
    best = [0, 1, 2, 3, 8, 7, 6, 5, 4, 9, 10, 11]
    for u, v in zip(best, best[1:] + best[:1]):
        c[u, v] = 1.0
    for u, v in zip(range(4, 8), range(5, 9)):  # the start's path 4 → 8 is cheap one way, dear back
        c[u, v] = 2.0
    c[3, 4] = c[8, 9] = 10.0
    start = list(range(n))
    costs = matrix_costs(c, n - 1)
    with_rev = Or3opt(costs.rows, start, costs.candidates, in_candidates=costs.in_candidates)
    with_rev.optimise()
    assert with_rev.length == pytest.approx(tour_cost(c, best)) == pytest.approx(12.0)
    assert rotations_equal(with_rev.t, best)
    without = Or3opt(costs.rows, start, costs.candidates, reversals=False)
    without.optimise()
    assert without.length == pytest.approx(tour_cost(c, start))


def test_reversals_run_on_near_symmetric_costs_only(monkeypatch):
    """Tests the gate: Euclidean costs with one-way noise take reversals; uniform random costs,
    a one-way sparse graph and ``ROUTEC_DIRECTED_REVERSALS=0`` do not."""
    rng = np.random.default_rng(3)
    p = rng.random((80, 2)) * 100
    d = np.sqrt(((p[:, None] - p[None]) ** 2).sum(-1)) * (1 + 0.2 * rng.random((80, 80)))
    np.fill_diagonal(d, np.inf)
    assert near_symmetric(matrix_costs(np.where(np.isfinite(d), d, 0.0)))
    assert not near_symmetric(matrix_costs(np.where(np.isfinite(c := random_matrix(80, 3)), c, 0.0)))
    n = 30
    one_way = arc_costs(n, np.arange(n), (np.arange(n) + 1) % n, np.ones(n))
    assert not near_symmetric(one_way)
    seen = []

    class Spy(Or3opt):
        def __init__(self, *args, **kwargs):
            seen.append(kwargs["reversals"])
            super().__init__(*args, **kwargs)

    monkeypatch.setattr(directed, "Or3opt", Spy)
    near = matrix_costs(np.where(np.isfinite(d), d, 0.0))
    chained_or3opt(near, list(range(80)), time.perf_counter() + 0.05)
    monkeypatch.setenv("ROUTEC_DIRECTED_REVERSALS", "0")
    chained_or3opt(near, list(range(80)), time.perf_counter() + 0.05)
    assert seen == [True, False]


@given(st.integers(3, 30), st.data())
def test_an_exchange_relinks_the_cycle_as_the_move_says(n, data):
    """Tests ``_exchange`` against the move written out: a, then b⁺ … c, then a⁺ … b, then c⁺ … —
    whichever of the three equivalent block swaps it writes."""
    tour = list(range(n))
    random.Random(n).shuffle(tour)
    c = random_matrix(n, n)
    search = search_on(c, tour, 2)
    i = data.draw(st.integers(0, n - 1))
    j = data.draw(st.integers(1, n - 2))
    k = data.draw(st.integers(j + 1, n - 1))
    rot = tour[i:] + tour[:i]
    a, b, cc = rot[0], rot[j], rot[k]
    expected = [a] + rot[j + 1 : k + 1] + rot[1 : j + 1] + rot[k + 1 :]
    search._exchange(a, b, cc)
    assert rotations_equal(search.t, expected)
    assert search.pos == [search.t.index(v) for v in range(n)]


@given(st.integers(8, 60), st.integers(0, 10_000))
def test_a_kick_changes_four_arcs_and_keeps_the_length_right(n, seed):
    """Tests the double bridge: a cycle through every node, exactly four arcs changed (so one Or-3opt
    move cannot undo it), the running length right, and its ends reported."""
    c = random_matrix(n, seed)
    search = search_on(c, list(range(n)), 3)
    before = set(zip(search.t, search.t[1:] + search.t[:1]))
    ends = search.kick(random.Random(seed))
    assert ends is not None and is_cycle(search.t, n)
    after = set(zip(search.t, search.t[1:] + search.t[:1]))
    assert len(before - after) == 4
    assert {v for arc in before - after for v in arc} <= set(ends)
    assert search.length == pytest.approx(tour_cost(c, search.t))


@given(st.integers(2, 40), st.integers(0, 10_000))
def test_the_patched_assignment_is_one_cycle_no_cheaper_than_the_assignment(n, seed):
    """Tests that the patched assignment visits every node once, costs at least the assignment
    bound, and is the assignment itself when that is already one cycle."""
    from scipy.optimize import linear_sum_assignment

    c = random_matrix(n, seed)
    finite = np.where(np.isfinite(c), c, missing_cost(c))
    tour = patched_assignment(finite)
    assert is_cycle(tour, n)
    rows, cols = linear_sum_assignment(finite)
    bound = float(finite[rows, cols].sum())
    assert tour_cost(finite, tour) >= bound - 1e-9
    succ = dict(zip(rows.tolist(), cols.tolist()))
    one, v = [0], succ[0]
    while v != 0:
        one.append(v)
        v = succ[v]
    if len(one) == n:
        assert tour_cost(finite, tour) == pytest.approx(bound)


@pytest.mark.parametrize("sparse", [False, True])
def test_the_search_drops_absent_arcs_and_never_adds_one(sparse):
    """Tests that from a start through absent arcs (cost ``missing``) the chained search returns a
    cycle of present arcs, and that absent arcs are in no candidate list — from a matrix and from
    arc arrays (a dict of out-arcs per node)."""
    n = 30
    c = random_matrix(n, 7)
    absent = np.random.default_rng(7).random((n, n)) < 0.3
    np.fill_diagonal(absent, True)
    missing = missing_cost(np.where(absent, np.inf, c))
    if sparse:
        tails, heads = np.nonzero(~absent)
        costs = arc_costs(n, tails, heads, c[tails, heads], missing)
        assert costs.rows[0][int(np.flatnonzero(absent[0])[0])] == missing
    else:
        costs = matrix_costs(np.where(absent, missing, c), missing=missing)
    assert all(not absent[u, v] for u, row in enumerate(costs.candidates) for v in row)
    assert all(c[u, row[i]] <= c[u, row[i + 1]] for u, row in enumerate(costs.candidates) for i in range(len(row) - 1))
    start = list(range(n))
    assert any(absent[a, b] for a, b in zip(start, start[1:] + start[:1]))
    result = chained_or3opt(costs, start, time.perf_counter() + 0.5)
    arcs = list(zip(result.tour, result.tour[1:] + result.tour[:1]))
    assert is_cycle(result.tour, n) and not any(absent[a, b] for a, b in arcs)
    assert result.cost == pytest.approx(tour_cost(c, result.tour))


@given(st.integers(8, 50), st.integers(0, 10_000))
def test_on_a_sparse_graph_every_kept_tour_uses_present_arcs_only(n, seed):
    """Tests the sparse rows end to end: a ring of cheap arcs plus random extra arcs (some one-way),
    started on the ring — every tour the search reports, and its result, use listed arcs only."""
    rng = np.random.default_rng(seed)
    ring = rng.permutation(n).tolist()
    arcs = {(a, b): float(rng.integers(5, 50)) for a, b in zip(ring, ring[1:] + ring[:1])}
    for _ in range(3 * n):
        a, b = (int(x) for x in rng.integers(0, n, 2))
        if a != b:
            arcs.setdefault((a, b), float(rng.integers(1, 50)))
    tails, heads = (np.array(x) for x in zip(*arcs))
    costs = arc_costs(n, tails, heads, np.array(list(arcs.values())), missing=n * 50.0 + 1)
    seen = []
    result = chained_or3opt(costs, ring, time.perf_counter() + 0.2, seed=seed, on_improve=lambda t, _c: seen.append(t[:]))
    for tour in [*seen, result.tour]:
        assert is_cycle(tour, n) and all((a, b) in arcs for a, b in zip(tour, tour[1:] + tour[:1]))
    assert result.cost <= sum(arcs[a, b] for a, b in zip(ring, ring[1:] + ring[:1])) + 1e-9


def test_the_chained_search_finds_a_planted_cheap_cycle():
    """Tests the search end to end: one directed cycle of cost-1 arcs hidden among costs 50–99 is
    found from the patched assignment of a matrix that hides it (its reverse costs 99)."""
    n = 80
    rng = np.random.default_rng(1)
    c = rng.integers(50, 100, (n, n)).astype(float)
    order = rng.permutation(n).tolist()
    for a, b in zip(order, order[1:] + order[:1]):
        c[a, b], c[b, a] = 1.0, 99.0
    np.fill_diagonal(c, missing_cost(c))
    result = chained_or3opt(matrix_costs(c, missing=missing_cost(c)), patched_assignment(c), time.perf_counter() + 3.0)
    assert result.cost == n


# ------------------------------------------------------------------ the ortools path


def directed_problem(n: int, seed: int, **kw) -> routec.Problem:
    rng = np.random.default_rng(seed)
    return routec.Problem.from_matrix(rng.integers(1, 100, (n, n)).astype(float), **kw)


def assert_route_with_ends(problem: routec.Problem, solution, start: int | None, end: int | None):
    """The solution's route is a route of ``problem`` (the evaluator's rules) from its fixed start to
    its fixed end; the lowered instance, for further checks."""
    inst = routec.lower(problem)
    assert inst.is_feasible([inst.index(v) for v in solution.route])
    if start is not None:
        assert solution.route[0] == f"v{start + 1}"
    if end is not None:
        assert solution.route[-1] == f"v{end + 1}"
    return inst


@pytest.mark.parametrize("route, start, end", [("closed", None, None), ("closed", 3, None), ("open", None, None),
                                                ("open", 5, None), ("open", None, 7), ("open", 5, 7)])
def test_ortools_solves_a_complete_directed_matrix_by_the_directed_search(route, start, end):
    """Tests that a complete directed matrix of 60 nodes, closed or open with any fixed ends, takes
    the directed search and gets a verified route no dearer than the nearest-neighbour order."""
    from routec.backends.ortools.backend import nearest_neighbour_route
    from routec.compiler.solving import prepare

    problem = directed_problem(60, 3, route=route, start=start, end=end)
    solution = routec.solve(problem, backend="ortools", time_limit=1.5)
    assert solution.status == routec.Status.FEASIBLE
    assert solution.info["path"].startswith("directed")
    inst = assert_route_with_ends(problem, solution, start, end)
    reduced = prepare(inst, "ortools").reduced  # what the backend sees: open routes closed through a dummy
    assert solution.cost <= reduced.cost(nearest_neighbour_route(reduced)) + 1e-9
    assert solution.info["reversals"] is False  # uniform random costs: reverse arcs unrelated


@pytest.mark.parametrize("route, start, end", [("closed", None, None), ("open", None, None), ("open", 5, None),
                                                ("open", None, 7), ("open", 5, 7)])
def test_near_symmetric_costs_take_reversals_and_keep_fixed_ends(route, start, end):
    """Tests the reversal moves end to end: Euclidean costs with one-way noise run them, and an
    open route's fixed ends hold (the dummy's arcs are one-way there: no reversal may drive one
    backwards), the route verified by the evaluator."""
    rng = np.random.default_rng(5)
    p = rng.random((70, 2)) * 100
    m = np.sqrt(((p[:, None] - p[None]) ** 2).sum(-1)) * (1 + 0.2 * rng.random((70, 70)))
    problem = routec.Problem.from_matrix(np.rint(m) + 1, route=route, start=start, end=end)
    solution = routec.solve(problem, backend="ortools", time_limit=1.5)
    assert solution.status == routec.Status.FEASIBLE and solution.info["reversals"] is True
    assert_route_with_ends(problem, solution, start, end)


def test_only_dense_directed_instances_take_the_directed_path():
    """Tests the gate: symmetric, sparse, small and group instances keep their own paths."""
    big = DIRECTED_NODES + 2
    assert dense_directed_costs(routec.lower(directed_problem(big, 1, route="closed"))) is not None
    assert dense_directed_costs(routec.lower(directed_problem(DIRECTED_NODES - 1, 1, route="closed"))) is None
    sym = np.random.default_rng(2).integers(1, 100, (big, big)).astype(float)
    assert dense_directed_costs(routec.lower(routec.Problem.from_matrix(sym + sym.T, route="closed"))) is None
    sparse = np.random.default_rng(3).integers(1, 100, (big, big)).astype(float)
    sparse[np.random.default_rng(3).random((big, big)) < 0.2] = np.inf
    assert dense_directed_costs(routec.lower(routec.Problem.from_matrix(sparse, route="closed"))) is None


def test_a_warm_start_is_the_directed_search_start():
    """Tests that a route given as warm start is used (and kept if nothing beats it), and that a
    non-route is ignored with a note."""
    inst = routec.lower(directed_problem(60, 4, route="closed"))
    first = routec.solve(inst, backend="ortools", time_limit=0.5)
    again = routec.solve(inst, backend="ortools", time_limit=0.3, warm_start=[inst.index(v) for v in first.route])
    assert again.info["warm_start"] == "used" and again.cost <= first.cost + 1e-9
    ignored = routec.solve(inst, backend="ortools", time_limit=0.3, warm_start=[0, 1, 2])
    assert ignored.info["warm_start"].startswith("not a route") and ignored.status == routec.Status.FEASIBLE


def one_way_panel(nodes: int, both_ways: bool) -> routec.Problem:
    """A generated panel whose moves cost 30 % more towards lower-numbered nodes: every edge two
    arcs (``both_ways``), else one arc per edge, its direction at random."""
    from routec.generate import generate

    inst = routec.lower(generate("panel", nodes, int(2.5 * nodes), seed=1))
    m = np.full((nodes, nodes), np.inf)
    t, h, c = inst.tails, inst.heads, inst.costs
    m[t, h] = c * (1 + 0.3 * (t > h))
    if not both_ways:
        drop = np.random.default_rng(1).random((nodes, nodes)) < 0.5
        m[np.triu(drop, 1)] = np.inf
        m[np.tril(~drop.T, -1)] = np.inf
    return routec.Problem.from_matrix(m, route="open")


def test_a_sparse_directed_panel_gets_a_route_from_its_two_way_arcs():
    """Tests the sparse directed path: 400 viewpoints, every edge two arcs of different costs
    (before: no route from the look-ahead DFS or CP-SAT's circuit) — a verified route, first built
    on the two-way arcs, then searched."""
    problem = one_way_panel(400, both_ways=True)
    solution = routec.solve(problem, backend="ortools", time_limit=4)
    assert solution.status == routec.Status.FEASIBLE
    assert solution.info["path"].startswith("directed") and "two-way arcs" in solution.info["first_route"]
    inst = routec.lower(problem)
    assert inst.is_feasible([inst.index(v) for v in solution.route])


def test_a_sparse_one_way_graph_keeps_the_routing_path():
    """Tests the fallback: with no two-way arcs there is no undirected construction, so the
    routing model's path runs (its own first-route searches), as before the directed search."""
    from routec.backends.search.directed import bidirectional_route
    from routec.compiler.solving import prepare

    inst = prepare(routec.lower(one_way_panel(400, both_ways=False)), "ortools").reduced
    order, how = bidirectional_route(inst, time.perf_counter() + 1, seed=0)
    assert order is None and how["first_route"].startswith("none")
    solution = routec.solve(inst, backend="ortools", time_limit=1)
    assert "path" not in solution.info or not solution.info["path"].startswith("directed")


def test_mip_highs_starts_a_sparse_directed_panel_from_its_two_way_arcs():
    """Tests that mip:highs reports a verified route (feasible, with its bound) on a 400-viewpoint
    panel with two differently priced arcs per edge, where its depth-first search found none."""
    problem = one_way_panel(400, both_ways=True)
    solution = routec.solve(problem, backend="mip:highs", time_limit=10)
    assert solution.status in (routec.Status.FEASIBLE, routec.Status.OPTIMAL)
    inst = routec.lower(problem)
    assert inst.is_feasible([inst.index(v) for v in solution.route])
    assert solution.bound is None or solution.bound <= solution.cost + 1e-6


@given(st.integers(5, 30), st.integers(0, 10_000))
def test_matrix_rows_as_views_search_exactly_as_lists(n, seed):
    """Tests that above ``LIST_ROWS_MAX`` nodes (rows read through memoryviews of the matrix, no float
    object per arc) Or-3opt makes exactly the moves it makes on list rows."""
    from routec.backends.search import directed

    c = np.where(np.isfinite(random_matrix(n, seed)), random_matrix(n, seed), 0.0)
    as_lists = matrix_costs(c, 4)
    limit = directed.LIST_ROWS_MAX
    try:
        directed.LIST_ROWS_MAX = 2
        as_views = matrix_costs(c, 4)
    finally:
        directed.LIST_ROWS_MAX = limit
    assert isinstance(as_views.rows[0], memoryview) and isinstance(as_lists.rows[0], list)
    assert as_views.candidates == as_lists.candidates
    runs = [Or3opt(costs.rows, list(range(n)), costs.candidates) for costs in (as_lists, as_views)]
    for run in runs:
        run.optimise()
    assert runs[0].t == runs[1].t and runs[0].length == runs[1].length


def test_sigint_during_the_directed_search_prints_the_route(tmp_path):
    """Tests that SIGINT to `routec solve` on a 300-node ATSP matrix (the directed search's chained
    Or-3opt) prints a verified route and exits 130 within 2 s."""
    from interrupting import interrupt_solve

    n = 300
    m = np.random.default_rng(5).integers(1, 1000, (n, n))
    np.fill_diagonal(m, 9999)
    path = tmp_path / "r300.atsp"
    path.write_text(f"NAME : r300\nTYPE : ATSP\nDIMENSION : {n}\nEDGE_WEIGHT_TYPE : EXPLICIT\n"
                    "EDGE_WEIGHT_FORMAT : FULL_MATRIX\nEDGE_WEIGHT_SECTION\n"
                    + "".join(" ".join(map(str, row)) + "\n" for row in m.tolist()) + "EOF\n")
    run = interrupt_solve(path, "ortools", after_s=4)
    assert run.returncode == 130 and "Traceback" not in run.stderr
    assert run.data["status"] == "feasible" and run.data["interrupted"] and len(run.data["route"]) == n
    assert run.seconds_to_stop < 2.0

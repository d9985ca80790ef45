"""Comb cuts for the walk MIP (backends/mip/walk_combs.py): every row returned is violated at the
point and valid for every closed walk — checked against all walks of small graphs, by brute force."""

from __future__ import annotations

import functools
import itertools

import numpy as np
from hypothesis import event, given
from hypothesis import strategies as st
from routec.backends.mip.walk import build_walk, solve_walk
from routec.backends.mip.walk_combs import MIN_VIOLATION, comb_cuts, comb_row
from routec.compiler.instance import Instance, same_cost
from routec.compiler.plan import Plan
from routec.compiler.solution import Status
from routec.compiler.solving import solve
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from test_walk_mip import walk_instance

PRISM = [(0, 1), (1, 2), (0, 2), (3, 4), (4, 5), (3, 5), (0, 3), (1, 4), (2, 5)]
#: Small graphs with fractional 2-matching points: the prism, the prism with a chord, the cube,
#: and a 7-node graph of two triangles joined by a path of rungs.
GRAPHS = [
    PRISM,
    [*PRISM, (0, 4), (2, 3)],
    [(0, 1), (1, 2), (2, 3), (0, 3), (4, 5), (5, 6), (6, 7), (4, 7), (0, 4), (1, 5), (2, 6), (3, 7)],
    [(0, 1), (1, 2), (0, 2), (3, 4), (4, 5), (3, 5), (0, 3), (1, 6), (6, 4), (2, 5)],
]


def arrays(edges):
    t = np.array([min(e) for e in edges])
    h = np.array([max(e) for e in edges])
    return t, h, int(max(h.max(), t.max()) + 1)


@functools.cache
def closed_walks(graph: int) -> np.ndarray:
    """Every edge multiset (multiplicities 0–2) with even degrees ≥ 2 that connects all nodes."""
    t, h, n = arrays(GRAPHS[graph])
    m = len(t)
    points = np.array(list(itertools.product((0, 1, 2), repeat=m)), np.int8)
    degree = np.zeros((len(points), n), np.int64)
    for k in range(m):
        degree[:, t[k]] += points[:, k]
        degree[:, h[k]] += points[:, k]
    points = points[np.all((degree % 2 == 0) & (degree >= 2), axis=1)]
    keep = []
    for x in points:
        on = x > 0
        graph_of_x = coo_matrix((np.ones(on.sum()), (t[on], h[on])), shape=(n, n))
        keep.append(connected_components(graph_of_x, directed=False)[0] == 1)
    return points[np.asarray(keep)].astype(float)


@functools.cache
def lp_point(graph: int, seed: int) -> np.ndarray:
    """The walk LP's optimum with every connectivity cut (all node sets, by brute force), for
    random costs: the points the MIP's comb rounds see, some of them cut by combs."""
    from scipy.optimize import linprog

    t, h, n = arrays(GRAPHS[graph])
    rng = np.random.default_rng(seed)
    cost = rng.choice([1.0, 10.0], size=len(t)) + rng.uniform(0, 0.5, size=len(t))
    rows = []
    for size in range(1, n):
        for nodes in itertools.combinations(range(n), size):
            inside = np.zeros(n, bool)
            inside[list(nodes)] = True
            rows.append(-(inside[t] != inside[h]).astype(float))  # x(δ(S)) ≥ 2 (degree ≥ 2 for |S| = 1)
    res = linprog(cost, A_ub=np.array(rows), b_ub=np.full(len(rows), -2.0), bounds=(0, 2), method="highs")
    assert res.status == 0
    return res.x


def row_value(row, x) -> float:
    idx, val, _, _ = row
    return float(np.dot(val, np.asarray(x)[idx]))


@given(st.integers(0, len(GRAPHS) - 1), st.integers(0, 10_000), st.booleans())
def test_every_comb_is_violated_and_valid_for_every_walk(graph, seed, random_point):
    """Tests that each comb comb_cuts returns is violated at the point and satisfied by every
    closed walk of the graph (all of them, enumerated); points are connectivity-LP optima for
    random costs, or random values in halves."""
    t, h, n = arrays(GRAPHS[graph])
    if random_point:
        x = np.random.default_rng(seed).choice([0.0, 0.5, 0.5, 1.0, 1.0, 1.5, 2.0], size=len(t))
    else:
        x = lp_point(graph, seed % 200)
    walks = closed_walks(graph)
    for row in comb_cuts(t, h, n, x):
        idx, val, lo, hi = row
        assert hi == np.inf and len(idx) > 0
        assert row_value(row, x) < lo - MIN_VIOLATION
        assert np.all(walks[:, idx] @ val >= lo - 1e-9)


def test_random_points_find_combs():
    """Tests that the property above is not vacuous: connectivity-LP optima on these graphs do get
    combs (fractional ones, for some costs)."""
    found = 0
    for graph, seed in itertools.product(range(len(GRAPHS)), range(200)):
        t, h, n = arrays(GRAPHS[graph])
        found += len(comb_cuts(t, h, n, lp_point(graph, seed)))
    assert found >= 10


def test_the_prism_point_gets_its_comb():
    """Tests that the prism's fractional 2-matching (triangles at ½, rungs at 1) is cut by the comb
    with a triangle as handle and the three rungs as teeth: 3 + 3·2 = 9 < 10."""
    t, h, n = arrays(PRISM)
    x = np.array([0.5] * 6 + [1.0] * 3)
    rows = comb_cuts(t, h, n, x)
    assert rows
    want = comb_row(t, h, n, [0, 1, 2], [6, 7, 8])
    assert any(np.array_equal(r[0], want[0]) and np.array_equal(r[1], want[1]) for r in rows)
    assert want[2] == 10 and row_value(want, x) == 9


def test_comb_row_counts_each_edge_once_per_set_it_crosses():
    """Tests comb_row against the definition: an edge's coefficient is the number of the handle and
    teeth it crosses (a tooth's own edge crosses the handle only)."""
    t, h, n = arrays(PRISM)
    idx, val, lo, _ = comb_row(t, h, n, [0, 1, 2], [6, 7, 8])
    coef = dict(zip(idx.tolist(), val.tolist()))
    assert coef == {0: 2, 1: 2, 2: 2, 3: 2, 4: 2, 5: 2, 6: 1, 7: 1, 8: 1}
    assert lo == 10


def test_combs_lift_the_walk_lp_and_the_mip_still_proves_the_optimum():
    """Tests the walk MIP on the prism with dear triangle edges (10) and cheap rungs (1): the
    connectivity LP stops at the fractional point (33), a comb cuts it, and the proven optimum is
    the brute-force one."""
    cost = {e: (1.0 if e in PRISM[6:] else 10.0) for e in PRISM}
    inst = walk_instance(6, [(a, b, cost[(a, b)]) for a, b in PRISM])
    walks = closed_walks(0)
    best = float((walks @ np.array([cost[e] for e in PRISM])).min())
    status, walk, _, info = solve_walk(build_walk(inst), 30, lambda: False)
    assert status == "optimal"
    assert info["combs"] >= 1
    assert best > 33.0
    plan = Plan.of_walk(walk)
    assert inst.is_feasible(plan) and inst.cost(plan) == best


def mesh_like_walk(n: int, seed: int, closed: bool, near: int = 3) -> Instance:
    """Points in the unit square joined to their ``near`` nearest neighbours (Euclidean costs): the
    sparse, near-planar graphs of meshed parts, where leaves force revisits and combs appear."""
    rng = np.random.default_rng(seed)
    p = rng.random((n, 2))
    d = np.linalg.norm(p[:, None] - p[None], axis=2)
    edges = {(min(a, b), max(a, b)) for a in range(n) for b in np.argsort(d[a])[1 : near + 1].tolist()}
    return walk_instance(n, [(a, b, float(d[a, b])) for a, b in sorted(edges)], closed)


@given(st.integers(8, 14), st.integers(0, 2**32 - 1), st.booleans(), st.sampled_from([3, 4]))
def test_walk_mip_proves_the_exact_optimum_on_mesh_like_walks(n, seed, closed, near):
    """Tests that the walk MIP (connectivity, combs, every met point's pieces, the bound test)
    proves the optimum the Held–Karp backend finds on the closure, open and closed."""
    inst = mesh_like_walk(n, seed, closed, near)
    reference = solve(inst, "exact", time_limit=60, static_check=False)
    status, walk, _, info = solve_walk(build_walk(inst), 60, lambda: False)
    event(f"combs {'> 0' if info['combs'] else '0'}")
    if reference.status is Status.INFEASIBLE:
        assert status == "infeasible"
        return
    assert status == "optimal"
    plan = Plan.of_walk(walk)
    assert inst.is_feasible(plan) and same_cost(inst.cost(plan), reference.cost)

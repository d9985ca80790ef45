"""Blossom separation (backends/mip/combs.py) and the cut pool: cuts are violated, and valid for every route."""

from __future__ import annotations

import itertools

import numpy as np
from hypothesis import given
from hypothesis import strategies as st
from routec.backends.mip import model as mip_model
from routec.backends.mip.combs import _flow_tree_sides, blossom_cuts, blossom_row, serves
from routec.backends.mip.cutpool import CutRows
from routec.backends.mip.solvers import _root_cuts, highs_model
from routec.compiler.instance import Instance
from strategies import instances


def _prism() -> Instance:
    """Two triangles {0, 1, 2} and {3, 4, 5} joined by the three edges 0–3, 1–4, 2–5."""
    pairs = [(0, 1), (1, 2), (0, 2), (3, 4), (4, 5), (3, 5), (0, 3), (1, 4), (2, 5)]
    ii = [a for a, _ in pairs] + [b for _, b in pairs]
    jj = [b for _, b in pairs] + [a for a, _ in pairs]
    return Instance(name="prism", names=tuple(f"v{k}" for k in range(6)), closed=True, tails=ii, heads=jj,
                    costs=[1.0] * len(ii))


def _row_value(row, x: np.ndarray) -> tuple[float, float, float]:
    idx, val, lo, hi = row
    return float(np.dot(val, x[idx])), lo, hi


def _tours(f: mip_model.Formulation) -> list[np.ndarray]:
    """The route values of every Hamiltonian cycle of the model graph (brute force, tiny graphs)."""
    out = []
    for rest in itertools.permutations(range(1, f.num_nodes)):
        values = mip_model.route_values(f, [0, *rest])
        if values is not None:
            out.append(values)
    return out


def test_blossom_found_on_the_fractional_prism_point():
    """Tests that the classic blossom point (triangles at 1/2, joining edges at 1) is cut, and no tour is."""
    f = mip_model.build(_prism(), "dfj")
    assert serves(f)
    x = np.zeros(f.num_cols)
    for k, (a, b) in enumerate(zip(f.route_tails.tolist(), f.route_heads.tolist())):
        x[k] = 0.5 if (a < 3) == (b < 3) else 1.0
    assert mip_model.fractional_cut_sets(f, x) == []  # every subtour inequality holds
    cuts = blossom_cuts(f, x)
    assert cuts
    tours = _tours(f)
    assert tours
    for row in cuts:
        value, lo, hi = _row_value(row, x)
        assert value < lo - 1e-4 or value > hi + 1e-4
        for t in tours:
            value, lo, hi = _row_value(row, t)
            assert lo - 1e-9 <= value <= hi + 1e-9


def test_the_three_forms_of_a_blossom_are_one_inequality():
    """Tests that the chosen sparsest form agrees with x(δ(H)∖T) − x(T) ≥ 1 − |T| on every 2-matching point."""
    f = mip_model.build(_prism(), "dfj")
    teeth = [k for k, (a, b) in enumerate(zip(f.route_tails.tolist(), f.route_heads.tolist())) if (a < 3) != (b < 3)]
    row = blossom_row(f, [0, 1, 2], teeth)
    crossing = [k for k in range(f.num_route) if (f.route_tails[k] < 3) != (f.route_heads[k] < 3)]
    for values in itertools.product([0.0, 0.5, 1.0], repeat=f.num_route):
        x = np.asarray(values)
        degree = np.bincount(np.concatenate([f.route_tails, f.route_heads]), weights=np.concatenate([x, x]),
                             minlength=f.num_nodes)
        if not np.allclose(degree, 2.0):
            continue
        canonical = sum(x[k] for k in crossing if k not in teeth) - sum(x[k] for k in teeth) >= 1 - len(teeth) - 1e-9
        value, lo, hi = _row_value(row, x)
        assert (lo - 1e-9 <= value <= hi + 1e-9) == canonical


def test_directed_and_two_node_models_get_no_blossoms():
    """Tests that blossoms are only separated where they are valid: undirected 0/1 edge models."""
    arcs = ([0, 1, 2, 3, 1, 2, 3, 0], [1, 2, 3, 0, 0, 1, 2, 3])
    directed = Instance(name="d", names=tuple(f"v{k}" for k in range(4)), closed=True, tails=arcs[0], heads=arcs[1],
                        costs=[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0])
    assert not serves(mip_model.build(directed, "dfj"))
    two = Instance(name="t", names=("a", "b"), closed=True, tails=[0, 1], heads=[1, 0], costs=[1.0, 1.0])
    assert not serves(mip_model.build(two, "dfj"))


@given(instances(min_n=4, max_n=7, closed=True, directed=False), st.data())
def test_blossoms_never_cut_off_a_route(inst, data):
    """Tests that every blossom found at a random point holds for every route (and is violated there on degree 2)."""
    f = mip_model.build(inst, "dfj")
    if not serves(f):
        return
    x = np.zeros(f.num_cols)
    x[: f.num_route] = data.draw(st.lists(st.sampled_from([0.0, 0.5, 1.0]), min_size=f.num_route, max_size=f.num_route))
    cuts = blossom_cuts(f, x)
    tours = _tours(f) if cuts else []
    degree = np.bincount(np.concatenate([f.route_tails, f.route_heads]),
                         weights=np.concatenate([x[: f.num_route]] * 2), minlength=f.num_nodes)
    on_degree_rows = np.allclose(degree, 2.0)  # LP points are: the sparsest form relies on it
    for row in cuts:
        value, lo, hi = _row_value(row, x)
        assert not on_degree_rows or value < lo - 1e-4 or value > hi + 1e-4
        for t in tours:
            value, lo, hi = _row_value(row, t)
            assert lo - 1e-9 <= value <= hi + 1e-9


def _cut(a, b, w, side: set[int]) -> float:
    return float(sum(c for u, v, c in zip(a, b, w) if (u in side) != (v in side)))


@given(st.integers(4, 8).flatmap(lambda k: st.lists(
    st.tuples(st.integers(0, k - 1), st.integers(0, k - 1), st.integers(1, 16)), min_size=k, max_size=3 * k)))
def test_flow_tree_sides_are_minimum_cuts(edges):
    """Each side Gusfield's tree yields is a minimum cut: no pair it separates has a smaller one
    (brute force over every node set), and a connected component of k nodes yields k − 1 sides."""
    edges = [(u, v, c / 32) for u, v, c in edges if u != v]
    if not edges:
        return
    a, b, w = (np.array(col) for col in zip(*edges))
    n = int(max(a.max(), b.max())) + 1
    comp = mip_model._components(n, a, b, np.ones(len(a), bool))
    subsets = [set(s) for r in range(1, n) for s in itertools.combinations(range(n), r)]

    def min_cut(u: int, v: int) -> float:
        return min(_cut(a, b, w, s) for s in subsets if (u in s) != (v in s))

    sides = list(_flow_tree_sides(n, a, b, w))
    sizes = np.bincount(comp[np.unique(np.concatenate([a, b]))])
    assert len(sides) == sum(int(k) - 1 for k in sizes if k >= 4)
    for side in sides:
        inside = set(side)
        piece = set(np.flatnonzero(comp == comp[side[0]]).tolist())
        outside = piece - inside
        assert inside < piece and outside
        value = _cut(a, b, w, inside)
        assert abs(value - max(min_cut(u, v) for u in inside for v in outside)) < 1e-5


@given(instances(min_n=4, max_n=7, closed=True, directed=False))
def test_root_cuts_keep_the_optimum(inst):
    """Tests that the root loop (subtours, blossoms, pool) bounds below the cheapest route and keeps it feasible."""
    f = mip_model.build(inst, "dfj")
    if not serves(f):
        return
    tours = _tours(f)
    h = highs_model(f)
    rows = CutRows(h, f.num_rows)
    _, bound, _ = _root_cuts(h, f, None, rows)
    kept = rows.active + list(rows.pool.values())
    for t in tours:
        for row in kept:
            value, lo, hi = _row_value(row, t)
            assert lo - 1e-9 <= value <= hi + 1e-9
    if tours and np.isfinite(bound):
        best = min(float(np.dot(f.col_cost[: f.num_route], t)) for t in tours)
        assert bound <= best + 1e-6


def test_slack_rows_go_to_the_pool_and_come_back_when_violated(tsplib_dir):
    """Tests that slack root cuts leave the model, sticky ones stay, and a violated pooled cut is returned."""
    from routec.compiler.lower import lower
    from routec.dsl import load

    f = mip_model.build(lower(load(tsplib_dir / "eil51.tsp")), "dfj")
    h = highs_model(f)
    rows = CutRows(h, f.num_rows)
    _root_cuts(h, f, None, rows)
    assert h.getNumRow() == f.num_rows + len(rows.active)
    assert rows.pool  # eil51's root loop leaves slack cuts behind
    for row in list(rows.pool.values())[:20]:
        idx, val, _, hi = row
        x = np.zeros(h.getNumCol())
        if np.isfinite(hi):  # "x(E(S)) (+ teeth) ≤ hi", all coefficients 1: put hi + 1 on them
            x[idx] = (hi + 1) / len(idx)
        else:  # "x(δ(S)) ≥ 2" or "x(δ(H)∖T) − x(T) ≥ 1 − |T|": 0 on δ, 1 on the teeth
            x[idx[val < 0]] = 1.0
        assert any(r is row for r in rows.violated_in_pool(x))

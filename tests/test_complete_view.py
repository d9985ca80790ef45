"""Complete instances read through one matrix (backends/search/graph.py, compiler/lower.py,
compiler/instance.py, compiler/analysis.py): every shortcut gives exactly what the general path gives."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from routec.backends.search import graph as graph_module
from routec.backends.search.graph import CompleteRow, cycle_view
from routec.backends.search.greedy import greedy_cycle
from routec.backends.search.large import lower_bound
from routec.backends.search.lk import LinKernighan
from routec.compiler.analysis import analyze
from routec.compiler.instance import Instance
from routec.compiler.lower import _complete_arcs


def _complete(n: int, seed: int, *, whole: bool, closed: bool = True, start=None, end=None,
              asymmetric: bool = False) -> Instance:
    rng = np.random.default_rng(seed)
    xy = rng.random((n, 2)) * 100
    c = np.hypot(*(xy[:, None, :] - xy[None, :, :]).transpose(2, 0, 1))
    if whole:  # TSPLIB's rounded distances: many ties
        c = np.rint(c / 10)
    if asymmetric:
        c = c + rng.integers(0, 2, size=c.shape)
    ii, jj = np.nonzero(~np.eye(n, dtype=bool))
    return Instance("k", tuple(f"v{k}" for k in range(n)), closed, ii, jj, c[ii, jj], start=start, end=end)


ROUTES = st.sampled_from(["closed", "open", "open from v0", "open to v1", "closed from v2"])


def _instance(n: int, seed: int, whole: bool, route: str) -> Instance:
    closed = route.startswith("closed")
    start = 0 if route == "open from v0" else (2 if route == "closed from v2" else None)
    end = 1 if route == "open to v1" else None
    return _complete(n, seed, whole=whole, closed=closed, start=start, end=end)


def _dict_view(inst: Instance):
    with pytest.MonkeyPatch.context() as m:
        m.setattr(graph_module, "_complete_matrix", lambda *args: None)
        return cycle_view(inst)


@settings(deadline=None)
@given(n=st.integers(3, 40), seed=st.integers(0, 10_000), whole=st.booleans(), route=ROUTES,
       rows=st.sampled_from(["lists", "memoryviews"]))
def test_the_matrix_view_reads_and_searches_as_the_dict_view(n, seed, whole, route, rows):
    """Tests that a complete instance's matrix-backed view (its rows lists of floats, or memoryviews
    of the matrix as above LIST_ROWS_MAX) has the dict view's rows (keys, order, costs), candidate
    lists, lower bound, weights, greedy tour and LK local optimum."""
    inst = _instance(n, seed, whole, route)
    with pytest.MonkeyPatch.context() as m:
        m.setattr(graph_module, "LIST_ROWS_MAX", 0 if rows == "memoryviews" else graph_module.LIST_ROWS_MAX)
        fast = cycle_view(inst)
    slow = _dict_view(inst)
    assert (fast is None) == (slow is None)
    if fast is None:
        return
    g, h = fast.graph, slow.graph
    assert (fast.node_of, fast.begin, fast.kind, fast.h2) == (slow.node_of, slow.begin, slow.kind, slow.h2)
    if g.matrix is None:  # a fixed end of a path: two hubs, not complete
        assert route in ("open from v0", "open to v1", "closed from v2") or n < 3
        return
    assert all(isinstance(row, CompleteRow) for row in g.cost) and not any(isinstance(r, CompleteRow) for r in h.cost)
    for row, ref in zip(g.cost, h.cost):
        assert list(row) == list(ref) and dict(row) == ref and sorted(row.values()) == sorted(ref.values())
    for k in (1, 2, 3, 5, 8, 10):
        assert g.candidates(k).lists == h.candidates(k).lists
    assert lower_bound(g) == lower_bound(h)
    assert np.array_equal(g.weights(np.inf), h.weights(np.inf))
    tour = greedy_cycle(g, 5)
    assert tour == greedy_cycle(h, 5)
    if tour is not None:
        fast_lk, slow_lk = LinKernighan(g.candidates(5), tour), LinKernighan(h.candidates(5), tour)
        fast_lk.optimise(deadline=float("inf"))
        slow_lk.optimise(deadline=float("inf"))
        assert fast_lk.t == slow_lk.t and fast_lk.length == slow_lk.length


@pytest.mark.parametrize("through", ["list", "memoryview"])
def test_a_complete_row_reads_as_the_dict_of_every_other_node(through):
    """Tests CompleteRow's mapping: keys are the other nodes ascending; the node itself, negative and
    out-of-range keys are missing (KeyError, ``get`` default), as in a dict row."""
    costs = [3.0, 0.0, 1.5, 2.0]
    row = CompleteRow(costs if through == "list" else memoryview(np.array(costs)), 1)
    assert list(row) == [0, 2, 3] and len(row) == 3 and row.values() == [3.0, 1.5, 2.0]
    assert dict(row.items()) == {0: 3.0, 2: 1.5, 3: 2.0}
    assert 2 in row and np.int64(3) in row and 1 not in row and -1 not in row and 4 not in row and "x" not in row
    for missing in (1, -1, 4):
        with pytest.raises(KeyError):
            row[missing]
        assert row.get(missing) is None
    assert row[np.int64(2)] == 1.5


def test_large_complete_rows_read_the_matrix_without_a_float_per_edge():
    """Tests that above LIST_ROWS_MAX nodes the rows are views of the matrix, and read its costs."""
    n = graph_module.LIST_ROWS_MAX + 1
    rng = np.random.default_rng(0)
    matrix = rng.random((n, n))
    np.fill_diagonal(matrix, np.inf)
    rows = graph_module._rows(matrix)
    assert isinstance(rows[5].costs, memoryview) and rows[5][7] == matrix[5, 7] and rows[7][5] == matrix[7, 5]
    assert isinstance(graph_module._rows(matrix[:50, :50])[5].costs, list)


@settings(deadline=None)
@given(n=st.integers(2, 30), seed=st.integers(0, 10_000), asymmetric=st.booleans())
def test_a_complete_instance_is_symmetric_and_analysed_as_the_general_path_says(n, seed, asymmetric):
    """Tests Instance.complete, and that the complete shortcuts of ``symmetric`` and ``analyze`` agree
    with the general sort and searches."""
    inst = _complete(n, seed, whole=True, asymmetric=asymmetric)
    assert inst.complete
    fast_symmetric, fast = inst.symmetric, analyze(inst)
    with pytest.MonkeyPatch.context() as m:
        m.setattr(Instance, "complete", property(lambda self: False))
        again = _complete(n, seed, whole=True, asymmetric=asymmetric)
        assert again.symmetric == fast_symmetric
        assert analyze(again) == fast
    assert not Instance("one", ("a", "b"), True, [0], [1], [1.0]).complete


@settings(deadline=None)
@given(n=st.integers(2, 25), seed=st.integers(0, 10_000))
def test_lowering_every_pair_gives_the_sorted_arcs(n, seed):
    """Tests that each pair listed once (any order, either orientation) lowers straight to the arcs
    sorted by (tail, head), and that a pair listed twice falls back to the general path."""
    rng = np.random.default_rng(seed)
    a, b = np.triu_indices(n, 1)
    order = rng.permutation(len(a))
    flip = rng.random(len(a)) < 0.5
    src, dst = np.where(flip, b, a)[order], np.where(flip, a, b)[order]
    cost = rng.integers(0, 9, len(a)).astype(float)
    tails, heads, costs = _complete_arcs(n, src, dst, cost)
    all_t, all_h, all_c = np.concatenate([src, dst]), np.concatenate([dst, src]), np.concatenate([cost, cost])
    by_arc = np.lexsort((all_h, all_t))
    assert np.array_equal(tails, all_t[by_arc]) and np.array_equal(heads, all_h[by_arc])
    assert np.array_equal(costs, all_c[by_arc])
    if len(a) >= 2:
        src[0], dst[0] = dst[1], src[1]  # the second pair twice, the first missing
        assert _complete_arcs(n, src, dst, cost) is None

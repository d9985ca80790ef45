"""The GTSP search's sparse cost stores (backends/search/costs.py) read as a dense matrix would."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st
from routec.backends.search.costs import BlockCosts, SparseCosts, block_costs

MISSING = 1e6


@st.composite
def arcs_and_parts(draw):
    """Random arcs (repeats and self-loops included) over up to 12 nodes, and a random partition."""
    size = draw(st.integers(1, 12))
    node = st.integers(0, size - 1)
    arcs = draw(st.lists(st.tuples(node, node, st.integers(0, 50)), max_size=60))
    labels = draw(st.lists(st.integers(0, size - 1), min_size=size, max_size=size))
    part = np.unique(labels, return_inverse=True)[1].ravel()  # parts 0 .. parts - 1, each used
    t, h, c = (np.asarray([a[k] for a in arcs], dtype=np.int64 if k < 2 else float) for k in range(3))
    return size, t, h, c, part


def reference(size, t, h, c):
    """The dense matrix: the cheapest of repeated arcs, MISSING elsewhere and on the diagonal."""
    ref = np.full((size, size), MISSING)
    for a, b, cost in zip(t, h, c):
        if a != b:
            ref[a, b] = min(ref[a, b], cost)
    return ref


@given(arcs_and_parts())
def test_both_stores_read_every_cost_as_the_dense_matrix(case):
    """Tests every read form the search uses (element arrays, broadcasting, np.ix_, scalars) on
    both stores against a dense matrix built arc by arc."""
    size, t, h, c, part = case
    ref = reference(size, t, h, c)
    i, j = np.meshgrid(np.arange(size), np.arange(size), indexing="ij")
    for store in (BlockCosts(size, t, h, c, MISSING, part), SparseCosts(size, t, h, c, MISSING)):
        assert np.array_equal(store[i, j], ref)
        rows, cols = np.arange(size)[::-1], np.arange(size)
        assert np.array_equal(store[rows[:, None], cols[None, :]], ref[rows[:, None], cols[None, :]])
        assert np.array_equal(store[np.ix_(rows, cols)], ref[np.ix_(rows, cols)])
        value = store[0, size - 1]
        assert isinstance(value, float) and value == ref[0, size - 1]
        assert store.shape == (size, size)


def test_the_blocks_give_way_to_the_keys_when_they_would_not_pay():
    """Tests that the block store is chosen for a meshed part's shape (few poses per patch, each
    patch joined to a few) and the sorted keys for thousands of singleton parts with few arcs,
    whose parts × parts table alone would be the n² array the sparse store exists to avoid."""
    patches, poses = 400, 6
    size = patches * poses
    part = np.repeat(np.arange(patches), poses)
    a, b = np.meshgrid(np.arange(poses), np.arange(poses), indexing="ij")
    t = np.concatenate([p * poses + a.ravel() for p in range(patches)])
    h = np.concatenate([((p + 1) % patches) * poses + b.ravel() for p in range(patches)])
    costs = np.ones(len(t))
    assert isinstance(block_costs(size, t, h, costs, MISSING, part), BlockCosts)
    ring = np.arange(5000)
    lone = block_costs(5000, ring, (ring + 1) % 5000, np.ones(5000), MISSING, ring)
    assert isinstance(lone, SparseCosts)
    assert lone[4999, 0] == 1.0 and lone[0, 4999] == MISSING

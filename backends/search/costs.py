"""A cost matrix read like a dense numpy one, kept as sorted arc keys: memory O(arcs), not n².

Why: the GTSP search (gtsp.py) reads its costs by numpy fancy indexing (``c[i, j]`` with index
arrays that broadcast, ``c[np.ix_(a, b)]``). A meshed part with several candidate poses per patch
has 5,000+ nodes; its dense matrix is refused (Instance.dense_costs), so such instances found no
route at all. Here every read is one ``searchsorted`` over the arc keys, a few times slower than
a dense read, and the search itself is unchanged.
"""

from __future__ import annotations

import numpy as np


class SparseCosts:
    """``c[i, j]``: the cost of arc i → j, ``missing`` where none is listed (the diagonal too)."""

    def __init__(self, size: int, tails: np.ndarray, heads: np.ndarray, costs: np.ndarray, missing: float):
        keys = np.asarray(tails, np.int64) * size + np.asarray(heads, np.int64)
        costs = np.asarray(costs, float)
        off_diagonal = np.asarray(tails) != np.asarray(heads)
        keys, costs = keys[off_diagonal], costs[off_diagonal]
        order = np.lexsort((costs, keys))  # by key, cheapest first: a repeated arc keeps its cheapest
        keys, costs = keys[order], costs[order]
        first = np.r_[True, keys[1:] != keys[:-1]] if len(keys) else np.zeros(0, bool)
        self.keys, self.values = keys[first], costs[first]
        self.size, self.missing = size, float(missing)
        self.shape = (size, size)

    def __getitem__(self, index):
        i, j = index
        query = np.asarray(i, np.int64) * self.size + np.asarray(j, np.int64)  # broadcasts as c[i, j] would
        if len(self.keys) == 0:
            out = np.full(query.shape, self.missing)
        else:
            at = np.minimum(np.searchsorted(self.keys, query), len(self.keys) - 1)
            out = np.where(self.keys[at] == query, self.values[at], self.missing)
        return float(out) if out.ndim == 0 else out

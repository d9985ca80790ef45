"""Cost matrices read like a dense numpy one, in memory O(arcs), not n².

Why: the GTSP search (gtsp.py) reads its costs by numpy fancy indexing (``c[i, j]`` with index
arrays that broadcast, ``c[np.ix_(a, b)]``). A meshed part with several candidate poses per patch
has 5,000+ nodes; its dense matrix is refused (Instance.dense_costs), so such instances found no
route at all. Two stores answer the same reads exactly:

- ``BlockCosts``: one small dense block per pair of parts (the search's clusters) joined by an
  arc, found through a parts × parts table — every read a few gathers. A meshed part's poses of
  one patch have arcs to the poses of its few neighbour patches, so the blocks hold a few times
  the arcs.
- ``SparseCosts``: sorted arc keys, every read one ``searchsorted`` (log arcs, and cache misses:
  ~40 % of a search step at 1,000 patches × 6 poses); for parts so large or so thinly joined that
  the blocks would not pay (``block_costs`` decides).
"""

from __future__ import annotations

import numpy as np

#: The block store may hold up to this many entries per arc (and BLOCK_FLOOR in any case), its
#: parts × parts table counted too, before the sorted keys are used instead.
BLOCKS_PER_ARC = 16
BLOCK_FLOOR = 1 << 20


def block_costs(size: int, tails: np.ndarray, heads: np.ndarray, costs: np.ndarray, missing: float,
                part: np.ndarray) -> BlockCosts | SparseCosts:
    """The block store over ``part`` (every node's part, 0 .. parts − 1) when it fits the budget
    above, else the sorted keys."""
    part = np.asarray(part, np.int64)
    t, h = np.asarray(tails, np.int64), np.asarray(heads, np.int64)
    off = t != h
    parts = int(part.max()) + 1 if len(part) else 1
    pairs = len(np.unique(part[t[off]] * parts + part[h[off]]))
    width = int(np.bincount(part).max()) if len(part) else 1
    if (pairs + 1) * width * width + parts * parts <= max(BLOCK_FLOOR, BLOCKS_PER_ARC * int(off.sum())):
        return BlockCosts(size, tails, heads, costs, missing, part)
    return SparseCosts(size, tails, heads, costs, missing)


def _cheapest_arcs(size: int, tails, heads, costs) -> tuple[np.ndarray, np.ndarray]:
    """Sorted keys (tail · size + head) of the off-diagonal arcs, a repeated arc at its cheapest."""
    keys = np.asarray(tails, np.int64) * size + np.asarray(heads, np.int64)
    costs = np.asarray(costs, float)
    off_diagonal = np.asarray(tails) != np.asarray(heads)
    keys, costs = keys[off_diagonal], costs[off_diagonal]
    order = np.lexsort((costs, keys))  # by key, cheapest first: a repeated arc keeps its cheapest
    keys, costs = keys[order], costs[order]
    first = np.r_[True, keys[1:] != keys[:-1]] if len(keys) else np.zeros(0, bool)
    return keys[first], costs[first]


class BlockCosts:
    """``c[i, j]``: the cost of arc i → j, ``missing`` where none is listed (the diagonal too),
    read from the dense block of the pair (part of i, part of j)."""

    def __init__(self, size: int, tails: np.ndarray, heads: np.ndarray, costs: np.ndarray, missing: float,
                 part: np.ndarray) -> None:
        keys, values = _cheapest_arcs(size, tails, heads, costs)
        part = np.asarray(part, np.int64)
        parts = int(part.max()) + 1 if len(part) else 1
        counts = np.bincount(part, minlength=parts)
        order = np.argsort(part, kind="stable")
        pos = np.empty(size, np.int64)
        pos[order] = np.arange(size) - np.repeat(np.cumsum(counts) - counts, counts)
        width = int(counts.max()) if len(part) else 1
        t, h = keys // size, keys % size
        pair_keys, pair_of_arc = np.unique(part[t] * parts + part[h], return_inverse=True)
        cells = width * width
        # each pair's block starts at its index × cells; pairs with no arc read the last block
        last = len(pair_keys) * cells
        self.start = np.full((parts, parts), last, np.int32 if last < 2**31 else np.int64)
        self.start[pair_keys // parts, pair_keys % parts] = np.arange(len(pair_keys)) * cells
        self.blocks = np.full((len(pair_keys) + 1) * cells, float(missing))
        self.blocks[pair_of_arc.ravel() * cells + pos[t] * width + pos[h]] = values
        self.part, self.row, self.col = part, pos * width, pos
        self.size, self.missing = size, float(missing)
        self.shape = (size, size)

    def __getitem__(self, index):
        i, j = index
        i, j = np.asarray(i, np.int64), np.asarray(j, np.int64)
        out = self.blocks[self.start[self.part[i], self.part[j]] + self.row[i] + self.col[j]]
        return float(out) if out.ndim == 0 else out


class SparseCosts:
    """``c[i, j]``: the cost of arc i → j, ``missing`` where none is listed (the diagonal too)."""

    def __init__(self, size: int, tails: np.ndarray, heads: np.ndarray, costs: np.ndarray, missing: float):
        self.keys, self.values = _cheapest_arcs(size, tails, heads, costs)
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

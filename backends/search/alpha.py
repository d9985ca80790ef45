"""Alpha-nearness candidate lists for complete graphs (Helsgaun's LKH, 2000).

Why: chained LK on each node's 10 cheapest edges stalls 0.4 % above LKH-3 on 1,000-viewpoint
walks (the closure of a mesh) however long it runs; LKH's candidates are the edges that a minimum
1-tree "almost" contains. With Held–Karp node penalties π (subgradient ascent on the 1-tree
bound), an edge's alpha value is how much the minimum 1-tree grows when forced to contain it:

    alpha(i, j) = c'(i, j) − β(i, j),   c'(i, j) = c(i, j) + π_i + π_j,

β(i, j) the dearest edge on the tree path from i to j (the special node: its second-cheapest
edge). Optimal tours use edges of small alpha far more often than cheap ones.

Cost: the 1-trees are taken over a sparse superset (each node's ``POOL`` cheapest edges by c),
so each ascent step is one scipy MST of O(n · POOL) edges; β for the pool's pairs by binary
lifting on the tree, O(n · POOL · log n). No n × n array beyond the matrix the caller has.
"""

from __future__ import annotations

import time

import numpy as np

#: Each node's cheapest edges (by cost) that the 1-trees and the alpha values are taken over.
POOL = 16
#: Ascent steps at most, and the share of the given time they may take.
ASCENT_STEPS = 400
#: Polyak's step factor starts here and halves after ``PATIENCE`` steps without a better bound.
STEP_START = 2.0
PATIENCE = 10


def _pool(matrix: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Each row's ``k`` cheapest columns (graph.py's lists, read in row blocks), as (tails, heads)
    with tail < head, no repeats."""
    from .graph import _matrix_candidates

    lists = _matrix_candidates(matrix, k)
    tails = np.repeat(np.arange(len(lists)), [len(c) for c in lists])
    heads = np.fromiter((u for c in lists for u in c), np.int64, len(tails))
    keep = tails < heads  # each pair is in both ends' lists
    return tails[keep], heads[keep]


def _one_tree(size, tails, heads, w):
    """A minimum 1-tree over the pool edges with weights ``w``: the spanning tree of nodes 1..n−1
    (scipy) plus node 0's two lightest pool edges. (tree tails, tree heads, tree weights) and the
    node degrees; None when the pool leaves nodes 1..n−1 disconnected."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import minimum_spanning_tree

    inner = (tails != 0) & (heads != 0)
    zero = ~inner
    if zero.sum() < 2:
        return None
    shift = 1.0 - float(w[inner].min())  # scipy drops zero weights: make every weight positive
    g = coo_matrix((w[inner] + shift, (tails[inner], heads[inner])), shape=(size, size)).tocsr()
    mst = minimum_spanning_tree(g).tocoo()
    if mst.nnz != size - 2:
        return None
    z = np.flatnonzero(zero)
    two = z[np.argsort(w[z], kind="stable")[:2]]
    t = np.concatenate([mst.row, tails[two]])
    h = np.concatenate([mst.col, heads[two]])
    weights = np.concatenate([mst.data - shift, w[two]])
    degree = np.bincount(t, minlength=size) + np.bincount(h, minlength=size)
    return t, h, weights, degree


def ascent(matrix: np.ndarray, upper: float, deadline: float, pool: int = POOL):
    """Held–Karp penalties π by subgradient ascent on the pool's 1-trees, to ``deadline``.

    ``upper`` is a tour's cost (Polyak's step aims at it). (π, best bound, pool tails, pool heads),
    or None when the pool's 1-tree does not span.
    """
    size = len(matrix)
    tails, heads = _pool(matrix, pool)
    cost = matrix[tails, heads]
    pi = np.zeros(size)
    best_pi, best = pi.copy(), -np.inf
    factor, idle = STEP_START, 0
    for _ in range(ASCENT_STEPS):
        tree = _one_tree(size, tails, heads, cost + pi[tails] + pi[heads])
        if tree is None:
            return None
        _, _, weights, degree = tree
        bound = float(weights.sum() - 2.0 * pi.sum())
        if bound > best + 1e-12 * max(1.0, abs(bound)):
            best, best_pi, idle = bound, pi.copy(), 0
        else:
            idle += 1
            if idle >= PATIENCE:
                factor, idle = factor / 2.0, 0
        v = degree - 2.0
        norm = float(v @ v)
        if norm == 0 or time.perf_counter() >= deadline or factor < 1e-4:
            break
        pi = pi + factor * max(upper - bound, 1e-9 * max(1.0, abs(upper))) / norm * v
    return best_pi, best, tails, heads


def _lifting(size: int, t: np.ndarray, h: np.ndarray, w: np.ndarray, root: int):
    """Binary-lifting tables of the tree (t, h, w) rooted at ``root``: depths, ancestors up[k][v]
    2^k levels up and the dearest edge on that climb."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import breadth_first_order

    g = coo_matrix((np.ones(len(t)), (t, h)), shape=(size, size)).tocsr()
    order, pred = breadth_first_order(g, root, directed=False, return_predecessors=True)
    parent = np.where(pred < 0, root, pred)
    up_w = np.full(size, -np.inf)  # the weight of each node's edge to its parent
    up_w[np.where(pred[t] == h, t, h)] = w
    depth = np.zeros(size, np.int64)
    for v in order[1:]:
        depth[v] = depth[parent[v]] + 1
    levels = max(1, int(depth.max()).bit_length())
    up, mx = [parent], [up_w]
    for _ in range(1, levels):
        prev_up, prev_mx = up[-1], mx[-1]
        up.append(prev_up[prev_up])
        mx.append(np.maximum(prev_mx, prev_mx[prev_up]))
    return depth, up, mx


def _path_max(a: np.ndarray, b: np.ndarray, depth, up, mx) -> np.ndarray:
    """The dearest tree edge on the path between a[i] and b[i], for every i at once."""
    a, b = a.copy(), b.copy()
    swap = depth[a] < depth[b]
    a[swap], b[swap] = b[swap], a[swap]
    m = np.full(len(a), -np.inf)
    diff = depth[a] - depth[b]
    for k in range(len(up)):
        sel = ((diff >> k) & 1).astype(bool)
        m[sel] = np.maximum(m[sel], mx[k][a[sel]])
        a[sel] = up[k][a[sel]]
    for k in reversed(range(len(up))):
        ne = up[k][a] != up[k][b]
        m[ne] = np.maximum(m[ne], np.maximum(mx[k][a[ne]], mx[k][b[ne]]))
        a[ne], b[ne] = up[k][a[ne]], up[k][b[ne]]
    ne = a != b
    m[ne] = np.maximum(m[ne], np.maximum(mx[0][a[ne]], mx[0][b[ne]]))
    return m


def alpha_values(matrix: np.ndarray, pi: np.ndarray, tails: np.ndarray, heads: np.ndarray) -> np.ndarray:
    """Each pool edge's alpha value under the penalties ``pi`` (module docstring), ≥ 0; 0 on the
    minimum 1-tree's own edges."""
    size = len(matrix)
    w = matrix[tails, heads] + pi[tails] + pi[heads]
    t, h, tw, _ = _one_tree(size, tails, heads, w)
    inner = (t != 0) & (h != 0)
    depth, up, mx = _lifting(size, t[inner], h[inner], tw[inner], root=1)
    alpha = np.empty(len(tails))
    off = (tails != 0) & (heads != 0)
    alpha[off] = w[off] - _path_max(tails[off], heads[off], depth, up, mx)
    second = np.sort(w[~off])[1]  # node 0's second-lightest edge: the one the 1-tree drops for another
    alpha[~off] = w[~off] - second
    return np.maximum(alpha, 0.0)


def alpha_candidates(matrix: np.ndarray, k: int, upper: float, deadline: float, pool: int = POOL) -> list[list[int]] | None:
    """Each node's ``k`` alpha-nearest nodes among its pool (both ends' picks), sorted by cost;
    None when the pool's 1-tree does not span (the caller keeps its nearest-neighbour lists)."""
    size = len(matrix)
    found = ascent(matrix, upper, deadline, pool)
    if found is None:
        return None
    pi, _, tails, heads = found
    alpha = alpha_values(matrix, pi, tails, heads)
    both_t, both_h = np.concatenate([tails, heads]), np.concatenate([heads, tails])
    both_a = np.concatenate([alpha, alpha])
    order = np.lexsort((matrix[both_t, both_h], both_a, both_t))  # by node, then alpha, then cost
    both_t, both_h = both_t[order], both_h[order]
    starts = np.searchsorted(both_t, np.arange(size + 1))
    chosen: list[set[int]] = [set() for _ in range(size)]
    for v in range(size):
        for u in both_h[starts[v] : starts[v] + k].tolist():
            chosen[v].add(u)
            chosen[u].add(v)
    return [sorted(c, key=matrix[v].__getitem__) for v, c in enumerate(chosen)]

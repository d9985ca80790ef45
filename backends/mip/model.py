"""The MIP formulation of a route, as plain arrays that every MIP tool reads.

One solver-neutral ``Formulation`` (columns, sparse rows, names) feeds HiGHS, Gurobi and Pyomo, so
the three cannot drift apart, and the tests check this one object against the evaluator.

The graph of the model: node k is the k-th declared node; an open route adds a depot node ``n``
with zero-cost arcs depot → v for every allowed first node and v → depot for every allowed last
node, so every route becomes a tour of n + 1 nodes. Route variables:

- symmetric instances: one integer per undirected edge {i, j} (i < j), degree(v) = 2. Fixed ends
  of an open route are depot edges fixed to 1 (a symmetric path has no direction; the decoder
  orients it). Closed n = 2 walks the one edge both ways, so there the edge takes 0, 1 or 2.
- asymmetric instances: one binary per listed arc, out(v) = in(v) = 1.
- n = 1: no variables at all (the route [0] costs 0).

Subtour elimination comes in three kinds:
- ``dfj``: none in the model; violated DFJ cuts are added lazily (``subtour_cuts``).
- ``flow``: single-commodity flow from the root (the depot, else node 0): complete, needs no
  callback — what ``routec compile --target mip`` writes.
- ``mtz``: textbook Miller–Tucker–Zemlin over directed arcs (used by the benchmark only).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Literal

import numpy as np
from routec.compiler.instance import Instance

from ..disjoint_sets import DisjointSets
from .matrix import MatrixModel

SubtourKind = Literal["dfj", "flow", "mtz"]
INF = float("inf")


@dataclass
class Formulation(MatrixModel):
    """A route as a MIP: the route columns' graph beside the matrix (matrix.py)."""

    instance: Instance
    subtour: SubtourKind
    directed: bool  # arc variables (True) or undirected edge variables (False)
    num_nodes: int  # nodes of the model graph: n, plus the depot of an open route
    depot: int | None
    #: Route variables are columns 0 .. num_route-1: their graph endpoints (tail < head for edges).
    route_tails: np.ndarray
    route_heads: np.ndarray

    @property
    def num_route(self) -> int:
        return len(self.route_tails)

    def node_label(self, v: int) -> str:
        return "depot" if v == self.depot else str(v)


def route_graph(inst: Instance, directed: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(tails, heads, costs, lower bounds) of the route variables, depot arcs or edges included."""
    n = inst.n
    if n <= 1:
        e = np.zeros(0, np.int64)
        return e, e, np.zeros(0), np.zeros(0)
    if directed:
        t, h, c = inst.tails, inst.heads, inst.costs
    else:
        t, h, c = inst.edges()
    lo = np.zeros(len(t))
    return np.asarray(t, np.int64), np.asarray(h, np.int64), np.asarray(c, float), lo


def model_size(inst: Instance, subtour: SubtourKind = "dfj") -> tuple[int, int]:
    """(variables, constraints) of the model, counted without building it (for licence limits)."""
    if inst.n <= 1:
        return 0, 0
    directed = subtour == "mtz" or not inst.symmetric
    t, _, _, _ = route_graph(inst, directed)
    nodes = inst.n + (0 if inst.closed else 1)
    rows = 2 * nodes if directed else nodes
    if subtour == "dfj":
        return len(t), rows
    raise ValueError("model_size counts the dfj model only")


def build(inst: Instance, subtour: SubtourKind = "dfj") -> Formulation:
    """The formulation of ``inst`` with the chosen subtour elimination.

    The MIP encodes closed tours only: the core hands it open routes as tours through a dummy node
    (compiler/reductions/open_to_closed.py), so ``depot`` is always None here.
    """
    if not inst.closed:
        raise ValueError("the MIP formulation takes closed tours; open routes are reduced by the core")
    directed = subtour == "mtz" or not inst.symmetric
    t, h, c, lo = route_graph(inst, directed)
    n = inst.n
    depot = None if inst.closed or n <= 1 else n
    nodes = n + (0 if depot is None else 1)
    f = Formulation(inst, subtour, directed, nodes, depot, t, h)
    hi = 2.0 if (inst.closed and n == 2 and not directed) else 1.0
    m = len(t)
    label = [f.node_label(v) for v in range(nodes)]
    # in bulk: a complete 2,000-node instance has 2 M columns, 10 s column by column
    f.add_cols([f"x_{label[a]}_{label[b]}" for a, b in zip(t.tolist(), h.tolist())], c.tolist(), lo.tolist(),
               [hi] * m, [True] * m)
    if n <= 1:
        return f
    cols = np.arange(m)
    if directed:  # rows out_0, in_0, out_1, in_1, ...: row 2v counts arcs leaving v, row 2v + 1 those entering
        row_cols, row_len = incident_columns(np.concatenate([2 * t, 2 * h + 1]), np.concatenate([cols, cols]), 2 * nodes)
        f.add_rows([f"{side}_{label[v]}" for v in range(nodes) for side in ("out", "in")], row_len.tolist(),
                   row_cols.tolist(), [1.0] * len(row_cols), [1.0] * 2 * nodes, [1.0] * 2 * nodes)
    else:
        at_cols, at_len = incident_columns(np.concatenate([t, h]), np.concatenate([cols, cols]), nodes)
        f.add_rows([f"degree_{label[v]}" for v in range(nodes)], at_len.tolist(), at_cols.tolist(),
                   [1.0] * len(at_cols), [2.0] * nodes, [2.0] * nodes)
    if subtour == "flow":
        _add_flow(f)
    elif subtour == "mtz":
        _add_mtz(f)
    return f


def incident_columns(ends: np.ndarray, cols: np.ndarray, rows: int) -> tuple[np.ndarray, np.ndarray]:
    """The columns of each row (``ends[k]`` is column ``cols[k]``'s row; ascending, row by row) and how
    many each row has: degree rows in bulk (this model and the groups model)."""
    order = np.lexsort((cols, ends))
    return cols[order], np.bincount(ends, minlength=rows)


def walk_columns(tails: np.ndarray, heads: np.ndarray, size: int, walk: list[int],
                 directed: bool) -> np.ndarray | None:
    """The column of each move of the closed ``walk`` among the columns (tails, heads) of a graph of
    ``size`` nodes (undirected columns have tail < head), or None when a move has no column."""
    a = np.asarray(walk, np.int64)
    b = np.roll(a, -1)
    if not directed:
        a, b = np.minimum(a, b), np.maximum(a, b)
    keys = tails * size + heads
    by_key = np.argsort(keys, kind="stable")  # a lookup by sorting, not a dict of every column
    wanted = a * size + b
    at = np.minimum(np.searchsorted(keys[by_key], wanted), max(len(keys) - 1, 0))
    if len(keys) == 0 or np.any(keys[by_key[at]] != wanted):
        return None
    return by_key[at]


def _add_flow(f: Formulation) -> None:
    """Single commodity: the root sends one unit to every other node, only over chosen arcs."""
    root = f.depot if f.depot is not None else 0
    cap = f.num_nodes - 1
    t, h = f.route_tails, f.route_heads
    arcs = [(t[k], h[k], k) for k in range(len(t))]
    if not f.directed:
        arcs += [(h[k], t[k], k) for k in range(len(t))]
    out: dict[int, list[int]] = {v: [] for v in range(f.num_nodes)}
    inc: dict[int, list[int]] = {v: [] for v in range(f.num_nodes)}
    for a, b, k in arcs:
        if b == root:
            continue
        j = f.add_col(f"f_{f.node_label(a)}_{f.node_label(b)}", 0.0, 0.0, cap, False)
        f.add_row(f"cap_{f.node_label(a)}_{f.node_label(b)}", [j, k], [1.0, -cap], -INF, 0.0)
        out[a].append(j)
        inc[b].append(j)
    for v in range(f.num_nodes):
        idx = out[v] + inc[v]
        sign = [1.0] * len(out[v]) + [-1.0] * len(inc[v])
        supply = cap if v == root else -1.0
        f.add_row(f"flow_{f.node_label(v)}", idx, sign, supply, supply)


def _add_mtz(f: Formulation) -> None:
    """u_i − u_j + N·x_ij ≤ N − 1 for arcs away from the root, N = number of graph nodes − 1."""
    root = f.depot if f.depot is not None else 0
    big = f.num_nodes - 1
    u = {v: f.add_col(f"u_{f.node_label(v)}", 0.0, 1.0, big, False) for v in range(f.num_nodes) if v != root}
    for k, (a, b) in enumerate(zip(f.route_tails, f.route_heads)):
        if a != root and b != root:
            f.add_row(f"mtz_{f.node_label(a)}_{f.node_label(b)}", [u[a], u[b], k], [1.0, -1.0, big], -INF, big - 1)


# ---------------------------------------------------------------- routes ↔ variable values
def route_values(f: Formulation, order: list[int]) -> np.ndarray | None:
    """Route-variable values that encode ``order``, or None when the model has no such route."""
    inst = f.instance
    if sorted(int(v) for v in order) != list(range(inst.n)):
        return None
    x = np.zeros(f.num_route)
    if inst.n <= 1:
        return x
    walk = list(order) if inst.closed else [f.depot, *order]
    cols = walk_columns(f.route_tails, f.route_heads, f.num_nodes, walk, f.directed)
    if cols is None:
        return None
    np.add.at(x, cols, 1)
    if np.any(x < np.asarray(f.col_lower[: f.num_route])) or np.any(x > np.asarray(f.col_upper[: f.num_route])):
        return None
    return x


def cycles(f: Formulation, x: np.ndarray) -> list[list[int]]:
    """The cycles of an integer solution (route columns), each as a node walk of the model graph."""
    chosen = np.flatnonzero(np.asarray(x[: f.num_route]) > 0.5)
    times = np.rint(np.asarray(x)[chosen]).astype(int)
    adj: dict[int, list[int]] = {v: [] for v in range(f.num_nodes)}
    for k, m in zip(chosen, times):
        a, b = int(f.route_tails[k]), int(f.route_heads[k])
        adj[a].extend([b] * m)
        if not f.directed:
            adj[b].extend([a] * m)
    want = 1 if f.directed else 2
    if any(len(nb) != want for nb in adj.values()):
        raise ValueError("not an integer solution of the degree constraints")
    seen: set[int] = set()
    out = []
    for s in range(f.num_nodes):
        if s in seen:
            continue
        walk, prev, cur = [s], None, s
        while True:
            nb = adj[cur]
            nxt = nb[0] if (f.directed or nb[0] != prev) else nb[1]
            if nxt == s:
                break
            walk.append(nxt)
            prev, cur = cur, nxt
        seen.update(walk)
        out.append(walk)
    return out


#: Largest shrunk support graph the exact minimum-cut pass runs on (its matrix is this squared).
SHRUNK_MAX = 1500


def fractional_cut_sets(
    f: Formulation, x: np.ndarray, limit: int = 50, deadline: float | None = None
) -> list[list[int]]:
    """Node sets S whose cut the LP point ``x`` crosses less than twice: violated DFJ inequalities.

    Sparse first (memory ∝ edges): every connected component of the support graph (edges with
    x > 0) is a violated cut by itself. A connected support graph is shrunk — each edge with
    x ≥ 1 joins its ends into one super-node (Padberg–Rinaldi's first rule; a heuristic here: it
    may hide a cut, never invents one) — and Stoer–Wagner runs on the shrunk graph, at most
    ``SHRUNK_MAX`` super-nodes (arc values added both ways, so for arc variables in(S) + out(S)
    < 2 means out(S) < 1): every phase's cut is checked, not only the global minimum, so one pass
    yields many cuts. Every set returned is checked against ``x`` before it is returned. No cut
    found means none of these passes found one; the integer subtours of the MIP rounds close the
    rest, so the proof never depends on this separation being complete.
    """
    n = f.num_nodes
    xs = np.asarray(x[: f.num_route], dtype=float)
    on = np.flatnonzero(xs > 1e-9)
    tails, heads, vals = f.route_tails[on], f.route_heads[on], xs[on]
    pieces = support_components(f, x)
    found: dict[frozenset[int], None] = {}
    if len(pieces) > 1:  # several components: each one's cut is crossed 0 times
        for piece in pieces:
            found[frozenset(_side(f, set(piece.tolist()), n))] = None
            if len(found) >= limit:
                break
        return [sorted(s) for s in found]
    # Shrink: arcs i→j and j→i add up for directed models; join the ends of every edge with x ≥ 1.
    lo, hi = np.minimum(tails, heads), np.maximum(tails, heads)
    key = lo * n + hi
    uniq, inv = np.unique(key, return_inverse=True)
    total = np.bincount(inv, weights=vals)
    ue, uf = uniq // n, uniq % n
    group = _components(n, ue, uf, total >= 1.0 - 1e-6)
    k = int(group.max()) + 1
    if k < 2 or k > SHRUNK_MAX:
        return []
    w = np.zeros((k, k))
    ga, gb = group[ue], group[uf]
    cross = ga != gb
    np.add.at(w, (ga[cross], gb[cross]), total[cross])
    w = w + w.T
    members: list[list[int]] = [[] for _ in range(k)]
    for v, g in enumerate(group.tolist()):
        members[g].append(v)
    groups = [list(m) for m in members]
    active = list(range(k))
    while len(active) > 1 and len(found) < limit:
        if deadline is not None and time.perf_counter() >= deadline:
            break
        sub = w[np.ix_(active, active)]
        key_w = sub[0].copy()
        added = np.zeros(len(active), bool)
        added[0] = True
        prev, last, value = 0, 0, 0.0
        for _ in range(len(active) - 1):
            cand = np.where(added, -np.inf, key_w)
            prev, last = last, int(np.argmax(cand))
            value = float(key_w[last])
            added[last] = True
            key_w += sub[last]
        if value < 2.0 - 1e-6:
            found[frozenset(_side(f, set(groups[active[last]]), n))] = None
        keep, gone = active[prev], active[last]
        w[keep] += w[gone]
        w[:, keep] += w[:, gone]
        w[keep, keep] = 0.0
        groups[keep] += groups[gone]
        active.remove(gone)
    return [sorted(s) for s in found if _crossing(s, n, tails, heads, vals) < 2.0 - 1e-6]


def support_components(f: Formulation, x: np.ndarray) -> list[np.ndarray]:
    """The node sets of the connected components of the support graph (route columns with x > 0)."""
    on = np.asarray(x[: f.num_route], dtype=float) > 1e-9
    comp = _components(f.num_nodes, f.route_tails, f.route_heads, on)
    return [np.flatnonzero(comp == c) for c in range(int(comp.max()) + 1)]


def _crossing(nodes: frozenset[int], n: int, tails: np.ndarray, heads: np.ndarray, vals: np.ndarray) -> float:
    """x(δ(S)): the LP weight on arcs with exactly one end in ``nodes`` (both directions)."""
    inside = np.zeros(n, bool)
    inside[list(nodes)] = True
    return float(vals[inside[tails] != inside[heads]].sum())


def _side(f: Formulation, nodes: set[int], n: int) -> set[int]:
    """The side of a cut a DFJ row is written for: the one without the depot (else the smaller)."""
    if f.depot in nodes or (f.depot is None and 2 * len(nodes) > n):
        return set(range(n)) - nodes
    return nodes


def _components(n: int, a: np.ndarray, b: np.ndarray, keep: np.ndarray) -> np.ndarray:
    """Component label (0, 1, …) of each node in the graph of the edges (a[k], b[k]) with keep[k]."""
    sets = DisjointSets(n)
    for u, v in zip(a[keep].tolist(), b[keep].tolist()):
        sets.union(u, v)
    roots = [sets.find(v) for v in range(n)]
    _, labels = np.unique(roots, return_inverse=True)
    return labels


def tour_order(f: Formulation, tours: list[list[int]]) -> list[int] | None:
    """The route when the solution is one tour (depot removed, oriented to the fixed ends), else None."""
    inst = f.instance
    if inst.n <= 1:
        return list(range(inst.n))
    if len(tours) != 1:
        return None
    walk = tours[0]
    if f.depot is None:
        return walk
    k = walk.index(f.depot)
    order = walk[k + 1 :] + walk[:k]
    wrong_way = (inst.start is not None and order[0] != inst.start) or (
        inst.end is not None and order[-1] != inst.end
    )
    if not f.directed and wrong_way:  # an undirected path read from its other end
        order.reverse()
    return order


def dfj_cut(f: Formulation, nodes: list[int]) -> tuple[np.ndarray, np.ndarray, float, float]:
    """The DFJ cut (index, value, lower, upper) of a node set S without the depot.

    Either "edges inside S ≤ |S| − 1" or "edges leaving S ≥ 1 (2 undirected)", whichever has
    fewer nonzeros; with the degree rows they are the same inequality, valid for every route.
    """
    t, h = f.route_tails, f.route_heads
    mask = np.zeros(f.num_nodes, bool)
    mask[nodes] = True
    inside = np.flatnonzero(mask[t] & mask[h])
    leaving = np.flatnonzero(mask[t] & ~mask[h]) if f.directed else np.flatnonzero(mask[t] ^ mask[h])
    if len(inside) <= len(leaving):
        return inside, np.ones(len(inside)), -INF, float(len(nodes) - 1)
    return leaving, np.ones(len(leaving)), 1.0 if f.directed else 2.0, INF


def subtour_cuts(f: Formulation, tours: list[list[int]]) -> list[tuple[np.ndarray, np.ndarray, float, float]]:
    """The DFJ cuts violated by the cycles of an integer solution: one per cycle but the depot's."""
    if len(tours) <= 1:
        return []
    return [dfj_cut(f, walk) for walk in tours if f.depot is None or f.depot not in walk]

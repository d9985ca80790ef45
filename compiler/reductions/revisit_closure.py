"""Walks → tours on the shortest-path closure; invert expands each leg into its moves.

With ``revisit allowed`` a robot may cross inspected viewpoints again, so the cheapest way from one
inspection to the next is a shortest path. The closure instance has an arc i → j for every pair
joined by a path, costing its length, and forbids revisits: a tour of it is an inspection order,
and expanding each leg along its shortest path gives a walk of the same cost. Conversely every walk
costs at least the closure tour of its inspection order, so optima agree.

Not exact with precedence: a leg may pass through a node that must be inspected later (first
visits inspect). The closure is dense (n² arcs, an n × n predecessor matrix), so above
``MAX_NODES`` it is built only for symmetric instances, up to ``NEAR_MAX_NODES``, and then only
between each node and its ``NEAREST`` closest nodes by path length, and along every edge: the
*near closure*, O(n · NEAREST) arcs. A near-closure tour is still a walk of the same cost, but the
best walk may need a leg it dropped, so it is not exact (``inexact``): the core then reports no
optimum, no infeasibility and no bound through it (compiler/solving.py) — it is for the heuristics
(ortools, lkh); the native walk MIP (backends/mip/walk.py) stays exact and sparse at any size.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, replace

import numpy as np

from ..instance import Feature, Instance
from ..plan import Plan, first_visits
from .base import Reduction

MAX_NODES = 2000
#: The near closure's limits (module docstring): nodes, and closest nodes kept per node.
NEAR_MAX_NODES = 10_000
NEAREST = 16
#: Sources per Dijkstra call when the near closure is built or its legs expanded (a CHUNK × n block).
CHUNK = 256


@dataclass(frozen=True)
class _State:
    #: (n, n): predecessors[i, j] = the node before j on a shortest i → j path; None for the near
    #: closure, whose legs are found again from ``graph`` when a plan is inverted.
    predecessors: np.ndarray | None
    closed: bool
    start: int | None
    grouped: frozenset[int]  # nodes in groups: inspected only when chosen
    graph: object = None  # the instance's arcs as a scipy CSR matrix (near closure only)


class RevisitClosure(Reduction):
    name = "revisits → shortest-path closure"
    removes = frozenset({Feature.REVISIT})
    excludes = frozenset({Feature.PRECEDENCE})

    def refusal(self, inst: Instance) -> str | None:
        grouped = {v for g in inst.groups for v in g}
        ends = [v for v in (inst.start, inst.end) if v is not None and v in grouped]
        if ends:  # the closure tour inspects its ends; the walk may only pass an unchosen end
            return (f"{inst.names[ends[0]]} is a fixed end and a member of a group: the closure would force "
                    "its inspection")
        if inst.n > MAX_NODES and not inst.symmetric:
            return (f"the shortest-path closure of {inst.n} nodes has {inst.n * (inst.n - 1):,} arcs; "
                    f"it is built up to {MAX_NODES} nodes (the near closure above that: symmetric "
                    "costs only)")
        if inst.n > NEAR_MAX_NODES:
            return f"the near closure is built up to {NEAR_MAX_NODES} nodes; this problem has {inst.n}"
        return None

    def inexact(self, state: _State) -> str | None:
        if state.predecessors is not None:
            return None
        return (f"the near closure of more than {MAX_NODES} nodes: each node joined only to its {NEAREST} "
                "closest nodes and its neighbours")

    def apply(self, inst: Instance) -> tuple[Instance, _State]:
        from scipy.sparse import csr_matrix
        from scipy.sparse.csgraph import shortest_path

        n = inst.n
        # Built from (data, (i, j)), zero-cost arcs stay explicit entries, which csgraph treats as arcs.
        graph = csr_matrix((inst.costs, (inst.tails, inst.heads)), shape=(n, n))
        grouped = frozenset(v for g in inst.groups for v in g)
        if n > MAX_NODES:
            a, b, c = near_pairs(graph, NEAREST)
            reduced = replace(inst, revisit=False, tails=np.concatenate([a, b]), heads=np.concatenate([b, a]),
                              costs=np.concatenate([c, c]))
            return reduced, _State(None, inst.closed, inst.start, grouped, graph)
        dist, pred = shortest_path(graph, method="D", directed=True, return_predecessors=True)
        if inst.symmetric:
            # u→v and v→u are the same path summed in opposite orders: equal up to rounding, which
            # would make the closure look directed to every backend that keys on symmetry.
            np.minimum(dist, dist.T, out=dist)
        ii, jj = np.nonzero(np.isfinite(dist) & ~np.eye(n, dtype=bool))
        reduced = replace(inst, revisit=False, tails=ii, heads=jj, costs=dist[ii, jj])
        return reduced, _State(pred, inst.closed, inst.start, grouped)

    def invert(self, plan: Plan, state: _State) -> Plan:
        routes, walks = [], []
        for route in plan.routes:
            order = list(route)
            if state.closed and state.start is not None and state.start in order:
                k = order.index(state.start)
                order = order[k:] + order[:k]
            pred = state.predecessors if state.predecessors is not None else _LegRows(state.graph, order, state.closed)
            walk = expand(order, pred, state.closed)
            inspected = set(order)
            routes.append(tuple(v for v in first_visits(walk) if v in inspected))
            walks.append(tuple(walk))
        return Plan(tuple(routes), tuple(walks))


def near_pairs(graph, nearest: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The near closure of a symmetric CSR graph: pairs (a < b) and their path lengths — each node
    with its ``nearest`` closest nodes and with every neighbour (so a route of the graph stays a
    tour of it). Dijkstra from CHUNK sources at a time: memory CHUNK × n, never n × n."""
    from scipy.sparse.csgraph import dijkstra

    n = graph.shape[0]
    keep = min(nearest, n - 1)
    best: dict[tuple[int, int], float] = {}
    for lo in range(0, n, CHUNK):
        rows = np.arange(lo, min(n, lo + CHUNK))
        dist = dijkstra(graph, directed=True, indices=rows)
        dist[np.arange(len(rows)), rows] = np.inf
        near = (np.argpartition(dist, keep - 1, axis=1)[:, :keep] if keep > 0
                else np.empty((len(rows), 0), dtype=np.int64))
        for r, v in enumerate(rows.tolist()):
            targets = set(near[r].tolist()) | set(graph.indices[graph.indptr[v]:graph.indptr[v + 1]].tolist())
            for w in targets:
                d = dist[r, w]
                if w != v and np.isfinite(d):
                    key = (v, w) if v < w else (w, v)
                    # u→v and v→u: one path summed both ways, equal up to rounding; keep one value
                    best[key] = min(best.get(key, np.inf), float(d))
    a = np.fromiter((k[0] for k in best), np.int64, len(best))
    b = np.fromiter((k[1] for k in best), np.int64, len(best))
    return a, b, np.fromiter(best.values(), np.float64, len(best))


class _LegRows:
    """``pred[a, v]`` for the near closure, along each leg a → b of ``order`` only: Dijkstra from
    CHUNK legs' first nodes at a time, keeping the predecessors on each leg's path (memory O(walk),
    where keeping the rows would be n × n again)."""

    def __init__(self, graph, order: list[int], closed: bool) -> None:
        from scipy.sparse.csgraph import dijkstra

        legs = _legs(order, closed)
        self.rows: dict[int, dict[int, int]] = {}
        for lo in range(0, len(legs), CHUNK):
            chunk = legs[lo : lo + CHUNK]
            _, pred = dijkstra(graph, directed=True, indices=[a for a, _ in chunk], return_predecessors=True)
            for row, (a, b) in zip(pred, chunk):
                on_path, v = {}, b
                while v != a and v >= 0:
                    on_path[v] = int(row[v])
                    v = on_path[v]
                self.rows[a] = on_path

    def __getitem__(self, key: tuple[int, int]) -> int:
        a, v = key
        return self.rows[a].get(v, -9999)  # scipy's "no predecessor"


def _legs(order: list[int], closed: bool) -> list[tuple[int, int]]:
    """The consecutive (from, to) pairs of ``order``, with the way back of a closed one."""
    return list(itertools.pairwise(order)) + ([(order[-1], order[0])] if closed and len(order) > 1 else [])


def expand(order: list[int], pred, closed: bool) -> list[int]:
    """The walk through ``order`` along shortest paths (a closed walk's way back is implied)."""
    if not order:
        return []
    walk = [order[0]]
    legs = _legs(order, closed)
    for k, (a, b) in enumerate(legs):
        leg = _path(pred, a, b)
        if leg is None:  # no path: keep the jump so the evaluator rejects the walk
            leg = [b]
        if closed and k == len(legs) - 1:
            leg = leg[:-1]  # back at the first node: implied by a closed walk
        walk.extend(leg)
    return walk


def _path(pred: np.ndarray, a: int, b: int) -> list[int] | None:
    """The nodes after ``a`` on the shortest a → b path, ending with b."""
    out = []
    v = b
    while v != a:
        out.append(int(v))
        v = pred[a, v]
        if v < 0:
            return None
    return out[::-1]

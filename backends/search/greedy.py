"""The greedy-edge tour: the first cycle of a dense graph (a walk's closure, a complete matrix).

Why: Pósa's rotation–extension (posa.py) finds *a* cycle — on a 1,000-viewpoint walk's closure one
15× dearer than LKH-3's route, in 0.5 s — and chained LK (lk.py) then spends its first second
only undoing that. The greedy edge heuristic (take the cheapest edges first, skipping any that
would give a node a third edge or close a cycle early) is 15–25 % above the optimum on geometric
instances, a classic start for LK, and costs a few hundredths of a second on candidate lists.
Measured, in-process, chained LK for 8 s from each start, seeds 0–2: aircraft's walk 51.57–51.68
against 51.81–51.94 from Pósa's (LKH-3: 51.286); spot's 91.76–91.83 against 91.68–91.92.

The fragments left (paths) are joined end to end: from the growing tour's last node to the cheapest
end of another fragment it has an edge to. When no such edge exists (a dense graph that is not
complete), there is no greedy cycle and the caller falls back to Pósa.
"""

from __future__ import annotations

from ..disjoint_sets import DisjointSets
from .graph import CycleGraph


def greedy_cycle(graph: CycleGraph, k: int) -> list[int] | None:
    """A Hamiltonian cycle of ``graph`` by greedy edges among each node's ``k`` cheapest, else None."""
    n, cost = graph.size, graph.cost
    if n < 3:
        return None
    lists = graph.candidates(k).neighbours
    edges = sorted({(cost[u][v], min(u, v), max(u, v)) for u in range(n) for v in lists[u]})
    joined = DisjointSets(n)
    adj: list[list[int]] = [[] for _ in range(n)]
    for _, u, v in edges:
        if len(adj[u]) < 2 and len(adj[v]) < 2 and joined.union(u, v):
            adj[u].append(v)
            adj[v].append(u)
    fragments = _paths(adj)
    tour = fragments.pop()
    while fragments:
        end = cost[tour[-1]]
        best = None
        for i, path in enumerate(fragments):
            for flip, first in ((False, path[0]), (True, path[-1])):
                c = end.get(first)
                if c is not None and (best is None or c < best[0]):
                    best = (c, i, flip)
        if best is None:
            return None
        path = fragments.pop(best[1])
        tour += path[::-1] if best[2] else path
    return tour if tour[0] in cost[tour[-1]] else None


def _paths(adj: list[list[int]]) -> list[list[int]]:
    """The paths of a graph of degree ≤ 2 with no cycle, each from one end (a lone node: itself)."""
    seen = [False] * len(adj)
    out = []
    for s in range(len(adj)):
        if seen[s] or len(adj[s]) == 2:
            continue
        path, prev, v = [s], -1, s
        seen[s] = True
        while True:
            ahead = [w for w in adj[v] if w != prev]
            if not ahead:
                break
            prev, v = v, ahead[0]
            seen[v] = True
            path.append(v)
        out.append(path)
    return out

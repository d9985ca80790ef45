"""2-opt and Or-opt on a Hamiltonian cycle of a sparse undirected graph, with neighbour lists.

Why: on 1,000–5,000 sparse nodes the routing solver's local search starts from nothing (it finds
no first route) and CP-SAT re-solves are too slow to sweep the whole tour; this is the classic
tour improvement a TSP code runs first, restricted to the graph:

- **neighbour lists are the graph's edges**: a move only ever adds listed edges (every candidate
  new edge is looked up), so the tour stays a route at every step;
- **2-opt**: remove (a, a⁺) and (b, b⁺), add (a, b) and (a⁺, b⁺), reversing the shorter side;
- **Or-opt**: move a segment of 1–3 nodes, either way round, between two neighbours elsewhere;
- **don't-look bits**: a queue of nodes worth looking at; a node whose moves all fail leaves it and
  comes back only when an edge at it changes. A sweep therefore costs O(changed nodes × degree).

Escaping its local optima is chained LK's business (lk.py, kicks on candidate lists) on dense
graphs, and the CP-SAT windows' (windows.py) on sparse ones.

The tour is a numpy array with the position of every node: a 2-opt move is one slice reversal,
an Or-opt move one rebuild of the array (C speed, O(n)); move evaluation is Python dict look-ups.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .graph import CycleGraph

#: A move must gain more than this (relative to the tour cost) to count: no float cycling.
GAIN_EPS = 1e-9
#: Longest segment Or-opt moves.
OR_MAX = 3


@dataclass
class LocalResult:
    tour: list[int]
    cost: float
    moves: int


class TourSearch:
    """A cycle of ``graph`` being improved in place."""

    def __init__(self, graph: CycleGraph, tour: list[int]) -> None:
        self.g = graph
        self.n = graph.size
        self.adj = graph.neighbours
        self.cost = graph.cost
        self.t = np.asarray(tour, dtype=np.int64).copy()
        self.pos = np.empty(self.n, dtype=np.int64)
        self.pos[self.t] = np.arange(self.n)
        self.moves = 0
        self.eps = GAIN_EPS * max(1.0, graph.tour_cost(self.t) / max(self.n, 1))

    # ------------------------------------------------------------------ tour access
    def succ(self, v: int) -> int:
        p = self.pos[v] + 1
        return int(self.t[p if p < self.n else 0])

    def pred(self, v: int) -> int:
        return int(self.t[self.pos[v] - 1])

    def _reverse(self, i: int, j: int) -> None:
        """Reverse the cyclic stretch t[i..j] (positions, inclusive), or its complement if shorter."""
        n = self.n
        length = (j - i) % n + 1
        if 2 * length > n:  # reversing the complement gives the same cycle, read the other way
            i, j = (j + 1) % n, (i - 1) % n
            length = n - length
        if length < 2:
            return
        if i <= j:
            seg = self.t[i : j + 1][::-1].copy()
            self.t[i : j + 1] = seg
            self.pos[seg] = np.arange(i, j + 1)
        else:
            idx = np.arange(i, i + length) % n
            seg = self.t[idx][::-1].copy()
            self.t[idx] = seg
            self.pos[seg] = idx

    # ------------------------------------------------------------------ moves
    def try_2opt(self, a: int) -> list[int] | None:
        """An improving 2-opt move at ``a`` applied; the nodes whose edges changed, else None."""
        cost, n = self.cost, self.n
        for forward in (True, False):
            a2 = self.succ(a) if forward else self.pred(a)
            d_a = cost[a][a2]
            for b, d_ab in cost[a].items():
                if b == a2 or d_ab >= d_a:
                    continue  # the new edge (a, b) must be shorter than the removed (a, a2)
                b2 = self.succ(b) if forward else self.pred(b)
                if b2 == a:
                    continue
                d_ab2 = cost[a2].get(b2)
                if d_ab2 is None:
                    continue
                if d_a + cost[b][b2] - d_ab - d_ab2 > self.eps:
                    if forward:  # edges (a, a2), (b, b2) at positions a→a2, b→b2
                        self._reverse(int(self.pos[a2]), int(self.pos[b]))
                    else:
                        self._reverse(int(self.pos[a]), int(self.pos[b2]))
                    self.moves += 1
                    return [a, a2, b, b2]
        del n
        return None

    def try_oropt(self, a: int) -> list[int] | None:
        """Move a segment starting or ending at ``a`` (1–OR_MAX nodes) between two neighbours."""
        cost = self.cost
        n = self.n
        if n < 5:
            return None
        for length in range(1, OR_MAX + 1):
            for forward in (True, False):
                seg = [a]
                for _ in range(length - 1):
                    seg.append(self.succ(seg[-1]) if forward else self.pred(seg[-1]))
                s1, s2 = seg[0], seg[-1]
                p = self.pred(s1) if forward else self.succ(s1)
                q = self.succ(s2) if forward else self.pred(s2)
                if p == q or q in seg or p in seg:
                    continue
                d_pq = cost[p].get(q)
                if d_pq is None:
                    continue
                removed = cost[p][s1] + cost[s2][q] - d_pq
                if removed <= self.eps:
                    continue
                inside = set(seg)
                for end, other in ((s1, s2), (s2, s1)):
                    for c, d_c in cost[end].items():
                        if c in inside or d_c >= removed:
                            continue
                        for d in (self.succ(c), self.pred(c)):
                            if d in inside or (c, d) in ((p, q), (q, p)):
                                continue
                            d_o = cost[other].get(d)
                            if d_o is None:
                                continue
                            gain = removed - (d_c + d_o - cost[c][d])
                            if gain > self.eps:
                                self._move_segment(seg if forward else seg[::-1], c, d, end)
                                self.moves += 1
                                return [p, q, c, d, s1, s2]
        return None

    def _move_segment(self, seg: list[int], c: int, d: int, joined_to_c: int) -> None:
        """Cut ``seg`` (in tour order) out and put it between the tour neighbours c and d."""
        n = self.n
        first = int(self.pos[seg[0]])
        rest = self.t[(first + len(seg) + np.arange(n - len(seg))) % n]
        piece = np.asarray(seg, dtype=np.int64)
        # Orientation: c is joined to ``joined_to_c``; place c then the piece then d.
        k = int(np.flatnonzero(rest == c)[0])
        after_c = int(rest[(k + 1) % len(rest)]) == d
        if after_c:  # … c [piece] d …
            if piece[0] != joined_to_c:
                piece = piece[::-1]
            new = np.concatenate([rest[: k + 1], piece, rest[k + 1 :]])
        else:  # … d [piece] c …: d comes right before c
            if piece[-1] != joined_to_c:
                piece = piece[::-1]
            new = np.concatenate([rest[:k], piece, rest[k:]])
        self.t = new
        self.pos[new] = np.arange(n)

    # ------------------------------------------------------------------ drivers
    def local_optimum(self, active: list[int] | None = None, deadline: float | None = None,
                      stop: Callable[[], bool] | None = None) -> None:
        """Apply improving moves until none is left around the active nodes (don't-look bits)."""
        queue = deque(range(self.n) if active is None else active)
        queued = np.zeros(self.n, dtype=bool)
        queued[list(queue)] = True
        steps = 0
        while queue:
            steps += 1
            if steps % 1024 == 0 and deadline is not None and (
                time.perf_counter() > deadline or (stop is not None and stop())
            ):
                return
            a = queue.popleft()
            queued[a] = False
            touched = self.try_2opt(a) or self.try_oropt(a)
            if touched:
                for v in touched:
                    if not queued[v]:
                        queued[v] = True
                        queue.append(v)
                if not queued[a]:
                    queued[a] = True
                    queue.append(a)

    def tour_cost(self) -> float:
        return self.g.tour_cost(self.t)


def improve_tour(
    graph: CycleGraph,
    tour: list[int],
    deadline: float,
    stop: Callable[[], bool] | None = None,
    on_improve: Callable[[list[int], float], None] | None = None,
) -> LocalResult:
    """2-opt + Or-opt from ``tour`` to a local optimum (or ``deadline``); the cycle reached."""
    search = TourSearch(graph, tour)
    search.local_optimum(deadline=deadline, stop=stop)
    best_t, best_cost = search.t.tolist(), search.tour_cost()
    if on_improve is not None:
        on_improve(best_t, best_cost)
    return LocalResult(best_t, best_cost, search.moves)

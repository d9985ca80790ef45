"""A first Hamiltonian cycle for sparse graphs: the cheapest 2-matching, its cycles patched into one.

Why: on a meshed part's neighbour graph the windows (windows.py) stop at a window-local optimum
that depends on where they start. From Pósa's first cycle (20 % above the optimum) they ended
1.2 % above LKH-3 on bumper (1,028 viewpoints, 10 s) and 2.2–2.6 % on its 1,996-viewpoint mesh
(60 s). The cheapest 2-matching — every node on exactly two edges — is the degree part of the
TSP's LP, made integral: on those meshes it costs 0.3–0.7 % less than LKH-3's route and falls
apart into 4–60 cycles, which join at a small price. Started there, the same windows ended
0.2 % and 0.9 % above LKH-3 (bench/RESULTS.md, "2-matching start").

- **The 2-matching** is a MILP over the edges (degree 2 at every node), solved by HiGHS: 0.3 s
  at 1,000 nodes, 2.6 s at 2,000. CP-SAT needed twice as long on two workers, and ten times as
  long on one. HiGHS' interrupt callback stops it at Ctrl-C (scipy's ``milp``, the same solver,
  has no such hook).
- **Patching**: the smallest cycle joins another by the cheapest 2-exchange — remove (a, b) of
  it and (c, d) of the other, add (a, d) and (b, c). A cycle with no such exchange waits for its
  neighbours to grow; when no cycle has one, one join takes a missing edge, and Lin–Kernighan
  (lk.py) on costs where missing edges cost more than any route removes it. A cycle that is still
  not one of the graph's after LK from every node is dropped (the caller falls back to Pósa).

Memory is O(edges).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from functools import cached_property

import numpy as np

from .graph import CycleGraph
from .lk import LinKernighan
from .posa import close_path

#: Seconds the repair of missing-edge joins may take at least (past the matching's deadline).
REPAIR_SECONDS = 0.5


def two_matching(graph: CycleGraph, deadline: float, stop: Callable[[], bool] | None = None) -> list[list[int]] | None:
    """The cycles of the cheapest 2-matching of ``graph`` found by ``deadline``, else None (also
    when ``stop()`` turns true first: HiGHS' interrupt callback asks it)."""
    import highspy

    from ..highs import interrupt_when, new_highs

    n = graph.size
    us, vs, cs = [], [], []
    for u, nbrs in enumerate(graph.cost):
        for v, c in nbrs.items():
            if u < v:
                us.append(u)
                vs.append(v)
                cs.append(c)
    m = len(cs)
    seconds = deadline - time.perf_counter()
    if m == 0 or seconds <= 0:
        return None
    lp = highspy.HighsLp()
    lp.num_col_, lp.num_row_ = m, n
    lp.col_cost_ = np.asarray(cs, float)
    lp.col_lower_, lp.col_upper_ = np.zeros(m), np.ones(m)
    lp.row_lower_ = lp.row_upper_ = np.full(n, 2.0)
    lp.a_matrix_.format_ = highspy.MatrixFormat.kColwise  # column k: its two end nodes
    lp.a_matrix_.num_col_, lp.a_matrix_.num_row_ = m, n
    lp.a_matrix_.start_ = np.arange(0, 2 * m + 1, 2, dtype=np.int32)
    lp.a_matrix_.index_ = np.column_stack([us, vs]).ravel().astype(np.int32)
    lp.a_matrix_.value_ = np.ones(2 * m)
    lp.integrality_ = [highspy.HighsVarType.kInteger] * m
    h = new_highs()
    h.passModel(lp)
    h.setOptionValue("time_limit", seconds)

    interrupt_when(h, lambda: time.perf_counter() >= deadline or (stop is not None and stop()))
    h.run()
    if h.getInfo().primal_solution_status != 2 or (stop is not None and stop()):
        return None
    x = np.asarray(h.getSolution().col_value)
    on = np.flatnonzero(x > 0.5)
    adj: list[list[int]] = [[] for _ in range(n)]
    for k in on.tolist():
        adj[us[k]].append(vs[k])
        adj[vs[k]].append(us[k])
    if any(len(a) != 2 for a in adj):
        return None
    return _cycles(adj)


def _cycles(adj: list[list[int]]) -> list[list[int]]:
    seen = [False] * len(adj)
    out = []
    for s in range(len(adj)):
        if seen[s]:
            continue
        cycle, prev, v = [s], s, adj[s][0]
        seen[s] = True
        while v != s:
            cycle.append(v)
            seen[v] = True
            a, b = adj[v]
            prev, v = v, (b if a == prev else a)
        out.append(cycle)
    return out


class _Patch:
    """Cycles joined one 2-exchange at a time (module docstring)."""

    def __init__(self, graph: CycleGraph, cycles: list[list[int]]) -> None:
        self.cost = graph.cost
        self.members = {k: list(c) for k, c in enumerate(cycles)}
        self.of = [0] * graph.size
        self.nxt = [0] * graph.size
        self.prv = [0] * graph.size
        for k, c in self.members.items():
            self._link(k, c)
        #: Joins made through an edge the graph lacks: their ends, for LK to start from.
        self.missing: list[int] = []

    def _link(self, k: int, cycle: list[int]) -> None:
        for a, b in zip(cycle, cycle[1:] + cycle[:1]):
            self.of[a], self.nxt[a], self.prv[b] = k, b, a

    def best_join(self, k: int, loose: bool = False) -> tuple[float, tuple[int, int, int, int]] | None:
        """The cheapest exchange joining cycle ``k`` to another: (added − removed, (a, b, c, d)).

        ``loose`` also allows (b, c) to be missing (counted at the longest edge's cost)."""
        cost, of, nxt, prv = self.cost, self.of, self.nxt, self.prv
        best, best_delta = None, float("inf")
        for a in self.members[k]:
            ca = cost[a]
            for b in (nxt[a], prv[a]):
                ab = ca.get(b, self.top)  # removing a missing edge gains as much as adding one costs
                for d, ad in ca.items():
                    if of[d] == k:
                        continue
                    for c in (nxt[d], prv[d]):
                        bc = cost[b].get(c)
                        if bc is None:
                            if not loose:
                                continue
                            bc = self.top
                        delta = ad + bc - ab - cost[c].get(d, self.top)
                        if delta < best_delta:
                            best, best_delta = (a, b, c, d), delta
        return None if best is None else (best_delta, best)

    @cached_property
    def top(self) -> float:
        """The longest edge: the price of a missing one while patching."""
        return max((c for nbrs in self.cost for c in nbrs.values()), default=1.0)

    def join(self, k: int, move: tuple[int, int, int, int]) -> None:
        """Remove (a, b) of cycle k and (c, d) of d's cycle; add (a, d) and (b, c)."""
        a, b, c, d = move
        other = self.of[d]
        mine, theirs = self.members[k], self.members.pop(other)
        path = _opened(mine, a, b)  # a … b
        rest = _opened(theirs, d, c)  # d … c
        joined = path[::-1] + rest  # b … a d … c, closed by (c, b)
        self.members[k] = joined
        self._link(k, joined)
        if c not in self.cost[b]:
            self.missing += [b, c]

    def next_join(self) -> tuple[int, tuple[int, int, int, int]] | None:
        """The smallest cycle's cheapest join through existing edges; if no cycle has one, the
        smallest cycle's through a missing edge; None when nothing joins."""
        for loose in (False, True):
            for k in sorted(self.members, key=lambda k: len(self.members[k])):
                found = self.best_join(k, loose)
                if found is not None:
                    return k, found[1]
        return None

    def run(self) -> list[int] | None:
        """One cycle through every node (maybe through missing edges), or None if none joins."""
        while len(self.members) > 1:
            move = self.next_join()
            if move is None:
                return None
            self.join(*move)
        (tour,) = self.members.values()
        return tour


def _opened(cycle: list[int], first: int, last: int) -> list[int]:
    """``cycle`` as a path from ``first`` to its tour neighbour ``last``."""
    i = cycle.index(first)
    path = cycle[i:] + cycle[:i]
    if len(path) > 1 and path[1] == last:
        path = [path[0]] + path[1:][::-1]
    return path


class _PricedMissing(dict):
    """A node's edge costs, where a missing edge costs ``big`` (more than any route)."""

    __slots__ = ("big",)

    def __missing__(self, key: int) -> float:
        return self.big


def repaired(graph: CycleGraph, tour: list[int], ends: list[int], deadline: float | None = None) -> list[int] | None:
    """``tour`` with its missing edges removed, or None if that fails by ``deadline``.

    LK under big-M costs first, from the missing edges' ends, then (one left) from every node. If
    exactly one is left, the tour cut there is a Hamiltonian path, and Pósa's rotations close it
    (posa.close_path): on the generated panels LK leaves one, and without the rotations the start
    fell back to a Pósa cycle 8–9 % above LKH-3 instead of the patched matching's 0.3 %."""
    big = 2.0 * sum(max(nbrs.values(), default=0.0) for nbrs in graph.cost) + 1.0
    priced = []
    for nbrs in graph.cost:
        d = _PricedMissing(nbrs)
        d.big = big
        priced.append(d)
    lk = LinKernighan(CycleGraph(graph.size, priced, graph.lists), tour)
    lk.optimise(active=ends)
    if not graph.is_cycle(lk.t):
        lk.optimise(deadline=deadline)
    t = lk.t
    gaps = [i for i in range(len(t)) if t[(i + 1) % len(t)] not in graph.cost[t[i]]]
    if not gaps:
        return t
    if len(gaps) > 1:
        return None
    i = gaps[0]
    return close_path(graph, t[i + 1:] + t[:i + 1], time.perf_counter() + REPAIR_SECONDS if deadline is None else deadline)


def matching_cycle(graph: CycleGraph, deadline: float,
                   stop: Callable[[], bool] | None = None) -> tuple[list[int] | None, dict]:
    """A Hamiltonian cycle of ``graph`` from its cheapest 2-matching (module docstring), and notes."""
    t0 = time.perf_counter()
    cycles = two_matching(graph, deadline, stop)
    notes: dict = {"matching_s": round(time.perf_counter() - t0, 3)}
    if cycles is None:
        return None, notes
    notes["matching_cycles"] = len(cycles)
    patch = _Patch(graph, cycles)
    tour = patch.run()
    if tour is not None and not graph.is_cycle(tour):  # a join through a missing edge: LK or nothing
        notes["matching_missing_joins"] = len(patch.missing) // 2
        tour = repaired(graph, tour, patch.missing, max(deadline, time.perf_counter() + REPAIR_SECONDS))
    notes["matching_patch_s"] = round(time.perf_counter() - t0 - notes["matching_s"], 3)
    return tour, notes

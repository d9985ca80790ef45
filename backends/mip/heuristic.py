"""Routes for the MIP to start from and fall back on: construct, patch subtours, improve locally.

Why: the HiGHS loop proves optimality by re-solving until the integer optimum is one tour, so
until the last round its solutions have subtours and are not routes. Without a route of its own
a solve that runs out of time (or is interrupted) would report nothing. These helpers work on the
*model graph* of a ``Formulation`` (the instance's nodes plus the depot of an open route), where
every route is one cycle, so open, closed, fixed ends and directed arcs are all one case:

- ``initial_walk``: a first cycle from the sparse-graph path search (backends/ortools_path.py),
  which on complete graphs succeeds at once and on sparse ones often does.
- ``patch``: join the subtours of an integer solution into one cycle, each step the cheapest
  exchange of two arcs (a→b, c→d) for (a→d, c→b) that exists in the graph.
- ``improve``: 2-opt (symmetric only) and Or-opt moves over listed arcs until none gains or the
  deadline passes.

Every cycle is only a candidate: ``Incumbent`` (backends/mip_incumbent.py) decodes it and keeps
it only if the evaluator accepts it.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from .model import Formulation

EPS = 1e-9
#: Or-opt tries to insert a segment next to this many of its end's cheapest neighbours only.
NEAREST = 12


@dataclass
class ModelGraph:
    """Arc costs of the model graph; undirected edges appear both ways. ``fixed`` edges must stay."""

    size: int
    directed: bool
    cost: dict[tuple[int, int], float]
    succ: list[list[int]]  # out-neighbours, cheapest first
    pred: list[list[int]]  # in-neighbours, cheapest first
    fixed: set[tuple[int, int]]

    @classmethod
    def of(cls, f: Formulation) -> ModelGraph:
        m = f.num_route
        t, h = np.asarray(f.route_tails[:m], np.int64), np.asarray(f.route_heads[:m], np.int64)
        c = np.asarray(f.col_cost[:m], float)
        on = np.asarray(f.col_lower[:m], float) >= 1
        if f.directed:
            a, b, cost = t, h, c
        else:  # both ways, each edge's two arcs side by side
            a, b, cost = np.stack([t, h], 1).ravel(), np.stack([h, t], 1).ravel(), np.repeat(c, 2)
        fixed = set(zip(t[on].tolist(), h[on].tolist())) | set(zip(h[on].tolist(), t[on].tolist()))
        cheap = np.argsort(cost, kind="stable")  # arcs cheapest first, ties in column order
        succ = _lists(a, b, cheap, f.num_nodes)
        pred = _lists(b, a, cheap, f.num_nodes)
        return cls(f.num_nodes, f.directed, dict(zip(zip(a.tolist(), b.tolist()), cost.tolist())), succ, pred,
                   fixed)

    def walk_cost(self, walk: list[int]) -> float:
        c = self.cost
        return sum(c.get((a, b), float("inf")) for a, b in zip(walk, walk[1:] + walk[:1]))


def _lists(ends: np.ndarray, others: np.ndarray, order: np.ndarray, size: int) -> list[list[int]]:
    """``others`` grouped by ``ends``, each group in ``order`` (a 2 M-arc graph in numpy, not a Python sort)."""
    grouped = order[np.argsort(ends[order], kind="stable")]
    bounds = np.cumsum(np.bincount(ends, minlength=size))[:-1]
    return [piece.tolist() for piece in np.split(others[grouped], bounds)]


def initial_walk(f: Formulation, deadline: float) -> list[int] | None:
    """A first cycle of the model graph from the DFS path search, or None if it finds none in time."""
    from ..search.paths import find_route

    inst = f.instance
    if inst.n < 3:
        return None  # the MIP settles these at once
    found = find_route(inst, deadline=deadline).order
    if found is None:
        return None
    return list(found) if f.depot is None else [f.depot, *found]


# ------------------------------------------------------------------------------ patching
def patch(g: ModelGraph, tours: list[list[int]]) -> list[int] | None:
    """One cycle through every node from the cycles ``tours``, or None when no exchange joins them."""
    if not tours:
        return None
    nxt: dict[int, int] = {}
    tour_of: dict[int, int] = {}
    for t, walk in enumerate(tours):
        for a, b in zip(walk, walk[1:] + walk[:1]):
            nxt[a] = b
            tour_of[a] = t
    members = {t: list(walk) for t, walk in enumerate(tours)}
    while len(members) > 1:
        small = min(members, key=lambda t: len(members[t]))
        move = _best_join(g, nxt, tour_of, members[small], small)
        if move is None:
            return None
        a, d, other, flip = move
        if flip:  # walk the other cycle backwards, so its arc c -> d becomes d -> c
            prev = {nxt[v]: v for v in members[other]}
            for v in members[other]:
                nxt[v] = prev[v]
        c = next(v for v in members[other] if nxt[v] == d)
        b = nxt[a]
        nxt[a], nxt[c] = d, b
        for v in members[other]:
            tour_of[v] = small
        members[small] += members.pop(other)
    start = tours[0][0]
    walk, v = [start], nxt[start]
    while v != start:
        walk.append(v)
        v = nxt[v]
    return walk


def _best_join(g: ModelGraph, nxt: dict[int, int], tour_of: dict[int, int], nodes: list[int], t: int):
    """The cheapest (a, d, other tour, flip) replacing a→b, c→d by a→d, c→b; None if none exists.

    ``flip`` (undirected only) walks the other cycle backwards first, so c is d's successor.
    """
    cost, fixed = g.cost, g.fixed
    prev = {b: a for a, b in nxt.items()}
    best, best_delta = None, float("inf")
    for a in nodes:
        b = nxt[a]
        if (a, b) in fixed:
            continue
        ab = cost[(a, b)]
        for d in g.succ[a]:
            other = tour_of[d]
            if other == t:
                continue
            for flip in (False,) if g.directed else (False, True):
                c = nxt[d] if flip else prev[d]
                cd = cost[(d, c)] if flip else cost[(c, d)]
                cb = cost.get((c, b))
                if cb is None or (c, d) in fixed or (d, c) in fixed:
                    continue
                delta = cost[(a, d)] + cb - ab - cd
                if delta < best_delta:
                    best, best_delta = (a, d, other, flip), delta
    return best


# ---------------------------------------------------------------------------- improving
def improve(g: ModelGraph, walk: list[int], deadline: float) -> list[int]:
    """Apply improving 2-opt (symmetric) and Or-opt moves until none is left or time is up."""
    walk = list(walk)
    if len(walk) < 4:
        return walk
    while time.perf_counter() < deadline:
        changed = False
        if not g.directed:
            changed |= _two_opt(g, walk, deadline)
        changed |= _or_opt(g, walk, deadline)
        if not changed:
            break
    return walk


def _two_opt(g: ModelGraph, t: list[int], deadline: float) -> bool:
    """First-improvement 2-opt with neighbour lists: replace a-b, c-d by a-c, b-d (reverse b..c)."""
    cost, fixed, n = g.cost, g.fixed, len(t)
    pos = {v: i for i, v in enumerate(t)}
    changed = False
    for i in range(n):
        if i % 64 == 0 and time.perf_counter() >= deadline:
            break
        a, b = t[i], t[(i + 1) % n]
        if (a, b) in fixed:
            continue
        ab = cost[(a, b)]
        for c in g.succ[a]:
            ac = cost[(a, c)]
            if ac >= ab - EPS:
                break
            j = pos[c]
            d = t[(j + 1) % n]
            if c == b or d == a or (c, d) in fixed:
                continue
            bd = cost.get((b, d))
            if bd is None or ac + bd - ab - cost[(c, d)] >= -EPS:
                continue
            lo, hi = (i + 1, j) if i < j else (j + 1, i)
            t[lo : hi + 1] = t[lo : hi + 1][::-1]
            for k in range(lo, hi + 1):
                pos[t[k]] = k
            changed = True
            break
    return changed


def _or_opt(g: ModelGraph, t: list[int], deadline: float) -> bool:
    """Move a segment of 1–3 nodes elsewhere (reversed too when symmetric) when that is cheaper."""
    cost, fixed = g.cost, g.fixed
    changed = False
    pos = {v: k for k, v in enumerate(t)}
    for length in (1, 2, 3):
        i = 0
        while i < len(t):
            if time.perf_counter() >= deadline:
                return changed
            n = len(t)
            if length >= n - 2:
                break
            seg = [t[(i + k) % n] for k in range(length)]
            p, q = t[(i - 1) % n], t[(i + length) % n]
            if (p, seg[0]) in fixed or (seg[-1], q) in fixed:
                i += 1
                continue
            pq = cost.get((p, q))
            if pq is None:
                i += 1
                continue
            gain = cost[(p, seg[0])] + cost[(seg[-1], q)] - pq
            move = _best_insertion(g, t, pos, seg, gain)
            if move is None:
                i += 1
                continue
            u, rev = move
            inside = set(seg)
            rest = [v for v in t if v not in inside]
            k = rest.index(u)
            piece = seg[::-1] if rev else seg
            t[:] = rest[: k + 1] + piece + rest[k + 1 :]
            pos = {v: k for k, v in enumerate(t)}
            changed = True
        # positions shifted; the next length starts over
    return changed


def _best_insertion(g: ModelGraph, t: list[int], pos: dict[int, int], seg: list[int], gain: float):
    """(u, reversed) to insert ``seg`` after u, one of its end's nearest neighbours, for less than ``gain``."""
    cost, fixed = g.cost, g.fixed
    n = len(t)
    inside = set(seg)
    before = t[(pos[seg[0]] - 1) % n]
    best, best_delta = None, gain - EPS
    options = [(seg[0], seg[-1], False)] + ([(seg[-1], seg[0], True)] if not g.directed else [])
    for first, last, rev in options:
        for u in g.pred[first][:NEAREST]:
            if u in inside or u == before:
                continue
            v = t[(pos[u] + 1) % n]
            if v in inside or (u, v) in fixed:
                continue
            lv = cost.get((last, v))
            if lv is None:
                continue
            delta = cost[(u, first)] + lv - cost[(u, v)]
            if delta < best_delta:
                best, best_delta = (u, rev), delta
    return best

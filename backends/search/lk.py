"""Chained Lin–Kernighan on candidate lists: the large search's moves for dense graphs.

Why: on a shortest-path closure (a walk) or a complete matrix, 2-opt + Or-opt and then CP-SAT
windows stopped 1.4–3.1 % above LKH-3 in 10 s on 1,000-viewpoint walks (bench/RESULTS.md).
Lin–Kernighan moves reach the deep sequential k-opt moves those tours need, and kicks (double
bridges of short segments) let it leave their local optima — Applegate, Cook and Rohe's chained
LK, in plain Python:

- **a move** is a chain of 2-opt flips from a base node t1: remove (t1, e), add (e, c) for a
  candidate c of e, remove (c, d) where d is c's neighbour on e's side, and go on from d while the
  partial gain stays positive. Every prefix whose closing edge (d, t1) exists is a tour; the best
  one is kept. The first levels try several candidates (``BREADTH``), deeper levels the best only;
  an added edge is never removed again, a removed one never added again;
- **Or-opt** moves a segment of 1–``OR_MAX`` nodes between two tour neighbours (three flips), a
  move LK's gain criterion often prunes;
- **don't-look bits**: a queue of nodes whose edges changed;
- **kicks**: a double bridge of three short consecutive segments, then local search from its six
  ends only; the result is kept when it is no worse, else every flip since the kick is undone.

A flip reverses the shorter side of the cycle in Python lists (the tour and each node's position).
Measured: a successor read costs 36 ns from a list and 200 ns from a numpy array, and a move
evaluation makes dozens of them, while reversing 250 nodes costs 6.5 µs in lists (1.5 in numpy).
Moves only add candidate edges, and a chain is only closed through an existing edge, so on a
sparse graph the tour stays a route at every kept step.
"""

from __future__ import annotations

import random
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

from .graph import CycleGraph

#: Candidates tried at the first levels of a chain; every deeper level tries its best one only.
BREADTH = (5, 3, 1)
#: Flips in one chain at most.
MAX_DEPTH = 10
#: Longest segment an Or-opt move carries.
OR_MAX = 3
#: Each of a kick's segments is OR_MAX + 1 to this many tour positions long (a shorter one is one
#: Or-opt move from undoing the kick).
KICK_SPAN = 30
#: A move must gain more than this (relative to the mean edge) to count: no float cycling.
GAIN_EPS = 1e-9


def _edge(u: int, v: int) -> tuple[int, int]:
    return (u, v) if u < v else (v, u)


@dataclass
class ChainedResult:
    tour: list[int]
    cost: float
    kicks: int
    kept: int


class LinKernighan:
    """A Hamiltonian cycle of ``graph`` improved in place by LK chains, Or-opt and kicks."""

    def __init__(self, graph: CycleGraph, tour: list[int]) -> None:
        self.n = graph.size
        self.cost = graph.cost
        self.cand = [sorted(nbrs, key=graph.cost[v].__getitem__) for v, nbrs in enumerate(graph.neighbours)]
        self.t = [int(v) for v in tour]
        self.pos = [0] * self.n
        for i, v in enumerate(self.t):
            self.pos[v] = i
        self.length = graph.tour_cost(self.t)
        self.eps = GAIN_EPS * max(1.0, self.length / max(self.n, 1))
        #: Every flip and kick since the last ``clear``, so a rejected kick can be undone.
        self.journal: list[tuple[int, int, int, int]] = []
        #: The best closed prefix of the chain: its gain, journal length and touched-node count.
        self._best: tuple[float, int | None, int] = (0.0, None, 0)
        self._added: set[tuple[int, int]] = set()
        self._removed: set[tuple[int, int]] = set()
        self._touched: list[int] = []

    # ------------------------------------------------------------------ tour access
    def succ(self, v: int) -> int:
        p = self.pos[v] + 1
        return self.t[p] if p < self.n else self.t[0]

    def pred(self, v: int) -> int:
        return self.t[self.pos[v] - 1]

    def _reverse_positions(self, i: int, j: int) -> None:
        t, pos, n = self.t, self.pos, self.n
        if i <= j:
            seg = t[i : j + 1]
            seg.reverse()
            t[i : j + 1] = seg
            for k, v in enumerate(seg, i):
                pos[v] = k
        else:
            idx = list(range(i, n)) + list(range(j + 1))
            vals = [t[k] for k in idx]
            vals.reverse()
            for k, v in zip(idx, vals):
                t[k] = v
                pos[v] = k

    def _reverse(self, i: int, j: int) -> None:
        """Reverse the cyclic stretch of positions i..j, or its complement when that is shorter."""
        n = self.n
        length = (j - i) % n + 1
        if 2 * length > n:  # the complement reversed is the same cycle read the other way
            i, j = (j + 1) % n, (i - 1) % n
            length = n - length
        if length < 2:
            return
        self.journal.append((0, i, j, 0))
        self._reverse_positions(i, j)

    def _swap_segments(self, i: int, j: int, k: int) -> None:
        """Positions i..j-1 and j..k-1 change places (i < j < k ≤ n)."""
        t, pos = self.t, self.pos
        t[i:k] = t[j:k] + t[i:j]
        for p in range(i, k):
            pos[t[p]] = p

    def move2(self, a: int, b: int, c: int, d: int) -> None:
        """Remove (a, b) and (c, d), add (a, c) and (b, d); b follows a and d follows c one way round."""
        if self.succ(a) == b:
            self._reverse(self.pos[b], self.pos[c])
        else:
            self._reverse(self.pos[c], self.pos[b])

    def undo(self, mark: int) -> None:
        """Undo every journal entry after the first ``mark`` (newest first)."""
        journal = self.journal
        while len(journal) > mark:
            kind, i, j, k = journal.pop()
            if kind == 0:
                self._reverse_positions(i, j)
            else:
                self._swap_segments(i, i + k - j, k)

    # ------------------------------------------------------------------ LK chains
    def lk_from(self, t1: int) -> list[int] | None:
        """An improving chain from ``t1`` applied; the nodes whose edges changed, else None."""
        for t2 in (self.succ(t1), self.pred(t1)):
            mark = len(self.journal)
            self._best = (self.eps, None, 0)
            self._added = set()
            self._removed = {_edge(t1, t2)}
            self._touched = [t1, t2]
            self._step(t1, t2, self.cost[t1][t2], 0)
            gain, keep, touched = self._best
            if keep is None:
                self.undo(mark)
                continue
            self.undo(keep)
            self.length -= gain
            return self._touched[:touched]
        return None

    def _step(self, t1: int, e: int, gain: float, level: int) -> None:
        """Extend the chain whose free end is ``e`` (a tour neighbour of t1) by one flip."""
        cost, eps = self.cost, self.eps
        ce = cost[e]
        forward = self.succ(t1) == e
        beyond = self.succ(e) if forward else self.pred(e)
        options = []
        for c in self.cand[e]:
            partial = gain - ce[c]
            if partial <= eps:
                break  # candidates are sorted by cost: no later one keeps the gain positive
            if c == t1 or c == beyond:
                continue
            d = self.pred(c) if forward else self.succ(c)
            if _edge(c, d) in self._added or _edge(e, c) in self._removed:
                continue
            options.append((cost[c][d] - ce[c], c, d))
        if not options:
            return
        options.sort(reverse=True)
        width = BREADTH[level] if level < len(BREADTH) else 1
        for _, c, d in options[:width]:
            after = gain - ce[c] + cost[c][d]
            close = cost[d].get(t1)
            closes = close is not None and after - close > self._best[0]
            cd = self.cand[d]
            # A flip costs O(n); skip the ones that would only be undone: the prefix does not close
            # better, and the next level has no candidate (sorted by cost) that keeps a gain.
            if not closes and not (level + 1 < MAX_DEPTH and cd and after - cost[d][cd[0]] > eps):
                continue
            mark = len(self.journal)
            self.move2(t1, e, d, c)  # remove (t1, e), (d, c); add (t1, d), (e, c)
            self._touched += (c, d)
            if closes:
                self._best = (after - close, len(self.journal), len(self._touched))
            added, removed = _edge(e, c), _edge(c, d)
            self._added.add(added)
            self._removed.add(removed)
            if level + 1 < MAX_DEPTH:
                self._step(t1, d, after, level + 1)
            if self._best[1] is not None:
                return  # first improvement: the caller keeps the best prefix
            self.undo(mark)
            del self._touched[-2:]
            self._added.discard(added)
            self._removed.discard(removed)

    # ------------------------------------------------------------------ Or-opt
    def oropt_from(self, a: int) -> list[int] | None:
        """Move a segment starting at ``a`` (1–OR_MAX nodes, either way) between two neighbours."""
        cost, eps = self.cost, self.eps
        if self.n < 8:
            return None
        for length in range(1, OR_MAX + 1):
            for forward in (True, False):
                nxt, prv = (self.succ, self.pred) if forward else (self.pred, self.succ)
                seg = [a]
                for _ in range(length - 1):
                    seg.append(nxt(seg[-1]))
                s1, s2 = seg[0], seg[-1]
                p, q = prv(s1), nxt(s2)
                if p in seg or q in seg:
                    continue
                d_pq = cost[p].get(q)
                if d_pq is None:
                    continue
                removed = cost[p][s1] + cost[s2][q] - d_pq
                if removed <= eps:
                    continue
                inside = set(seg)
                for end, other in ((s1, s2), (s2, s1)):
                    ce = cost[end]
                    for c in self.cand[end]:
                        d_c = ce[c]
                        if d_c >= removed:
                            break
                        if c in inside or c == p or c == q:
                            continue
                        for d in (nxt(c), prv(c)):
                            if d in inside or d == p or d == q:
                                continue
                            d_o = cost[other].get(d)
                            if d_o is None:
                                continue
                            gain = removed - (d_c + d_o - cost[c][d])
                            if gain > eps:
                                self._insert(p, s1, s2, q, c, d, end)
                                self.length -= gain
                                return [p, q, c, d, s1, s2]
        return None

    def _insert(self, p: int, s1: int, s2: int, q: int, c: int, d: int, end: int) -> None:
        """p s1 … s2 q and the tour edge (c, d) become p q and c end … d (three flips at most)."""
        forward = self.succ(p) == s1
        c0, d0 = (c, d) if (self.succ(c) == d) == forward else (d, c)  # d0 follows c0 as s1 follows p
        self.move2(p, s1, c0, d0)  # p c0 … q s2 … s1 d0
        self.move2(p, c0, q, s2)  # p q … c0 s2 … s1 d0
        if (end == s2) != (c0 == c):  # the wrong end faces c
            self.move2(c0, s2, s1, d0)

    # ------------------------------------------------------------------ drivers
    def optimise(self, active: list[int] | None = None, deadline: float | None = None,
                 stop: Callable[[], bool] | None = None) -> bool:
        """Apply improving moves until none is left around the active nodes; False if cut short."""
        queue = deque(range(self.n) if active is None else dict.fromkeys(active))
        queued = [False] * self.n
        for v in queue:
            queued[v] = True
        steps = 0
        while queue:
            steps += 1
            if steps % 256 == 0 and deadline is not None and (
                time.perf_counter() > deadline or (stop is not None and stop())
            ):
                return False
            a = queue.popleft()
            queued[a] = False
            touched = self.lk_from(a) or self.oropt_from(a)
            if touched:
                for v in (*touched, a):
                    if not queued[v]:
                        queued[v] = True
                        queue.append(v)
        return True

    def _bridge(self, i: int, j: int, k: int) -> list[int]:
        """Swap the segments at positions i..j-1 and j..k-1 (journalled); their six ends."""
        t, cost = self.t, self.cost
        a, b1, b2, c1, c2, d = t[i - 1], t[i], t[j - 1], t[j], t[k - 1], t[k]
        self.length += cost[a][c1] + cost[c2][b1] + cost[b2][d] - cost[a][b1] - cost[b2][c1] - cost[c2][d]
        self.journal.append((1, i, j, k))
        self._swap_segments(i, j, k)
        return [a, b1, b2, c1, c2, d]

    def kick(self, rng: random.Random) -> list[int] | None:
        """A double bridge of three short consecutive segments at a random place; its six ends, or
        None when 20 tries found none whose new edges all exist (on a meshed part's sparse graph there
        is none: search_route gives those graphs windows instead)."""
        n, t, cost = self.n, self.t, self.cost
        if n < 8:
            return None
        span = max(1, min(KICK_SPAN, (n - 2) // 3))
        low = min(span, OR_MAX + 1)
        for _ in range(20):
            i = rng.randrange(1, n - 2 * span)
            j = i + rng.randint(low, span)
            k = min(n - 1, j + rng.randint(low, span))
            a, b1, b2, c1, c2, d = t[i - 1], t[i], t[j - 1], t[j], t[k - 1], t[k]
            if c1 in cost[a] and b1 in cost[c2] and d in cost[b2]:
                return self._bridge(i, j, k)
        return None


def chained_lk(
    graph: CycleGraph,
    tour: list[int],
    deadline: float,
    seed: int = 0,
    stop: Callable[[], bool] | None = None,
    on_improve: Callable[[list[int], float], None] | None = None,
) -> ChainedResult:
    """LK + Or-opt to a local optimum, then kicks until ``deadline``; the best cycle found."""
    stopped = (lambda: False) if stop is None else stop
    lk = LinKernighan(graph, tour)
    lk.optimise(deadline=deadline, stop=stop)
    lk.journal.clear()
    best_t, best_cost = lk.t[:], graph.tour_cost(lk.t)
    lk.length = best_cost
    if on_improve is not None:
        on_improve(best_t, best_cost)
    rng = random.Random(seed)
    kicks = kept = 0
    while time.perf_counter() < deadline and not stopped():
        before = lk.length
        touched = lk.kick(rng)
        if touched is None:
            break
        kicks += 1
        finished = lk.optimise(touched, deadline, stop)
        if finished and lk.length <= before + lk.eps:
            kept += 1
            if lk.length < best_cost - lk.eps:
                best_cost = graph.tour_cost(lk.t)  # re-read: the running sum drifts
                lk.length = best_cost
                best_t = lk.t[:]
                if on_improve is not None:
                    on_improve(best_t, best_cost)
        else:
            lk.undo(0)
            lk.length = before
        lk.journal.clear()
    return ChainedResult(best_t, best_cost, kicks, kept)

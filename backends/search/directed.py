"""The large search for directed instances: a first tour, then chained Or-3opt with reversals.

Why: on a complete directed matrix the routing model's guided local search barely moves — measured
at 400 nodes in 10 s (bench/RESULTS.md): 3.6× LKH-3's cost on uniform random costs, 1.25× on
stacker-crane-like costs, 1.11× on near-metric ones — and the undirected search (graph.py, lk.py)
does not apply: its 2-opt flips reverse a piece of the tour, which changes a directed route's cost.
Here every move keeps the direction of travel:

- **the first tour** is the optimal assignment (each node's successor; scipy's
  ``linear_sum_assignment``), its cycles joined by Karp's patching — repeatedly the cheapest swap of
  two successors between the largest cycle and any other. On uniform random costs that start is
  within ~5 % of LKH-3 (the assignment bound is tight there), on near-metric costs ~17 % above;
- **the local search** is Or-3opt, the sequential 3-opt move that keeps every segment's direction:
  remove (a, a⁺), (b, b⁺), (c, c⁺) in tour order, add (a, b⁺), (b, c⁺), (c, a⁺) — the segment
  a⁺ … b moves between c and c⁺ (Or-opt when it is short). Moves are found from candidate lists
  (each node's ``k`` cheapest out-arcs) with LK's gain criterion: every partial sum positive, which
  some rotation of any improving move satisfies, so starting from every a misses none. Don't-look
  bits: a queue of nodes whose arcs changed;
- **reversals** (2-opt): remove (r, r⁺), (b, b⁺), add (r, b), (r⁺, b⁺) and drive r⁺ … b backwards.
  On a directed tour the path's own cost changes too; prefix sums of the tour's arcs driven
  forwards and backwards (kept up to date by every move: a moved block's inner arcs keep their
  costs, so only its ends are re-read) give that change in O(1). Near-symmetric costs (Euclidean
  with one-way noise, the kind direction-dependent robot moves give) need them: without them the
  search stayed 1–2.8 % above LKH-3 at 400–1,000 nodes in 10 s. They run when the cheap arcs'
  reverses cost about the same (``near_symmetric``); ``ROUTEC_DIRECTED_REVERSALS=0`` leaves them
  out always (the benchmarks' same-run anchor);
- **kicks**: three short consecutive segments S₁ S₂ S₃ re-linked as S₃ S₂ S₁ (a double bridge: four
  arcs change, so one Or-3opt move cannot undo it), then local search from the kick's ends; kept
  when no worse, else the tour before it is restored.

A move exchanges two adjacent blocks of the cyclic tour; of the three equivalent exchanges the one
that is contiguous in the tour list and shortest is written, so a move costs O(moved nodes).
Costs are read as ``rows[u][v]``: lists from a complete matrix, or per node a dict of its out-arcs
on a sparse graph (``arc_costs``: memory grows with the arcs). Arcs that do not exist (an open
route's closing arcs through the dummy, a sparse instance's gaps) cost ``missing``, more than
every tour without them, so the search drops them first and never adds one back: no candidate
list holds one and no kick makes one.
"""

from __future__ import annotations

import os
import random
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from itertools import accumulate
from typing import Any

import numpy as np
from routec.compiler.instance import Instance

from .graph import LIST_ROWS_MAX

#: Out-arcs per node the moves try (the cheapest ones).
CANDIDATES = 8
#: ``ROUTEC_DIRECTED_REVERSALS=0``: Or-3opt without its reversal moves (the search before them).
REVERSALS_ENV = "ROUTEC_DIRECTED_REVERSALS"
#: Reversals run when the cheap arcs' reverses cost at most this many times as much (near_symmetric).
REVERSAL_RATIO = 2.0
#: Moves over at most this many positions update the prefix sums arc by arc (numpy's fixed cost
#: per call is more there).
SHORT_MOVE = 40
#: Each of a kick's three segments is 1 to this many tour positions long.
KICK_SPAN = 30


@dataclass
class DirectedResult:
    tour: list[int]
    cost: float
    kicks: int
    kept: int
    reversals: bool = False  # whether the reversal moves ran (``near_symmetric``)


def missing_cost(costs: np.ndarray, n: int | None = None) -> float:
    """A cost for absent arcs above every tour of present ones: n × the dearest present arc, plus one.

    ``costs``: an n × n matrix (absent arcs inf), or the arc costs of an ``n``-node instance.
    """
    finite = costs[np.isfinite(costs)]
    return float((len(costs) if n is None else n) * (finite.max() if finite.size else 0.0) + 1.0)


def patched_assignment(costs: np.ndarray) -> list[int]:
    """One cycle through every node: the optimal assignment's cycles patched together (module docstring).

    ``costs`` is n × n with every absent arc (the diagonal too) at a large finite cost.
    """
    n = len(costs)
    if n <= 2:
        return list(range(n))
    from scipy.optimize import linear_sum_assignment

    _, succ = linear_sum_assignment(costs)
    succ = succ.astype(np.int64)
    cycles = _cycles(succ)
    while len(cycles) > 1:
        cycles.sort(key=len)
        big = cycles.pop()
        rest = np.concatenate(cycles)
        # swapping the successors of a (in big) and b (elsewhere) joins their two cycles
        delta = (costs[big[:, None], succ[rest][None, :]] + costs[rest[None, :], succ[big][:, None]]
                 - costs[big, succ[big]][:, None] - costs[rest, succ[rest]][None, :])
        i, j = np.unravel_index(int(np.argmin(delta)), delta.shape)
        a, b = int(big[i]), int(rest[j])
        succ[a], succ[b] = succ[b], succ[a]
        cycles = _cycles(succ)
    tour = [0]
    for _ in range(n - 1):
        tour.append(int(succ[tour[-1]]))
    return tour


def _cycles(succ: np.ndarray) -> list[np.ndarray]:
    seen = np.zeros(len(succ), bool)
    out = []
    for s in range(len(succ)):
        if seen[s]:
            continue
        cycle, v = [], s
        while not seen[v]:
            seen[v] = True
            cycle.append(v)
            v = int(succ[v])
        out.append(np.array(cycle, dtype=np.int64))
    return out


class Or3opt:
    """A directed Hamiltonian cycle over ``costs`` (a list of rows), improved in place by Or-3opt
    moves and (``reversals``) 2-opt moves."""

    def __init__(self, costs: list[list[float]], tour: list[int], candidates: list[list[int]],
                 reversals: bool = True, in_candidates: list[list[int]] | None = None) -> None:
        self.n = len(tour)
        self.reversals = reversals
        self.cand_in = in_candidates
        self.c = costs
        self.cand = candidates
        self.t = [int(v) for v in tour]
        self.pos = [0] * self.n
        for i, v in enumerate(self.t):
            self.pos[v] = i
        self.length = self.tour_cost()
        self.eps = 1e-9 * max(1.0, self.length / max(self.n, 1))
        self.fwd = self.back = np.zeros(0)
        self._resum()

    def tour_cost(self) -> float:
        t, c = self.t, self.c
        return float(sum(c[a][b] for a, b in zip(t, t[1:] + t[:1])))

    def optimise(self, queue: list[int] | None = None, deadline: float = float("inf"),
                 stop: Callable[[], bool] | None = None) -> bool:
        """Or-3opt moves until none improves from a queued node; False when cut short.

        With no queue every node is tried, and again after any move, until a whole sweep finds none:
        a move elsewhere can put three untouched arcs into the order a move needs, which the queue of
        changed nodes alone would not revisit.
        """
        sweep = queue is None
        todo = deque(range(self.n) if queue is None else queue)
        queued = [False] * self.n
        for v in todo:
            queued[v] = True
        steps, moved = 0, False
        while todo:
            steps += 1
            if steps % 64 == 0 and (time.perf_counter() > deadline or (stop is not None and stop())):
                return False
            a = todo.popleft()
            queued[a] = False
            touched = self._improve_from(a)
            if touched:
                moved = True
                for v in touched:
                    if not queued[v]:
                        queued[v] = True
                        todo.append(v)
            if not todo and sweep and moved:
                todo.extend(range(self.n))
                queued = [True] * self.n
                moved = False
        return True

    def _improve_from(self, a: int) -> tuple[int, ...] | None:
        """Apply the best improving move from ``a``: an Or-3opt move whose first removed arc is
        (a, a⁺), or a reversal through a; the ends of the arcs it changed."""
        n, c, pos, t = self.n, self.c, self.pos, self.t
        if n < 3:
            return None
        pa = pos[a]
        a1 = t[pa + 1 if pa + 1 < n else 0]
        ca = c[a]
        g0 = ca[a1]
        best, move = self.eps, None
        for b1 in self.cand[a]:
            g1 = g0 - ca[b1]
            if g1 <= 0:
                break  # candidates ascend by cost: no later one gains either
            if b1 == a1:
                continue
            rb = pos[b1] - pa
            if rb < 0:
                rb += n
            b = t[pos[b1] - 1]  # b⁺'s predecessor (index -1 is the last)
            cb = c[b]
            g1b = g1 + cb[b1]
            for c1 in self.cand[b]:
                g2 = g1b - cb[c1]
                if g2 <= 0:
                    break
                rc1 = pos[c1] - pa
                if rc1 < 0:
                    rc1 += n
                # c⁺ must lie after b⁺, up to a itself (c = a's predecessor): rb < rc1 <= n
                if rc1 == 0:
                    rc1 = n
                if rc1 <= rb:
                    continue
                cc = t[pos[c1] - 1]
                gain = g2 + c[cc][c1] - c[cc][a1]
                if gain > best:
                    best, move = gain, (b, b1, cc, c1)
        if self.reversals:
            best, move = self._best_reversal(a, pa, a1, best, move)
        if move is None:
            return None
        if len(move) == 3:  # a reversal: (a, a⁺, b)
            r, r1, b = move
            b1 = t[pos[b] + 1 if pos[b] + 1 < n else 0]
            self._reverse(pos[r1], (pos[b] - pos[r]) % n)
            self.length -= best
            return (r, r1, b, b1)
        b, b1, cc, c1 = move
        self._exchange(a, b, cc)
        self.length -= best
        return (a, a1, b, b1, cc, c1)

    def _best_reversal(self, a: int, pa: int, a1: int, best: float, move):
        """The best 2-opt move through ``a`` if it beats ``best``: remove (r, r⁺) and (b, b⁺), add
        (r, b) and (r⁺, b⁺), the path r⁺ … b driven backwards. Tried three ways in, each new arc
        cheaper than a removed arc it meets: a as r (new out-arc (a, b) against (a, a⁺)), a as r⁺
        (new out-arc (a, b⁺) against (r, a)) and a as b⁺ (new in-arc (r⁺, a) against (b, a), from
        the in-candidates). With symmetric costs an improving move passes the first or the last
        (its two pairs of arcs cannot both lose), so none is missed; with one-way costs the
        reversed path's own change can decide, and the test is a filter, as LK's is."""
        n, c, pos, t = self.n, self.c, self.pos, self.t
        ca = c[a]
        g0 = ca[a1]
        for b in self.cand[a]:  # a = r
            if g0 - ca[b] <= 0:
                break
            if b == a1:
                continue
            pb = pos[b]
            b1 = t[pb + 1 if pb + 1 < n else 0]
            if b1 == a:
                continue
            gain = self._reversal_gain(a, a1, b, b1, pa, pb)
            if gain > best:
                best, move = gain, (a, a1, b)
        r = t[pa - 1]  # a = r⁺
        g0 = c[r][a]
        for b1 in self.cand[a]:
            if g0 - ca[b1] <= 0:
                break
            if b1 == a1 or b1 == r:
                continue
            pb = pos[b1] - 1
            b = t[pb]
            gain = self._reversal_gain(r, a, b, b1, pa - 1 if pa else n - 1, pb if pb >= 0 else n - 1)
            if gain > best:
                best, move = gain, (r, a, b)
        if self.cand_in is not None:  # a = b⁺: its new in-arc (r⁺, a) replaces (b, a)
            b = r
            g0 = c[b][a]
            for r1 in self.cand_in[a]:
                if g0 - c[r1][a] <= 0:
                    break
                if r1 == b or r1 == a1:
                    continue
                pr = pos[r1] - 1
                r = t[pr]
                gain = self._reversal_gain(r, r1, b, a, pr if pr >= 0 else n - 1, pa - 1 if pa else n - 1)
                if gain > best:
                    best, move = gain, (r, r1, b)
        return best, move

    def _reversal_gain(self, r: int, r1: int, b: int, b1: int, pr: int, pb: int) -> float:
        """What driving r⁺ … b backwards saves (positions pr of r, pb of b), the path's own change
        read from the prefix sums in O(1)."""
        c, n, fwd, back = self.c, self.n, self.fwd, self.back
        p = pr + 1 if pr + 1 < n else 0
        if p <= pb:
            turned = back[pb] - back[p] - fwd[pb] + fwd[p]
        else:
            turned = back[n] - back[p] + back[pb] - fwd[n] + fwd[p] - fwd[pb]
        return c[r][r1] + c[b][b1] - c[r][b] - c[r1][b1] - float(turned)

    def _resum(self) -> None:
        """Re-read the prefix sums of the whole tour.

        ``fwd[j]`` / ``back[j]`` sum the tour's arcs before position j driven forwards /
        backwards (arc k: position k to k + 1, the last one closing the cycle), so a reversal's
        change is the difference of two spans, read in O(1).
        """
        if not self.reversals:
            return
        t, c = self.t, self.c
        nxt = t[1:] + t[:1]
        self.fwd = np.fromiter(accumulate((c[u][v] for u, v in zip(t, nxt)), initial=0.0), float, self.n + 1)
        self.back = np.fromiter(accumulate((c[v][u] for u, v in zip(t, nxt)), initial=0.0), float, self.n + 1)

    def _reread(self, lo: int, hi: int) -> None:
        """_moved for a short window: its arcs re-read one by one."""
        t, c, n, fwd, back = self.t, self.c, self.n, self.fwd, self.back
        first = lo - 1 if lo else 0
        f, b = float(fwd[first]), float(back[first])
        old_f, old_b = fwd[hi], back[hi]
        for k in range(first, hi):
            u, v = t[k], t[k + 1 if k + 1 < n else 0]
            f += c[u][v]
            b += c[v][u]
            fwd[k + 1] = f
            back[k + 1] = b
        if hi < n:
            fwd[hi + 1 :] += f - old_f
            back[hi + 1 :] += b - old_b
            if not lo:
                u, v = t[n - 1], t[0]
                fwd[n], back[n] = fwd[n - 1] + c[u][v], back[n - 1] + c[v][u]

    def _moved(self, lo: int, hi: int, blocks: list[tuple[int, int, bool]]) -> None:
        """Update the prefix sums after positions lo … hi − 1 (hi ≤ n) came to hold, in order, the
        old blocks (start, length, reversed). A block's inner arcs keep their costs (swapped between
        the two sums when it was reversed), so only the arcs at its ends are read; the sums after
        hi shift by one constant."""
        if not self.reversals:
            return
        t, c, n, fwd, back = self.t, self.c, self.n, self.fwd, self.back
        if hi - lo <= SHORT_MOVE:  # re-reading a few arcs beats numpy's fixed cost per call
            self._reread(lo, hi)
            return
        parts_f: list = []
        parts_b: list = []

        def junction(k: int) -> None:  # the arc from (new) position k to k + 1
            u, v = t[k], t[k + 1 if k + 1 < n else 0]
            parts_f.append((c[u][v],))
            parts_b.append((c[v][u],))

        if lo:
            junction(lo - 1)
        at = lo
        for i, (start, length, reversed_) in enumerate(blocks):
            if i:
                junction(at - 1)
            if length > 1:
                df, db = np.diff(fwd[start : start + length]), np.diff(back[start : start + length])
                parts_f.append(db[::-1] if reversed_ else df)
                parts_b.append(df[::-1] if reversed_ else db)
            at += length
        junction(hi - 1)
        first = lo - 1 if lo else 0
        old_f, old_b = fwd[hi], back[hi]
        fwd[first + 1 : hi + 1] = fwd[first] + np.cumsum(np.concatenate(parts_f))
        back[first + 1 : hi + 1] = back[first] + np.cumsum(np.concatenate(parts_b))
        if hi < n:
            fwd[hi + 1 :] += fwd[hi] - old_f
            back[hi + 1 :] += back[hi] - old_b
            if not lo:  # position 0 changed: so did the closing arc
                u, v = t[n - 1], t[0]
                fwd[n], back[n] = fwd[n - 1] + c[u][v], back[n - 1] + c[v][u]

    def _reverse(self, p: int, count: int) -> None:
        """Reverse the ``count`` tour positions from ``p`` on (cyclically)."""
        t, pos, n = self.t, self.pos, self.n
        idx = list(range(p, p + count)) if p + count <= n else [(p + k) % n for k in range(count)]
        vals = [t[i] for i in reversed(idx)]
        for i, v in zip(idx, vals):
            t[i] = v
            pos[v] = i
        if p + count <= n:
            self._moved(p, p + count, [(p, count, True)])
        else:
            self._resum()

    def _exchange(self, a: int, b: int, cc: int) -> None:
        """Re-link a → b⁺ … c → a⁺ … b → c⁺: the blocks X = a⁺…b and Y = b⁺…c trade places."""
        n, pos = self.n, self.pos
        start_x = pos[a] + 1
        len_x = (pos[b] - pos[a]) % n
        len_y = (pos[cc] - pos[b]) % n
        len_z = n - len_x - len_y  # Z = c⁺ … a
        blocks = [(start_x % n, len_x, len_y), ((start_x + len_x) % n, len_y, len_z),
                  ((start_x + len_x + len_y) % n, len_z, len_x)]
        # swapping any two adjacent blocks of a cycle gives the same cycle: write the cheapest contiguous one
        s, first, second = min((blk for blk in blocks if blk[0] + blk[1] + blk[2] <= n), key=lambda blk: blk[1] + blk[2])
        self._swap(s, first, second)

    def _swap(self, s: int, first: int, second: int) -> None:
        t, pos = self.t, self.pos
        t[s : s + first + second] = t[s + first : s + first + second] + t[s : s + first]
        for i in range(s, s + first + second):
            pos[t[i]] = i
        self._moved(s, s + first + second, [(s + first, second, False), (s, first, False)])

    def kick(self, rng: random.Random, missing: float = np.inf) -> list[int] | None:
        """A double bridge of three short consecutive segments through present arcs only (20 tries);
        the nodes whose arcs changed, or None when no try found one."""
        n = self.n
        if n < 8:
            return None
        span = max(1, min(KICK_SPAN, (n - 2) // 3))
        t, c = self.t, self.c
        for _ in range(20):
            lens = [rng.randint(1, span) for _ in range(3)]
            total = sum(lens)
            if total >= n:
                continue
            i = rng.randrange(n - total + 1)  # the three segments contiguous in the list
            j, k, m = i + lens[0], i + lens[0] + lens[1], i + total
            if c[t[i - 1]][t[k]] + c[t[m - 1]][t[j]] + c[t[k - 1]][t[i]] + c[t[j - 1]][t[m % n]] < missing:
                return self._bridge(i, j, k, m)
        return None

    def _bridge(self, i: int, j: int, k: int, m: int) -> list[int]:
        """Re-link S₁ S₂ S₃ = t[i:j] t[j:k] t[k:m] as S₃ S₂ S₁; the ends of the arcs it changed."""
        t, c, n = self.t, self.c, self.n
        p, q = t[i - 1], t[m % n]
        s1, s2, s3 = t[i:j], t[j:k], t[k:m]
        added = c[p][s3[0]] + c[s3[-1]][s2[0]] + c[s2[-1]][s1[0]] + c[s1[-1]][q]
        self.length += added - (c[p][s1[0]] + c[s1[-1]][s2[0]] + c[s2[-1]][s3[0]] + c[s3[-1]][q])
        t[i:m] = s3 + s2 + s1
        for at in range(i, m):
            self.pos[t[at]] = at
        self._moved(i, m, [(k, m - k, False), (j, k - j, False), (i, j - i, False)])
        return [p, s1[0], s1[-1], s2[0], s2[-1], s3[0], s3[-1], q]

    def restore(self, tour: list[int], length: float, sums: tuple[np.ndarray, np.ndarray] | None = None) -> None:
        """Go back to ``tour`` (and its prefix sums, when saved: else they are re-read)."""
        self.t = tour[:]
        for i, v in enumerate(self.t):
            self.pos[v] = i
        self.length = length
        if sums is not None:
            self.fwd, self.back = sums[0].copy(), sums[1].copy()
        else:
            self._resum()

    def sums(self) -> tuple[np.ndarray, np.ndarray]:
        return self.fwd.copy(), self.back.copy()


class SparseRow(dict):
    """A node's out-arcs {head: cost}; an absent head reads as ``missing`` (a dict hit stays C-fast)."""

    __slots__ = ("missing",)

    def __init__(self, arcs, missing: float) -> None:
        super().__init__(arcs)
        self.missing = missing

    def __missing__(self, key: int) -> float:
        return self.missing


@dataclass
class DirectedCosts:
    """What the search reads: ``rows[u][v]`` the cost of u → v (``missing`` when absent), and each
    node's candidate heads (and tails), cheapest first."""

    rows: list
    candidates: list[list[int]]
    missing: float
    #: each node's cheapest in-arcs' tails (the reversal moves' third way in), cheapest first
    in_candidates: list[list[int]] | None = None


def matrix_costs(costs: np.ndarray, k: int = CANDIDATES, missing: float = np.inf) -> DirectedCosts:
    """From an n × n matrix whose absent arcs cost ``missing`` (the diagonal is ignored)."""
    c = costs.copy()
    np.fill_diagonal(c, np.inf)
    n = len(c)
    k = max(1, min(k, n - 1))
    # rows as lists up to LIST_ROWS_MAX nodes (list reads are the fastest), else views of the
    # matrix: a float object per arc would be 25 M of them at 5,000 nodes
    rows = costs.tolist() if n <= LIST_ROWS_MAX else [memoryview(row) for row in np.ascontiguousarray(costs, np.float64)]
    return DirectedCosts(rows, _cheapest(c, k, missing), missing, _cheapest(c.T, k, missing))


def _cheapest(c: np.ndarray, k: int, missing: float, rows_at_once: int = 512) -> list[list[int]]:
    """Per row of ``c`` its ``k`` cheapest columns below ``missing``, cheapest first (ties to the
    lower index); in blocks of rows, so no n × n index array is made."""
    out: list[list[int]] = []
    for lo in range(0, len(c), rows_at_once):
        block = c[lo : lo + rows_at_once]
        order = np.argsort(block, axis=1, kind="stable")[:, :k]
        present = np.take_along_axis(block, order, axis=1) < missing
        out += [row[keep].tolist() for row, keep in zip(order, present)]
    return out


def arc_costs(n: int, tails: np.ndarray, heads: np.ndarray, costs: np.ndarray, missing: float | None = None,
              k: int = CANDIDATES) -> DirectedCosts:
    """From arc arrays (a sparse graph: memory grows with the arcs, no n × n array); absent arcs cost
    ``missing``, by default ``missing_cost`` of the arcs."""
    if missing is None:
        missing = missing_cost(costs, n)
    by = np.lexsort((heads, costs, tails))  # per tail, cheapest first (ties to the lower head)
    t, h, c = tails[by], heads[by], costs[by]
    bounds = np.searchsorted(t, np.arange(n + 1)).tolist()
    hl, cl = h.tolist(), c.tolist()
    rows = [SparseRow(zip(hl[bounds[v] : bounds[v + 1]], cl[bounds[v] : bounds[v + 1]]), missing) for v in range(n)]
    into = np.lexsort((tails, costs, heads))  # per head, cheapest first (ties to the lower tail)
    ti = tails[into].tolist()
    ends = np.searchsorted(heads[into], np.arange(n + 1)).tolist()
    return DirectedCosts(rows, [hl[bounds[v] : min(bounds[v] + k, bounds[v + 1])] for v in range(n)], missing,
                         [ti[ends[v] : min(ends[v] + k, ends[v + 1])] for v in range(n)])


def near_symmetric(costs: DirectedCosts, sample: int = 2000) -> bool:
    """Whether the reversal moves should run: the candidate arcs' reverses cost at most
    ``REVERSAL_RATIO`` × as much, at the median (over at most ``sample`` nodes' three cheapest).

    Why: where a path costs about the same driven backwards (Euclidean with one-way noise, the TSPLIB
    ATSP files but ft53) reversals lift the search; where reverse arcs are unrelated (uniform
    random costs: median ratio 46–104; stacker-crane-like: 10–16) no reversal gains and their
    bookkeeping cuts the kicks to a third (bench/RESULTS.md). A one-way sparse graph reads its
    absent reverses as ``missing``: no reversals.
    """
    rows, n = costs.rows, len(costs.rows)
    step = max(1, n // sample)
    ratios = [rows[v][u] / w for u in range(0, n, step) for v in costs.candidates[u][:3] if (w := rows[u][v]) > 0]
    return bool(ratios) and float(np.median(ratios)) <= REVERSAL_RATIO


def chained_or3opt(
    costs: DirectedCosts,
    tour: list[int],
    deadline: float,
    seed: int = 0,
    stop: Callable[[], bool] | None = None,
    on_improve: Callable[[list[int], float], None] | None = None,
) -> DirectedResult:
    """Or-3opt to a local optimum from ``tour``, then kicks until ``deadline``; the best cycle found.

    Absent arcs cost ``costs.missing`` (finite: the search must be able to drop one from its start)
    and are never added: no candidate list holds one and no kick makes one.
    """
    stopped = (lambda: False) if stop is None else stop
    reversals = os.environ.get(REVERSALS_ENV, "1") != "0" and near_symmetric(costs)
    search = Or3opt(costs.rows, tour, costs.candidates, reversals=reversals, in_candidates=costs.in_candidates)
    search.optimise(deadline=deadline, stop=stop)
    best_t, best_cost = search.t[:], search.tour_cost()
    search.length = best_cost
    if on_improve is not None:
        on_improve(best_t, best_cost)
    rng = random.Random(seed)
    kicks = kept = 0
    current_t, current_cost, current_sums = best_t[:], best_cost, search.sums()
    while time.perf_counter() < deadline and not stopped():
        touched = search.kick(rng, costs.missing)
        if touched is None:
            break
        kicks += 1
        finished = search.optimise(touched, deadline, stop)
        if finished and search.length <= current_cost + search.eps:
            kept += 1
            current_cost = search.tour_cost()  # re-read: the running sum drifts
            search.length = current_cost
            current_t, current_sums = search.t[:], search.sums()
            if current_cost < best_cost - search.eps:
                best_t, best_cost = current_t[:], current_cost
                if on_improve is not None:
                    on_improve(best_t, best_cost)
        else:
            search.restore(current_t, current_cost, current_sums)
    return DirectedResult(best_t, best_cost, kicks, kept, reversals)


def bidirectional_route(instance: Instance, deadline: float, seed: int,
                        stop: Callable[[], bool] | None = None) -> tuple[list[int] | None, dict[str, Any]]:
    """A first route of a sparse directed instance from the undirected graph of its two-way arcs.

    Why: a Hamiltonian cycle of that graph is a route either way round, and the undirected
    constructions (a patched 2-matching, Pósa rotation–extension; search/large.py) find one where
    the look-ahead DFS and CP-SAT's circuit found none in 20 s (a 1,000-viewpoint panel whose
    arcs cost 30 % more one way). Each edge costs the mean of its two arcs; the dummy's one-way arcs
    (an open route's ends) stay as they are, and the view joins them through its hub (graph.py).
    """
    from dataclasses import replace

    from .graph import cycle_view
    from .large import first_cycle

    t, h, c = instance.tails, instance.heads, instance.costs
    rev = instance.arc_ids(h, t)
    hub = np.isin(t, list(instance.dummies)) | np.isin(h, list(instance.dummies))
    keep = (rev >= 0) | hub
    lo, hi = np.minimum(t[keep], h[keep]), np.maximum(t[keep], h[keep])
    pairs = np.unique(lo * instance.n + hi)
    degree = np.bincount(np.concatenate([pairs // instance.n, pairs % instance.n]), minlength=instance.n)
    if degree.min() < 2:  # a node with fewer than two neighbours there lies on no cycle of them
        return None, {"first_route": "none: a node has fewer than two two-way arcs"}
    mean = np.where((rev >= 0) & ~hub, (c + c[np.maximum(rev, 0)]) / 2, c)
    view = cycle_view(replace(instance, tails=t[keep], heads=h[keep], costs=mean[keep]))
    if view is None:
        return None, {"first_route": "none: the two-way arcs have no undirected view"}
    now = time.perf_counter()
    tour, how = first_cycle(view.graph, deadline, now + 0.6 * (deadline - now), seed=seed, stop=stop)
    if tour is None:
        return None, {**how, "first_route": "none: no cycle of the two-way arcs found in time"}
    order = view.order(tour)
    back = [order[0]] + order[1:][::-1]  # the same cycle the other way round, if the ends allow it
    if instance.is_feasible(back) and instance.cost(back) < instance.cost(order):
        order = back
    built_by = how.pop("first_cycle")
    return order, {**how, "first_route": f"{built_by} on the two-way arcs"}

"""A generalized-TSP search on the order of the groups, in the style of GLNS (Smith & Imeson 2017).

Why: the routing model with one disjunction per group (ortools/groups.py) searches nodes, and a
move that changes a group's member and its place at once is out of its reach; on 130–200-node
GTSPLIB instances it stalls 3–10 % above the optimum. GTSP heuristics instead search the *order of
the clusters* and re-pick every member optimally for an order, which is cheap:

- **cluster optimisation** ("re-opt"): for a cyclic order of clusters the best members are a
  shortest path through the layers, once for each member of the smallest cluster as the start
  (numpy: one (start × from × to) block per layer, all starts at once);
- **insertion**: a cluster enters the tour at its cheapest (edge × member), one numpy block;
- **moving** (Or-opt with re-choice): each cluster taken out and put back at its cheapest place;
- **2-opt** on the chosen nodes (the whole delta matrix at once; the reversal's cost when directed);
- **ruin and recreate**: remove k clusters (at random, a stretch, or the ones nearest a random one)
  and re-insert them in random order; the result is accepted when below a threshold that shrinks
  to zero over a run and over the time limit; **restarts** from a fresh random insertion when a run
  stalls, to the deadline.

On a sparse cluster graph (a meshed part: each patch joined to its few neighbours, 50+ clusters)
the search starts from a Hamiltonian cycle of that graph (``cluster_cycle``) and prices only
neighbour moves: a cluster's places are the edges with an end in a cluster joined to it, 2-opt's
pairs those whose new edge joins two joined clusters — every move without a missing arc is among
them — and after the first round of an ``improve`` only the clusters whose tour neighbours changed
move again, and re-opt re-picks only the members near them (``reopt_near``). At 1,000 patches × 6
poses that is ~180× more ruin-and-recreate steps a second (ico4: 2,680–2,900 against 15 in 20 s,
with the block costs of costs.py).

Every rule of a groups instance becomes the one model: a cluster per group and one per node in no
group; a fixed start or end narrows its cluster to that node; an open route gets a dummy cluster
d with d → allowed first nodes and allowed last nodes → d at cost 0, so every route is a closed
tour. Missing arcs cost ``big`` (more than any tour of real arcs): the search minimises them away,
and a tour that keeps one is no route. It polls the deadline and ``stop_requested`` between moves
and returns the best tour found so far; the caller verifies it with the evaluator.
"""

from __future__ import annotations

import math
import os
import random
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from routec.compiler.instance import DENSE_NODE_LIMIT, Instance

from .costs import block_costs

#: A move must gain more than this share of the mean arc cost: no cycling on float noise.
GAIN_EPS = 1e-9
#: Ruin size: up to this share of the clusters (at least 1, at most MAX_RUIN).
RUIN_SHARE = 0.3
MAX_RUIN = 30
#: On up to SMALL_RUIN_ALL clusters, this share of the ruins may remove up to all but one, and half
#: the restarts begin from a random order instead of random insertion: two 6-cluster directed
#: instances (found by the long property profile) had every run end 0.3 % above their optimum,
#: insertion always falling back into the same basin.
SMALL_RUIN_ALL = 12
SMALL_RUIN_SHARE = 0.2
SMALL_RANDOM_ORDER_SHARE = 0.5
#: A run ends after this many ruin-and-recreate steps without a new best of the run (× clusters,
#: at least MIN_STALL); then the search restarts from a new random insertion.
STALL_PER_CLUSTER = 10
MIN_STALL = 100
#: Largest (clusters × edges × members) block ``moving`` prices at once (floats).
MOVE_BLOCK = 3_000_000
#: Above this many model nodes the costs are kept sparse (costs.py): a dense matrix is refused there.
DENSE_NODES = DENSE_NODE_LIMIT
#: The cluster-graph start (``cluster_cycle``) runs from this many clusters on, when the cluster
#: graph has at most SPARSE_DEGREE edges per cluster (each counted from both ends), taking at most
#: CLUSTER_CYCLE_SHARE of the time left for Pósa's construction.
SPARSE_CLUSTERS = 50
SPARSE_DEGREE = 24
CLUSTER_CYCLE_SHARE = 0.5
#: ``ROUTEC_CLUSTER_START=0`` turns that start off (the benchmarks' same-run anchor).
CLUSTER_START_ENV = "ROUTEC_CLUSTER_START"
#: ``ROUTEC_GTSP_NEAR=0``: on a sparse cluster graph, price every place and every pair of edges as
#: on a dense one (the benchmarks' same-run anchor for the neighbour-list moves).
NEAR_MOVES_ENV = "ROUTEC_GTSP_NEAR"
#: On a sparse cluster graph a re-opt after a few moves re-picks only the members within
#: WINDOW_MARGIN positions of a cluster whose tour neighbours changed (``reopt_near``), unless
#: that covers more than WINDOW_SHARE of the tour; ``ROUTEC_GTSP_WINDOW=0`` re-picks them all.
WINDOW_MARGIN = 8
WINDOW_SHARE = 0.5
WINDOW_ENV = "ROUTEC_GTSP_WINDOW"
#: Threshold acceptance: a worse tour is accepted while below best_of_run · (1 + τ), τ falling
#: linearly to 0 over the steps of a run without improvement, and over the search's time: from
#: START_THRESHOLD on up to THRESHOLD_CLUSTERS clusters, in proportion to 1 / clusters above (a
#: share of the tour is ~ that many moves: at 1,000 patches 1 % let the search wander 10 moves'
#: worth above its best and every run ended at its time limit, not its schedule's end).
START_THRESHOLD = 0.01
THRESHOLD_CLUSTERS = 50


@dataclass(frozen=True)
class GtspResult:
    route: list[int] | None  # instance nodes in route order; None when no tour of real arcs was found
    cost: float  # the search's own cost of that route (the evaluator's is the one reported)
    iterations: int
    restarts: int


class GtspModel:
    """Clusters over a cost matrix (``big`` for a missing arc; sparse above ``DENSE_NODES`` nodes),
    every route a closed tour."""

    def __init__(self, inst: Instance, sparse: bool | None = None) -> None:
        n = inst.n
        grouped = {v for g in inst.groups for v in g}
        clusters = [list(g) for g in inst.groups] + [[v] for v in range(n) if v not in grouped]
        for fixed in (inst.start, None if inst.closed else inst.end):
            if fixed is not None:  # a fixed end decides its group's member
                clusters = [[fixed] if fixed in cl else cl for cl in clusters]
        size = n if inst.closed else n + 1
        self.k = len(clusters) + (0 if inst.closed else 1)
        finite = np.asarray(inst.costs, float)
        top = float(finite.max()) if len(finite) else 0.0
        self.big = (self.k + 1) * (top + 1.0)
        self.dummy: int | None = None
        if not inst.closed:
            self.dummy = n
            clusters.append([n])
        self.members = [np.asarray(cl, dtype=np.int64) for cl in clusters]
        self.sizes = np.array([len(cl) for cl in clusters])
        # members padded to the largest cluster's size with repeats of the first (harmless duplicates)
        self.pad = np.array([np.resize(m, self.sizes.max()) for m in self.members], dtype=np.int64)
        self.cluster_of = np.full(size, -1, dtype=np.int64)
        for ci, cl in enumerate(self.members):
            self.cluster_of[cl] = ci
        self.sparse = size > DENSE_NODES if sparse is None else sparse
        t, h, cost = self._arcs(inst)
        if self.sparse:  # the blocks' parts: the clusters, and alone each node a fixed end ruled out
            part = self.cluster_of.copy()
            part[part < 0] = self.k + np.arange(int((part < 0).sum()))
            self.c = block_costs(size, t, h, cost, self.big, part)
        else:
            self.c = _dense(size, t, h, cost, self.big)
        self.directed = not np.array_equal(self.c[h, t], self.c[t, h])  # the dummy's links may be one-way (fixed ends)
        self.closed, self.start = inst.closed, inst.start
        self._blocks: dict[tuple[int, int], np.ndarray] = {}
        self.near = self._nearness(t, h, cost)
        self.eps = GAIN_EPS * max(1.0, top)
        joined = self.near < self.big
        #: a meshed part's patches, each joined to its few neighbours (``sparse_clusters``)
        self.sparse_graph = self.k >= SPARSE_CLUSTERS and int(joined.sum()) <= SPARSE_DEGREE * self.k
        #: per cluster, the clusters joined to it: the only places and 2-opt partners worth pricing
        #: on a sparse cluster graph (None: price them all)
        self.adj: list[np.ndarray] | None = None
        if self.sparse_graph and os.environ.get(NEAR_MOVES_ENV, "1") != "0":
            self.adj = [np.flatnonzero(row) for row in joined]
            self._pairs = np.nonzero(np.triu(joined | joined.T, 1))  # each joined pair once
        #: whether re-opts after a few moves re-pick only the members near them (``reopt_near``)
        self.windowed = self.adj is not None and os.environ.get(WINDOW_ENV, "1") != "0"

    def _arcs(self, inst: Instance) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Every arc of the model: the instance's, and the dummy's links of an open route (cost 0)."""
        t, h, c = (np.asarray(a) for a in (inst.tails, inst.heads, inst.costs))
        if self.dummy is None:
            return t, h, np.asarray(c, float)
        n = inst.n
        firsts = np.asarray([inst.start] if inst.start is not None else range(n), np.int64)
        lasts = np.asarray([inst.end] if inst.end is not None else range(n), np.int64)
        return (np.concatenate([t, np.full(len(firsts), n), lasts]), np.concatenate([h, firsts, np.full(len(lasts), n)]),
                np.concatenate([np.asarray(c, float), np.zeros(len(firsts) + len(lasts))]))

    def _nearness(self, t: np.ndarray, h: np.ndarray, cost: np.ndarray) -> np.ndarray:
        """Cluster × cluster: the cheapest arc either way between them (``big`` when none), for the
        "related" ruin; from the arcs (t, h, cost) alone when the costs are sparse."""
        if self.sparse:
            ct, ch = self.cluster_of[t], self.cluster_of[h]
            on = (ct >= 0) & (ch >= 0)
            least = np.full((self.k, self.k), self.big)
            np.minimum.at(least, (ct[on], ch[on]), np.asarray(cost, float)[on])
        else:
            perm = np.concatenate(self.members)  # nodes a fixed end ruled out are in no cluster
            starts = np.cumsum(np.r_[0, self.sizes[:-1]])
            least = np.minimum.reduceat(np.minimum.reduceat(self.c[np.ix_(perm, perm)], starts, axis=0), starts, axis=1)
        near = np.minimum(least, least.T)
        np.fill_diagonal(near, np.inf)
        return near

    def block(self, a: int, b: int) -> np.ndarray:
        """Costs from each member of cluster a to each member of cluster b (cached)."""
        key = (a, b)
        out = self._blocks.get(key)
        if out is None:
            out = self.c[np.ix_(self.members[a], self.members[b])]
            self._blocks[key] = out
        return out

    def tour_cost(self, nodes: np.ndarray) -> float:
        if len(nodes) < 2:
            return 0.0
        return float(self.c[nodes, np.roll(nodes, -1)].sum())

    # ------------------------------------------------------------------ cluster optimisation
    def reopt(self, nodes: np.ndarray) -> tuple[np.ndarray, float]:
        """The best members for the cyclic cluster order of ``nodes`` (a layered shortest path)."""
        k = len(nodes)
        order = self.cluster_of[nodes]
        if k == 1:
            return nodes.copy(), 0.0
        r = int(np.argmin(self.sizes[order]))
        order = np.roll(order, -r)
        dist = self.block(int(order[0]), int(order[1]))  # (start, member of layer 1)
        backs = []
        for i in range(2, k):
            tot = dist[:, :, None] + self.block(int(order[i - 1]), int(order[i]))[None, :, :]
            backs.append(tot.argmin(axis=1))
            dist = tot.min(axis=1)
        close = dist + self.block(int(order[-1]), int(order[0])).T
        a, last = np.unravel_index(int(np.argmin(close)), close.shape)
        picks = [int(last)]
        for arg in reversed(backs):
            picks.append(int(arg[a, picks[-1]]))
        picks.reverse()
        out = np.empty(k, dtype=np.int64)
        out[0] = self.members[order[0]][a]
        for i in range(1, k):
            out[i] = self.members[order[i]][picks[i - 1]]
        return out, float(close[a, last])

    def reopt_near(self, nodes: np.ndarray, ref: np.ndarray | None) -> tuple[np.ndarray, float]:
        """``reopt`` where the cluster order changed since ``ref`` (a tour whose members a re-opt
        chose): only the members within WINDOW_MARGIN positions of a cluster whose tour neighbours
        differ from ``ref``'s are re-picked, each window between its two fixed neighbours; the whole
        layered shortest path when there is no ``ref`` or the windows would cover much of the tour."""
        windows = None if ref is None else self._windows(nodes, ref)
        if windows is None:
            return self.reopt(nodes)
        out = nodes.copy()
        for lo, width in windows:
            self._repick(out, lo, width)
        return out, self.tour_cost(out)

    def _windows(self, nodes: np.ndarray, ref: np.ndarray) -> list[tuple[int, int]] | None:
        """(first position, width) of each stretch to re-pick (cyclic, disjoint, each with a fixed
        neighbour on both sides), or None for the whole tour."""
        k = len(nodes)
        if not self.windowed or len(ref) != k or k != self.k:
            return None
        changed = self._positions(nodes)[self._relinked(ref, nodes)]
        mark = np.zeros(k, bool)
        if len(changed):
            mark[(changed[:, None] + np.arange(-WINDOW_MARGIN, WINDOW_MARGIN + 1)).ravel() % k] = True
        if mark.sum() > WINDOW_SHARE * k:
            return None
        r = int(np.argmin(mark))  # a fixed position: no stretch wraps past it
        edges = np.diff(np.r_[0, np.roll(mark, -r).astype(np.int8), 0])
        starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
        return [((int(a) + r) % k, int(b - a)) for a, b in zip(starts, ends)]

    def _positions(self, nodes: np.ndarray) -> np.ndarray:
        """Each cluster's position in the tour ``nodes`` (−1 for a cluster not in it)."""
        at = np.full(self.k, -1, dtype=np.int64)
        at[self.cluster_of[nodes]] = np.arange(len(nodes))
        return at

    def _repick(self, t: np.ndarray, lo: int, width: int) -> None:
        """Re-pick, in place, the best members at positions lo … lo + width − 1 (cyclic) between
        the fixed t[lo − 1] and t[lo + width]: a shortest path through those layers."""
        k = len(t)
        pos = (lo + np.arange(width)) % k
        order = self.cluster_of[t[pos]]
        dist = np.asarray(self.c[t[(lo - 1) % k], self.members[order[0]]], float)
        backs = []
        for i in range(1, width):
            tot = dist[:, None] + self.block(int(order[i - 1]), int(order[i]))
            backs.append(tot.argmin(axis=0))
            dist = tot.min(axis=0)
        dist = dist + self.c[self.members[order[-1]], t[(lo + width) % k]]
        picks = [int(np.argmin(dist))]
        for arg in reversed(backs):
            picks.append(int(arg[picks[-1]]))
        picks.reverse()
        t[pos] = [self.members[c][p] for c, p in zip(order.tolist(), picks)]

    # ------------------------------------------------------------------ insertion
    def best_insertion(self, nodes: np.ndarray, cluster: int) -> tuple[int, int, float]:
        """(edge position i, member, added cost) of the cheapest insertion of ``cluster`` after nodes[i]."""
        m = self.members[cluster]
        if len(nodes) == 0:
            return 0, int(m[0]), 0.0
        edges, delta = self._insertion_costs(nodes, cluster)
        i, j = divmod(int(np.argmin(delta)), len(m))
        return int(edges[i]), int(m[j]), float(delta[i, j])

    def _insertion_costs(self, nodes: np.ndarray, cluster: int) -> tuple[np.ndarray, np.ndarray]:
        """(edge positions, their added cost per member of ``cluster``): the neighbour places on a
        sparse cluster graph (``_near_edges``), else every edge of the tour."""
        c, m = self.c, self.members[cluster]
        edges = self._near_edges(nodes, cluster)
        if edges is None:
            edges = np.arange(len(nodes))
        a, b = nodes[edges], nodes[(edges + 1) % len(nodes)]
        base = c[a, b] if len(nodes) > 1 else np.zeros(1)  # one node: no edge to break
        return edges, c[a[:, None], m[None, :]] + c[m[None, :], b[:, None]] - base[:, None]

    def _near_edges(self, nodes: np.ndarray, cluster: int) -> np.ndarray | None:
        """On a sparse cluster graph, the tour edges (by position) with an end in a cluster joined to
        ``cluster``: every place it can go without a missing arc, and the places with one, so the
        cheapest of them is the cheapest place of all unless none of its neighbours is in the tour
        (then None, as on a dense graph: price every edge)."""
        if self.adj is None or len(nodes) < 3:
            return None
        p = self._positions(nodes)[self.adj[cluster]]
        p = p[p >= 0]
        return np.unique(np.concatenate((p, (p - 1) % len(nodes)))) if len(p) else None

    def insert_all(self, nodes: np.ndarray, clusters: list[int], rng: random.Random, noise: float = 0.0) -> np.ndarray:
        """Insert each cluster at its cheapest place, in the given order (noise: random cost factors)."""
        out = list(nodes.tolist())
        for cl in clusters:
            arr = np.asarray(out, dtype=np.int64)
            if noise > 0 and len(arr) > 1:
                i, v = self._noisy_insertion(arr, cl, rng, noise)
            else:
                i, v, _ = self.best_insertion(arr, cl)
            out.insert(i + 1, v)
        return np.asarray(out, dtype=np.int64)

    def _noisy_insertion(self, nodes: np.ndarray, cluster: int, rng: random.Random, noise: float) -> tuple[int, int]:
        edges, delta = self._insertion_costs(nodes, cluster)
        gen = np.random.default_rng(rng.getrandbits(32))
        delta = delta * (1.0 + noise * gen.random(delta.shape))
        i, j = divmod(int(np.argmin(delta)), len(self.members[cluster]))
        return int(edges[i]), int(self.members[cluster][j])

    # ------------------------------------------------------------------ local search
    def two_opt(self, nodes: np.ndarray, stop: Callable[[], bool]) -> np.ndarray:
        """Best-improvement 2-opt on the chosen nodes until no move gains (or ``stop``)."""
        t = nodes.copy()
        k = len(t)
        if k < 4:
            return t
        if self.adj is not None and k == self.k:
            return self._two_opt_near(t, stop)
        iu = np.triu(np.ones((k, k), bool), 2)
        iu[0, k - 1] = False  # the two edges at t[0] are adjacent
        while not stop():
            nxt = np.roll(t, -1)
            out = self.c[t, nxt]
            delta = self.c[np.ix_(t, t)] + self.c[np.ix_(nxt, nxt)] - out[:, None] - out[None, :]
            if self.directed:  # reversing t[i+1..j] turns its arcs round
                back = self.c[nxt, t] - out  # per edge (t[l], t[l+1]): reversed minus forward
                pre = np.r_[0.0, np.cumsum(back)]
                # segment t[i+1..j] has inner edges l = i+1 .. j-1
                delta = delta + (pre[None, :-1] - pre[1:, None])
            delta = np.where(iu, delta, np.inf)
            flat = int(np.argmin(delta))
            i, j = divmod(flat, k)
            if not delta[i, j] < -self.eps:
                break
            t[i + 1 : j + 1] = t[i + 1 : j + 1][::-1].copy()
        return t

    def _two_opt_near(self, t: np.ndarray, stop: Callable[[], bool]) -> np.ndarray:
        """``two_opt`` on a sparse cluster graph: only moves whose new edge (t[i], t[j]) or
        (t[i+1], t[j+1]) joins two joined clusters are priced (every move without a missing arc is
        one of them) — about k × 24 instead of k² / 2 pairs."""
        k = len(t)
        cu, cv = self._pairs
        while not stop():
            at = self._positions(t)
            pu, pv = at[cu], at[cv]
            lo, hi = np.minimum(pu, pv), np.maximum(pu, pv)
            # the pair as the first new edge (t[i], t[j]), or as the second (t[i+1], t[j+1]) —
            # which closes the tour (j + 1 = k ≡ 0) when one end is at position 0
            wrap = lo == 0
            i = np.concatenate((lo, lo - 1, hi[wrap] - 1))
            j = np.concatenate((hi, hi - 1, np.full(int(wrap.sum()), k - 1)))
            keep = (i >= 0) & (j - i >= 2) & ~((i == 0) & (j == k - 1))
            i, j = i[keep], j[keep]
            nxt = np.roll(t, -1)
            out = self.c[t, nxt]
            delta = self.c[t[i], t[j]] + self.c[nxt[i], nxt[j]] - out[i] - out[j]
            if self.directed:  # reversing t[i+1..j] turns its inner arcs round
                pre = np.r_[0.0, np.cumsum(self.c[nxt, t] - out)]
                delta = delta + pre[j] - pre[i + 1]
            if not len(delta):
                break
            best = int(np.argmin(delta))
            if not delta[best] < -self.eps:
                break
            a, b = int(i[best]), int(j[best])
            t[a + 1 : b + 1] = t[a + 1 : b + 1][::-1].copy()
        return t

    def moving(self, nodes: np.ndarray, stop: Callable[[], bool], rng: random.Random,
               which: list[int] | None = None) -> np.ndarray:
        """Take a cluster out and put it back at its cheapest place and member, best move first, while one gains.

        Every (cluster, edge, member) is priced at once — a (clusters × edges × largest cluster)
        block — when that block is small enough; else one cluster at a time (``_moving_each``).
        """
        k = len(nodes)
        if k < 3 or (which is not None and not len(which)):
            return nodes.copy()
        if k * k * self.pad.shape[1] > MOVE_BLOCK:
            return self._moving_each(nodes, stop, rng, which)
        c, t = self.c, nodes.copy()
        while not stop():
            nxt, prv = np.roll(t, -1), np.roll(t, 1)
            rows = np.arange(k) if which is None else np.flatnonzero(np.isin(self.cluster_of[t], which))
            r = np.arange(len(rows))
            memb = self.pad[self.cluster_of[t[rows]]]  # (row, member): the cluster at each row's position
            ins = c[t[None, :, None], memb[:, None, :]] + c[memb[:, None, :], nxt[None, :, None]]
            ins -= c[t, nxt][None, :, None]  # (row at position p, edge e = (t[e], t[e+1]), member)
            ins[r, rows, :] = np.inf  # the two edges at p itself: putting it back (priced below)
            a, b = prv[rows], nxt[rows]
            ins[r, rows - 1, :] = c[a[:, None], memb] + c[memb, b[:, None]] - c[a, b][:, None]
            delta = ins.reshape(len(rows), -1).min(axis=1) - (c[a, t[rows]] + c[t[rows], b] - c[a, b])
            if not len(rows) or not delta.min() < -self.eps:
                break
            i = int(np.argmin(delta))
            p = int(rows[i])
            e, j = divmod(int(np.argmin(ins[i])), ins.shape[2])
            v = memb[i, j]
            if e == (p - 1) % k:  # same place, another member
                t[p] = v
                continue
            rest = np.delete(t, p)
            t = np.insert(rest, e + (0 if e < p else -1) + 1, v)
        return t

    def _moving_each(self, nodes: np.ndarray, stop: Callable[[], bool], rng: random.Random,
                     which: list[int] | None = None) -> np.ndarray:
        """``moving`` one cluster at a time, in random order (for instances too big for one block)."""
        t = nodes.copy()
        k = len(t)
        todo = list(range(self.k)) if which is None else list(which)
        rng.shuffle(todo)
        for cl in todo:
            if stop():
                break
            pos = np.flatnonzero(self.cluster_of[t] == cl)
            if not len(pos):
                continue
            p = int(pos[0])
            v, a, b = t[p], t[p - 1], t[(p + 1) % k]
            gain = self.c[a, v] + self.c[v, b] - self.c[a, b]
            rest = np.delete(t, p)
            i, w, add = self.best_insertion(rest, cl)
            if add < gain - self.eps:
                t = np.insert(rest, i + 1, w)
        return t

    def improve(self, nodes: np.ndarray, stop: Callable[[], bool], rng: random.Random,
                which: list[int] | None = None, base: np.ndarray | None = None) -> tuple[np.ndarray, float]:
        """2-opt, moving and re-opt until none of them gains; on a directed model the cluster order
        is also tried the other way round (no 2-opt or one-cluster move reaches a tour's mirror
        image, and a directed tour can be stuck one missing arc from it: a 5-cluster instance whose
        every random insertion ended there, found by the long property profile). ``base``: a
        re-opted tour that ``nodes`` was made from by a few changes (``reopt_near``)."""
        t, cost = nodes, self.tour_cost(nodes)
        settled = False  # whether t's members are the best for its order (a re-opt chose them)
        while not stop():
            moved = self.moving(self.two_opt(t, stop), stop, rng, which)
            if settled and np.array_equal(moved, t):  # nothing moved: re-opt would give t back
                new = cost
            else:
                moved, new = self.reopt_near(moved, t if settled else base)
            settled = True
            # a sparse cluster graph's next round moves only the clusters whose tour neighbours
            # changed (don't-look bits: a whole pass is 1,000 insertions at 1,000 patches)
            which = None if self.adj is None else self._relinked(t, moved)
            if self.directed and not new < cost - self.eps:
                back, back_cost = self.reopt(moved[::-1].copy())
                if back_cost < new:
                    moved, new = back, back_cost
            if not new < cost - self.eps:
                break
            t, cost = moved, new
        return t, cost

    def _relinked(self, before: np.ndarray, after: np.ndarray) -> list[int]:
        """The clusters whose tour neighbours differ between two tours of every cluster (as a pair
        on an undirected model: a reversed stretch keeps them)."""
        def links(t: np.ndarray) -> np.ndarray:
            c = self.cluster_of[t]
            pair = np.stack((np.roll(c, 1), np.roll(c, -1)), axis=1)
            out = np.empty((self.k, 2), dtype=np.int64)
            out[c] = pair if self.directed else np.sort(pair, axis=1)
            return out

        if len(before) != self.k or len(after) != self.k:
            return list(range(self.k))
        return np.flatnonzero((links(before) != links(after)).any(axis=1)).tolist()

    # ------------------------------------------------------------------ ruin
    def ruin(self, nodes: np.ndarray, rng: random.Random) -> tuple[np.ndarray, list[int]]:
        """Remove k clusters (random, a stretch, or the nearest to a random one); returns (rest, removed)."""
        k = len(nodes)
        top = max(1, min(MAX_RUIN, math.ceil(RUIN_SHARE * k), k - 1))
        if k <= SMALL_RUIN_ALL and rng.random() < SMALL_RUIN_SHARE:  # now and then re-build most of it
            top = k - 1
        size = rng.randint(1, top)
        how = rng.random()
        if how < 1 / 3:
            gone = rng.sample(range(k), size)
        elif how < 2 / 3:
            s = rng.randrange(k)
            gone = [(s + i) % k for i in range(size)]
        else:
            seed = int(self.cluster_of[nodes[rng.randrange(k)]])
            order = self.cluster_of[nodes]
            d = self.near[seed, order]
            d[order == seed] = -1.0
            gone = [int(i) for i in np.argsort(d, kind="stable")[:size]]
        removed = [int(self.cluster_of[nodes[i]]) for i in gone]
        keep = np.ones(k, bool)
        keep[gone] = False
        return nodes[keep], removed


def _dense(size: int, t: np.ndarray, h: np.ndarray, cost: np.ndarray, missing: float) -> np.ndarray:
    """The size × size cost matrix of the arcs (t, h), ``missing`` elsewhere and on the diagonal."""
    c = np.full((size, size), missing)
    c[t, h] = cost
    np.fill_diagonal(c, missing)
    return c


def search_gtsp(inst: Instance, deadline: float, stop: Callable[[], bool] | None = None, seed: int = 0,
                initial: list[int] | None = None) -> GtspResult:
    """The best tour found by ruin-and-recreate with restarts before ``deadline`` (perf_counter)."""
    from routec.compiler.interrupt import stop_requested

    asked = stop or stop_requested

    def over() -> bool:
        return time.perf_counter() >= deadline or asked()

    began = time.perf_counter()
    model = GtspModel(inst)
    rng = random.Random(seed)
    if model.k == 1:  # closed, one cluster: one inspected node, no moves
        return GtspResult([int(model.members[0][0])], 0.0, 0, 0)
    best, best_cost = None, math.inf
    start = _tour_of(model, initial) if initial is not None else None
    if start is None and sparse_clusters(model):
        start = cluster_cycle(model, deadline, seed, asked)
    if start is not None:
        best, best_cost = model.improve(start, over, rng)
    iterations = restarts = 0
    tau = START_THRESHOLD * min(1.0, THRESHOLD_CLUSTERS / model.k)
    while not over():
        if restarts == 0 and best is not None:  # the first run starts from the given route
            cur, cur_cost = best, best_cost
        else:
            cur, cur_cost = model.improve(_construct(model, rng), over, rng)
        restarts += 1
        if cur_cost < best_cost - model.eps:
            best, best_cost = cur, cur_cost
        run_best, run_cost = cur, cur_cost
        stall_limit = max(MIN_STALL, STALL_PER_CLUSTER * model.k)
        stall = 0
        while stall < stall_limit and not over():
            iterations += 1
            stall += 1
            rest, removed = model.ruin(cur, rng)
            rng.shuffle(removed)
            noise = 0.1 if rng.random() < 0.3 else 0.0
            new, new_cost = model.improve(model.insert_all(rest, removed, rng, noise), over, rng, removed, cur)
            threshold = tau * min(1.0 - stall / stall_limit, _time_left(began, deadline)) * abs(run_cost)
            if new_cost < run_cost - model.eps:
                run_best, run_cost, stall = new, new_cost, 0
                cur, cur_cost = new, new_cost
            elif new_cost < cur_cost - model.eps or new_cost <= run_cost + threshold:
                cur, cur_cost = new, new_cost
            if run_cost < best_cost - model.eps:
                best, best_cost = run_best, run_cost
    if best is not None and model.windowed:  # the windowed re-opts may have left better members
        again, again_cost = model.reopt(best)
        if again_cost < best_cost - model.eps:
            best, best_cost = again, again_cost
    if best is None or best_cost >= model.big:
        return GtspResult(None, best_cost, iterations, restarts)
    return GtspResult(_route_of(model, best), best_cost, iterations, restarts)


def _time_left(began: float, deadline: float) -> float:
    """The share of the search's time still to come (1 without a finite deadline)."""
    if not math.isfinite(deadline) or deadline <= began:
        return 1.0
    return max(0.0, (deadline - time.perf_counter()) / (deadline - began))


def sparse_clusters(model: GtspModel) -> bool:
    """Whether the cluster graph (an edge where any two members are joined) is sparse: a meshed part's
    patches, each joined to its few neighbours, where random insertion leaves missing arcs."""
    return os.environ.get(CLUSTER_START_ENV, "1") != "0" and model.sparse_graph


def cluster_cycle(model: GtspModel, deadline: float, seed: int, stop: Callable[[], bool]) -> np.ndarray | None:
    """A tour of real arcs from a Hamiltonian cycle of the cluster graph, its members re-picked (``reopt``).

    Why: on a 1,008-patch part with 6 candidate poses per patch (ico4) random insertion and
    ruin-and-recreate never shed their missing arcs, so neither ortools nor mip:highs reported a
    route in 30 s, though one exists (neighbouring patches join every pair of their poses). The
    cluster graph is an undirected sparse graph of ~1,000 nodes (each edge at its cheapest arc, the
    open route's dummy cluster a hub at 0), whose cycle the large search's constructions find in
    seconds (a patched 2-matching, else Pósa; large.py); the layered shortest path then picks
    members joined along it, either way round. None when no cycle or no such members are found.
    """
    from .graph import CycleGraph
    from .large import first_cycle

    a, b = np.nonzero(model.near < model.big)
    rows: list[dict[int, float]] = [{} for _ in range(model.k)]
    for u, v, c in zip(a.tolist(), b.tolist(), model.near[a, b].tolist()):
        rows[u][v] = c
    now = time.perf_counter()
    cycle, _ = first_cycle(CycleGraph(model.k, rows), deadline, now + CLUSTER_CYCLE_SHARE * (deadline - now),
                           seed=seed, stop=stop)
    if cycle is None:
        return None
    best: tuple[float, np.ndarray] | None = None
    for order in (cycle, cycle[::-1]):  # a directed model may take its cycle one way only
        nodes, cost = model.reopt(np.asarray([model.members[c][0] for c in order], dtype=np.int64))
        if cost < model.big and (best is None or cost < best[0]):
            best = (cost, nodes)
    return None if best is None else best[1]


def _construct(model: GtspModel, rng: random.Random) -> np.ndarray:
    """A random insertion tour: clusters in random order, each at its cheapest place and member; on
    a small instance now and then the random order itself, its members re-picked (SMALL_RUIN_ALL)."""
    order = list(range(model.k))
    rng.shuffle(order)
    if model.k <= SMALL_RUIN_ALL and rng.random() < SMALL_RANDOM_ORDER_SHARE:  # members re-picked
        return model.reopt(np.asarray([model.members[c][0] for c in order], dtype=np.int64))[0]
    first = model.members[order[0]]
    return model.insert_all(np.asarray([first[rng.randrange(len(first))]], dtype=np.int64), order[1:], rng)


def _tour_of(model: GtspModel, route: list[int]) -> np.ndarray | None:
    """The model's tour of an instance route (the dummy in front of an open one), or None if it is none."""
    nodes = [int(v) for v in route] + ([] if model.dummy is None else [model.dummy])
    clusters = model.cluster_of[np.asarray(nodes, dtype=np.int64)]
    if len(nodes) != model.k or (clusters < 0).any() or len(set(clusters.tolist())) != model.k:
        return None
    return np.asarray(nodes, dtype=np.int64)


def _route_of(model: GtspModel, nodes: np.ndarray) -> list[int]:
    """The instance route of a tour: rotated to the dummy (dropped) or to a closed route's start."""
    t = [int(v) for v in nodes]
    first = model.dummy if model.dummy is not None else model.start
    if first is not None and first in t:
        k = t.index(first)
        t = t[k:] + t[:k]
    return t[1:] if model.dummy is not None else t

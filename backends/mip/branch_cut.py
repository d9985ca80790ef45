"""Branch and cut of our own over HiGHS' LP: subtour and blossom cuts at every node of the tree.

Why not HiGHS' MIP: it has no lazy-constraint callback (HiGHS 1.16), so each of its rounds proves
optimal a point that still holds subtours, and the next round starts again from scratch. On the
1,000-node sparse panels a round is 20–40 s of branch and bound. Here the tree is ours: every
node's LP is cut until it violates no subtour cut found (components of the support graph; at
the root also minimum cuts) and no blossom found (component handles; at the root also flow-tree
handles), and an integer LP point with subtours is always cut again, so a node is closed by an
integer point only when that point is a tour. One HiGHS LP (the core, core.py) serves the whole
tree; a node is its fixings on top of the global column bounds, so moving between nodes is a
bound change that the dual simplex takes from the current basis (hot start).

The proof: every row is valid for every route (DFJ and blossoms), so each node's LP value bounds
the routes of its subtree; a subtree is dropped only when that bound reaches the incumbent (or
its LP is infeasible), and the reported bound is the least bound of the nodes still open. Column
fixings by reduced cost follow the usual argument (cost ≥ z + d_j·(x_j − bound)), the root's
globally, a node's within its subtree.
"""

from __future__ import annotations

import heapq
import itertools
import time
from dataclasses import dataclass, field

import numpy as np
from routec.compiler.instance import COST_ATOL, COST_RTOL
from routec.compiler.interrupt import stop_requested

from .combs import blossom_cuts
from .core import CoreLP
from .cutpool import violation
from .incumbent import KICK_MIN_ARCS_PER_NODE, Incumbent
from .model import Formulation, cycles, dfj_cut, fractional_cut_sets, subtour_cuts, support_components

#: LP rounds at the root, and the tailing-off stop there: ``TAIL_ROUNDS`` LPs lifting the bound
#: by less than ``TAIL_RISE`` (relative) end the loop (as the old root loop, solvers.py).
ROOT_ROUNDS = 150
TAIL_ROUNDS = 10
TAIL_RISE = 1e-6
#: LP rounds at any other node; each must lift the node's value by ``NODE_TAIL`` (relative).
NODE_ROUNDS = 25
NODE_TAIL = 1e-7
#: Branching (reliability branching, Achterberg–Koch–Martin 2005): the ``BRANCH_CANDIDATES``
#: fractional columns with the best pseudo-cost score are looked at; one whose pseudo-costs rest on
#: fewer than ``RELIABLE`` observations a side is probed by two dual-simplex runs of at most
#: ``PROBE_ITERATIONS`` iterations. Scores are the product of the two sides' rises.
BRANCH_CANDIDATES = 8
RELIABLE = 2
PROBE_ITERATIONS = 60
SCORE_EPS = 1e-6
#: Seconds the root may spend on flow-tree blossom handles (one Python max flow per node of each
#: fractional component: rat195 spent 8 s there for a bound the tree reaches sooner).
FLOW_SECONDS = 1.0
#: The MIP dive (``_dive_for_routes``): once the tree is still open after ``DIVE_AFTER`` seconds
#: and the incumbent is more than ``DIVE_GAP`` (relative) above the root bound, for
#: ``DIVE_SHARE`` of the time left, at most ``DIVE_SECONDS``.
DIVE_GAP = 3e-4
DIVE_SHARE = 0.25
DIVE_SECONDS = 15.0
DIVE_AFTER = 2.0
#: The last share of the dive polishes its best route with the large tour search (search/large.py).
POLISH_SHARE = 0.3
#: At most this many (the most violated) rows join a tree node's LP per round.
CUTS_PER_ROUND = 40
#: The core LP is rebuilt when fewer than this share of its columns are still free.
REBUILD_SHARE = 0.7
#: Every this many nodes the rows slack at the current LP go back to the pool.
PURGE_EVERY = 50
INTEGRAL = 1e-6


@dataclass(order=True)
class _Node:
    bound: float
    seq: int
    fixes: dict[int, float] = field(compare=False)  # column → the value it is fixed at in this subtree
    depth: int = field(compare=False, default=0)
    #: How it was made: (column, 0 | 1, distance the parent's LP value moved it, parent's LP value).
    branched: tuple[int, int, float, float] | None = field(compare=False, default=None)


@dataclass
class TreeResult:
    """The tree's verdict: ``proven`` when no open node may hold a cheaper route than the incumbent."""

    proven: bool
    bound: float
    nodes: int
    cuts: int
    fixed: int
    reason: str | None = None
    info: dict = field(default_factory=dict)


class PseudoCosts:
    """Bound rise per unit of change, for each column and side (0: down, 1: up)."""

    def __init__(self, n: int):
        self.total = [np.zeros(n), np.zeros(n)]
        self.count = [np.zeros(n, np.int64), np.zeros(n, np.int64)]

    def learn(self, j: int, side: int, moved: float, rise: float) -> None:
        if moved > INTEGRAL and np.isfinite(rise):
            self.total[side][j] += rise / moved
            self.count[side][j] += 1

    def mean(self, side: int) -> float:
        seen = self.count[side] > 0
        return float((self.total[side][seen] / self.count[side][seen]).mean()) if seen.any() else 1.0


class BranchAndCut:
    """The tree over the core LP of ``f`` within the column bounds given; ``run()`` to the deadline."""

    def __init__(self, f: Formulation, lower: np.ndarray, upper: np.ndarray, incumbent: Incumbent,
                 deadline: float | None, seed: int | None = None):
        import highspy

        self.f, self.best, self.deadline = f, incumbent, deadline
        self.ms = highspy.HighsModelStatus
        self.lower = np.asarray(lower, float).copy()  # the global bounds (root fixings included)
        self.upper = np.asarray(upper, float).copy()
        self.root: tuple[float, np.ndarray] | None = None  # (LP value, reduced costs) of a root LP
        self.cuts = self.fixed = self.nodes = self.failed = self.rebuilds = 0
        self.fixed_at = np.inf  # the incumbent cost the global fixings were last made for
        self.seq = itertools.count()
        self.pseudo = PseudoCosts(f.num_cols)
        self.root_bound = -np.inf
        self.last_value = -np.inf
        self.dive_seconds: float | None = None  # None: not dived yet
        self.flow_seconds = 0.0
        self.lp = CoreLP(f, self.lower, self.upper, seed)
        self.applied: dict[int, float] = {}

    @property
    def h(self):
        return self.lp.h

    # ------------------------------------------------------------------------------ the tree
    def run(self) -> TreeResult:
        open_nodes: list[_Node] = [_Node(-np.inf, next(self.seq), {})]
        reason = None
        started = time.perf_counter()
        while open_nodes:
            if self._timed_out():
                reason = "interrupted" if stop_requested() else "time limit"
                break
            if self.best.cost < self.fixed_at:
                self._fix_globally()
            node = heapq.heappop(open_nodes)
            if self._pruned(node.bound):
                continue
            self.nodes += 1
            children = self._process(node)
            if children is None:  # unfinished: its bound stands, lifted by any LP it solved
                node.bound = max(node.bound, self.last_value)
                heapq.heappush(open_nodes, node)
                reason = "interrupted" if stop_requested() else "time limit" if self._timed_out() else "LP failure"
                break
            for child in children:  # _branch dropped the pruned ones
                heapq.heappush(open_nodes, child)
            if self.nodes % PURGE_EVERY == 0:
                self.lp.drop_slack()
            if self.dive_seconds is None and np.isfinite(self.root_bound) and time.perf_counter() - started >= DIVE_AFTER:
                self.dive_seconds = 0.0
                self._dive_for_routes(self.root_bound)
        open_nodes = [n for n in open_nodes if not self._pruned(n.bound)]
        bound = min((n.bound for n in open_nodes), default=np.inf)
        return TreeResult(not open_nodes, bound, self.nodes, self.cuts, self.fixed, reason,
                          {"open_nodes": len(open_nodes), "root_bound": self.root_bound, "core_columns": self.lp.size(),
                           "rebuilds": self.rebuilds, **({"dive_s": self.dive_seconds} if self.dive_seconds else {}),
                           **({"lp_failures": self.failed} if self.failed else {})})

    def _timed_out(self) -> bool:
        return stop_requested() or (self.deadline is not None and time.perf_counter() >= self.deadline)

    def _cutoff(self) -> float:
        ub = self.best.cost
        return ub - (COST_ATOL + COST_RTOL * abs(ub)) if np.isfinite(ub) else np.inf

    def _pruned(self, bound: float) -> bool:
        return bound >= self._cutoff()

    # ------------------------------------------------------------------------------- a node
    def _process(self, node: _Node) -> list[_Node] | None:
        """Cut ``node``'s LP, then branch: its children, [] when it is done, None when it is unfinished.

        The root (no fixings) gets the long loop of the old root: up to ``ROOT_ROUNDS`` LPs with
        every separation, until ``TAIL_ROUNDS`` LPs lifted it by less than ``TAIL_RISE``; its
        reduced costs fix columns for the whole tree. Other nodes get ``NODE_ROUNDS`` cheap ones.
        """
        root = node.depth == 0
        fixes = dict(node.fixes)
        history: list[float] = []
        x = None
        rounds, limit = 0, ROOT_ROUNDS if root else NODE_ROUNDS
        self.last_value = -np.inf  # the node's latest LP value: a bound of its subtree
        while True:  # integer points with subtours are always cut again; fractional ones ``limit`` times
            self._maybe_rebuild()
            self._apply(fixes)
            state = self._solve_lp()
            if state == "infeasible":
                return []
            if state != "optimal":
                return None
            value = self.h.getInfo().objective_function_value
            if not history and node.branched is not None:
                self._learn(node.branched, value)
            history.append(value)
            self.last_value = value
            if self._pruned(value):
                return []
            x = self.lp.x()
            self.lp.note_lp()
            if root:
                self._note_root(value)
            fixes.update(self._local_fixings(value, x, fixes))
            if np.all(np.abs(x - np.rint(x)) <= INTEGRAL):
                tours = cycles(self.f, np.rint(x))
                self.best.offer_solution(x, self.deadline)  # a tour, or its subtours patched
                if len(tours) == 1:
                    return []
                self.cuts += self.lp.add(subtour_cuts(self.f, tours))
                continue
            rounds += 1
            tail, rise = (TAIL_ROUNDS, TAIL_RISE) if root else (1, NODE_TAIL)
            if rounds >= limit or (len(history) > tail and value - history[-1 - tail] <= rise * max(1.0, abs(value))):
                break
            new = self._separate(x, root)
            if not new:
                break
            self.cuts += self.lp.add(new)
            if self._timed_out():
                break
        if x is None or self._timed_out():
            return None  # unfinished: the node goes back with its bound
        if root:
            self.root_bound = value
            self.lp.drop_slack()
        return self._branch(node, fixes, value, x)

    def _dive_for_routes(self, root_value: float) -> None:
        """A primal heuristic: HiGHS' MIP on the root's core LP for a few seconds, each integer point
        it meets patched into a route and offered to the incumbent; the best then polished by the
        large search for n / 250 s (at least 1). It runs once, when the tree is still open after
        ``DIVE_AFTER`` seconds: most trees close sooner (the paper parts in 0.2 s) and need no dive.

        Why: on 1,000-node sparse panels the first route is 0.5 % above the optimum, far outside the
        gap (0.04 %) at which reduced costs fix columns and nodes are pruned; the integer points of
        the cut relaxation are 2-matchings a few subtours away from near-optimal tours (HiGHS' own
        rounds got within 0.02 % that way). Only on sparse graphs (complete ones get iterated local
        search on the first route, incumbent.py, and their root gap is no sign of a poor route)
        and when the incumbent is that far off.
        """
        best, inst = self.best, self.f.instance
        if len(inst.costs) > KICK_MIN_ARCS_PER_NODE * max(inst.n, 1):
            return
        if np.isfinite(best.cost) and best.cost - root_value <= DIVE_GAP * max(1.0, abs(best.cost)):
            return
        budget = DIVE_SHARE * (np.inf if self.deadline is None else self.deadline - time.perf_counter())
        budget = min(budget, DIVE_SECONDS)
        if budget <= 0.1:
            return
        until = time.perf_counter() + budget
        before, t0 = best.cost, time.perf_counter()
        self.lp.run_as_mip(until - POLISH_SHARE * budget, lambda x: best.offer_solution(x, until))
        if best.cost < before and best.order is not None:
            best.polish(min(until, time.perf_counter() + max(1.0, inst.n / 250)))
        self.dive_seconds = round(time.perf_counter() - t0, 3)
        self.fixed_at = np.inf  # a better incumbent: fix again

    def _separate(self, x: np.ndarray, root: bool) -> list:
        """Violated rows at ``x``: pooled ones, components, blossoms on component handles; at the
        root also minimum cuts and flow-tree blossoms (in the tree they cost more than they give)."""
        f = self.f
        new = self.lp.violated_in_pool(x)
        if not new:
            pieces = support_components(f, x)
            if len(pieces) > 1:
                new = [dfj_cut(f, piece.tolist()) for piece in pieces]
        if not new and root:
            new = [dfj_cut(f, s) for s in fractional_cut_sets(f, x, deadline=self.deadline)]
        if not new:
            flow = root and self.flow_seconds < FLOW_SECONDS
            t = time.perf_counter()
            new = blossom_cuts(f, x, flow=flow)
            if flow:
                self.flow_seconds += time.perf_counter() - t
        return new if root else self._most_violated(new, x)

    def _most_violated(self, rows: list, x: np.ndarray) -> list:
        if len(rows) <= CUTS_PER_ROUND:
            return rows
        keep = np.argsort([violation(r, x) for r in rows])[::-1][:CUTS_PER_ROUND]
        return [rows[k] for k in keep.tolist()]

    def _branch(self, node: _Node, fixes: dict[int, float], value: float, x: np.ndarray) -> list[_Node]:
        """Two children on the best-scored candidate; a side that a probe proved infeasible or at
        the incumbent is dropped, and an exact probe's value is its child's bound."""
        j, bounds = self._choose(fixes, value, x)
        kids = []
        for v, b in zip((0, 1), bounds):
            if not self._pruned(b):
                moved = x[j] if v == 0 else 1.0 - x[j]
                kids.append(_Node(b, next(self.seq), {**fixes, j: float(v)}, node.depth + 1, (j, v, moved, value)))
        return kids

    def _choose(self, fixes: dict[int, float], value: float, x: np.ndarray) -> tuple[int, list[float]]:
        frac = np.flatnonzero((x > INTEGRAL) & (x < 1 - INTEGRAL))
        down, up = x[frac], 1.0 - x[frac]
        pc = self.pseudo
        avg = [pc.mean(side) for side in (0, 1)]
        est = [np.where(pc.count[side][frac] > 0, pc.total[side][frac] / np.maximum(pc.count[side][frac], 1), avg[side])
               for side in (0, 1)]
        score = np.maximum(est[0] * down, SCORE_EPS) * np.maximum(est[1] * up, SCORE_EPS)
        order = frac[np.argsort(-score, kind="stable")][:BRANCH_CANDIDATES]
        best = (-1.0, int(order[0]), [value, value])
        h = self.h
        basis = None
        try:
            for j in order.tolist():
                k = int(np.searchsorted(frac, j))
                if min(pc.count[0][j], pc.count[1][j]) >= RELIABLE:
                    rises = [est[0][k] * down[k], est[1][k] * up[k]]
                    bounds = [value, value]
                else:
                    if basis is None:
                        basis = h.getBasis()
                        h.setOptionValue("simplex_iteration_limit", PROBE_ITERATIONS)
                    rises, bounds = self._probe(j, fixes, value, x[j], basis)
                s_j = max(rises[0], SCORE_EPS) * max(rises[1], SCORE_EPS)
                if all(self._pruned(b) for b in bounds):
                    return j, bounds  # the node is done whichever way
                if s_j > best[0]:
                    best = (s_j, j, bounds)
        finally:
            if basis is not None:
                h.setOptionValue("simplex_iteration_limit", 2**31 - 1)
        return best[1], best[2]

    def _probe(self, j: int, fixes: dict[int, float], value: float, xj: float, basis) -> tuple[list[float], list[float]]:
        """Both children of column ``j`` by a few dual-simplex iterations: (rises, bounds)."""
        h, ms = self.h, self.ms
        rises, bounds = [], []
        for v in (0, 1):
            self._set(j, v, v)
            h.run()
            status = h.getModelStatus()
            got = h.getInfo().objective_function_value
            if status == ms.kInfeasible:
                rises.append(np.inf)
                bounds.append(np.inf)
            elif status == ms.kOptimal:
                rises.append(max(0.0, got - value))
                bounds.append(max(value, got))
                self.pseudo.learn(j, v, xj if v == 0 else 1 - xj, rises[-1])
            else:  # iteration limit: a dual simplex estimate, a score but not a bound
                rises.append(max(0.0, got - value) if status == ms.kIterationLimit else 0.0)
                bounds.append(value)
            self._set(j, *self._bounds_of(j, fixes))
            h.setBasis(basis)
        return rises, bounds

    def _learn(self, branched: tuple[int, int, float, float], value: float) -> None:
        j, v, moved, parent = branched
        self.pseudo.learn(j, v, moved, max(0.0, value - parent))

    # --------------------------------------------------------------------------- bookkeeping
    def _bounds_of(self, j: int, fixes: dict[int, float]) -> tuple[float, float]:
        if j in fixes:
            return fixes[j], fixes[j]
        return float(self.lower[j]), float(self.upper[j])

    def _set(self, j: int, lo: float, hi: float) -> None:
        self.lp.set_bounds(np.array([j]), np.array([lo]), np.array([hi]))

    def _apply(self, fixes: dict[int, float]) -> None:
        """Make the LP's column bounds the global ones plus ``fixes`` (only the changed columns)."""
        changed = {j for j in self.applied if fixes.get(j) != self.applied[j]} | (fixes.keys() - self.applied.keys())
        if changed:
            cols = np.asarray(sorted(changed), np.int64)
            lo, hi = self.lower[cols].copy(), self.upper[cols].copy()
            for k, j in enumerate(cols.tolist()):
                if j in fixes:
                    lo[k] = hi[k] = fixes[j]
            self.lp.set_bounds(cols, lo, hi)
        self.applied = dict(fixes)

    def _maybe_rebuild(self) -> None:
        """A new core LP once the core holds ``REBUILD_SHARE`` more columns than are still free."""
        free = int((self.upper > 0).sum())
        if free < REBUILD_SHARE * self.lp.size():
            self.lp.build()
            self.applied = {}
            self.rebuilds += 1

    def _solve_lp(self) -> str:
        """Solve the current LP: "optimal", "infeasible", or "stopped" (time, Ctrl-C or an LP failure).

        A failed solve is retried once from scratch; a node whose LP still fails stays open, so the
        tree ends unproven rather than dropping routes it never bounded.
        """
        h = self.h
        for attempt in range(2):
            if self.deadline is not None:
                h.setOptionValue("time_limit", h.getRunTime() + max(0.0, self.deadline - time.perf_counter()))
            h.run()
            status = h.getModelStatus()
            if status == self.ms.kOptimal:
                return "optimal"
            if status == self.ms.kInfeasible:
                return "infeasible"
            if self._timed_out() or status in (self.ms.kTimeLimit, self.ms.kInterrupt):
                return "stopped"
            if attempt == 0:
                h.clearSolver()
        self.failed += 1
        return "stopped"

    def _note_root(self, value: float) -> None:
        """A root LP (no fixings): its reduced costs fix columns globally, now and at every better incumbent."""
        self.root = (value, self.lp.reduced_costs())
        self._fix_globally()

    def _fix_globally(self) -> None:
        """Fix columns by the root's reduced costs against the incumbent, for the whole tree."""
        keep = self.best.values()
        self.fixed_at = self.best.cost
        if self.root is None or keep is None:
            return
        value, rc = self.root
        gap = self._cutoff() - value
        free = self.lower < self.upper
        # The incumbent keeps its columns, so it stays a solution of the fixed LP.
        for mask, v in ((free & (rc > gap) & (keep < 0.5), 0.0), (free & (-rc > gap) & (keep > 0.5), 1.0)):
            cols = np.flatnonzero(mask)
            if len(cols) == 0:
                continue
            self.lower[cols] = self.upper[cols] = v
            self.fixed += len(cols)
            mine = [j for j in cols.tolist() if j not in self.applied]  # node fixings are restored later
            if mine:
                self.lp.set_bounds(np.asarray(mine), np.full(len(mine), v), np.full(len(mine), v))

    def _local_fixings(self, value: float, x: np.ndarray, fixes: dict[int, float]) -> dict[int, float]:
        """Columns this node's reduced costs fix for its subtree (none without an incumbent)."""
        gap = self._cutoff() - value
        if not np.isfinite(gap) or not self.h.getSolution().dual_valid:
            return {}
        rc = self.lp.reduced_costs()
        free = self.lower < self.upper
        out = {}
        for mask, v in (((x < INTEGRAL) & (rc > gap), 0.0), ((x > 1 - INTEGRAL) & (-rc > gap), 1.0)):
            for j in np.flatnonzero(mask & free).tolist():
                if j not in fixes:
                    out[j] = v
        return out

"""The native MIP of alternative viewpoints (the generalized TSP), solved with HiGHS by cut loops.

Variables: x on every edge (arc) between two different clusters — a cluster is a group, or a
node in no group — and a selection y_v ∈ {0, 1} for each grouped node (y = 1 for a required node).

- degree = selection: Σ_{e ∋ v} x_e = 2·y_v (arcs: out(v) = in(v) = y_v);
- one node per group: Σ_{v ∈ g} y_v = 1;
- generalized subtour elimination between clusters: for every proper set T of clusters, the edges
  leaving ∪T carry x ≥ 2 (arcs: ≥ 1). With one chosen node per cluster they are valid and, with
  the degree rows, leave exactly the routes. They are separated on the *cluster graph* (edge
  weights summed per cluster pair): Stoer–Wagner on the LP point at the root, connected
  components of each integer solution after.

Open routes get a depot node of their own (GroupsModel), so the core's dummy-node reduction is
not needed and a symmetric instance keeps its edge variables.
Every answer is verified by the evaluator; the MIP's objective is only the proof.
"""

from __future__ import annotations

import time
from types import SimpleNamespace

import numpy as np
from routec.compiler.instance import Instance
from routec.compiler.interrupt import stop_requested

from ..highs import PollDeadline, interrupt_when, new_highs, stop_on_request
from .groups_cuts import GroupsSeparation
from .model import fractional_cut_sets, incident_columns, walk_columns
from .solvers import Outcome


class GroupsModel(GroupsSeparation):
    """The arrays of the groups MIP: columns x (edges / arcs) then y (grouped nodes).

    An open route gets a depot node d = n, a required node of its own, joined at cost 0 to the
    nodes that may begin and end the route (a fixed end's depot edge is forced to 1), so the
    model is always a tour and a symmetric instance keeps its edge variables.
    """

    def __init__(self, inst: Instance) -> None:
        self.inst = inst
        n = inst.n
        self.depot = None if inst.closed else n
        self.num_nodes = n + (0 if inst.closed else 1)
        self.cluster = np.arange(self.num_nodes) + len(inst.groups)
        for g, members in enumerate(inst.groups):
            self.cluster[list(members)] = g
        _, self.cluster = np.unique(self.cluster, return_inverse=True)
        self.k = int(self.cluster.max()) + 1 if self.num_nodes else 0
        self.directed = not inst.symmetric
        t, h, c = (inst.tails, inst.heads, inst.costs) if self.directed else inst.edges()
        forced = np.zeros(0, bool)
        if self.depot is not None:
            t, h, c, forced = self._depot_links(t, h, c)
        keep = self.cluster[t] != self.cluster[h]
        self.tails, self.heads, self.costs = t[keep], h[keep], c[keep]
        self.col_lower = np.zeros(len(self.tails))
        if len(forced):
            self.col_lower[forced[keep]] = 1.0
        self.grouped = np.flatnonzero(np.isin(np.arange(self.num_nodes), [v for g in inst.groups for v in g]))
        self.y_col = {int(v): len(self.tails) + i for i, v in enumerate(self.grouped)}
        self.y_lower = np.zeros(len(self.grouped))
        if inst.closed and inst.start is not None and inst.start in self.y_col:  # a tour passes its start
            self.y_lower[self.y_col[inst.start] - len(self.tails)] = 1.0
        self.x_upper = 2.0 if (self.k == 2 and not self.directed) else 1.0

    def _depot_links(self, t, h, c):
        """The route's arcs plus the depot's links; ``forced`` marks the links fixed ends make sure of."""
        inst, d, n = self.inst, self.depot, self.inst.n
        s, e = inst.start, inst.end
        firsts = [s] if s is not None else list(range(n))
        lasts = [e] if e is not None else list(range(n))
        if self.directed:
            lt = np.r_[np.full(len(firsts), d), lasts]
            lh = np.r_[firsts, np.full(len(lasts), d)]
            lf = np.zeros(len(lt), bool)
        else:  # one edge d–v per allowed end; the fixed ones carry 1
            ends = sorted(set(firsts) | set(lasts)) if (s is None) == (e is None) else list(range(n))
            lt, lh = np.asarray(ends, np.int64), np.full(len(ends), d)
            lf = np.isin(lt, [v for v in (s, e) if v is not None])
        t = np.r_[t, lt].astype(np.int64)
        h = np.r_[h, lh].astype(np.int64)
        return t, h, np.r_[c, np.zeros(len(lt))], np.r_[np.zeros(len(t) - len(lt), bool), lf]

    @property
    def num_cols(self) -> int:
        return len(self.tails) + len(self.grouped)

    def rows(self):
        """(lower, upper, index, value) of every structural row."""
        cols = np.arange(len(self.tails))
        need = 1.0 if self.directed else 2.0
        # row r of node r // sides: directed, the arcs out of it then those into it; undirected, its edges
        sides = 2 if self.directed else 1
        keys = np.r_[2 * self.tails, 2 * self.heads + 1] if self.directed else np.r_[self.tails, self.heads]
        at, lengths = incident_columns(keys, np.r_[cols, cols], sides * self.num_nodes)
        at = at.tolist()
        bounds = np.r_[0, np.cumsum(lengths)].tolist()
        out = []
        for r in range(sides * self.num_nodes):
            v = r // sides
            idx = at[bounds[r]:bounds[r + 1]]
            val = [1.0] * len(idx)
            if v in self.y_col:
                out.append((0.0, 0.0, idx + [self.y_col[v]], val + [-need]))
            else:
                out.append((need, need, idx, val))
        for members in self.inst.groups:
            out.append((1.0, 1.0, [self.y_col[v] for v in members], [1.0] * len(members)))
        return out

    def route(self, x: np.ndarray) -> list[int]:
        """The route of an integer one-tour solution: the depot removed, oriented to the fixed ends."""
        walk = self.order(x)
        if self.depot is None:
            return walk
        k = walk.index(self.depot)
        route = walk[k + 1 :] + walk[:k]
        s, e = self.inst.start, self.inst.end
        if not self.directed and ((s is not None and route[0] != s) or (e is not None and route[-1] != e)):
            route.reverse()
        return route

    def values(self, route: list[int]) -> np.ndarray | None:
        """The column values of a route (one robot, no revisits), or None when the model has no such route."""
        x = np.zeros(self.num_cols)
        tour = list(route) if self.depot is None else [self.depot, *route]
        if len(tour) > 1:
            cols = walk_columns(self.tails, self.heads, self.num_nodes, tour, self.directed)
            if cols is None:
                return None
            np.add.at(x, cols, 1)
        for v in route:
            if v in self.y_col:
                x[self.y_col[v]] += 1
        return x

    def evaluate(self, plan) -> tuple[float | None, bool]:
        """The model's objective and feasibility of a plan (every row, bound and integrality)."""
        route = [int(v) for v in plan.routes[0]] if len(plan.routes) == 1 else None
        if route is None or (plan.walks is not None and list(plan.walks[0]) != route):
            return None, False
        if len(set(route)) != len(route) or not route or not all(0 <= v < self.inst.n for v in route):
            return None, False
        if self.k <= 1:  # one cluster, closed: a single inspected node, no moves
            ok = len(route) == 1 and (self.inst.start is None or route == [self.inst.start])
            return (0.0, True) if ok else (None, False)
        if self.depot is not None and not self.directed:  # edges have no direction: the decoder orients
            s, e = self.inst.start, self.inst.end
            if (s is not None and route[0] != s) or (e is not None and route[-1] != e):
                return None, False
        x = self.values(route)
        if x is None:
            return None, False
        lower = np.r_[self.col_lower, self.y_lower]
        upper = np.r_[np.full(len(self.tails), self.x_upper), np.ones(len(self.grouped))]
        ok = bool(np.all(x >= lower) and np.all(x <= upper))
        for lo, hi, idx, val in self.rows():
            act = float(np.dot(x[np.asarray(idx, np.int64)], val)) if len(idx) else 0.0
            ok &= lo - 1e-9 <= act <= hi + 1e-9
        ok &= not ok or len(self.components(x)) == 1  # the generalized subtour cuts (lazy rows)
        return (float(np.dot(self.costs, x[: len(self.tails)])), True) if ok else (None, False)

    def components(self, x: np.ndarray) -> list[set[int]]:
        """Cluster sets of the connected pieces of an integer solution."""
        parent = list(range(self.k))

        def find(a: int) -> int:
            while parent[a] != a:
                parent[a] = parent[parent[a]]
                a = parent[a]
            return a

        used = set()
        for e in np.flatnonzero(x[: len(self.tails)] > 0.5):
            a, b = int(self.cluster[self.tails[e]]), int(self.cluster[self.heads[e]])
            used.update((a, b))
            parent[find(a)] = find(b)
        pieces: dict[int, set[int]] = {}
        for c in range(self.k):
            pieces.setdefault(find(c), set()).add(c)
        return list(pieces.values())

    def order(self, x: np.ndarray) -> list[int]:
        """The route of an integer solution that is one tour (chosen nodes in tour order)."""
        adj: dict[int, list[int]] = {}
        for e in np.flatnonzero(x[: len(self.tails)] > 0.5):
            a, b = int(self.tails[e]), int(self.heads[e])
            for _ in range(int(np.rint(x[e]))):
                adj.setdefault(a, []).append(b)
                if not self.directed:
                    adj.setdefault(b, []).append(a)
        start = min(adj)
        walk, prev, cur = [start], None, start
        while True:
            nb = adj[cur]
            nxt = nb[0] if (self.directed or nb[0] != prev or len(nb) == 1) else nb[1]
            if nxt == start or len(walk) > len(adj):
                break
            walk.append(nxt)
            prev, cur = cur, nxt
        return walk


def _add_rows(h, rows) -> None:
    """Add (lower, upper, index, value) rows to HiGHS in one call (one call per row is slow)."""
    rows = list(rows)
    if not rows:
        return
    lower = np.array([r[0] for r in rows], float)
    upper = np.array([r[1] for r in rows], float)
    index = [np.asarray(r[2], np.int32) for r in rows]
    starts = np.cumsum([0] + [len(i) for i in index[:-1]]).astype(np.int32)
    flat = np.concatenate(index) if index else np.zeros(0, np.int32)
    values = np.concatenate([np.asarray(r[3], float) for r in rows])
    h.addRows(len(rows), lower, upper, len(flat), starts, flat, values)


def solve_groups_highs(inst: Instance, time_limit: float | None = None, max_root_rounds: int = 200) -> Outcome:
    """Root LP cut loop (cluster min cuts), then MIP solves with component cuts until one tour."""
    import highspy

    t0 = time.perf_counter()
    deadline = None if time_limit is None else t0 + time_limit
    m = GroupsModel(inst)
    if m.k <= 1:  # one cluster of a closed route: inspect one node, cost 0
        first = inst.start if inst.start is not None else (inst.groups[0][0] if inst.groups else 0)
        return Outcome("optimal", [int(first)], 0.0, {"solve_s": 0.0})
    h = new_highs()
    stop_on_request(h)
    clock = None
    if deadline is not None:  # each solve also gets the time left as its time_limit
        interrupt_when(h, lambda: time.perf_counter() >= deadline)
        clock = PollDeadline(h, deadline)
    nx, ny = len(m.tails), len(m.grouped)
    h.addVars(nx + ny, np.r_[m.col_lower, m.y_lower], np.r_[np.full(nx, m.x_upper), np.ones(ny)])
    h.changeColsCost(nx + ny, np.arange(nx + ny, dtype=np.int32), np.r_[m.costs, np.zeros(ny)])
    structural = m.rows()
    _add_rows(h, structural)
    pool: list = []  # the root cuts, in the order of their rows after the structural ones
    for name, value in (("mip_rel_gap", 0.0), ("mip_abs_gap", 0.0)):
        h.setOptionValue(name, value)
    MS = highspy.HighsModelStatus
    cuts, bound = 0, -np.inf
    shim = SimpleNamespace(num_nodes=m.k, num_route=nx, route_tails=m.cluster[m.tails], route_heads=m.cluster[m.heads], depot=None)

    def remaining() -> float | None:
        return None if deadline is None else deadline - time.perf_counter()

    best = _first_route(inst, m, time_limit)  # (order, cost) or None: the MIP start and the cutoff

    def proven(b: float) -> bool:
        return best is not None and b >= best[1] - 1e-6 * max(1.0, abs(best[1]))

    def add(clusters) -> None:
        nonlocal cuts
        lo, hi, idx, val = m.cluster_cut(set(clusters))
        h.addRow(lo, hi, len(idx), idx.astype(np.int32), val)
        cuts += 1

    lp_point = None
    for _ in range(max_root_rounds):  # the LP relaxation, cut until no cluster cut is violated
        left = remaining()
        if stop_requested() or (left is not None and left <= 0):
            break
        if left is not None:
            h.setOptionValue("time_limit", left)
        h.run()
        if h.getModelStatus() != MS.kOptimal:
            break
        bound = max(bound, h.getInfo().objective_function_value)
        x = np.asarray(h.getSolution().col_value)
        lp_point = x
        found = [m.cluster_cut(set(c)) for c in fractional_cut_sets(shim, x, deadline=deadline)]
        found += m.node_cuts(x, deadline)
        if not found:  # the cheap separations are exhausted: max flow, exactly
            found = m.flow_cuts(x, deadline)
        _add_rows(h, found)
        pool += found
        cuts += len(found)
        if not found:
            break
    root_bound = bound
    if inst.groups and not proven(bound) and lp_point is not None:  # the root LP is usually tight: follow it
        left = remaining()
        guided = _lp_guided_route(inst, m, lp_point, None if left is None else 0.5 * left)
        if guided is not None and (best is None or guided[1] < best[1]):
            best = guided
    if proven(bound):
        return Outcome("optimal", best[0], min(bound, best[1]), _info(t0, 0, cuts, None, root_bound))
    if lp_point is not None:
        _drop_slack_cuts(h, len(structural), pool, lp_point)
    h.changeColsIntegrality(nx + ny, np.arange(nx + ny, dtype=np.int32),
                            np.full(nx + ny, highspy.HighsVarType.kInteger))
    rounds, reason = 0, "time limit"
    while True:
        left = remaining()
        if stop_requested():
            reason = "interrupted"
            break
        if left is not None:
            if left <= 0:
                break
            h.setOptionValue("time_limit", left)
        if best is not None:
            start = m.values(best[0])
            if start is not None:
                h.setSolution(len(start), np.arange(len(start), dtype=np.int32), start)
        if clock is not None:
            clock.arm()
        h.run()
        rounds += 1
        status, info = h.getModelStatus(), h.getInfo()
        if status in (MS.kInfeasible, MS.kUnboundedOrInfeasible):
            return Outcome("infeasible", bound=np.inf, info=_info(t0, rounds, cuts))
        if status == MS.kOptimal:
            bound = max(bound, info.objective_function_value)
        elif np.isfinite(info.mip_dual_bound):
            bound = max(bound, info.mip_dual_bound)
        if status == MS.kInterrupt:
            reason = "interrupted" if stop_requested() else "time limit"
        if info.primal_solution_status != 2:
            break
        x = np.rint(np.asarray(h.getSolution().col_value))
        pieces = m.components(x)
        if len(pieces) == 1:
            order = m.route(x)
            if best is not None and status != MS.kOptimal and best[1] < float(np.dot(m.costs, x[:nx])):
                order = best[0]
            kind = "optimal" if status == MS.kOptimal or proven(bound) else "feasible"
            why = None if kind == "optimal" else reason
            return Outcome(kind, order, bound if np.isfinite(bound) else None, _info(t0, rounds, cuts, why, root_bound))
        if status != MS.kOptimal:
            break
        for piece in pieces:
            add(piece)
    if best is not None:
        kind = "optimal" if proven(bound) else "feasible"
        return Outcome(kind, best[0], bound if np.isfinite(bound) else None, _info(t0, rounds, cuts, reason, root_bound))
    return Outcome("unknown", None, bound if np.isfinite(bound) else None, _info(t0, rounds, cuts, reason, root_bound))


#: A root cut whose activity exceeds its bound by more than this at the last LP point is dropped.
SLACK_TOL = 1e-6


def _drop_slack_cuts(h, first_cut_row: int, pool: list, x: np.ndarray) -> None:
    """Delete the root cuts slack at the LP point ``x`` before the MIP solves.

    The LP bound is unchanged (only binding rows define it), and the MIP's presolve — which
    checks no time limit — and every node LP work on far fewer rows. Cuts added after ``x`` was
    solved are violated by it, so they stay.
    """
    if not pool:
        return
    act = np.array([float(np.dot(x[np.asarray(idx, np.int64)], val)) for _, _, idx, val in pool])
    lower = np.array([lo for lo, _, _, _ in pool])
    slack = np.flatnonzero(act > lower + SLACK_TOL * np.maximum(1.0, np.abs(lower)))
    if len(slack):
        h.deleteRows(len(slack), (first_cut_row + slack).astype(np.int32))


def _lp_guided_route(inst: Instance, m: GroupsModel, x: np.ndarray, time_limit: float | None):
    """The best route through each group's member of largest LP selection (a plain tour, solved by
    this same model without groups), or None."""
    from dataclasses import replace

    from routec.compiler import evaluator

    y = m.y_values(x)
    chosen = [max(g, key=lambda v: y[v]) for g in inst.groups]
    if inst.start is not None:
        chosen = [inst.start if inst.start in g else v for g, v in zip(inst.groups, chosen)]
    if not inst.closed and inst.end is not None:
        chosen = [inst.end if inst.end in g else v for g, v in zip(inst.groups, chosen)]
    drop = {v for g in inst.groups for v in g} - set(chosen)
    keep = ~(np.isin(inst.tails, list(drop)) | np.isin(inst.heads, list(drop)))
    kept = [v for v in range(inst.n) if v not in drop]  # the tour instance over the kept nodes only
    index = np.full(inst.n, -1)
    index[kept] = np.arange(len(kept))
    tour_inst = replace(
        inst, names=tuple(inst.names[v] for v in kept), groups=(), group_names=(),
        tails=index[inst.tails[keep]], heads=index[inst.heads[keep]], costs=inst.costs[keep],
        start=None if inst.start is None else int(index[inst.start]),
        end=None if inst.end is None else int(index[inst.end]),
        points=None if inst.points is None else inst.points[kept],
        views=None if inst.views is None else inst.views[kept], dummies=(),
    )
    out = solve_groups_highs(tour_inst, time_limit)
    if out.order is None:
        return None
    order = [kept[v] for v in out.order]
    if evaluator.violations(inst, order):
        return None
    return order, evaluator.cost(inst, order)


#: Without a route after the first budget (large instances: 800 nodes need ~1 s for the GTSP search's
#: first route), the search may go on until this share of the limit (0.01 s per node at most).
LARGE_FIRST_SHARE = 0.25
#: Below this many nodes the MIP needs no first route (it proves them in a blink).
FIRST_ROUTE_NODES = 12


def _first_route(inst: Instance, m: GroupsModel, time_limit: float | None) -> tuple[list[int], float] | None:
    """A verified route from the ortools groups search (0.01 s per node, at most 1 s and a tenth of
    the limit; its GTSP search meets the GTSPLIB optima up to 200 nodes in 0.5 s; when that finds
    none, again up to 0.01 s per node and ``LARGE_FIRST_SHARE`` of the limit): the MIP start, and a
    proof of optimality as soon as a bound reaches it."""
    if inst.n < FIRST_ROUTE_NODES:
        return None
    from routec.compiler import evaluator

    budget = min(1.0, 0.01 * inst.n, 0.1 * time_limit if time_limit is not None else 1.0)
    try:
        from routec.backends.ortools.groups import solve_groups_ortools

        order, _ = solve_groups_ortools(inst, budget)
        more = (0.01 * inst.n if time_limit is None else min(0.01 * inst.n, LARGE_FIRST_SHARE * time_limit)) - budget
        if order is None and more > 0 and not stop_requested():
            order, _ = solve_groups_ortools(inst, more)  # large: the search needs longer for a first route
    except ImportError:
        return None
    if order is None or evaluator.violations(inst, order) or m.values(order) is None:
        return None
    return order, evaluator.cost(inst, order)


def _info(t0: float, rounds: int, cuts: int, reason: str | None = None, root: float | None = None) -> dict:
    d = {"solve_s": round(time.perf_counter() - t0, 6), "rounds": rounds, "cuts": cuts, "model": "groups", "root_bound": root}
    if reason:
        d["reason"] = reason
    return d

"""Several robots, makespan objective: an exact MIP with a max variable, solved by HiGHS.

The graph is the core's one-tour graph (compiler/reductions/robots.py): the depot split into K
copies, no arc between two copies, so a tour through every node is K pieces, one per robot. On it:

- ``x_a`` binary per arc, in = out = 1 at every node (copies included);
- MTZ order potentials ``p`` from the first copy (subtours are cut by them, whatever the costs),
  and the copies in increasing order (they are interchangeable: this removes K! − 1 mirror images);
- load potentials ``u_v`` ∈ [0, U] for every original node: the cost of its piece up to ``v``,
  reset at each copy (``u_j ≥ c_a`` after a copy, ``u_j ≥ u_i + c_a − M(1 − x_a)`` otherwise);
- ``z ≥ u_i + c_a − M(1 − x_a)`` for every arc into a copy (the way home of a closed plan; open
  plans end for free), and ``K z ≥ Σ c_a x_a`` (the longest piece is at least the average);
- minimise ``z``, bounded below by the farthest node's shortest round trip (search/minmax.py).

U is the makespan of a first plan (any optimum has every piece ≤ U), M = U + c_a per arc, the
tightest big-M that leaves a non-chosen arc's row slack. ``evaluate`` sets a plan as the model's
state (x from its pieces, u as prefix costs, p as tour positions, z as the longest piece) and
checks every row: its objective is the model's own.
"""

from __future__ import annotations

import itertools
import time
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from routec.compiler.backend import Evaluation
from routec.compiler.instance import Instance
from routec.compiler.plan import Plan
from routec.compiler.reductions.robots import RobotsToTour

from .matrix import MatrixModel

ROW_TOLERANCE = 1e-6


@dataclass
class MakespanModel(MatrixModel):
    """min z over the matrix (matrix.py), with the tour graph it was built on."""

    instance: Instance
    tour: Instance  # the one-tour graph through the depot copies
    state: Any  # RobotsToTour's state: how a tour of ``tour`` maps back to a plan
    copies: list[int]  # the copies in tour order; the first is the depot itself
    upper: float  # U: every piece's cost is at most this
    tails: np.ndarray
    heads: np.ndarray
    arc_costs: np.ndarray

    # columns: x_a = a, then u (original nodes but the depot), p (tour nodes but the root), z
    def u_col(self, v: int) -> int:
        return self._u[v]

    def p_col(self, v: int) -> int:
        return self._p[v]

    _u: dict[int, int] = field(default_factory=dict)
    _p: dict[int, int] = field(default_factory=dict)
    z: int = -1

    def is_copy(self, v: int) -> bool:
        return v == self.instance.depot or v >= self.instance.n

    def tour_of(self, plan: Plan) -> list[int] | None:
        """The plan's tour through the copies (robot i after copy i), or None when it has the wrong shape."""
        inst = self.instance
        routes = [list(r) for r in plan.routes]
        if len(routes) != inst.robots or any(not r or r[0] != inst.depot for r in routes):
            return None
        tour: list[int] = []
        for copy, route in zip(self.copies, routes):
            tour += [copy] + route[1:]
        return tour

    def values_of(self, plan: Plan) -> np.ndarray | None:
        """The model's state for a plan, or None when it uses an arc the model lacks."""
        tour = self.tour_of(plan)
        if tour is None or any(not (0 <= v < self.tour.n) for v in tour):
            return None
        index = {(int(a), int(b)): k for k, (a, b) in enumerate(zip(self.tails, self.heads))}
        x = np.zeros(self.num_cols)
        longest, load = 0.0, 0.0
        for pos, v in enumerate(tour):
            w = tour[(pos + 1) % len(tour)]
            if self.is_copy(v):
                load = 0.0
            else:
                x[self.p_col(v)] = pos
                x[self.u_col(v)] = load
            k = index.get((v, w))
            if k is None:
                return None
            x[k] += 1
            load += self.arc_costs[k]
            if self.is_copy(w):
                longest = max(longest, load)
        for pos, v in enumerate(tour):
            if self.is_copy(v) and v != self.copies[0]:
                x[self.p_col(v)] = pos
        x[self.z] = longest
        return x

    def row_activities(self, x: np.ndarray) -> np.ndarray:
        start = np.asarray(self.row_start)
        prod = np.asarray(self.row_value) * x[np.asarray(self.row_index, dtype=np.int64)]
        return np.add.reduceat(prod, start[:-1]) if len(prod) else np.zeros(self.num_rows)


def build_makespan(inst: Instance, upper: float | None = None) -> MakespanModel:
    """The model for K robots from the depot (the makespan objective), with U = ``upper`` if given."""
    reduction = RobotsToTour()
    tour, state = reduction.apply(replace(inst, objective="total"))
    t, h, c = tour.tails, tour.heads, np.asarray(tour.costs, dtype=float)
    copies = [inst.depot] + list(range(inst.n, tour.n))
    if upper is None:  # no plan yet: every piece costs at most the sum of each node's dearest arc out
        upper = float(sum(c[t == v].max() for v in range(tour.n) if np.any(t == v)))
    m = MakespanModel(inst, tour, state, copies, float(upper), t, h, c)
    for k, (a, b) in enumerate(zip(t, h)):
        m.add_col(f"x[{tour.names[a]},{tour.names[b]}]", 0.0, 0.0, 1.0, True)
    big_n = tour.n
    for v in range(inst.n):
        if v != inst.depot:
            m._u[v] = m.add_col(f"u[{inst.names[v]}]", 0.0, 0.0, m.upper, False)
    for v in range(tour.n):
        if v != copies[0]:
            m._p[v] = m.add_col(f"p[{tour.names[v]}]", 0.0, 1.0, big_n - 1, False)
    from ..search.minmax import makespan_lower_bound

    m.z = m.add_col("z", 1.0, min(makespan_lower_bound(inst) or 0.0, m.upper), m.upper, False)
    for v in range(tour.n):
        out, into = np.flatnonzero(t == v), np.flatnonzero(h == v)
        m.add_row(f"out[{tour.names[v]}]", out, np.ones(len(out)), 1.0, 1.0)
        m.add_row(f"in[{tour.names[v]}]", into, np.ones(len(into)), 1.0, 1.0)
    for k, (a, b) in enumerate(zip(t, h)):
        a, b, cost = int(a), int(b), float(c[k])
        big = m.upper + cost
        if m.is_copy(a):  # the first move of a piece
            m.add_row(f"load[{k}]", [m.u_col(b), k], [1.0, -cost], 0.0, np.inf)
        elif m.is_copy(b):  # the last move of a piece: z is at least its cost
            m.add_row(f"span[{k}]", [m.z, m.u_col(a), k], [1.0, -1.0, -(cost + big)], -big, np.inf)
        else:
            m.add_row(f"load[{k}]", [m.u_col(b), m.u_col(a), k], [1.0, -1.0, -(cost + big)], -big, np.inf)
        if a != copies[0] and b != copies[0]:  # MTZ: p_b ≥ p_a + 1 when the arc is used
            m.add_row(f"order[{k}]", [m.p_col(a), m.p_col(b), k], [1.0, -1.0, big_n - 1], -np.inf, big_n - 2)
    for first, second in itertools.pairwise(copies[1:]):  # interchangeable copies in increasing order
        m.add_row(f"copies[{second}]", [m.p_col(second), m.p_col(first)], [1.0, -1.0], 1.0, np.inf)
    arcs = np.arange(len(t))
    m.add_row("average", [m.z, *arcs], [float(inst.robots), *(-c)], 0.0, np.inf)
    return m


def plan_of_values(m: MakespanModel, x: np.ndarray) -> Plan | None:
    """The plan a 0/1 point describes (following the chosen arcs from the depot), or None if it is no tour."""
    succ: dict[int, int] = {}
    for k in np.flatnonzero(np.rint(x[: len(m.tails)]) == 1):
        succ[int(m.tails[k])] = int(m.heads[k])
    tour, v = [], m.copies[0]
    while v not in tour and v in succ:
        tour.append(v)
        v = succ[v]
    if len(tour) != m.tour.n:
        return None
    return RobotsToTour().invert(Plan.of_route(tour), m.state)


def evaluate_makespan(m: MakespanModel, plan: Plan) -> Evaluation:
    """The model's objective (z) for a plan set as its state, and whether every row and bound holds."""
    x = m.values_of(plan)
    if x is None:
        return Evaluation(None, False)
    act = m.row_activities(x)
    scale = 1.0 + np.abs(act)
    rows_ok = np.all(act >= np.asarray(m.row_lower) - ROW_TOLERANCE * scale) and np.all(
        act <= np.asarray(m.row_upper) + ROW_TOLERANCE * scale)
    cols_ok = np.all(x >= np.asarray(m.col_lower) - ROW_TOLERANCE) and np.all(
        x <= np.asarray(m.col_upper) + ROW_TOLERANCE * (1 + m.upper))
    objective = float(np.dot(m.col_cost, x))
    return Evaluation(objective, bool(rows_ok and cols_ok), ROW_TOLERANCE * (1 + objective))


def solve_makespan(inst: Instance, start: Plan | None, time_limit: float | None, seed: int | None = None) -> tuple[str, Plan | None, float | None, dict]:
    """(kind, best plan, proven lower bound, info): kind is optimal | feasible | infeasible | unknown."""
    import highspy

    from ..highs import PollDeadline, stop_on_request
    from .solvers import highs_model

    t0 = time.perf_counter()
    upper = None if start is None else inst.cost(start)
    m = build_makespan(inst, upper)
    h = highs_model(m)
    if seed is not None:
        h.setOptionValue("random_seed", int(seed))
    if time_limit is not None:
        limit = max(0.01, float(time_limit))
        h.setOptionValue("time_limit", limit)
        PollDeadline(h, t0 + limit)
    stop_on_request(h)  # Ctrl-C stops the search; the best plan so far is reported
    if start is not None:
        x0 = m.values_of(start)
        if x0 is not None:
            h.setSolution(len(x0), np.arange(len(x0), dtype=np.int32), x0)
    h.run()
    status, info = h.getModelStatus(), h.getInfo()
    MS = highspy.HighsModelStatus
    notes = {"model": "makespan (depot copies, MTZ, load potentials)", "columns": m.num_cols,
             "rows": m.num_rows, "mip_s": round(time.perf_counter() - t0, 3)}
    plan = None
    if info.primal_solution_status == 2:  # a feasible point exists
        plan = plan_of_values(m, np.asarray(h.getSolution().col_value))
    if plan is None or inst.violations(plan):
        plan = start
    if plan is not None and start is not None and inst.cost(start) < inst.cost(plan):
        plan = start
    bound = float(info.mip_dual_bound) if np.isfinite(info.mip_dual_bound) else None
    if status == MS.kOptimal and plan is not None:
        cost = inst.cost(plan)
        if bound is None or cost <= bound + 1e-6 * (1 + abs(cost)):  # proven only for the MIP's own optimum
            return "optimal", plan, min(bound if bound is not None else cost, cost), notes
    if status == MS.kInfeasible and start is None:
        return "infeasible", None, float("inf"), notes
    return ("feasible" if plan is not None else "unknown"), plan, bound, notes

"""Running a ``Formulation`` in HiGHS (cuts between solves) and Gurobi (lazy-constraint callback).

Both talk to the solver's own Python API (highspy, gurobipy) with the formulation's arrays: no
modelling layer between, so a re-solve after adding cuts costs only the solve. Each returns an
``Outcome``; the backend turns it into a RawResult and the core verifies the route.
"""

from __future__ import annotations

import contextlib
import os
import time
from dataclasses import dataclass, field

import numpy as np
from routec.compiler.errors import BackendUnavailable
from routec.compiler.interrupt import stop_requested
from routec.compiler.threads import solver_threads

from ..highs import PollDeadline, new_highs, stop_on_request
from .combs import blossom_cuts
from .combs import serves as blossoms_serve
from .cutpool import CutRows
from .incumbent import Incumbent
from .model import Formulation, cycles, dfj_cut, fractional_cut_sets, subtour_cuts, tour_order

#: gurobipy's bundled licence: at most this many variables and this many linear constraints.
GUROBI_SIZE_LIMIT = 2000
GUROBI_TOO_LARGE = 10010  # GurobiError.errno: "Model too large for size-limited license"


@dataclass
class Outcome:
    """What a solver proved: ``kind`` is optimal | feasible | infeasible | unknown."""

    kind: str
    order: list[int] | None = None
    bound: float | None = None
    info: dict = field(default_factory=dict)


# ------------------------------------------------------------------------------------- HiGHS
def highs_model(f: Formulation):
    """A highspy.Highs holding ``f`` (rows, bounds, integrality, names), not yet solved."""
    import highspy

    lp = highspy.HighsLp()
    lp.num_col_, lp.num_row_ = f.num_cols, f.num_rows
    lp.col_cost_ = np.asarray(f.col_cost, float)
    lp.col_lower_ = np.asarray(f.col_lower, float)
    lp.col_upper_ = np.asarray(f.col_upper, float)
    lp.row_lower_ = np.asarray(f.row_lower, float)
    lp.row_upper_ = np.asarray(f.row_upper, float)
    lp.a_matrix_.format_ = highspy.MatrixFormat.kRowwise
    lp.a_matrix_.num_col_, lp.a_matrix_.num_row_ = f.num_cols, f.num_rows
    lp.a_matrix_.start_ = np.asarray(f.row_start, np.int32)
    lp.a_matrix_.index_ = np.asarray(f.row_index, np.int32)
    lp.a_matrix_.value_ = np.asarray(f.row_value, float)
    kint, kcont = highspy.HighsVarType.kInteger, highspy.HighsVarType.kContinuous
    lp.integrality_ = [kint if i else kcont for i in f.col_integer]
    lp.col_names_ = list(f.col_names)
    lp.row_names_ = list(f.row_names)
    h = new_highs()
    h.passModel(lp)
    for name, value in (("mip_rel_gap", 0.0), ("mip_abs_gap", 0.0)):
        h.setOptionValue(name, value)
    return h


def solve_highs(
    f: Formulation,
    time_limit: float | None = None,
    start: np.ndarray | None = None,
    incumbent: Incumbent | None = None,
    seed: int | None = None,
) -> Outcome:
    """Solve, add a DFJ cut for every subtour of the integer optimum, re-solve: until one tour.

    With an ``incumbent``, every integer solution met (each round's and each improving one found
    during a solve) is patched into a route and offered to it, its best route is the MIP start
    of each round, and it is what a time-out or Ctrl-C reports. It is proven optimal as soon as
    a round's bound reaches its cost. Without one (the benchmark's MTZ runs), only ``start``.
    """
    import highspy

    MS = highspy.HighsModelStatus
    t0 = time.perf_counter()
    deadline = None if time_limit is None else t0 + time_limit
    if incumbent is not None and takes_tree(f):
        return _solve_tree(f, deadline, incumbent, t0, seed)
    h = highs_model(f)
    if seed is not None:
        h.setOptionValue("random_seed", int(seed))
    stop_on_request(h)
    clock = PollDeadline(h, deadline) if deadline is not None else None
    seen_subtours: list[list[list[int]]] = []  # the subtours of every integer point met in a round

    def on_solution(e) -> None:
        x_int = np.asarray(e.data_out.mip_solution)
        with contextlib.suppress(ValueError):  # not integral on the degree rows: nothing to cut
            found = cycles(f, np.rint(x_int))
            if len(found) > 1:
                seen_subtours.append(found)
        if incumbent is not None:
            incumbent.offer_solution(x_int, deadline)

    def on_any_solution(e) -> None:  # a point HiGHS found but did not keep: its subtours still teach
        with contextlib.suppress(ValueError):
            found = cycles(f, np.rint(np.asarray(e.data_out.mip_solution)))
            if len(found) > 1:
                seen_subtours.append(found)

    if f.subtour == "dfj" or incumbent is not None:
        h.cbMipImprovingSolution += on_solution
    if f.subtour == "dfj":
        h.cbMipSolution += on_any_solution
    rows = CutRows(h, f.num_rows)
    cuts, bound, fixed = _root_cuts(h, f, deadline, rows, incumbent) if f.subtour == "dfj" else (0, -np.inf, 0)
    rounds, best, reason = 0, None, "time limit"
    while True:
        if stop_requested():
            reason = "interrupted"
            break
        if incumbent is not None and incumbent.proven_by(bound):
            return Outcome("optimal", incumbent.order, min(bound, incumbent.cost), _info(t0, rounds, cuts, incumbent))
        if deadline is not None:
            remaining = deadline - time.perf_counter()
            if remaining <= 0:
                break
            h.setOptionValue("time_limit", remaining)
            clock.arm()
        _run_checked(h, f, incumbent.values() if incumbent is not None else start)
        rounds += 1
        status = h.getModelStatus()
        info = h.getInfo()
        if status in (MS.kInfeasible, MS.kUnboundedOrInfeasible):  # bounded columns: never unbounded
            return Outcome("infeasible", bound=np.inf, info=_info(t0, rounds, cuts, incumbent))
        if status == MS.kOptimal:
            bound = max(bound, info.objective_function_value)
        elif np.isfinite(info.mip_dual_bound):
            bound = max(bound, info.mip_dual_bound)
        if status == MS.kInterrupt and stop_requested():  # else the clock's last check before the deadline
            reason = "interrupted"
        if info.primal_solution_status != 2:  # no integer-feasible point
            break
        x = np.asarray(h.getSolution().col_value)
        tours = cycles(f, np.rint(x))
        order = tour_order(f, tours)
        if order is not None:
            if status == MS.kOptimal:
                return Outcome("optimal", order, bound, _info(t0, rounds, cuts, incumbent))
            best = order
            break
        if incumbent is not None:
            incumbent.offer_solution(x, deadline)
        if status != MS.kOptimal:
            break
        # Cut every subtour of this round's optimum and of every improving point met on the way:
        # fewer rounds, each of which restarts the branch and bound.
        new: dict[tuple[int, ...], tuple] = {}
        for found in [tours, *seen_subtours]:
            for idx, val, lo, hi in subtour_cuts(f, found):
                new.setdefault(tuple(idx.tolist()), (idx, val, lo, hi))
        seen_subtours.clear()
        cuts += rows.add([*new.values(), *rows.violated_in_pool(x)], sticky=True)
        # The new rows open the LP to fractional subtours and blossoms again, and a better
        # incumbent fixes more columns: both make the next round's branch and bound smaller.
        more, lp_bound, more_fixed = _root_cuts(h, f, deadline, rows, incumbent)
        cuts, fixed, bound = cuts + more, fixed + more_fixed, max(bound, lp_bound)
    if stop_requested():
        reason = "interrupted"
    if incumbent is not None:
        incumbent.offer(best)
        best = incumbent.order
        if incumbent.proven_by(bound):
            return Outcome("optimal", best, min(bound, incumbent.cost), _info(t0, rounds, cuts, incumbent))
    return Outcome("feasible" if best else "unknown", best, _finite(bound), _info(t0, rounds, cuts, incumbent, reason, fixed))


#: Up to this many model nodes, undirected tours go to our branch and cut (branch_cut.py) instead
#: of HiGHS' MIP rounds. Measured (bench/RESULTS.md, "branch and cut"): TSPLIB rat195 18.4 → 9.0 s,
#: kroA200 21.1 → 7.9 s, panel500 38 → 30–36 s; at 1,000 nodes the rounds end a minute with the
#: better route on the generated panels and prove ico1000 as fast (23–35 s against 26 s).
#: ``ROUTEC_MIP_TREE_NODES`` overrides it (0: always the rounds — the benchmarks' anchor).
TREE_MAX_NODES = 600


def tree_max_nodes() -> int:
    raw = os.environ.get("ROUTEC_MIP_TREE_NODES", "").strip()
    return int(raw) if raw.isdigit() else TREE_MAX_NODES


def takes_tree(f: Formulation) -> bool:
    """True when ``f`` is the plain undirected tour model (degree rows only) the tree is built for."""
    return (f.subtour == "dfj" and not f.directed and f.num_nodes <= tree_max_nodes() and blossoms_serve(f)
            and f.num_cols == f.num_route and f.num_rows == f.num_nodes)


def _solve_tree(f: Formulation, deadline: float | None, incumbent: Incumbent, t0: float,
                seed: int | None = None) -> Outcome:
    """Our branch and cut (subtours and blossoms at every node) from the model's bounds."""
    from .branch_cut import BranchAndCut

    tree = BranchAndCut(f, np.asarray(f.col_lower), np.asarray(f.col_upper), incumbent, deadline, seed)
    res = tree.run()
    info = {"solve_s": round(time.perf_counter() - t0, 6), "model": "branch and cut", "nodes": res.nodes,
            "cuts": res.cuts, "fixed_by_reduced_cost": res.fixed, "heuristic_routes": incumbent.improvements,
            **{k: v for k, v in res.info.items() if k != "root_bound"}}
    if np.isfinite(res.info["root_bound"]):
        info["root_bound"] = float(res.info["root_bound"])
    if res.proven:
        if incumbent.order is None:  # no open node and no route: no route exists
            return Outcome("infeasible", bound=np.inf, info=info)
        return Outcome("optimal", incumbent.order, min(res.bound, incumbent.cost), info)
    info["reason"] = res.reason
    if incumbent.proven_by(res.bound):
        return Outcome("optimal", incumbent.order, min(res.bound, incumbent.cost), info)
    return Outcome("feasible" if incumbent.order else "unknown", incumbent.order, _finite(res.bound), info)


def _run_checked(h, f: Formulation, start: np.ndarray | None) -> None:
    """Run the MIP from ``start``; if HiGHS's answer contradicts itself, run again without presolve.

    Found by the property tests (HiGHS 1.16): on some small models, a MIP start plus presolve
    gave "optimal" with the start as the solution and an objective that is not the start's cost
    (reported 15, solution costs 26, true optimum 19). HiGHS presolve bugs of this kind are known
    upstream (ERGO-Code/HiGHS issues 1273, 1725, 3094); with presolve off the answer was right.
    """
    if start is not None:
        full = np.zeros(h.getNumCol())
        full[: len(start)] = start
        h.setSolution(len(full), np.arange(len(full), dtype=np.int32), full)
    h.run()
    info = h.getInfo()
    if info.primal_solution_status != 2:
        return
    x = np.asarray(h.getSolution().col_value)
    claimed, actual = info.objective_function_value, float(np.dot(f.col_cost, x))
    if abs(claimed - actual) <= 1e-6 * max(1.0, abs(actual)):
        return
    h.setOptionValue("presolve", "off")
    h.clearSolver()
    h.run()


#: Share of the remaining time one cut loop may take: the MIP rounds that follow need the rest.
ROOT_SHARE = 0.3
#: The loop stops tailing off: when ``TAIL_ROUNDS`` LPs lifted the bound by less than ``TAIL_RISE``
#: (relative) — on the near-cubic mesh graphs hundreds of blossoms per LP then move nothing.
TAIL_ROUNDS = 10
TAIL_RISE = 1e-6


def _root_cuts(h, f: Formulation, deadline: float | None, rows: CutRows, incumbent: Incumbent | None = None,
               max_rounds: int = 150) -> tuple[int, float, int]:
    """Cut the LP relaxation until it violates no DFJ or found blossom cut: (cuts, LP bound, columns fixed).

    Cheap (LP solves only) and it removes most subtours before the first branch-and-bound, so
    far fewer MIP re-solves follow; blossoms (combs.py) then lift the subtour bound, which
    closes 30–85 % of the gap to the optimum on TSPLIB and the 1,000-node panels. After each LP
    the incumbent fixes columns by reduced cost, so later LPs (and the MIP) are smaller. Pooled
    cuts the LP violates come back first; at the end of the loop, the rows slack at its last LP go
    to the pool (cutpool.py). The loop takes at most ``ROOT_SHARE`` of the time left.
    """
    import highspy

    added, bound, fixed = 0, -np.inf, 0
    history: list[float] = []
    until = None if deadline is None else time.perf_counter() + ROOT_SHARE * max(0.0, deadline - time.perf_counter())
    h.setOptionValue("solve_relaxation", True)
    try:
        for _ in range(max_rounds):
            if stop_requested():
                break
            if until is not None:
                remaining = until - time.perf_counter()
                if remaining <= 0:
                    break
                # HiGHS' simplex measures its limit on the model's run clock, which keeps counting
                # over earlier runs (MIP rounds included); its MIP solver counts from its own start.
                h.setOptionValue("time_limit", h.getRunTime() + remaining)
            h.run()
            if h.getModelStatus() != highspy.HighsModelStatus.kOptimal:
                break
            value = h.getInfo().objective_function_value  # a relaxation: a lower bound
            bound = max(bound, value)
            rows.note_lp()
            history.append(bound)
            if len(history) > TAIL_ROUNDS and bound - history[-1 - TAIL_ROUNDS] < TAIL_RISE * max(1.0, abs(bound)):
                break
            fixed += _fix_by_reduced_cost(h, f, incumbent, value)
            x = np.asarray(h.getSolution().col_value)
            new = rows.violated_in_pool(x)
            if not new:
                new = [dfj_cut(f, s) for s in fractional_cut_sets(f, x, deadline=until)]
            if not new:  # the subtour bound is reached: lift it with blossoms
                new = blossom_cuts(f, x)
            if not new:
                break
            added += rows.add(new)
    finally:
        h.setOptionValue("solve_relaxation", False)
    rows.drop_slack()  # also when time or the round limit ended the loop
    return added, bound, fixed


def _fix_by_reduced_cost(h, f: Formulation, incumbent: Incumbent | None, lp_bound: float) -> int:
    """Fix at 0 every route column whose reduced cost alone lifts the LP bound past the incumbent.

    Called right after an optimal LP solve (with every cut and fixing so far); a column at 0 with
    reduced cost d can only be 1 in a solution costing at least lp_bound + d. When that exceeds
    the incumbent's cost, no better route uses it — so the MIP may drop it, and its optimum is
    still the true optimum (or the incumbent is). The incumbent itself never loses a column
    (its own columns have d ≤ cost − bound), so the MIP stays feasible from its start. Returns the
    number of columns fixed; none without an incumbent or an optimal LP.
    """
    import highspy

    if incumbent is None or incumbent.order is None or not np.isfinite(lp_bound):
        return 0
    if h.getModelStatus() != highspy.HighsModelStatus.kOptimal or not h.getSolution().dual_valid:
        return 0
    sol = h.getSolution()
    x = np.asarray(sol.col_value)[: f.num_route]
    rc = np.asarray(sol.col_dual)[: f.num_route]
    gap = incumbent.cost - lp_bound
    slack = 1e-6 * max(1.0, abs(incumbent.cost))  # never fix on a float tie
    upper = np.asarray(h.getLp().col_upper_)[: f.num_route]
    mask = (x < 1e-9) & (rc > gap + slack) & (upper > 0)
    keep = incumbent.values()
    if keep is not None:
        mask &= np.asarray(keep)[: f.num_route] < 0.5
    cols = np.flatnonzero(mask).astype(np.int32)
    if len(cols):
        h.changeColsBounds(len(cols), cols, np.zeros(len(cols)), np.zeros(len(cols)))
    return len(cols)


def _finite(b: float) -> float | None:
    return float(b) if np.isfinite(b) else None


def _info(t0: float, rounds: int, cuts: int, incumbent: Incumbent | None = None, reason: str | None = None,
          fixed: int | None = None) -> dict:
    d = {"solve_s": round(time.perf_counter() - t0, 6), "rounds": rounds, "cuts": cuts}
    if fixed is not None:
        d["fixed_by_reduced_cost"] = fixed
    if incumbent is not None:
        d["heuristic_routes"] = incumbent.improvements
    if reason:
        d["reason"] = reason
    return d


# ------------------------------------------------------------------------------------ Gurobi
def licence_file() -> str | None:
    """The gurobi.lic Gurobi would find (GRB_LICENSE_FILE or a default place), else None.

    Without one, gurobipy runs on its bundled size-limited licence. Checked by file existence
    only, so it is cheap; a found file may still be limited, which the solve reports (10010).
    """
    env = os.environ.get("GRB_LICENSE_FILE")
    places = [env] if env else []
    home = os.path.expanduser("~")
    places += [os.path.join(home, "gurobi.lic"), "/opt/gurobi/gurobi.lic", "/Library/gurobi/gurobi.lic",
               r"C:\gurobi\gurobi.lic"]
    with contextlib.suppress(OSError):
        places += [os.path.join("/opt", d, "gurobi.lic") for d in os.listdir("/opt") if d.startswith("gurobi")]
    return next((p for p in places if p and os.path.isfile(p)), None)


def too_large_message(variables: int, constraints: int) -> str:
    return (
        f"the model has {variables} variables and {constraints} constraints, more than the "
        f"{GUROBI_SIZE_LIMIT:,} each allowed by gurobipy's bundled size-limited licence; get a full "
        "Gurobi licence (free for academics: https://www.gurobi.com/academia/), point "
        "GRB_LICENSE_FILE at its gurobi.lic, or use mip:highs"
    )


def solve_gurobi(
    f: Formulation,
    time_limit: float | None = None,
    start: np.ndarray | None = None,
    incumbent: Incumbent | None = None,
    seed: int | None = None,
) -> Outcome:
    """One branch-and-cut: subtours of every incumbent candidate are cut off by a lazy constraint.

    With an ``incumbent``, its route is the MIP start, each candidate with subtours is patched
    into a route and offered to it (and handed back to Gurobi at the next node), and Ctrl-C
    ends the solve from the callback with the best route kept.
    """
    import gurobipy as gp
    import scipy.sparse as sp
    from gurobipy import GRB

    t0 = time.perf_counter()
    cuts = [0]
    try:
        env = gp.Env(empty=True)
        env.setParam("OutputFlag", 0)
        if solver_threads() is not None:
            env.setParam("Threads", solver_threads())
        env.start()
        m = gp.Model(env=env)
        vtype = [GRB.INTEGER if i else GRB.CONTINUOUS for i in f.col_integer]
        x = m.addMVar(f.num_cols, lb=f.col_lower, ub=f.col_upper, obj=f.col_cost, vtype=vtype)
        a = sp.csr_matrix((f.row_value, f.row_index, f.row_start), shape=(f.num_rows, f.num_cols))
        lo, hi = np.asarray(f.row_lower), np.asarray(f.row_upper)
        for rows, sense, rhs in ((lo == hi, "=", lo), (np.isinf(lo) & ~np.isinf(hi), "<", hi),
                                 (~np.isinf(lo) & np.isinf(hi), ">", lo)):
            if rows.any():
                m.addMConstr(a[rows], x, sense, rhs[rows])
        m.Params.MIPGap = 0.0
        m.Params.MIPGapAbs = 0.0
        if seed is not None:
            m.Params.Seed = int(seed)
        if time_limit is not None:
            m.Params.TimeLimit = max(time_limit, 0.0)
        first = incumbent.values() if incumbent is not None else None
        first = start if first is None else first
        if first is not None:
            x[: len(first)].Start = first
        xs = x.tolist()[: f.num_route]
        deadline = None if time_limit is None else t0 + time_limit
        handed = [incumbent.cost if incumbent is not None else np.inf]  # the best route Gurobi was given
        if f.subtour == "dfj":
            m.Params.LazyConstraints = 1

        def callback(model, where):
            if stop_requested():
                model.terminate()
                return
            if where == GRB.Callback.MIPSOL and f.subtour == "dfj":
                vals = np.rint(model.cbGetSolution(xs))
                tours = cycles(f, vals)
                for idx, val, clo, chi in subtour_cuts(f, tours):
                    expr = gp.LinExpr(val.tolist(), [xs[k] for k in idx])
                    model.cbLazy(expr <= chi if np.isinf(clo) else expr >= clo)
                    cuts[0] += 1
                if incumbent is not None:  # a tour as it is, subtours patched and improved
                    if len(tours) == 1:
                        incumbent.offer(tour_order(f, tours))
                    else:
                        incumbent.offer_solution(vals, deadline)
            elif (where == GRB.Callback.MIPNODE and incumbent is not None and incumbent.cost < handed[0]
                  and model.cbGet(GRB.Callback.MIPNODE_STATUS) == GRB.OPTIMAL):
                model.cbSetSolution(xs, incumbent.values().tolist())  # a patched route, back to Gurobi
                handed[0] = incumbent.cost

        m.optimize(callback)
    except gp.GurobiError as e:
        if e.errno == GUROBI_TOO_LARGE:
            raise BackendUnavailable(f"mip:gurobi: {too_large_message(f.num_cols, f.num_rows)}") from None
        raise
    info = {"solve_s": round(time.perf_counter() - t0, 6), "cuts": cuts[0], "nodes": int(m.NodeCount)}
    if m.Status in (GRB.INFEASIBLE, GRB.INF_OR_UNBD):  # costs ≥ 0 and bounded columns: never unbounded
        return Outcome("infeasible", bound=np.inf, info=info)
    bound = _finite(m.ObjBound) if m.Status != GRB.OPTIMAL else float(m.ObjBound)
    order = None
    if m.SolCount > 0:
        order = tour_order(f, cycles(f, np.rint(np.asarray(x.X))))
    if m.Status == GRB.OPTIMAL and order is not None:
        return Outcome("optimal", order, bound, info)
    if incumbent is not None:
        incumbent.offer(order)
        order = incumbent.order
        info["heuristic_routes"] = incumbent.improvements
        if incumbent.proven_by(bound):
            return Outcome("optimal", order, min(bound, incumbent.cost), info)
    reasons = {GRB.TIME_LIMIT: "time limit", GRB.INTERRUPTED: "interrupted"}
    info["reason"] = reasons.get(m.Status, f"gurobi status {m.Status}")
    return Outcome("feasible" if order else "unknown", order, bound, info)

"""The sparse walk MIP (graphical TSP): how often each listed edge is crossed, not who follows whom.

With ``revisit allowed`` on a symmetric instance an optimal walk crosses no edge more than twice
(Cornuéjols, Fonlupt and Naddef, 1985), so a walk is an integer multiplicity x_e ∈ {0, 1, 2} on
every listed edge such that

- every node has even degree, at least 2:   Σ_{e ∋ v} x_e = 2·y_v,  y_v ∈ {1, 2, …};
- the chosen edges connect everything:      x(δ(S)) ≥ 2 for every proper node set S (lazy cuts);

and any such x is the edge multiset of a closed walk through every node (an Euler circuit), whose
cost is c·x. The model has one column per edge and one per node — memory ∝ edges, where the
shortest-path closure would need n² arcs.

Open walks get one extra model node d (not a viewpoint: it may not be revisited) joined to the
allowed first and last nodes with degree exactly 2, so the circuit runs d, first, …, last, d
(x = 2 on one d–v edge: the walk begins and ends at v). Directed walks are left to the closure reduction (``MipBackend.encodes``).

Connectivity cuts: the LP relaxation is cut until no cut below 2 is found — the support graph's
components while it has several, then Stoer–Wagner on the shrunk support (``lp_cut_sets``; every
set checked against the point, so each round changes the LP), then combs (walk_combs.py) until
they tail off — then each integer optimum's components get a cut each, until it is connected.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from routec.compiler.backend import Evaluation
from routec.compiler.instance import COST_ATOL, COST_RTOL, Instance
from routec.compiler.plan import Plan, first_visits

from .model import Formulation, fractional_cut_sets, support_components
from .walk_combs import comb_cuts
from .walk_heuristic import first_walk

TOL = 1e-7
#: The LP's comb rounds stop once ``TAIL_ROUNDS`` of them lifted the bound by less than ``TAIL_RISE``
#: (relative), as the tours' root loop (branch_cut.py).
TAIL_ROUNDS = 10
TAIL_RISE = 1e-6


@dataclass
class WalkModel:
    """The walk formulation and what decoding needs: the dummy (open walks) and the edge columns."""

    form: Formulation
    dummy: int | None  # model node of an open walk's ends, else None
    edge_tails: np.ndarray  # columns 0 .. m-1: edge (tail, head), tail < head; dummy edges last
    edge_heads: np.ndarray
    y_cols: dict[int, int]  # node → its half-degree column


def build_walk(inst: Instance) -> WalkModel:
    """The walk model of a symmetric instance (revisits allowed)."""
    if not inst.symmetric:
        raise ValueError("the walk MIP takes symmetric instances; directed walks use the closure")
    n = inst.n
    t, h, c = inst.edges()
    lo = np.zeros(len(t))
    hi = np.full(len(t), 2.0)
    dummy = None
    if not inst.closed and n >= 2:
        dummy = n
        fixed = [v for v in (inst.start, inst.end) if v is not None]
        firsts, lasts = inst.first_candidates(), inst.last_candidates()
        ends = sorted(set(firsts) | set(lasts))
        t = np.concatenate([t, np.asarray(ends, np.int64)])
        h = np.concatenate([h, np.full(len(ends), dummy, np.int64)])
        c = np.concatenate([c, np.zeros(len(ends))])
        # d–v twice: the walk begins and ends at v (allowed when v may be both first and last)
        both = set(firsts) & set(lasts)
        lo = np.concatenate([lo, [float(fixed.count(v)) for v in ends]])
        hi = np.concatenate([hi, [2.0 if v in both else 1.0 for v in ends]])
    nodes = n + (1 if dummy is not None else 0)
    f = Formulation(inst, "walk", False, nodes, None, np.asarray(t, np.int64), np.asarray(h, np.int64))
    for k in range(len(t)):
        f.add_col(f"x_{f.node_label(t[k])}_{f.node_label(h[k])}", float(c[k]), float(lo[k]), float(hi[k]), True)
    cols = np.arange(len(t))
    y_cols: dict[int, int] = {}
    for v in range(nodes):
        at = cols[(t == v) | (h == v)]
        if v == dummy:
            f.add_row("degree_ends", at, np.ones(len(at)), 2.0, 2.0)
            continue
        # y_v = half the degree: the walk passes v y_v times (at least once)
        y = f.add_col(f"y_{f.node_label(v)}", 0.0, 1.0 if n >= 2 else 0.0, max(1.0, float(len(at))), True)
        y_cols[v] = y
        f.add_row(f"even_{f.node_label(v)}", [*at, y], [*np.ones(len(at)), -2.0], 0.0, 0.0)
    return WalkModel(f, dummy, np.asarray(t, np.int64), np.asarray(h, np.int64), y_cols)


def connectivity_cut(model: WalkModel, nodes) -> tuple[np.ndarray, np.ndarray, float, float]:
    """x(δ(S)) ≥ 2 for the node set S (every proper S is crossed at least twice by a closed walk)."""
    mask = np.zeros(model.form.num_nodes, bool)
    mask[list(nodes)] = True
    crossing = np.flatnonzero(mask[model.edge_tails] ^ mask[model.edge_heads])
    return crossing, np.ones(len(crossing)), 2.0, np.inf


def components(model: WalkModel, x: np.ndarray) -> list[list[int]]:
    """The connected pieces of the chosen edges (every model node is in one)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    on = np.flatnonzero(np.asarray(x[: len(model.edge_tails)]) > 0.5)
    nn = model.form.num_nodes
    graph = coo_matrix((np.ones(len(on)), (model.edge_tails[on], model.edge_heads[on])), shape=(nn, nn))
    count, label = connected_components(graph, directed=False)
    return [np.flatnonzero(label == k).tolist() for k in range(count)]


def walk_of(model: WalkModel, x: np.ndarray) -> list[int]:
    """An Euler circuit of the chosen edge multiset, read as the instance's walk."""
    inst = model.form.instance
    if inst.n == 1:
        return [0]
    counts = np.rint(np.asarray(x[: len(model.edge_tails)])).astype(int)
    adj: dict[int, list[tuple[int, int]]] = {v: [] for v in range(model.form.num_nodes)}
    for k in np.flatnonzero(counts > 0):
        a, b = int(model.edge_tails[k]), int(model.edge_heads[k])
        for _ in range(counts[k]):
            adj[a].append((b, k))
            adj[b].append((a, k))
    left = counts.copy()
    begin = model.dummy if model.dummy is not None else (inst.start if inst.start is not None else 0)
    circuit, stack = [], [begin]
    while stack:  # Hierholzer
        v = stack[-1]
        while adj[v] and left[adj[v][-1][1]] == 0:
            adj[v].pop()
        if adj[v]:
            w, k = adj[v].pop()
            left[k] -= 1
            stack.append(w)
        else:
            circuit.append(stack.pop())
    circuit.reverse()  # begin … begin
    if model.dummy is None:
        return circuit[:-1]
    walk = circuit[1:-1]
    if inst.start is not None and walk[0] != inst.start or inst.end is not None and walk[-1] != inst.end:
        walk.reverse()
    return walk


def values_of(model: WalkModel, walk: list[int]) -> np.ndarray | None:
    """Every column's value for ``walk`` (edge multiplicities, half-degrees), or None if not a point."""
    f, inst = model.form, model.form.instance
    x = np.zeros(f.num_cols)
    steps = list(zip(walk, walk[1:]))
    if inst.closed and len(walk) >= 2:
        steps.append((walk[-1], walk[0]))
    if model.dummy is not None and walk:
        steps += [(model.dummy, walk[0]), (walk[-1], model.dummy)]
    key = {(int(a), int(b)): k for k, (a, b) in enumerate(zip(model.edge_tails, model.edge_heads))}
    for a, b in steps:
        k = key.get((min(a, b), max(a, b)))
        if k is None:
            return None
        x[k] += 1
    degree = np.zeros(f.num_nodes)
    np.add.at(degree, model.edge_tails, x[: len(model.edge_tails)])
    np.add.at(degree, model.edge_heads, x[: len(model.edge_tails)])
    for v, j in model.y_cols.items():
        x[j] = degree[v] / 2
    return x


def evaluate_walk(model: WalkModel, plan: Plan) -> Evaluation:
    """The walk model's objective and feasibility of the plan's walk (rows, bounds, connectivity)."""
    walk = list(plan.walk_of(0))
    x = values_of(model, walk)
    if x is None:
        return Evaluation(None, False)
    f = model.form
    ok = bool(np.all(x >= np.asarray(f.col_lower) - TOL) and np.all(x <= np.asarray(f.col_upper) + TOL))
    ok = ok and bool(np.allclose(x, np.rint(x)))
    for i in range(f.num_rows):
        a, b = f.row_start[i], f.row_start[i + 1]
        value = float(np.dot(f.row_value[a:b], x[f.row_index[a:b]]))
        ok = ok and f.row_lower[i] - TOL <= value <= f.row_upper[i] + TOL
    ok = ok and (f.instance.n <= 1 or len(components(model, x)) == 1)
    # The decoder reads a closed walk from the start and inspects at first visits, like the evaluator.
    inst = f.instance
    # ... and an open one from its fixed start to its fixed end (the edge multiset has no direction).
    ok = ok and not (inst.start is not None and walk and walk[0] != inst.start)
    ok = ok and not (not inst.closed and inst.end is not None and walk and walk[-1] != inst.end)
    ok = ok and tuple(plan.routes[0]) == first_visits(walk)
    return Evaluation(float(np.dot(f.col_cost, x)), ok)


def lp_cut_sets(model: WalkModel, x: np.ndarray, deadline: float | None) -> list[list[int]]:
    """Node sets whose connectivity cut the LP point ``x`` violates: every component of the support
    (crossed 0 times), else the tours' separation (model.fractional_cut_sets: the shrunk graph's
    Stoer–Wagner phases, every set checked against ``x``; it would stop at 50 components)."""
    pieces = support_components(model.form, x)
    if len(pieces) > 1:
        return [p.tolist() for p in pieces]
    return fractional_cut_sets(model.form, x, deadline=deadline)


def add_connectivity_cuts(h, model: WalkModel, sets) -> int:
    """Add the connectivity cut of every node set to the HiGHS model ``h`` in one call (HiGHS
    takes ~0.4 ms a row one by one at 1,000 nodes); the count added."""
    from .cutpool import add_rows

    add_rows(h, [connectivity_cut(model, s) for s in sets])
    return len(sets)


def _out_of_time(h, deadline: float | None) -> bool:
    """True once ``deadline`` has passed; until then HiGHS' own time limit is set to the time left."""
    if deadline is None:
        return False
    left = deadline - time.perf_counter()
    if left > 0:
        h.setOptionValue("time_limit", left)
    return left <= 0


def _tailing_off(history: list[float]) -> bool:
    """The LP bound rose by less than ``TAIL_RISE`` (relative) over the last ``TAIL_ROUNDS`` rounds."""
    if len(history) <= TAIL_ROUNDS:
        return False
    return history[-1] - history[-1 - TAIL_ROUNDS] <= TAIL_RISE * max(1.0, abs(history[-1]))


@dataclass
class LpRounds:
    """What the LP rounds did: the last LP value (a bound), LPs solved, connectivity and comb rows added."""

    bound: float = -np.inf
    lps: int = 0
    cuts: int = 0
    combs: int = 0


def cut_lp(h, model: WalkModel, deadline: float | None, stop, combs: bool = True) -> LpRounds:
    """Cut the LP relaxation of the HiGHS model ``h``: connectivity cuts while any is found, then
    (with ``combs``) comb cuts until they tail off or none is found. ``h`` is left a MIP."""
    import highspy

    from .cutpool import add_rows

    done = LpRounds()
    history: list[float] = []
    h.setOptionValue("solve_relaxation", True)
    while not stop() and not _out_of_time(h, deadline):
        h.run()
        done.lps += 1
        if h.getModelStatus() != highspy.HighsModelStatus.kOptimal:
            break
        x = np.asarray(h.getSolution().col_value)
        done.bound = max(done.bound, float(h.getInfo().objective_function_value))
        history.append(done.bound)
        sets = lp_cut_sets(model, x, deadline)
        if sets:
            done.cuts += add_connectivity_cuts(h, model, sets)
            continue
        if not combs or _tailing_off(history):
            break
        rows = comb_cuts(model.edge_tails, model.edge_heads, model.form.num_nodes, x)
        if not rows:
            break
        add_rows(h, rows)
        done.combs += len(rows)
    h.setOptionValue("solve_relaxation", False)
    return done


def solve_walk(model: WalkModel, time_limit: float | None, stop) -> tuple[str, list[int] | None, float | None, dict]:
    """(status, walk or None, bound, info) with HiGHS: LP cut rounds, then integer cut rounds.

    A heuristic walk (walk_heuristic.py) is the MIP start of every round and the answer when time
    runs out first.
    """
    import highspy

    from ..highs import PollDeadline, interrupt_when
    from .solvers import _run_checked, highs_model

    MS = highspy.HighsModelStatus
    t0 = time.perf_counter()
    deadline = None if time_limit is None else t0 + time_limit
    inst = model.form.instance
    if inst.n == 1:
        return "optimal", [0], 0.0, {}
    first = first_walk(inst, deadline, stop)
    start = values_of(model, first) if first is not None else None
    best, best_cost = (first, float(np.dot(model.form.col_cost, start))) if start is not None else (None, np.inf)
    h = highs_model(model.form)
    interrupt_when(h, stop)
    clock = PollDeadline(h, deadline) if deadline is not None else None
    lp = cut_lp(h, model, deadline, stop)
    bound = lp.bound
    cuts = rounds = 0  # the integer rounds'

    def info(**extra) -> dict:
        return {"cuts": lp.cuts + cuts, "combs": lp.combs, "lp_rounds": lp.lps, "rounds": rounds,
                "first_walk_cost": None if first is None else best_cost, **extra}

    def timed_out(reason: str | None = None):
        reason = reason or ("interrupted" if stop() else "time limit")
        if best is None:
            return "unknown", None, None, info(reason=reason)
        return "feasible", best, (bound if np.isfinite(bound) else None), info(reason=reason)

    met: list[np.ndarray] = []  # every integer point HiGHS meets in a round: its pieces teach too

    def on_point(e) -> None:
        met.append(np.array(e.data_out.mip_solution))

    h.cbMipSolution += on_point
    h.cbMipImprovingSolution += on_point

    def pieces_of(x: np.ndarray) -> list[list[int]]:
        """The pieces of the integer point ``x``; a connected one is kept if it is the cheapest walk."""
        nonlocal best, best_cost, start
        pieces = components(model, x)
        if len(pieces) == 1:
            cost = float(np.dot(model.form.col_cost, x))
            if cost < best_cost - 1e-9:
                best, best_cost, start = walk_of(model, x), cost, np.rint(x)
        return pieces

    while True:
        if stop():
            return timed_out("interrupted")
        if _out_of_time(h, deadline):
            return timed_out("time limit")
        met.clear()
        if clock is not None:
            clock.arm()
        _run_checked(h, model.form, start)
        rounds += 1
        status = h.getModelStatus()
        if status in (MS.kInfeasible, MS.kUnboundedOrInfeasible):
            return "infeasible", None, None, info()
        hinfo = h.getInfo()
        if np.isfinite(hinfo.mip_dual_bound):
            bound = max(bound, float(hinfo.mip_dual_bound))
        if hinfo.primal_solution_status != 2:  # no integer point in time
            return timed_out()
        x = np.asarray(h.getSolution().col_value)
        pieces = pieces_of(x)
        if len(pieces) == 1:
            if status == MS.kOptimal:
                return "optimal", best, None, info()
            return timed_out()
        # Cut the pieces of every point met, not only the round's last: fewer rounds, each of
        # which restarts HiGHS' branch and bound (as the tours' rounds, solvers.py).
        new = {frozenset(p): p for p in pieces}
        for y in met:
            if len(ps := pieces_of(y)) > 1:
                new.update((frozenset(p), p) for p in ps)
        if status == MS.kOptimal and bound >= best_cost - (COST_ATOL + COST_RTOL * abs(best_cost)):
            return "optimal", best, None, info()  # no point of the relaxation is cheaper than the best walk
        if status != MS.kOptimal:  # stopped: by Ctrl-C, the time limit or the clock's last check
            return timed_out()
        cuts += add_connectivity_cuts(h, model, list(new.values()))


def with_flow(model: WalkModel) -> WalkModel:
    """The walk model made self-contained for a model file: connectivity by a single-commodity flow.

    Node 0 sends one unit to every other model node over chosen edges (either way round):
    f_ab ≤ (N − 1)·x_e, so a connected edge multiset and only that carries the flow.
    """
    import copy

    m = copy.deepcopy(model)
    f = m.form
    big = f.num_nodes - 1
    out: dict[int, list[int]] = {v: [] for v in range(f.num_nodes)}
    inc: dict[int, list[int]] = {v: [] for v in range(f.num_nodes)}
    for k, (a, b) in enumerate(zip(m.edge_tails.tolist(), m.edge_heads.tolist())):
        for u, w in ((a, b), (b, a)):
            if w == 0:
                continue
            j = f.add_col(f"f_{f.node_label(u)}_{f.node_label(w)}", 0.0, 0.0, float(big), False)
            f.add_row(f"cap_{f.node_label(u)}_{f.node_label(w)}", [j, k], [1.0, -float(big)], -np.inf, 0.0)
            out[u].append(j)
            inc[w].append(j)
    for v in range(f.num_nodes):
        supply = float(big) if v == 0 else -1.0
        f.add_row(f"flow_{f.node_label(v)}", out[v] + inc[v], [1.0] * len(out[v]) + [-1.0] * len(inc[v]),
                  supply, supply)
    return m

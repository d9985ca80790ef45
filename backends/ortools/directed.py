"""The ``ortools`` backend on dense directed instances: patched assignment, chained Or-3opt, CP-SAT windows.

Why a third path: the routing model's guided local search barely moves on a complete directed
matrix (search/directed.py has the figures: 1.25–3.9× LKH-3's cost at 400–1,000 nodes, and
at 1,000 nodes its model alone overran a 10 s limit by 10 s); its own moves are fine on sparse
graphs, where few orders are routes. So an instance whose arcs between its own nodes are all there
and not all mirrored (TSPLIB's ATSP, a one-way complete problem; an open route's dummy aside) takes
the directed search of search/directed.py:

1. the first route is the caller's warm start if it is one, else the patched assignment;
2. chained Or-3opt to the limit — up to ``POLISH_MAX_NODES`` nodes only to ``1 - POLISH_SHARE`` of
   it, then the CP-SAT circuit re-solved on clusters (lns.py) for the rest: its windows re-link a
   cluster in any way, reversals included, which Or-3opt never tries (ft70 38,784 → 38,673, the
   optimum, in 3 s).

No routing model is built on this path (its n² arc callbacks were 1.2–2 GB at 1,000 nodes).
"""

from __future__ import annotations

import os
import time
from typing import Any

import numpy as np
from routec.compiler.instance import Instance
from routec.compiler.solution import RawResult, Status

#: From this many nodes on, dense directed instances take this path (below it CP-SAT's first window
#: holds the whole problem and proves it, lns.py).
DIRECTED_NODES = 48
#: Up to this many nodes the CP-SAT windows polish the last ``POLISH_SHARE`` of the time.
POLISH_MAX_NODES = 200
POLISH_SHARE = 0.25
#: ``ROUTEC_DIRECTED_SEARCH=0`` keeps every directed instance on the routing model's path, as before
#: this search (the benchmarks' same-run anchor, bench/bench_directed.py).
DIRECTED_ENV = "ROUTEC_DIRECTED_SEARCH"


def dense_directed_costs(instance: Instance) -> tuple[np.ndarray, float] | None:
    """(the n × n costs, the cost standing for an absent arc) when ``instance`` should take this path,
    else None. Absent arcs (the dummy's, the diagonal) cost ``missing_cost``."""
    from routec.compiler.instance import DENSE_NODE_LIMIT

    n = instance.n
    if os.environ.get(DIRECTED_ENV, "1") == "0":
        return None
    if not DIRECTED_NODES <= n <= DENSE_NODE_LIMIT or instance.groups or instance.precedence or instance.robots > 1:
        return None
    own = np.ones(n, bool)
    own[list(instance.dummies)] = False
    m = int(own.sum())
    inside = own[instance.tails] & own[instance.heads]
    if int(inside.sum()) != m * (m - 1):
        return None  # a sparse graph: the routing model's moves and first routes fit it better
    costs = instance.dense_costs()
    sub = costs[np.ix_(own, own)]
    if np.array_equal(sub, sub.T):
        return None  # symmetric between its own nodes: the undirected searches apply
    from ..search.directed import missing_cost

    missing = missing_cost(costs)
    return np.where(np.isfinite(costs), costs, missing), missing


def solve_directed(backend: Any, instance: Instance, dense: tuple[np.ndarray, float], limit: float,
                   warm_start: list[int] | None, seed: int) -> RawResult:
    from routec.compiler.interrupt import stop_requested

    from ..search.directed import chained_or3opt, patched_assignment

    costs, missing = dense
    t0 = time.perf_counter()
    deadline = t0 + limit
    info: dict[str, Any] = {"path": "directed: patched assignment, chained Or-3opt, CP-SAT windows (small)"}
    tour: list[int] | None = None
    if warm_start is not None:
        ok = instance.is_feasible(list(warm_start))
        tour = [int(v) for v in warm_start] if ok else None
        info["warm_start"] = "used" if ok else "not a route of this problem: ignored"
    if tour is None:
        tour = patched_assignment(costs)
        info["first_route"] = "patched assignment"
        info["construction_s"] = round(time.perf_counter() - t0, 3)

    def record(t: list[int], _cost: float | None = None) -> None:
        order = _rotated(instance, t)
        if instance.is_feasible(order):
            backend.incumbent = order

    record(tour)
    polish = instance.n <= POLISH_MAX_NODES
    search_end = deadline - POLISH_SHARE * limit if polish else deadline
    result = chained_or3opt(costs, tour, search_end, seed=seed, stop=stop_requested, on_improve=record,
                            missing=missing)
    info.update(kicks=result.kicks, kicks_kept=result.kept, or3opt_s=round(time.perf_counter() - t0, 3))
    order = _rotated(instance, result.tour)
    if not instance.is_feasible(order):
        return RawResult(Status.UNKNOWN, info={**info, "reason": "no route found in time (the search kept an absent arc)"})
    if polish and not stop_requested() and time.perf_counter() < deadline:
        order = _polish(backend, instance, order, deadline, seed, info)
    info["reason"] = "interrupted" if stop_requested() else "time limit"
    return RawResult(Status.FEASIBLE, order=order, info=info)


def _polish(backend: Any, instance: Instance, order: list[int], deadline: float, seed: int,
            info: dict[str, Any]) -> list[int]:
    """CP-SAT's circuit re-solved on clusters of the route until ``deadline`` (lns.py)."""
    from routec.compiler.interrupt import stop_requested

    from .lns import CircuitLns
    from .model import cost_scale, scaled_costs

    def record(better: list[int]) -> None:
        backend.incumbent = better

    lns = CircuitLns(instance, scaled_costs(instance.costs, cost_scale(instance.costs)).tolist())
    result = lns.improve(order, deadline, stop_requested, record, seed=seed)
    info.update(lns_rounds=result.rounds, lns_gains=result.improvements, lns_cluster=result.cluster)
    better = list(result.order)
    return better if instance.cost(better) <= instance.cost(order) else order


def _rotated(instance: Instance, tour: list[int]) -> list[int]:
    """The closed tour as an order from the instance's first node."""
    first = instance.first_candidates()[0]
    k = tour.index(first)
    return [int(v) for v in tour[k:] + tour[:k]]

"""The ``ortools`` backend on directed instances it can search directly: chained Or-3opt, CP-SAT windows.

Why a third path: the routing model's guided local search barely moves on a complete directed
matrix (bench/RESULTS.md: 1.07–3.3× LKH-3's cost at 400–1,000 nodes in 10 s, 3–13 s past its
limit, 1.2 GB at 1,000 nodes), and on a sparse directed graph of 1,000 viewpoints its first-route
searches (look-ahead DFS, CP-SAT circuit) found no route in 20 s. Two kinds of instance take the
directed search of search/directed.py instead:

- **complete directed** (between its own nodes; an open route's dummy aside), 48+ nodes: TSPLIB's
  ATSP, a one-way complete problem. First route: the patched assignment;
- **sparse directed**, 400+ nodes (``LARGE_NODES``): first route: a Hamiltonian cycle of the
  undirected graph of its two-way arcs (``bidirectional_route``). When there is none in time the
  routing model's path runs as before.

Then (a warm start that is a route replaces the first route) chained Or-3opt, and the CP-SAT
circuit re-solved on clusters (lns.py) for the last ``POLISH_SHARE`` of the time on sparse
instances and on complete ones up to ``POLISH_MAX_NODES`` nodes: its windows re-link a cluster in
any way, reversals included, which Or-3opt never tries (ft70 38,784 → 38,673, the optimum, in
3 s). No routing model is built (its n² arc callbacks were 1.2–2 GB at 1,000 nodes), and a sparse
instance gets no n × n array.
"""

from __future__ import annotations

import os
import time
from typing import Any

import numpy as np
from routec.compiler.instance import DENSE_NODE_LIMIT, Instance
from routec.compiler.solution import RawResult, Status

from .scale import LARGE_NODES, accepted_warm_start

#: From this many nodes on, dense directed instances take this path (below it CP-SAT's first window
#: holds the whole problem and proves it, lns.py).
DIRECTED_NODES = 48
#: Up to this many nodes the CP-SAT windows polish the last ``POLISH_SHARE`` of the time.
POLISH_MAX_NODES = 200
POLISH_SHARE = 0.25
#: Share of the time a sparse instance's first route may take (the undirected constructions).
FIRST_SHARE = 0.5
#: ``ROUTEC_DIRECTED_SEARCH=0`` keeps every directed instance on the routing model's path, as before
#: this search (the benchmarks' same-run anchor, bench/bench_directed.py).
DIRECTED_ENV = "ROUTEC_DIRECTED_SEARCH"


def dense_directed_costs(instance: Instance) -> tuple[np.ndarray, float] | None:
    """(the n × n costs, the cost standing for an absent arc) when ``instance`` should take this path,
    else None. Absent arcs (the dummy's, the diagonal) cost ``missing_cost``. The caller has sent
    groups, precedence and several robots elsewhere already."""
    n = instance.n
    if not (_enabled() and DIRECTED_NODES <= n <= DENSE_NODE_LIMIT):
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
    costs[~np.isfinite(costs)] = missing  # dense_costs made this array: ours to fill
    return costs, missing


def solve_directed(backend: Any, instance: Instance, dense: tuple[np.ndarray, float] | None, limit: float,
                   warm_start: list[int] | None, seed: int) -> RawResult | None:
    """The directed search (module docstring); None when a sparse instance gets no first route here
    (the caller then runs the routing model's path)."""
    from routec.compiler.interrupt import stop_requested

    from ..search.directed import (
        arc_costs,
        bidirectional_route,
        chained_or3opt,
        matrix_costs,
        patched_assignment,
    )

    t0 = time.perf_counter()
    deadline = t0 + limit
    info: dict[str, Any] = {"path": "directed: a first route, chained Or-3opt, CP-SAT windows"}
    tour = accepted_warm_start(instance, warm_start, info)
    if dense is not None:
        matrix, missing = dense
        costs = matrix_costs(matrix, missing=missing)
        if tour is None:
            tour = patched_assignment(matrix)
            info["first_route"] = "patched assignment"
    else:
        costs = arc_costs(instance.n, instance.tails, instance.heads, instance.costs)
        if tour is None:
            tour, how = bidirectional_route(instance, t0 + FIRST_SHARE * limit, seed, stop_requested)
            info.update(how)
            if tour is None and stop_requested():
                return RawResult(Status.UNKNOWN, info={**info, "reason": "interrupted"})
            if tour is None:
                return None
    info["construction_s"] = round(time.perf_counter() - t0, 3)

    def record(t: list[int], _cost: float | None = None) -> None:
        order = instance.canonical(t)
        if instance.is_feasible(order):
            backend.incumbent = order

    record(tour)
    polish = dense is None or instance.n <= POLISH_MAX_NODES
    search_end = deadline - POLISH_SHARE * limit if polish else deadline
    result = chained_or3opt(costs, tour, search_end, seed=seed, stop=stop_requested, on_improve=record)
    info.update(kicks=result.kicks, kicks_kept=result.kept, reversals=result.reversals,
                or3opt_s=round(time.perf_counter() - t0, 3))
    order = instance.canonical(result.tour)
    if not instance.is_feasible(order):
        return RawResult(Status.UNKNOWN, info={**info, "reason": "no route found in time (the search kept an absent arc)"})
    if polish and not stop_requested() and time.perf_counter() < deadline:
        order = _polish(backend, instance, order, deadline, seed, info)
    info["reason"] = "interrupted" if stop_requested() else "time limit"
    return RawResult(Status.FEASIBLE, order=order, info=info)


def sparse_directed(instance: Instance) -> bool:
    """Whether a directed instance without an undirected view should try this path first: large
    enough that the routing model's first routes fail (400+ nodes, ``LARGE_NODES``). As above, the
    caller has sent groups, precedence and several robots elsewhere already."""
    return _enabled() and instance.n >= LARGE_NODES


def _enabled() -> bool:
    return os.environ.get(DIRECTED_ENV, "1") != "0"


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

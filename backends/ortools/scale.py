"""The ``ortools`` backend on large undirected instances: construction, then local search to the limit.

Why a second path: above ``LARGE_NODES`` nodes the routing model's own search starts from nothing
(its first-solution strategies find no route on sparse graphs), the look-ahead DFS drowns in its
backtracking, and one CP-SAT circuit over every arc needs minutes — measured on a generated
1,000-node panel (2,500 edges): no route at all in 30 s. Here (backends/search/large.py):

1. the first route is the caller's warm start if it is a route, else (on a sparse graph with
   varied costs) the cheapest 2-matching with its cycles patched into one (search/matching.py),
   else Pósa rotation–extension on the undirected view (up to ``CONSTRUCT_SHARE`` of the time),
   else CP-SAT's ``AddCircuit`` over the same arcs for the rest of the time;
2. on a sparse graph, 2-opt and Or-opt with neighbour lists and don't-look bits bring it to a
   local optimum, then CP-SAT re-solves windows of ~20–120 nearby nodes exactly (every k-opt move
   inside a window) until the time limit;
3. on a dense graph (a walk's shortest-path closure, a complete matrix), chained Lin–Kernighan on
   candidate lists runs until the time limit instead (search/lk.py).

The solve stops early only when the route's cost reaches a proven lower bound (every node pays
half of its two cheapest edges: any Hamiltonian-cycle graph with unit costs stops at its first
cycle); otherwise it uses its time and ``info["reason"]`` says why it stopped. Memory is
O(edges): no routing model (its NextVar domains and cost callbacks) is built on this path, and no
n × n array anywhere. Directed instances (no undirected view) take the directed search of directed.py when they are
complete or start from their two-way arcs, else the routing path of backend.py.
"""

from __future__ import annotations

import time
from typing import Any

from routec.compiler.instance import Instance
from routec.compiler.solution import RawResult, Status

from ..search.graph import CycleView, cycle_view
from ..search.large import first_cycle, search_route

#: From this many nodes on, undirected instances take this path.
LARGE_NODES = 400
#: Share of the time Pósa rotation–extension may use before CP-SAT's circuit takes over.
CONSTRUCT_SHARE = 0.6


def accepted_warm_start(instance: Instance, warm_start: list[int] | None, info: dict[str, Any]) -> list[int] | None:
    """The caller's warm start as an order when it is a route of ``instance`` (noted in ``info``), else None."""
    if warm_start is None:
        return None
    ok = instance.is_feasible(list(warm_start))
    info["warm_start"] = "used" if ok else "not a route of this problem: ignored"
    return [int(v) for v in warm_start] if ok else None


def large_view(instance: Instance) -> CycleView | None:
    """The undirected view when ``instance`` should take this path, else None."""
    if instance.n < LARGE_NODES:
        return None
    return cycle_view(instance)


def solve_large(backend: Any, instance: Instance, view: CycleView, limit: float,
                warm_start: list[int] | None, seed: int) -> RawResult:
    from routec.compiler.interrupt import stop_requested

    from .first import circuit_route

    t0 = time.perf_counter()
    deadline = t0 + limit
    info: dict[str, Any] = {"path": "large: construction, then 2-opt/Or-opt + CP-SAT windows (sparse) "
                                               "or chained Lin-Kernighan (dense)"}
    initial = accepted_warm_start(instance, warm_start, info)
    if initial is None:
        tour, how = first_cycle(view.graph, deadline, t0 + CONSTRUCT_SHARE * limit, seed=seed, stop=stop_requested)
        built_by = how.pop("first_cycle")
        info.update(how)
        if tour is not None:
            initial, info["first_route"] = view.order(tour), built_by
        elif not stop_requested():
            order, proven_none = circuit_route(instance, deadline - time.perf_counter(), seed=seed)
            if proven_none:  # a heuristic claims no proofs: unknown, with the reason
                return RawResult(Status.UNKNOWN, info={**info, "reason": "no route exists (CP-SAT circuit)"})
            initial, info["first_route"] = order, "CP-SAT circuit"
        info["construction_s"] = round(time.perf_counter() - t0, 3)
        if initial is None:
            why = "interrupted" if stop_requested() else (
                f"no route found in {time.perf_counter() - t0:.1f} s of {limit:g} s "
                "(rotation-extension, then CP-SAT circuit)")
            return RawResult(Status.UNKNOWN, info={**info, "reason": why})

    def record(order: list[int]) -> None:
        backend.incumbent = order

    record(initial)
    result = search_route(instance, deadline, seed=seed, stop=stop_requested, on_improve=record,
                          view=view, initial=initial)
    info.update(result.notes)
    info["reason"] = f"stopped: {result.reason}"
    if result.reason.startswith("proven optimal"):
        info["proven_optimal"] = "the route's cost equals a lower bound (half the two cheapest edges per node)"
    order = result.order if result.order is not None else initial
    return RawResult(Status.FEASIBLE, order=order, info=info)

"""The OR-Tools backend: the routing model (pywrapcp) with missing arcs removed, improved by CP-SAT.

A heuristic: it finds routes and reports FEASIBLE (never OPTIMAL: this backend claims no proofs,
even when CP-SAT proves a small instance's route optimal — then it only stops early and says so in
``info["proven_optimal"]``), and UNKNOWN when it finds none in time. The model is built in
ortools/model.py (one vehicle on a closed tour — the core reduces open routes —, integer costs at a documented
power-of-ten scale, NextVar domains cut to the listed arcs); it is what ``compile`` returns, and
every route this backend returns has been read into it (``ReadAssignmentFromRoutes``), so it
holds the route at its own integer cost. The search, every part of it OR-Tools but the DFS:

1. First route, in this order: the caller's ``warm_start`` if the model accepts it; else a
   look-ahead depth-first search for a Hamiltonian path (ortools_path, our code, up to
   ``DFS_SHARE`` of the time); else CP-SAT's circuit constraint over the same arcs (ortools_first,
   up to ``FIRST_ROUTE_SHARE`` of the time in all). The routing solver's own first-solution
   strategies find no route at all in 5 s on paper-scale sparse graphs. A search that proves no
   route exists ends the solve at once (still UNKNOWN).
2. Improvement, phases in ``PHASES``, each from the best route so far:
   - CP-SAT large-neighbourhood search (ortools_lns, ``LNS_SHARE`` of the time): the CP-SAT
     circuit model of the same arcs and integer costs, re-solved exactly on clusters of about 40
     nearby nodes while the rest of the route stays fixed; our code only picks the clusters. On an
     instance of up to ~40 nodes the first cluster is the whole problem, so CP-SAT proves the
     optimum and the solve ends there.
   - the routing solver's guided local search (``SolveFromAssignmentWithParameters``) to the time
     limit (``DEFAULT_TIME_LIMIT`` seconds when none is given: GLS never stops by itself).

Why this order, measured on examples/paper at 5 s (optimum / cost, one run each, a loaded 2-core
machine): GLS alone stalls at 0.89–0.98 (removed arcs make most 2-opt / relocate moves infeasible;
more time, simulated annealing, tabu search or the LNS operators did not help); one CP-SAT solve of
the whole circuit model 0.97–0.999 (its bound is within 0.1 % of the optimum, its routes are not);
the earlier GLS → routing ``use_cp_sat`` → GLS 0.981–0.9995 (mean of 15). LNS alone reached
0.9971–1.0, GLS 10 % → LNS 0.994–1.0, LNS 80 % → GLS 0.9976–1.0 (kept). The GLS tail seldom
gains; it stays because it polishes at no risk and is the routing library's own search.

Ctrl-C (compiler/interrupt.py): the DFS polls ``stop_requested`` every 512 steps, GLS through a
``CustomLimit`` monitor, every CP-SAT solve through ``solve_until_stopped`` (``StopSearch`` within
0.05 s); ``self.incumbent`` always holds the best route so far. Every CP-SAT parameter set has
``catch_sigint_signal = False``: CP-SAT otherwise resets SIGINT to SIG_DFL afterwards.

Always-on rule: the core re-checks the returned route and costs it with the evaluator.
"""

from __future__ import annotations

import time
from typing import Any, ClassVar

import numpy as np
from routec.compiler.atomic import write_text
from routec.compiler.backend import Backend, Evaluation
from routec.compiler.errors import VerificationError
from routec.compiler.instance import Feature, Instance
from routec.compiler.solution import RawResult, Status

from ..search.paths import find_route
from .directed import dense_directed_costs, solve_directed, sparse_directed
from .first import circuit_route
from .lns import CircuitLns
from .model import OrtoolsModel, build_model, scaled_costs
from .precedence import add_precedence, solve_with_rules
from .scale import large_view, solve_large

#: Seconds of search when the caller gives no time limit.
DEFAULT_TIME_LIMIT = 5.0
#: Shares of the time limit the depth-first search, and the whole first-route phase, may use (all of
#: it: without a route there is nothing to improve, so the search for one never stops early).
DFS_SHARE = 0.05
FIRST_ROUTE_SHARE = 1.0
#: Share of the time limit for the CP-SAT neighbourhood search.
LNS_SHARE = 0.8
#: The improvement phases in order: (kind, share of the time limit; None = to the limit).
PHASES: tuple[tuple[str, float | None], ...] = (("lns", LNS_SHARE), ("gls", None))
#: Below this the routing search is skipped (it needs some time to start at all).
MIN_SEARCH_SECONDS = 0.01

STRATEGIES = {
    "first route": "warm start, else look-ahead DFS for a Hamiltonian path, else CP-SAT AddCircuit",
    "first solution strategy": "none of the routing solver's own (they find no route on sparse graphs)",
    "improvement": f"CP-SAT AddCircuit re-solved on clusters of nearby nodes ({LNS_SHARE:.0%} of the "
    "time; ends the solve once a cluster holds every node and is proven optimal), then "
    "GUIDED_LOCAL_SEARCH to the time limit",
}


class OrtoolsBackend(Backend):
    name = "ortools"
    solvers = ("routing",)
    exact_solvers = frozenset()
    # Open routes arrive as tours through the core's dummy node (compiler/reductions/open_to_closed.py).
    # Precedence: a counter dimension in the routing model and CP-SAT windows (ortools/precedence.py).
    # Groups: one disjunction per group, with its own depot for open routes (ortools/groups.py).
    capabilities = frozenset({Feature.CLOSED, Feature.DIRECTED, Feature.PRECEDENCE, Feature.GROUPS,
                              Feature.ROBOTS, Feature.MAKESPAN})
    #: Several robots: K vehicles (fleet.py; the makespan as a span cost), from the depot-copy tour.
    FLEET_FEATURES = frozenset({Feature.ROBOTS, Feature.MAKESPAN, Feature.OPEN, Feature.CLOSED, Feature.DIRECTED})
    GROUPS_FEATURES = frozenset({Feature.GROUPS, Feature.CLOSED, Feature.OPEN, Feature.FIXED_START,
                                 Feature.FIXED_END, Feature.DIRECTED})

    def encodes(self, features: frozenset[Feature]) -> bool:
        if Feature.MAKESPAN in features:
            return features <= self.FLEET_FEATURES
        if Feature.ROBOTS in features:  # K vehicles (fleet.py), started from the depot-copy tour
            return features <= self.FLEET_FEATURES
        if Feature.GROUPS in features:
            return features <= self.GROUPS_FEATURES
        return features <= self.capabilities - {Feature.GROUPS}
    requires: ClassVar[dict[str, tuple[tuple[str, str], ...]]] = {"routing": (("ortools", "ortools"),)}
    export_suffixes = (".txt",)
    # --seed: the DFS tie-breaks, the LNS cluster choice and CP-SAT's random_seed (GLS is deterministic).
    options_read: ClassVar[dict[str, frozenset[str]]] = {"routing": frozenset({"seed"})}

    def compile(self, instance: Instance, solver: str = "routing", time_limit: float | None = None) -> OrtoolsModel:
        """The routing model, index manager and search parameters (guided local search)."""
        if instance.robots > 1:
            from .fleet import build_fleet

            return build_fleet(instance)
        if instance.groups:
            from .groups import build_groups

            return build_groups(instance)
        model = build_model(instance, search_parameters(DEFAULT_TIME_LIMIT if time_limit is None else time_limit))
        model.strategies.update(STRATEGIES)
        if instance.precedence:
            add_precedence(model)
        return model

    def evaluate(self, model: OrtoolsModel, answer) -> Evaluation:
        """The routing model's own cost of the route read into it (None if the model rejects it).

        Costs are integers at ``model.scale``: the tolerance is the stated rounding bound.
        """
        from .fleet import FleetModel, evaluate_fleet

        if isinstance(model, FleetModel):
            return evaluate_fleet(model, answer)
        from .groups import GroupsRouting

        if isinstance(model, GroupsRouting):
            value, ok = model.evaluate(list(answer.routes[0]) if answer.walks is None else [-1])
            return Evaluation(value, ok, (model.instance.n + 1) * 0.5 / model.scale)
        assignment = model.assignment_for(list(answer.routes[0]))
        if assignment is None:
            return Evaluation(None, False, model.rounding_bound())
        return Evaluation(model.model_cost(assignment) / model.scale, True, model.rounding_bound())

    def export(self, instance: Instance, path: str) -> dict[str, int]:
        """A text summary of the model (the routing solver has no model file format)."""
        if instance.groups:
            from routec.compiler.errors import BackendUnavailable

            raise BackendUnavailable("ortools writes no summary of a groups model yet")
        model = self.compile(instance)
        write_text(path, summary(model))
        return size_figures(model)

    def _solve_makespan(self, instance, solver, limit, options) -> RawResult:
        """Several robots, either objective: the total objective's plan (one tour through depot copies),
        its giant tour split and improved by the balancing search (search/minmax.py), then the
        fleet model's GLS with what is left."""
        from dataclasses import replace

        from routec.compiler.plan import Plan
        from routec.compiler.reductions.robots import RobotsToTour

        from ..search.minmax import balance, makespan_lower_bound
        from .fleet import improve_fleet

        t0 = time.perf_counter()
        reduction = RobotsToTour()
        tour, state = reduction.apply(replace(instance, objective="total"))
        first = self.solve(tour, solver, time_limit=_makespan_start_share() * limit, options=options)
        if first.order is None:
            return RawResult(Status.UNKNOWN, info={**first.info, "reason": "no plan found in time"})
        start = reduction.invert(Plan.of_route(first.order), state)
        # the makespan search always gets a fair share, even when the start took longer than planned
        left = max(limit - (time.perf_counter() - t0), (1 - _makespan_start_share()) * limit / 2)
        seed = options.seed if options is not None and options.seed is not None else 0
        plan, notes = start, {}
        if instance.robots < instance.n - 1:  # else every robot inspects one node: nothing to balance
            balanced, notes = balance(instance, start, time.perf_counter() + _BALANCE_SHARE * left, seed)
            if not instance.violations(balanced) and instance.cost(balanced) <= instance.cost(plan):
                plan = balanced
        polish = max(0.05, limit - (time.perf_counter() - t0)) if instance.robots < instance.n - 1 else left
        polished, fleet_notes = improve_fleet(instance, plan, polish)
        if not instance.violations(polished) and instance.cost(polished) < instance.cost(plan):
            plan, notes = polished, {**notes, "polished_by": "fleet guided local search"}
        info = {"start": "total-objective plan, split for the makespan and balanced (search/minmax.py)",
                **notes, **fleet_notes}
        bound = makespan_lower_bound(instance) if instance.objective == "makespan" else None
        return RawResult(Status.FEASIBLE, plan=plan, bound=bound, info=info)

    def solve(self, instance, solver="routing", time_limit=None, warm_start=None, options=None) -> RawResult:
        t0 = time.perf_counter()
        limit = DEFAULT_TIME_LIMIT if time_limit is None else max(0.0, float(time_limit))
        deadline = t0 + limit
        if instance.n == 0:
            return RawResult(Status.UNKNOWN, info={"reason": "the problem has no nodes"})
        if instance.robots > 1:
            return self._solve_makespan(instance, solver, limit, options)
        seed = options.seed if options is not None and options.seed is not None else 0
        if instance.groups:
            from .groups import solve_groups_ortools

            order, info = solve_groups_ortools(instance, limit, seed=seed)
            return RawResult(Status.FEASIBLE if order else Status.UNKNOWN, order=order, info=info)
        if instance.precedence:
            return solve_with_rules(self, instance, limit, warm_start, seed)
        view = large_view(instance)
        if view is not None:  # 400+ undirected nodes: construction, 2-opt/Or-opt, CP-SAT windows (scale.py)
            # the view (0.3 s on a complete 1,000-node instance) counts against the limit
            return solve_large(self, instance, view, max(0.0, deadline - time.perf_counter()), warm_start, seed)
        dense = dense_directed_costs(instance)
        if dense is not None or sparse_directed(instance):  # the directed search (directed.py)
            found = solve_directed(self, instance, dense, max(0.0, deadline - time.perf_counter()), warm_start, seed)
            if found is not None:
                return found
        model = self.compile(instance, solver, limit)
        info: dict[str, Any] = {"scale": model.scale}
        initial, how = None, None
        if warm_start is not None:
            accepted = model.assignment_for(list(warm_start)) is not None
            initial, how = (list(warm_start), "warm start") if accepted else (None, None)
            info["warm_start"] = "used" if accepted else "rejected by the model"
        if initial is None:
            initial, how, proven_none = first_route(instance, t0, limit, seed)
            if initial is None:
                why = "no route exists (exhaustive search)" if proven_none else (
                    f"no route found in {time.perf_counter() - t0:.1f} s of {limit:g} s "
                    "(look-ahead DFS, then CP-SAT circuit to the time limit)")
                return RawResult(Status.UNKNOWN, info={**info, "reason": why})
            if model.assignment_for(initial) is None:  # the model must take every valid route
                raise VerificationError(f"the routing model rejects a valid route found by {how}")
        info["first_route"] = how
        self.incumbent = initial
        best, info["model_cost"], notes = improve(model, initial, t0, deadline, self, seed)
        info.update(notes)
        return RawResult(Status.FEASIBLE, order=best, info=info)


#: Of the makespan search's time, the balancing search's share (the fleet model's GLS polishes after).
#: Measured at 30 s (eil51 K=3, ch150 K=5, kroA100 K=10): the GLS polish never improved on the
#: balanced plan, so it only gets what is left.
_BALANCE_SHARE = 1.0


def _makespan_start_share() -> float:
    """Share of the time spent on the total objective's plan, the makespan search's start."""
    return 0.3


def improve(model: OrtoolsModel, initial: list[int], t0: float, deadline: float,
            backend: OrtoolsBackend | None = None, seed: int = 0) -> tuple[list[int], int, dict[str, Any]]:
    """The best order of the phases in ``PHASES`` (each from the best so far), its model cost, and notes.

    Each routing run gets a freshly built model: once a search has stopped at its time limit,
    ``ReadAssignmentFromRoutes`` on that model fails for every route (measured, 9.15).
    """
    from routec.compiler.interrupt import stop_requested

    inst, limit = model.instance, deadline - t0
    best, best_cost = initial, model.model_cost(model.assignment_for(initial))
    notes: dict[str, Any] = {}
    if inst.n == 1:
        return best, best_cost, notes  # one node: one route

    def record(order: list[int]) -> None:
        if backend is not None:
            backend.incumbent = order

    for phase, share in PHASES:
        if stop_requested():  # Ctrl-C: keep the best route so far
            break
        now = time.perf_counter()
        seconds = deadline - now if share is None else min(share * limit, deadline - now)
        if seconds < MIN_SEARCH_SECONDS:
            continue
        if phase == "lns":
            lns = CircuitLns(inst, scaled_costs(inst.costs, model.scale).tolist())
            result = lns.improve(best, now + seconds, stop_requested, record, seed=seed)
            notes.update(lns_rounds=result.rounds, lns_gains=result.improvements, lns_cluster=result.cluster)
            model, start = model_assignment(model, result.order)  # the hard routing model must accept it
            cost = model.model_cost(start)
            if cost <= best_cost:
                best, best_cost = result.order, cost
            if result.proven_optimal:
                notes["proven_optimal"] = "CP-SAT proved the route optimal for the integer arc costs"
                break
        else:
            current = build_model(inst)
            start = current.assignment_for(best)
            if start is None:
                raise VerificationError("the routing model rejects its own earlier route")
            current.routing.AddSearchMonitor(current.routing.solver().CustomLimit(stop_requested))
            found = current.routing.SolveFromAssignmentWithParameters(start, search_parameters(seconds))
            if found is not None:
                cost = current.model_cost(found)
                if cost <= best_cost:
                    best, best_cost = current.order_of(found), cost
                    record(best)
    return best, best_cost, notes


def model_assignment(model: OrtoolsModel, order: list[int]) -> tuple[OrtoolsModel, Any]:
    """The routing model's assignment of a route found outside it; an error if the model rejects it.

    A model that has already run a search sometimes rejects every route (see ``improve``), so a
    rejection is confirmed on a freshly built model before it counts.
    """
    assignment = model.assignment_for(order)
    if assignment is None:
        model = build_model(model.instance)
        assignment = model.assignment_for(order)
    if assignment is None:
        raise VerificationError("the routing model rejects a route the CP-SAT search found")
    return model, assignment


def first_route(instance: Instance, t0: float, limit: float, seed: int = 0) -> tuple[list[int] | None, str, bool]:
    """(a feasible order or None, which method found it, whether no route provably exists)."""
    from routec.compiler.interrupt import stop_requested

    if instance.complete:  # every arc exists (a TSPLIB matrix): the nearest-neighbour order is a route
        order = nearest_neighbour_route(instance)
        if instance.is_feasible(order):
            return order, "nearest neighbour (complete graph)", False
    dfs = find_route(instance, deadline=t0 + DFS_SHARE * limit, seed=seed, stop=stop_requested)
    if dfs.order is not None or dfs.proven_none:
        return dfs.order, "depth-first search", dfs.proven_none
    budget = t0 + FIRST_ROUTE_SHARE * limit - time.perf_counter()  # no route: nothing else to do
    order, proven_none = circuit_route(instance, budget, seed=seed)
    return order, "CP-SAT circuit", proven_none


def nearest_neighbour_route(instance: Instance) -> list[int]:
    """From the first node, always the cheapest unvisited one; an open route's fixed end last.

    Why: on a complete directed 1,000-node matrix the look-ahead DFS and CP-SAT's circuit over its
    999,000 arcs found no route in 20 s, though every order is one.
    """
    n = instance.n
    costs = instance.dense_costs()
    first = instance.first_candidates()[0]
    last = instance.end if not instance.closed and instance.end not in (None, first) else None
    taken = np.zeros(n, bool)
    taken[first] = True
    if last is not None:
        taken[last] = True
    order = [first]
    for _ in range(n - int(taken.sum())):
        row = np.where(taken, np.inf, costs[order[-1]])
        nxt = int(np.argmin(row))
        taken[nxt] = True
        order.append(nxt)
    if last is not None:
        order.append(last)
    return order


def search_parameters(time_limit: float) -> Any:
    """Guided local search for ``time_limit`` seconds; no first-solution strategy."""
    from ortools.constraint_solver import pywrapcp, routing_enums_pb2

    params = pywrapcp.DefaultRoutingSearchParameters()
    params.local_search_metaheuristic = routing_enums_pb2.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH
    params.time_limit.FromMilliseconds(max(1, int(time_limit * 1000)))
    params.sat_parameters.catch_sigint_signal = False  # in case a routing search ever uses CP-SAT
    return params


def size_figures(model: OrtoolsModel) -> dict[str, int]:
    inst = model.instance
    return {
        "nodes": inst.n,
        "routing_nodes": model.manager.GetNumberOfNodes(),
        "arcs": inst.num_arcs,
        "next_values_kept": model.kept_values,
        "next_values_removed": model.removed_values,
        "scale": model.scale,
    }


def summary(model: OrtoolsModel) -> str:
    """What ``routec compile --target ortools`` writes: the model's shape, in plain text."""
    inst = model.instance
    names = inst.names
    lines = [
        f"# OR-Tools routing model of {inst.name}",
        f"nodes: {inst.n} ({len(inst.dummies)} added by the core's reductions), vehicles: 1",
        f"route: {'closed' if inst.closed else 'open'}",
        f"depot: {names[model.depot]} (node {model.depot})",
        "first nodes: " + _names(model.first_nodes, names),
        "last nodes: " + _names(model.last_nodes, names),
        f"arcs kept: {inst.num_arcs} of {inst.n * (inst.n - 1)} ordered pairs",
        (
            f"NextVar values kept: {model.kept_values}, removed: {model.removed_values}, "
            f"empty domains: {model.empty_domains}"
        ),
        (
            f"cost scale: {model.scale} (integer arc cost = round(cost x scale); "
            f"route rounding <= {model.rounding_bound():.3g})"
        ),
        f"missing-pair matrix entry (never in a domain): {model.missing_cost}",
    ]
    lines += [f"{k}: {v}" for k, v in model.strategies.items()]
    lines.append(f"time limit (s): {model.parameters.time_limit.ToMilliseconds() / 1000:g}")
    return "\n".join(lines) + "\n"


def _names(nodes: list[int], names: tuple[str, ...], limit: int = 10) -> str:
    if len(nodes) == len(names):
        return "any"
    shown = ", ".join(names[v] for v in nodes[:limit])
    return shown + (f" … ({len(nodes)} in all)" if len(nodes) > limit else "")

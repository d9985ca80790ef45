"""Alternative viewpoints for the ortools backend: the GTSP search, and the routing model with one
disjunction per group.

``solve_groups_ortools`` runs the GTSP search on the group order (search/gtsp.py), which meets the
GTSPLIB optima where this routing model stalled 3–10 % above them; the routing model below searches
only when that finds no route (a sparse graph), and stays the backend's compiled model.

Every group is ``AddDisjunction(members, P, max_cardinality=1)`` with a penalty P above any
route's cost (Σ over clusters of the dearest arc leaving it, scaled, + 1), so the search may
choose which member to visit but always visits one; a node in no group is a plain, required node.
Arc costs are integers at the power-of-ten scale of ortools/model.py; unlisted arcs are removed
from the NextVar domains.

The vehicle needs a depot node it leaves and returns to:
- an open route: a dummy d, d → each allowed first node and each allowed last node → d at cost 0;
- a closed route with a start, or with a node in no group: that node;
- a closed route whose nodes are all grouped (GTSPLIB): a dummy d in front of the smallest group
  G. Each v ∈ G gets a copy v′ standing for "back at v": d → v (0), v → w as v, u → v′ as u → v,
  v′ → d (0); (v, v′) is a pickup-and-delivery pair, so the copy visited is the member the route
  began with, and the tour d, v, …, u, v′ costs exactly the closed route v, …, u.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from routec.compiler.instance import DENSE_NODE_LIMIT, Instance

from .model import cost_scale, scaled_costs


@dataclass
class GroupsRouting:
    """The routing model of a groups instance and how to read its routes back."""

    instance: Instance
    manager: Any
    routing: Any
    scale: int
    depot: int  # routing node the vehicle starts and ends at
    dummy: int | None  # the depot when it is no instance node
    copies: dict[int, int] = field(default_factory=dict)  # routing node of v′ → v
    groups: list[list[int]] = field(default_factory=list)  # routing indices of each disjunction's group

    def order(self, assignment) -> list[int]:
        """The inspected nodes of an assignment, in route order (the depot first when it is a node)."""
        r, m = self.routing, self.manager
        out = [] if self.dummy is not None else [self.depot]
        index = assignment.Value(r.NextVar(r.Start(0)))
        while not r.IsEnd(index):
            node = m.IndexToNode(index)
            if node not in self.copies:
                out.append(int(node))
            index = assignment.Value(r.NextVar(index))
        return out

    def route_indices(self, order: list[int]) -> list[int] | None:
        """The routing indices of an instance route (the depot left out), or None if it cannot be one."""
        o = [int(v) for v in order]
        if self.dummy is None:
            if self.depot not in o:
                return None
            k = o.index(self.depot)
            o = o[k + 1 :] + o[:k] if self.instance.closed else o
            if not self.instance.closed and (not o or o[0] != self.depot):
                return None
        elif self.copies:  # closed, all grouped: the route must begin in the copied group
            back = {v: c for c, v in self.copies.items()}
            k = next((i for i, v in enumerate(o) if v in back), None)
            if k is None:
                return None
            o = o[k:] + o[:k] + [back[o[k]]]
        return [self.manager.NodeToIndex(v) for v in o]

    def evaluate(self, order: list[int]) -> tuple[float | None, bool]:
        """The routing model's own cost of a route (penalties included), or (None, False) if it rejects it."""
        idx = self.route_indices(order)
        if idx is None or len(set(order)) != len(order):
            return None, False
        assignment = self.routing.ReadAssignmentFromRoutes([idx], True)
        if assignment is None or not all(assignment.Value(self.routing.ActiveVar(i)) for i in idx):
            return None, False  # (ReadAssignmentFromRoutes drops the nodes the model keeps inactive)
        value = assignment.ObjectiveValue()
        for members in self.groups:
            if not any(assignment.Value(self.routing.ActiveVar(i)) for i in members):
                return None, False  # a group left out: only the penalty pays for it
        return value / self.scale, True


def build_groups(inst: Instance) -> GroupsRouting:
    from ortools.constraint_solver import pywrapcp

    n = inst.n
    c = inst.dense_costs()
    allowed = np.isfinite(c)
    np.fill_diagonal(allowed, False)
    scale = cost_scale(inst.costs)
    grouped = {v for g in inst.groups for v in g}
    required = [v for v in range(n) if v not in grouped]
    copies: dict[int, int] = {}
    dummy = None
    groups = [list(g) for g in inst.groups]
    if not inst.closed:
        depot = dummy = n
        firsts = [inst.start] if inst.start is not None else list(range(n))
        lasts = [inst.end] if inst.end is not None else list(range(n))
        size = n + 1
        links = [(dummy, v) for v in firsts] + [(v, dummy) for v in lasts]
        ext = _extend(c, allowed, size, links, [])
    elif inst.start is not None or required:
        depot = inst.start if inst.start is not None else required[0]
        size = n
        ext = (c.copy(), allowed.copy())
        for g in groups:  # the start's group is decided: its other members may not be visited
            if depot in g:
                ext[1][[v for v in g if v != depot], :] = False
                ext[1][:, [v for v in g if v != depot]] = False
        groups = [g for g in groups if depot not in g]
    else:
        first = min(range(len(groups)), key=lambda k: len(groups[k]))
        g0 = groups.pop(first)
        depot = dummy = n
        size = n + 1 + len(g0)
        copies = {n + 1 + i: v for i, v in enumerate(g0)}
        # v → v′ (the route of v alone, cost 0) lets insertion heuristics start from the pair
        links = [(dummy, v) for v in g0] + [(cv, dummy) for cv in copies] + [(v, cv) for cv, v in copies.items()]
        into = [(u, cv, v) for cv, v in copies.items() for u in range(n)]  # u → v′ costs u → v
        ext = _extend(c, allowed, size, links, into)
        ext[1][:n, g0] = False  # a member of g0 is entered from d only
    costs, ok = ext
    scaled = np.where(ok, scaled_costs(np.where(ok, costs, 0.0), scale), 0)
    penalty = int(np.sum(np.max(np.where(ok, scaled, 0), axis=1))) + 1

    manager = pywrapcp.RoutingIndexManager(size, 1, depot)
    routing = pywrapcp.RoutingModel(manager)
    matrix = scaled.tolist()

    def arc(i: int, j: int) -> int:
        return matrix[manager.IndexToNode(i)][manager.IndexToNode(j)]

    cb = routing.RegisterTransitCallback(arc)
    routing.SetArcCostEvaluatorOfAllVehicles(cb)
    optional = {v for g in groups for v in g} | set(copies)
    for node in range(size):
        if node == depot:
            continue
        i = manager.NodeToIndex(node)
        banned = [manager.NodeToIndex(j) for j in range(size) if j != node and j != depot and not ok[node, j]]
        if not ok[node, depot]:
            banned.append(routing.End(0))
        if banned:
            routing.NextVar(i).RemoveValues(banned)
    start_banned = [manager.NodeToIndex(j) for j in range(size) if j != depot and not ok[depot, j]]
    if start_banned:
        routing.NextVar(routing.Start(0)).RemoveValues(start_banned)
    for node in range(n):  # members a fixed start ruled out
        if node != depot and node not in optional and node not in required and not ok[:, node].any():
            routing.ActiveVar(manager.NodeToIndex(node)).SetValue(0)
    disjunctions = [[manager.NodeToIndex(v) for v in g] for g in groups]
    if copies:
        disjunctions.append([manager.NodeToIndex(v) for v in copies.values()])
    for members in disjunctions:
        routing.AddDisjunction(members, penalty, 1)
    if copies:
        for cv, v in copies.items():  # each copy optional on its own; its pair makes it follow v
            routing.AddDisjunction([manager.NodeToIndex(cv)], 0)
            routing.AddPickupAndDelivery(manager.NodeToIndex(v), manager.NodeToIndex(cv))
    return GroupsRouting(inst, manager, routing, scale, depot, dummy, copies, disjunctions)


def _extend(c: np.ndarray, allowed: np.ndarray, size: int, links, into):
    """Costs and allowed arcs over ``size`` routing nodes: the instance's, plus zero-cost links and copies."""
    n = len(c)
    costs = np.zeros((size, size))
    ok = np.zeros((size, size), bool)
    costs[:n, :n] = np.where(allowed, c, 0.0)
    ok[:n, :n] = allowed
    for a, b in links:
        ok[a, b] = True
    for u, cv, v in into:
        if allowed[u, v]:
            ok[u, cv] = True
            costs[u, cv] = c[u, v]
    return costs, ok


def best_members(inst: Instance, order: list[int]) -> list[int]:
    """The cheapest choice of members for the cluster sequence of ``order`` (a layered shortest path).

    Keeps the order of the groups and required nodes, re-picks each group's member: the
    "cluster optimisation" step of GTSP heuristics. Fixed ends stay fixed.
    """
    of = {v: list(g) for g in inst.groups for v in g}
    layers = [[v] if (v not in of or v in (inst.start, inst.end)) else of[v] for v in order]
    if not layers:
        return order
    c = inst.dense_costs()
    best_cost, best = float(np.inf), order
    for v0 in (layers[0] if inst.closed else [None]):
        first = [v0] if v0 is not None else layers[0]
        dist = {v: 0.0 for v in first}
        back: list[dict[int, int]] = []
        for layer in layers[1:]:
            step, nxt = {}, {}
            for v in layer:
                u = min(dist, key=lambda u: dist[u] + c[u, v])
                nxt[v], step[v] = u, dist[u] + c[u, v]
            back.append(nxt)
            dist = step
        ends = {v: d + (c[v, v0] if inst.closed and len(layers) > 1 else 0.0) for v, d in dist.items()}
        last = min(ends, key=ends.get)
        if ends[last] < best_cost:
            path = [last]
            for nxt in reversed(back):
                path.append(nxt[path[-1]])
            best_cost, best = ends[last], path[::-1]
    return [int(v) for v in best] if np.isfinite(best_cost) else order


#: Of the time limit, the share the GTSP search (search/gtsp.py) may spend without a route before
#: the routing model's own search gets the rest (on sparse graphs it may find one the search cannot).
SEARCH_ALONE_SHARE = 0.5


def _parameters(seconds: float):
    from ortools.constraint_solver import pywrapcp, routing_enums_pb2
    from ortools.util import optional_boolean_pb2

    params = pywrapcp.DefaultRoutingSearchParameters()
    params.first_solution_strategy = routing_enums_pb2.FirstSolutionStrategy.PARALLEL_CHEAPEST_INSERTION
    params.local_search_metaheuristic = routing_enums_pb2.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH
    on = optional_boolean_pb2.BOOL_TRUE
    ops = params.local_search_operators  # the moves that swap a group's visited member (off by default)
    ops.use_extended_swap_active = on
    ops.use_swap_active = on
    ops.use_relocate_and_make_active = on
    ops.use_make_chain_inactive = on
    params.time_limit.FromMilliseconds(max(10, int(1000 * seconds)))
    return params


def routing_search(inst: Instance, seconds: float, initial: list[int] | None = None) -> list[int] | None:
    """The route of the routing model's guided local search (from ``initial`` when it takes it), or None.

    Ctrl-C ends it at the next search step (a CustomLimit on ``stop_requested``).
    """
    from routec.compiler.interrupt import stop_requested

    model = build_groups(inst)
    model.routing.AddSearchMonitor(model.routing.solver().CustomLimit(stop_requested))
    params = _parameters(seconds)
    idx = model.route_indices(initial) if initial is not None else None
    start = model.routing.ReadAssignmentFromRoutes([idx], True) if idx is not None else None
    found = (model.routing.SolveFromAssignmentWithParameters(start, params) if start is not None
             else model.routing.SolveWithParameters(params))
    return None if found is None else model.order(found)


def solve_groups_ortools(inst: Instance, time_limit: float, seed: int = 0) -> tuple[list[int] | None, dict]:
    """The best route found within ``time_limit`` seconds (None: none found).

    The GTSP search on the group order (search/gtsp.py) runs to the deadline once it has a route;
    if it has none after ``SEARCH_ALONE_SHARE`` of the time (a sparse graph), the routing model's
    guided local search with the member-swapping operators gets the rest. Either stops at Ctrl-C
    with its best route so far; every candidate is judged by the evaluator.
    """
    from routec.backends.search.gtsp import search_gtsp
    from routec.compiler import evaluator
    from routec.compiler.interrupt import stop_requested

    t0 = time.perf_counter()
    deadline = t0 + time_limit
    # The routing model (and best_members) read a dense matrix, refused above DENSE_NODE_LIMIT
    # nodes; there the search (sparse costs) keeps the whole time.
    routing = inst.n <= DENSE_NODE_LIMIT
    found = search_gtsp(inst, t0 + (SEARCH_ALONE_SHARE if routing else 1.0) * time_limit, seed=seed)
    info: dict[str, Any] = {"model": "GTSP ruin-and-recreate on the group order (search/gtsp.py)"}
    candidates, iterations, restarts = [], found.iterations, found.restarts
    if found.route is not None:
        candidates.append(found.route)
        if time.perf_counter() < deadline and not stop_requested():
            more = search_gtsp(inst, deadline, seed=seed + 1, initial=found.route)
            iterations, restarts = iterations + more.iterations, restarts + more.restarts
            if more.route is not None:
                candidates.append(more.route)
    elif routing and time.perf_counter() < deadline - 0.05 and not stop_requested():
        order = routing_search(inst, deadline - time.perf_counter())
        info["model"] = "routing with one disjunction per group (the GTSP search found no route)"
        if order is not None:
            candidates += [order, best_members(inst, order)]
    info.update(search_iterations=iterations, search_restarts=restarts)
    feasible = [o for o in candidates if not evaluator.violations(inst, o)]
    info["solve_s"] = round(time.perf_counter() - t0, 6)
    if stop_requested():
        info["reason"] = "interrupted"
    if not feasible:  # a penalty paid: some group (or required node) could not be visited
        info["reason"] = ("no route found (the best assignment leaves a group or node out)" if candidates
                          else "no route found in time" + ("" if routing else
                                f" (above {DENSE_NODE_LIMIT} nodes only the GTSP search runs: the routing "
                                "model needs a dense matrix)"))
        return None, info
    return min(feasible, key=lambda o: evaluator.cost(inst, o)), info


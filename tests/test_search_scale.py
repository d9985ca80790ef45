"""The large-scale route search: undirected views, Pósa construction, 2-opt/Or-opt, CP-SAT windows."""

from __future__ import annotations

import itertools
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from routec.backends.search.graph import CycleGraph, cycle_view
from routec.backends.search.large import lower_bound, search_route
from routec.backends.search.local import improve_tour
from routec.backends.search.posa import hamiltonian_cycle
from routec.compiler.instance import Instance, same_cost
from strategies import handed, instances

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "bench"))
from bench_scale import cubic_hcp


def cubic_graph(n: int, seed: int) -> CycleGraph:
    """A 3-regular graph with a planted Hamiltonian cycle, unit costs."""
    from routec.compiler.lower import lower
    from routec.dsl.tsplib.hcp import parse_hcp

    inst = lower(parse_hcp(cubic_hcp(n, seed)))
    view = cycle_view(inst)
    assert view is not None
    return view.graph


def feasible_orders(inst: Instance) -> list[list[int]]:
    return [list(p) for p in itertools.permutations(range(inst.n)) if inst.is_feasible(list(p))]


@given(instances(min_n=3, max_n=6, directed=False))
def test_view_cycles_are_exactly_the_routes(inst):
    """Tests that every route maps to a Hamiltonian cycle of the view at the same cost and back."""
    view = cycle_view(inst)
    if view is None:
        return
    for order in feasible_orders(inst):
        tour = view.tour(order)
        assert view.graph.is_cycle(tour)
        assert same_cost(view.graph.tour_cost(tour), inst.cost(order))
        back = view.order(tour)
        assert inst.is_feasible(back) and same_cost(inst.cost(back), inst.cost(order))


@given(instances(min_n=3, max_n=6, directed=False))
def test_every_view_cycle_reads_as_a_route(inst):
    """Tests that every Hamiltonian cycle of the view reads as a feasible route of the same cost."""
    view = cycle_view(inst)
    if view is None:
        return
    g = view.graph
    first = 0
    for rest in itertools.permutations(range(1, g.size)):
        tour = [first, *rest]
        if g.is_cycle(tour):
            order = view.order(tour)
            assert inst.is_feasible(order), (tour, order)
            assert same_cost(inst.cost(order), g.tour_cost(tour))


@given(instances(min_n=3, max_n=6, closed=True))
def test_view_of_a_closed_instance_takes_any_rotation(inst):
    """Tests that every rotation of a closed route maps to a cycle of the view (a node as the hub)."""
    view = cycle_view(inst)
    if view is None:
        return
    for order in feasible_orders(inst):
        tour = view.tour(order)
        assert view.graph.is_cycle(tour), (order, tour)
        assert same_cost(view.graph.tour_cost(tour), inst.cost(order))


@given(instances(min_n=3, max_n=6, directed=False))
def test_view_of_the_core_reduced_instance(inst):
    """Tests that the closed instance the core hands ortools (dummy nodes) has a faithful view."""
    reduced = handed(inst, "ortools")
    view = cycle_view(reduced)
    if view is None:
        return
    for order in feasible_orders(reduced)[:20]:
        tour = view.tour(order)
        assert view.graph.is_cycle(tour)
        assert reduced.is_feasible(view.order(tour))


@pytest.mark.parametrize("n", [200, 1000])
def test_posa_finds_planted_cycles_on_cubic_graphs(n):
    """Tests that rotation–extension finds a Hamiltonian cycle of a 3-regular graph in seconds."""
    g = cubic_graph(n, seed=n)
    t0 = time.perf_counter()
    tour = hamiltonian_cycle(g, t0 + 30)
    assert tour is not None and g.is_cycle(tour)
    assert time.perf_counter() - t0 < 30


def test_posa_gives_up_on_a_node_of_degree_one():
    """Tests that a graph with a pendant node (no cycle through it) returns None at once."""
    cost = [{1: 1.0, 2: 1.0}, {0: 1.0, 2: 1.0, 3: 1.0}, {0: 1.0, 1: 1.0}, {1: 1.0}]
    assert hamiltonian_cycle(CycleGraph(4, cost), time.perf_counter() + 5) is None


def test_posa_stops_at_its_deadline_without_a_cycle():
    """Tests that a graph with no Hamiltonian cycle (two triangles joined by one edge) ends in time."""
    edges = [(0, 1), (1, 2), (2, 0), (3, 4), (4, 5), (5, 3), (2, 3)]
    cost: list[dict[int, float]] = [{} for _ in range(6)]
    for a, b in edges:
        cost[a][b] = cost[b][a] = 1.0
    t0 = time.perf_counter()
    assert hamiltonian_cycle(CycleGraph(6, cost), t0 + 0.5) is None
    assert time.perf_counter() - t0 < 2.0


def geometric_graph(n: int, k: int, seed: int) -> CycleGraph:
    """Points in the unit square joined to their k nearest neighbours, plus a planted random tour."""
    rng = np.random.default_rng(seed)
    pts = rng.random((n, 2))
    cost: list[dict[int, float]] = [{} for _ in range(n)]
    d = np.linalg.norm(pts[:, None] - pts[None], axis=2)
    for a in range(n):
        for b in np.argsort(d[a])[1 : k + 1].tolist():
            cost[a][b] = cost[b][a] = float(d[a, b])
    perm = rng.permutation(n).tolist()
    for a, b in zip(perm, perm[1:] + perm[:1]):
        cost[a][b] = cost[b][a] = float(d[a, b])
    return CycleGraph(n, cost)


@given(st.integers(0, 10_000))
def test_local_search_keeps_a_cycle_and_never_worsens(seed):
    """Tests that 2-opt + Or-opt returns a cycle no dearer than its start, costed right."""
    g = geometric_graph(60, 4, seed)
    start = hamiltonian_cycle(g, time.perf_counter() + 5, seed=seed)
    assert start is not None
    result = improve_tour(g, start, time.perf_counter() + 0.2)
    assert g.is_cycle(result.tour)
    assert result.cost <= g.tour_cost(start) + 1e-9
    assert same_cost(result.cost, g.tour_cost(result.tour))


@given(st.integers(0, 10_000))
def test_windows_keep_a_cycle_and_never_worsen(seed):
    """Tests that the CP-SAT window search returns a cycle no dearer than its start."""
    pytest.importorskip("ortools")
    from routec.backends.search.windows import improve_windows

    g = geometric_graph(80, 4, seed)
    start = hamiltonian_cycle(g, time.perf_counter() + 5, seed=seed)
    result = improve_windows(g, start, time.perf_counter() + 0.3, seed=seed)
    assert g.is_cycle(result.tour)
    assert result.cost <= g.tour_cost(start) + 1e-9
    assert same_cost(result.cost, g.tour_cost(result.tour))


def test_windows_reach_the_optimum_of_a_small_instance():
    """Tests that windows as large as the instance find its optimum (brute force on 8 nodes)."""
    pytest.importorskip("ortools")
    from routec.backends.search.windows import improve_windows

    g = geometric_graph(8, 4, 3)
    best = min(g.tour_cost([0, *p]) for p in itertools.permutations(range(1, 8)) if g.is_cycle([0, *p]))
    start = hamiltonian_cycle(g, time.perf_counter() + 5)
    result = improve_windows(g, start, time.perf_counter() + 1.0)
    assert same_cost(result.cost, best)


def test_lower_bound_is_a_bound():
    """Tests that the half-two-cheapest-edges bound is at most every cycle's cost (and tight on HCP)."""
    g = geometric_graph(8, 4, 5)
    cycles = [[0, *p] for p in itertools.permutations(range(1, 8)) if g.is_cycle([0, *p])]
    assert all(lower_bound(g) <= g.tour_cost(c) + 1e-9 for c in cycles)
    assert lower_bound(cubic_graph(50, 1)) == 50


def test_search_route_on_an_open_generated_panel():
    """Tests the whole large search on a generated 500-node open problem: a verified route, a reason."""
    pytest.importorskip("ortools")
    from routec.compiler.lower import lower

    from routec.generate import generate

    inst = lower(generate("panel", 500, 1250, seed=1))
    result = search_route(inst, time.perf_counter() + 3)
    assert result.order is not None and inst.is_feasible(result.order)
    assert result.reason in ("time limit", "proven optimal (lower bound)")


def test_candidate_lists_keep_short_edges_and_every_hub_edge():
    """Tests that a dense graph's moves try each node's k cheapest edges, that every edge keeps its
    cost (a move may still close through any edge), and that a zero-cost hub keeps all its edges."""
    rng = np.random.default_rng(3)
    n = 40
    pts = rng.uniform(0, 10, (n, 2))
    cost = [{v: float(np.hypot(*(pts[u] - pts[v]))) for v in range(n) if v != u} for u in range(n)]
    hub = n
    for u in range(n):
        cost[u][hub] = 0.0
    cost.append({u: 0.0 for u in range(n)})
    graph = CycleGraph(n + 1, cost).candidates(4)
    assert graph.cost is cost
    assert sorted(graph.neighbours[hub]) == list(range(n))
    for u in range(n):
        nearest = sorted((c, v) for v, c in cost[u].items())[:4]
        assert {v for _, v in nearest} <= set(graph.neighbours[u])
        assert len(graph.neighbours[u]) < n


def test_large_search_on_a_complete_instance_uses_candidate_lists():
    """Tests that a complete 450-node instance is searched on candidate lists and gives a route."""
    rng = np.random.default_rng(4)
    n = 450
    pts = rng.uniform(0, 100, (n, 2))
    ii, jj = np.nonzero(~np.eye(n, dtype=bool))
    inst = Instance("complete", tuple(f"v{k}" for k in range(n)), True, ii, jj,
                    np.hypot(*(pts[ii] - pts[jj]).T))
    result = search_route(inst, time.perf_counter() + 3.0)
    assert result.order is not None and inst.is_feasible(result.order)
    assert 0 < result.notes["candidate_edges"] < n * 20

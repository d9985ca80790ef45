"""The sparse graphs' first cycle: the cheapest 2-matching, its cycles patched into one."""

from __future__ import annotations

import itertools
import time

import pytest
from hypothesis import given
from hypothesis import strategies as st
from routec.backends.search.graph import CycleGraph
from routec.backends.search.large import first_cycle, lower_bound, search_route
from routec.backends.search.matching import _Patch, matching_cycle, repaired, two_matching
from routec.backends.search.posa import close_path, hamiltonian_cycle
from routec.compiler.instance import same_cost
from test_search_scale import cubic_graph, geometric_graph

pytest.importorskip("scipy")


def cycles_cost(g: CycleGraph, cycles: list[list[int]]) -> float:
    return sum(g.tour_cost(c) for c in cycles)


def assert_two_factor(g: CycleGraph, cycles: list[list[int]]) -> None:
    """Every node on exactly one cycle, every cycle closed through edges of ``g``, none shorter than 3."""
    nodes = [v for c in cycles for v in c]
    assert sorted(nodes) == list(range(g.size))
    for c in cycles:
        assert len(c) >= 3
        assert all(b in g.cost[a] for a, b in zip(c, c[1:] + c[:1]))


@given(st.integers(0, 10_000), st.sampled_from([3, 4]))
def test_two_matching_is_a_two_factor_below_every_cycle(seed, k):
    """Tests that the 2-matching is a 2-factor of the graph, at least the lower bound and at most
    the cheapest Hamiltonian cycle (brute force over 8 nodes)."""
    g = geometric_graph(8, k, seed)
    cycles = two_matching(g, time.perf_counter() + 5)
    assert cycles is not None
    assert_two_factor(g, cycles)
    tours = [[0, *p] for p in itertools.permutations(range(1, 8)) if g.is_cycle([0, *p])]
    assert tours  # the planted tour
    cost = cycles_cost(g, cycles)
    assert lower_bound(g) <= cost + 1e-9
    assert cost <= min(g.tour_cost(t) for t in tours) + 1e-9


@given(st.integers(0, 10_000), st.sampled_from([3, 4, 6]))
def test_matching_cycle_is_a_hamiltonian_cycle_or_none(seed, k):
    """Tests that the patched 2-matching is a Hamiltonian cycle of the graph (through real edges
    only, repaired joins included) no cheaper than the 2-matching, or None — never a broken tour."""
    g = geometric_graph(60, k, seed)
    tour, notes = matching_cycle(g, time.perf_counter() + 5)
    cycles = two_matching(g, time.perf_counter() + 5)
    if tour is None:
        return
    assert g.is_cycle(tour)
    assert g.tour_cost(tour) >= cycles_cost(g, cycles) - 1e-9
    assert notes["matching_cycles"] >= 1


@given(st.integers(0, 10_000))
def test_each_join_removes_two_edges_and_adds_two(seed):
    """Tests that a 2-exchange join keeps every node on one cycle and changes the cost by the delta
    it priced (joins through real edges only)."""
    g = geometric_graph(50, 4, seed)
    cycles = two_matching(g, time.perf_counter() + 5)
    patch = _Patch(g, cycles)
    while len(patch.members) > 1:
        move = next(((k, f) for k in list(patch.members) if (f := patch.best_join(k)) is not None), None)
        if move is None:
            return
        k, found = move
        before = sum(g.tour_cost(c) for c in patch.members.values())
        patch.join(k, found[1])
        after = sum(g.tour_cost(c) for c in patch.members.values())
        assert same_cost(after - before, found[0])
        assert_two_factor(g, list(patch.members.values()))
    assert g.is_cycle(next(iter(patch.members.values())))


def test_a_join_through_a_missing_edge_is_repaired_by_lk():
    """Tests that where no 2-exchange joins the cycles, a join through a missing edge is made and
    Lin–Kernighan under big-M costs turns it into a Hamiltonian cycle of the graph."""
    g = geometric_graph(40, 3, 3)  # found by search: its 2-matching needs two missing-edge joins
    cycles = two_matching(g, time.perf_counter() + 5)
    patch = _Patch(g, cycles)
    joined = patch.run()
    assert joined is not None and sorted(joined) == list(range(g.size))
    assert not g.is_cycle(joined) and patch.missing
    tour = repaired(g, joined, patch.missing)
    assert tour is not None and g.is_cycle(tour)
    found, notes = matching_cycle(g, time.perf_counter() + 5)
    assert found is not None and g.is_cycle(found) and notes["matching_missing_joins"] >= 1


@given(st.integers(0, 10_000), st.sampled_from([3, 4, 6]))
def test_close_path_turns_a_hamiltonian_path_into_a_cycle_or_none(seed, k):
    """Tests that Pósa's closing rotations turn a Hamiltonian path whose ends are not neighbours
    into a Hamiltonian cycle of the graph, or give None — never a broken tour: the path is a
    Hamiltonian cycle of a kNN graph with one of its edges taken out of the graph."""
    g = geometric_graph(60, k, seed)
    cycle = hamiltonian_cycle(g, time.perf_counter() + 5, seed=seed)
    assert cycle is not None
    a, b = cycle[-1], cycle[0]
    cost = [dict(nbrs) for nbrs in g.cost]
    del cost[a][b], cost[b][a]
    h = CycleGraph(g.size, cost)
    closed = close_path(h, cycle, time.perf_counter() + 2, seed=seed)
    if closed is not None:
        assert h.is_cycle(closed)


def test_a_generated_panel_keeps_its_patched_matching():
    """Tests that the generated 1,000-node panel, whose 2-matching needs one join through a missing
    edge that LK cannot remove, still starts from the patched matching (the join closed by
    rotations) — within 1 % of the 2-matching, where the Pósa fallback is 9 % above LKH-3."""
    from routec.backends.search.graph import cycle_view
    from routec.compiler.lower import lower

    from routec.generate import generate

    g = cycle_view(lower(generate("panel", 1000, 2500, seed=0))).graph
    tour, notes = matching_cycle(g, time.perf_counter() + 10)
    assert notes["matching_missing_joins"] >= 1
    assert tour is not None and g.is_cycle(tour)
    assert g.tour_cost(tour) <= 1.01 * cycles_cost(g, two_matching(g, time.perf_counter() + 10))


def test_no_cycle_when_the_graph_has_none():
    """Tests that two triangles joined by one edge (no Hamiltonian cycle, every degree ≥ 2) give
    None after the forced join's repair fails — and that first_cycle then says Pósa built none."""
    cost: list[dict[int, float]] = [{} for _ in range(6)]
    for a, b, c in [(0, 1, 1.0), (1, 2, 1.0), (0, 2, 1.5), (3, 4, 1.0), (4, 5, 1.0), (3, 5, 1.5), (2, 3, 2.0)]:
        cost[a][b] = cost[b][a] = c
    g = CycleGraph(6, cost)
    tour, notes = matching_cycle(g, time.perf_counter() + 5)
    assert tour is None and notes["matching_cycles"] == 2
    tour, how = first_cycle(g, time.perf_counter() + 1, time.perf_counter() + 0.5)
    assert tour is None and how["first_cycle"] == "Pósa rotation-extension"


def test_first_cycle_takes_the_matching_on_varied_costs_and_posa_on_unit_costs():
    """Tests the choice of construction: the 2-matching on a sparse graph with varied costs, Pósa on
    a 3-regular unit-cost Hamiltonian-cycle graph (any cycle is optimal; its 2-factors seldom join)."""
    g = geometric_graph(200, 4, 1)
    tour, how = first_cycle(g, time.perf_counter() + 5, time.perf_counter() + 5)
    assert how["first_cycle"] == "patched 2-matching" and g.is_cycle(tour)
    h = cubic_graph(200, 2)
    tour, how = first_cycle(h, time.perf_counter() + 5, time.perf_counter() + 5)
    assert how["first_cycle"] == "Pósa rotation-extension" and "matching_s" not in how and h.is_cycle(tour)


def test_search_route_starts_a_generated_panel_from_the_matching():
    """Tests that the large search on a generated 500-node open panel starts from the patched
    2-matching and ends with a verified route no dearer than that start."""
    pytest.importorskip("ortools")
    from routec.compiler.lower import lower

    from routec.generate import generate

    inst = lower(generate("panel", 500, 1250, seed=1))
    firsts: list[float] = []
    result = search_route(inst, time.perf_counter() + 3, on_improve=lambda order: firsts.append(inst.cost(order)))
    assert result.notes["first_cycle"] == "patched 2-matching"
    assert result.order is not None and inst.is_feasible(result.order)
    assert inst.cost(result.order) <= firsts[0] + 1e-9


def test_two_matching_returns_at_once_when_stopped():
    """Tests that a stop request (Ctrl-C) ends the wait for the MILP within a poll, not at its limit."""
    g = geometric_graph(1200, 5, 0)
    t0 = time.perf_counter()
    assert two_matching(g, t0 + 2.0, stop=lambda: True) is None
    assert time.perf_counter() - t0 < 0.5


def test_a_stop_during_the_matching_still_reports_posas_route(monkeypatch):
    """Tests that Ctrl-C while the MILP runs (simulated: the matching returns nothing and the stop
    flag is up) leaves the quick Pósa cycle built before it as the route, reason "interrupted"."""
    pytest.importorskip("ortools")
    from routec.backends.search import large
    from routec.compiler.lower import lower

    from routec.generate import generate

    pressed: list[bool] = []

    def interrupted_matching(graph, deadline, stop):
        pressed.append(True)
        return None, {"matching_s": 0.0}

    monkeypatch.setattr(large, "matching_cycle", interrupted_matching)
    inst = lower(generate("panel", 500, 1250, seed=1))
    result = search_route(inst, time.perf_counter() + 30, stop=lambda: bool(pressed))
    assert pressed and result.order is not None and inst.is_feasible(result.order)
    assert result.reason == "interrupted" and result.notes["first_cycle"] == large.POSA

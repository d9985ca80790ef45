"""The dense graphs' first cycle: greedy edges on candidate lists, fragments joined end to end."""

from __future__ import annotations

import time

import numpy as np
from hypothesis import given
from hypothesis import strategies as st
from routec.backends.search.graph import CycleGraph
from routec.backends.search.greedy import greedy_cycle
from routec.backends.search.large import first_cycle
from routec.backends.search.posa import hamiltonian_cycle
from test_lk import complete_graph, open_complete_instance


@given(st.integers(3, 80), st.integers(0, 10_000), st.booleans(), st.sampled_from([3, 5, 10]))
def test_greedy_cycle_of_a_complete_graph_is_a_hamiltonian_cycle(n, seed, hub, k):
    """Tests that on a complete graph (with or without an open route's zero-cost hub) the greedy
    tour always exists and is a Hamiltonian cycle through the graph's edges."""
    g = complete_graph(n, seed, hub)
    tour = greedy_cycle(g, k)
    assert tour is not None and g.is_cycle(tour)


@given(st.integers(0, 10_000))
def test_greedy_cycle_of_an_incomplete_graph_is_a_cycle_or_none(seed):
    """Tests that where fragments may lack an edge to join them (a complete graph with a third of
    its edges removed), the answer is a Hamiltonian cycle of the graph or None — never a broken tour."""
    g = complete_graph(40, seed)
    rng = np.random.default_rng(seed)
    cost = [dict(c) for c in g.cost]
    for u in range(40):
        for v in list(cost[u]):
            if u < v and rng.random() < 0.33:
                del cost[u][v], cost[v][u]
    h = CycleGraph(40, cost)
    tour = greedy_cycle(h, 5)
    assert tour is None or h.is_cycle(tour)


def test_greedy_starts_far_below_posa_on_random_cities():
    """Tests what the greedy start is for: on 500 random cities it is far cheaper than Pósa's cycle
    (about 1.2 against several times the optimum), and first_cycle takes it on dense graphs."""
    g = complete_graph(500, 7)
    greedy = greedy_cycle(g, 10)
    posa = hamiltonian_cycle(g, time.perf_counter() + 5, seed=0)
    assert g.tour_cost(greedy) < 0.5 * g.tour_cost(posa)
    tour, how = first_cycle(g, time.perf_counter() + 5, time.perf_counter() + 5)
    assert how == {"first_cycle": "greedy edges"} and tour == greedy


def test_an_open_complete_instance_starts_from_greedy_edges():
    """Tests that the large search on an open complete instance (hub edges at 0) starts from the
    greedy tour and returns a verified route."""
    from routec.backends.search.large import search_route

    inst = open_complete_instance(450, 3)
    result = search_route(inst, time.perf_counter() + 1.5)
    assert result.notes["first_cycle"] == "greedy edges"
    assert result.order is not None and inst.is_feasible(result.order)

"""The large-instance route search: construction, local search, CP-SAT windows — to a deadline.

One entry point, ``search_route``, for any instance with an undirected view (graph.py). The first
Hamiltonian cycle of a sparse graph with varied costs is the cheapest 2-matching, patched
(matching.py; a quick Pósa cycle comes first, so that a Ctrl-C during its MILP has a route);
the first cycle of a dense graph is the greedy-edge tour on candidate lists (greedy.py); Pósa
rotation–extension (posa.py) builds it when those fail and on every other graph (unit costs: any
cycle is optimal there, and a 2-matching's cycles do not join on 3-regular graphs). Then

- on a sparse graph (an inspection part's neighbour graph): 2-opt + Or-opt to a local optimum
  (local.py), then CP-SAT re-solves of small windows (windows.py) until the deadline — improving
  moves there need several of the few listed edges at once, which a window finds;
- on a dense graph (a walk's shortest-path closure, a complete matrix): chained Lin–Kernighan on
  candidate lists (lk.py), each node's few alpha-nearest edges (alpha.py; its cheapest edges
  when the matrix gives none) — every double-bridge kick is feasible
  there, and LK's deep moves are what 2-opt + Or-opt + windows lacked (1.1–3 % above LKH-3 on
  1,000-viewpoint walks before, 0.5–0.8 % with it; bench/RESULTS.md). Windows take any time left
  if no kick is feasible.

It stops early only when the route provably cannot get cheaper (its cost equals the lower bound
"each node pays half of its two cheapest edges" — every Hamiltonian-cycle problem with unit costs
ends there at once), and says why it stopped either way. Memory is O(edges).
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field

from .graph import CycleGraph, CycleView, cycle_view
from .greedy import greedy_cycle
from .lk import chained_lk
from .local import improve_tour
from .matching import matching_cycle
from .posa import hamiltonian_cycle
from .windows import improve_windows

#: Share of the time the local search may use before the windows start (it usually needs less).
LOCAL_SHARE = 0.2
#: Share of the time the 2-matching start may take (its MILP's time limit), and at most this many seconds.
MATCHING_SHARE = 0.15
MATCHING_SECONDS = 15.0
#: Share of that budget Pósa may take first, for a route while the MILP runs.
QUICK_SHARE = 0.2
POSA = "Pósa rotation-extension"
GREEDY = "greedy edges"
#: ``ROUTEC_MATCHING_START=0`` starts every graph from Pósa's cycle, as before the 2-matching start
#: (the benchmarks' same-run anchor).
MATCHING_ENV = "ROUTEC_MATCHING_START"
#: Above this mean degree the search runs on candidate lists: each node's CANDIDATES cheapest edges.
DENSE_DEGREE = 24
CANDIDATES = 10
#: ``ROUTEC_CHAINED_LK=0`` turns chained Lin–Kernighan off: dense graphs then take the sparse
#: graphs' 2-opt/Or-opt and windows, the search before it (the benchmarks' same-run anchor).
CHAINED_ENV = "ROUTEC_CHAINED_LK"


def chained_on() -> bool:
    return os.environ.get(CHAINED_ENV, "1") != "0"


#: On a complete graph the moves try each node's ALPHA_CANDIDATES alpha-nearest edges (alpha.py)
#: instead of its CANDIDATES cheapest; the Held–Karp ascent behind them may take ALPHA_SHARE of
#: the time left. ``ROUTEC_ALPHA=0``: the cheapest edges, as before (the benchmarks' anchor).
ALPHA_CANDIDATES = 8
ALPHA_SHARE = 0.1
ALPHA_ENV = "ROUTEC_ALPHA"


def alpha_on() -> bool:
    return os.environ.get(ALPHA_ENV, "1") != "0"


@dataclass
class LargeSearch:
    order: list[int] | None
    #: Why the search stopped: "time limit", "interrupted", "proven optimal (lower bound)",
    #: "no undirected view", "no Hamiltonian cycle found in time", "a node has fewer than two edges".
    reason: str
    notes: dict = field(default_factory=dict)


def lower_bound(graph: CycleGraph) -> float:
    """Σ over nodes of half its two cheapest edges: no Hamiltonian cycle costs less."""
    total = 0.0
    for two in graph.two_cheapest():
        total += sum(two) / 2.0
    return total


def _matching_pays(graph: CycleGraph) -> bool:
    """Whether the first cycle should come from a 2-matching: a sparse graph whose edges do not all
    cost the same (zero-cost hub edges aside)."""
    if os.environ.get(MATCHING_ENV, "1") == "0" or graph.mean_degree() > DENSE_DEGREE:
        return False
    first = None
    for nbrs in graph.cost:
        for c in nbrs.values():
            if c == 0:
                continue
            if first is None:
                first = c
            elif c != first:
                return True
    return False


def first_cycle(graph: CycleGraph, deadline: float, posa_deadline: float, seed: int = 0,
                stop: Callable[[], bool] | None = None) -> tuple[list[int] | None, dict]:
    """A first Hamiltonian cycle of ``graph``, and notes on how it was built (module docstring):
    greedy edges on a dense graph, the patched 2-matching (``MATCHING_SHARE`` of the time) where it
    pays, else or failing either Pósa rotation–extension until ``posa_deadline``.

    Pósa also runs briefly before the 2-matching (``QUICK_SHARE`` of its budget; a few hundredths
    of a second on a meshed part), so that a Ctrl-C during the MILP still has a route to report.
    """
    if graph.mean_degree() > DENSE_DEGREE and chained_on():  # chained LK's start (greedy.py); its anchor keeps Pósa's
        tour = greedy_cycle(graph, CANDIDATES)
        if tour is not None:
            return tour, {"first_cycle": GREEDY}
    if not _matching_pays(graph):
        return hamiltonian_cycle(graph, posa_deadline, seed=seed, stop=stop), {"first_cycle": POSA}
    now = time.perf_counter()
    budget = min(MATCHING_SECONDS, MATCHING_SHARE * (deadline - now))
    quick = hamiltonian_cycle(graph, min(posa_deadline, now + QUICK_SHARE * budget), seed=seed, stop=stop)
    tour, notes = matching_cycle(graph, min(deadline, now + budget), stop)
    if tour is not None and (quick is None or graph.tour_cost(tour) <= graph.tour_cost(quick)):
        return tour, {**notes, "first_cycle": "patched 2-matching"}
    if quick is None:
        quick = hamiltonian_cycle(graph, posa_deadline, seed=seed, stop=stop)
    return quick, {**notes, "first_cycle": POSA}


def search_route(
    inst,
    deadline: float,
    seed: int = 0,
    stop: Callable[[], bool] | None = None,
    on_improve: Callable[[list[int]], None] | None = None,
    view: CycleView | None = None,
    initial: list[int] | None = None,
) -> LargeSearch:
    """The best route of ``inst`` found by ``deadline`` (perf_counter seconds), and why it stopped."""
    t0 = time.perf_counter()
    view = view or cycle_view(inst)
    if view is None:
        return LargeSearch(None, "no undirected view")
    graph = view.graph
    if min(len(c) for c in graph.cost) < 2:
        return LargeSearch(None, "a node has fewer than two edges")
    stopped = (lambda: False) if stop is None else stop
    notes: dict = {}
    tour = view.tour(initial) if initial is not None else None
    if tour is not None and not graph.is_cycle(tour):
        tour = None
    if tour is None:
        tour, how = first_cycle(graph, deadline, deadline, seed=seed, stop=stop)
        notes.update(how, construction_s=round(time.perf_counter() - t0, 3))
        if tour is None:
            return LargeSearch(None, "interrupted" if stopped() else "no Hamiltonian cycle found in time", notes)
    if on_improve is not None:
        on_improve(view.order(tour))
    bound = lower_bound(graph)
    best_cost = graph.tour_cost(tour)
    notes["lower_bound"] = bound

    def proven(cost: float) -> bool:
        return cost <= bound + 1e-9 * max(1.0, abs(bound))

    if graph.mean_degree() > DENSE_DEGREE:
        alpha = None
        if alpha_on() and chained_on() and not proven(best_cost):  # ROUTEC_CHAINED_LK=0: the search before both
            now = time.perf_counter()
            alpha = graph.alpha_candidates(ALPHA_CANDIDATES, best_cost, now + ALPHA_SHARE * max(0.0, deadline - now))
            notes["alpha_s"] = round(time.perf_counter() - now, 3)
        graph = alpha if alpha is not None else graph.candidates(CANDIDATES)
        notes["candidates"] = "alpha-nearest" if alpha is not None else "cheapest"
        notes["candidate_edges"] = sum(map(len, graph.neighbours)) // 2

    def report(t: list[int], cost: float) -> None:
        if on_improve is not None:
            on_improve(view.order(t))

    if graph.lists is not None and not proven(best_cost) and chained_on():
        now = time.perf_counter()
        chained = chained_lk(graph, tour, deadline, seed=seed, stop=stop, on_improve=report)
        tour, best_cost = chained.tour, chained.cost
        notes.update(kicks=chained.kicks, kicks_kept=chained.kept, chained_lk_s=round(time.perf_counter() - now, 3))
    elif not proven(best_cost):
        now = time.perf_counter()
        local_deadline = min(deadline, now + LOCAL_SHARE * (deadline - now))
        result = improve_tour(graph, tour, local_deadline, stop=stop, on_improve=report)
        tour, best_cost = result.tour, result.cost
        notes.update(local_moves=result.moves, local_s=round(time.perf_counter() - now, 3))
    if not proven(best_cost) and time.perf_counter() < deadline and not stopped():
        result = improve_windows(graph, tour, deadline, seed=seed, stop=stop, on_improve=report)
        tour, best_cost = result.tour, result.cost
        notes.update(windows=result.windows, window_gains=result.gains, window_size=result.window)
    if proven(best_cost):
        reason = "proven optimal (lower bound)"
    elif stopped():
        reason = "interrupted"
    else:
        reason = "time limit"
    return LargeSearch(view.order(tour), reason, notes)

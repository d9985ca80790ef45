"""The best verified route of a MIP solve, so that a time-out or Ctrl-C always has one to report.

The solve loops offer it every candidate they meet: the warm start, the constructed first route,
each integer solution (its subtours patched into one tour, then improved locally). Only a
candidate the evaluator accepts (``Instance.is_feasible``) and that is cheaper (``Instance.cost``)
replaces the incumbent; its model values are the next MIP start.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from functools import cached_property

import numpy as np
from routec.compiler.instance import COST_ATOL, COST_RTOL

from . import heuristic as heur
from .model import Formulation, cycles, route_values, tour_order

#: Longest local search spent on one patched integer solution, in seconds.
IMPROVE_SECONDS = 0.5
#: From this many nodes on, the first route comes from the large search (backends/search/large.py).
LARGE_NODES = 400
#: Seconds of chained LK on the first route: this times (n / 100)², at most ``KICK_MAX`` —
#: negligible on the tiny instances of the tests, 2 s at 200 nodes (half of it measured no faster).
KICK_SCALE = 0.5
KICK_MAX = 3.0
#: Only graphs with more arcs per node than this get those seconds.
KICK_MIN_ARCS_PER_NODE = 20


def kick_seconds(n: int, arcs: int | None = None) -> float:
    """The chained-LK budget of a first route on ``n`` nodes (below ``LARGE_NODES``).

    Why only dense graphs: a near-optimal cutoff pays through reduced-cost fixing, which removes
    columns of complete TSPLIB graphs by the thousand; a sparse inspection graph (paper parts: 2–3
    edges per node) is proven in a fraction of a second without it, and the seconds were pure delay
    (aircraft151: 0.21 s → 1.28 s).
    """
    if arcs is not None and arcs <= KICK_MIN_ARCS_PER_NODE * max(n, 1):
        return 0.0
    return min(KICK_MAX, KICK_SCALE * (n / 100) ** 2)


class Incumbent:
    """The cheapest route offered so far; ``on_better(order)`` is told each time it improves."""

    def __init__(self, f: Formulation, on_better: Callable[[list[int]], None] | None = None):
        self.form = f
        self.on_better = on_better
        self.order: list[int] | None = None
        self.cost = float("inf")
        self.offers = 0
        self.improvements = 0
        self._values: tuple[list[int], np.ndarray | None] | None = None

    @cached_property
    def graph(self) -> heur.ModelGraph:
        return heur.ModelGraph.of(self.form)

    def offer(self, order: list[int] | None) -> bool:
        """Keep ``order`` if the evaluator accepts it and it is cheaper; True when it was kept."""
        if order is None:
            return False
        self.offers += 1
        inst = self.form.instance
        order = [int(v) for v in order]
        if not inst.is_feasible(order):
            return False
        cost = inst.cost(order)
        if cost >= self.cost:
            return False
        self.order, self.cost = order, cost
        self.improvements += 1
        if self.on_better is not None:
            self.on_better(list(order))
        return True

    def offer_walk(self, walk: list[int] | None) -> bool:
        """Offer a cycle of the model graph (depot included) as a route."""
        if walk is None or len(walk) != self.form.num_nodes:
            return False
        return self.offer(tour_order(self.form, [walk]))

    def offer_solution(self, x: np.ndarray, deadline: float | None = None) -> bool:
        """Offer an integer solution: its one tour, or its subtours patched together; improved locally."""
        try:
            tours = cycles(self.form, np.rint(np.asarray(x, float)))
        except ValueError:  # not integral on the degree rows: nothing to read
            return False
        walk = tours[0] if len(tours) == 1 else heur.patch(self.graph, tours)
        if walk is None:
            return False
        return self.offer_walk(self.improved(walk, deadline))

    def improved(self, walk: list[int], deadline: float | None) -> list[int]:
        until = time.perf_counter() + IMPROVE_SECONDS
        return heur.improve(self.graph, walk, until if deadline is None else min(until, deadline))

    def construct(self, search_until: float, improve_until: float | None = None) -> bool:
        """Offer a constructed first route: path search until ``search_until``, then local search.

        From ``LARGE_NODES`` nodes on, undirected problems use the large search instead (a patched
        2-matching or Pósa construction, then windows or chained LK; search/large.py) until ``improve_until``: the depth-first
        path search rarely finds a route there, and a good incumbent is the MIP's cutoff.
        """
        inst = self.form.instance
        if inst.n >= LARGE_NODES:
            from routec.compiler.interrupt import stop_requested

            from ..search.graph import cycle_view
            from ..search.large import search_route

            view = cycle_view(inst)
            if view is not None:
                until = improve_until if improve_until is not None else search_until
                found = search_route(inst, until, stop=stop_requested, view=view, on_improve=self.offer)
                if found.order is not None:
                    self.offer(found.order)
                    return True
            elif self._directed_first_route(search_until, improve_until):
                return True
        walk = heur.initial_walk(self.form, search_until)
        if walk is None:
            return False
        kept = self.offer_walk(self.improved(walk, improve_until))
        if self.order is not None:
            until = time.perf_counter() + kick_seconds(inst.n, len(inst.costs))
            self.kicked(until if improve_until is None else min(until, improve_until))
        return kept

    def _directed_first_route(self, search_until: float, improve_until: float | None) -> bool:
        """A large directed instance's first route: a cycle of its two-way arcs (search/directed.py),
        improved by chained Or-3opt on its arcs; both until ``improve_until`` (as the undirected
        large search above).

        Why: the depth-first path search found no route in 20 s on a 1,000-viewpoint panel whose
        arcs cost 30 % more one way, so the MIP reported nothing at its limit.
        """
        from routec.compiler.interrupt import stop_requested

        from ..search.directed import arc_costs, bidirectional_route, chained_or3opt

        inst = self.form.instance
        order, _ = bidirectional_route(inst, improve_until if improve_until is not None else search_until, seed=0,
                                       stop=stop_requested)
        if order is None or not self.offer(order):
            return False
        if improve_until is not None and time.perf_counter() < improve_until:
            costs = arc_costs(inst.n, inst.tails, inst.heads, inst.costs)
            found = chained_or3opt(costs, order, improve_until, stop=stop_requested,
                                   on_improve=lambda t, _cost: self.offer(inst.canonical(t)))
            self.offer(inst.canonical(found.tour))
        return True

    def polish(self, deadline: float) -> bool:
        """Improve the incumbent with the large search (search/large.py: windows on sparse graphs,
        chained LK on dense ones) from it until ``deadline``; undirected views only. True when it got cheaper."""
        from routec.compiler.interrupt import stop_requested

        from ..search.large import search_route

        def run(view) -> None:
            search_route(self.form.instance, deadline, stop=stop_requested, view=view, on_improve=self.offer,
                         initial=self.order)

        return self._improve_with(run, deadline)

    def kicked(self, deadline: float) -> bool:
        """Improve the incumbent by chained Lin–Kernighan (search/lk.py) on candidate lists to ``deadline``.

        Why: the incumbent's cost is the cutoff of reduced-cost fixing and every round's MIP start.
        2-opt / Or-opt alone stop 1.5–7 % above the optimum on TSPLIB kroA150–d198; with kicks they
        reached 0–0.5 % in 2 s, and chained LK reaches kroA200's optimum in 0.1–1.3 s and rat195 within
        0.2 % (bench/RESULTS.md, "Chained LK for the MIP's first route"). Undirected views only.
        """
        from routec.compiler.interrupt import stop_requested

        from ..search.large import CANDIDATES
        from ..search.lk import chained_lk

        def run(view) -> None:
            start = view.tour(self.order)
            if view.graph.is_cycle(start):
                chained_lk(view.graph.candidates(CANDIDATES), start, deadline, stop=stop_requested,
                           on_improve=lambda tour, _cost: self.offer(view.order(tour)))

        return self._improve_with(run, deadline)

    def _improve_with(self, run: Callable, deadline: float) -> bool:
        """``run(view)`` a search from the incumbent on the instance's undirected view (none: nothing
        to do) before ``deadline``; True when it offered a cheaper route."""
        from ..search.graph import cycle_view

        view = cycle_view(self.form.instance)
        if view is None or self.order is None or time.perf_counter() >= deadline:
            return False
        before = self.cost
        run(view)
        return self.cost < before

    def values(self) -> np.ndarray | None:
        """Route-variable values of the incumbent (a MIP start), or None without one."""
        if self.order is None:
            return None
        if self._values is None or self._values[0] is not self.order:  # built once per route
            values = route_values(self.form, self.order)
            if values is not None:
                values.flags.writeable = False  # shared by every caller
            self._values = (self.order, values)
        return self._values[1]

    def proven_by(self, bound: float | None) -> bool:
        """True when ``bound`` (a proven lower bound) meets the incumbent's cost: it is optimal."""
        if bound is None or self.order is None or not np.isfinite(bound):
            return False
        return bool(bound >= self.cost - (COST_ATOL + COST_RTOL * abs(self.cost)))

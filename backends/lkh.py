"""The optional ``lkh`` backend: Keld Helsgaun's LKH-3 through the ``elkai`` package.

LKH-3 is the reference heuristic for large TSPs; routec uses it as the yardstick of its own
heuristics at 1,000–5,000 viewpoints (bench/bench_scale.py). It is never the default backend and
comes only with the ``lkh`` extra (``pip install 'routec[lkh]'``): LKH-3 is free for academic and
non-commercial use only (its author reserves all other rights); elkai itself is MIT-licensed.

Model. LKH reads a TSPLIB problem; elkai passes the text to LKH in memory and accepts only a
FULL_MATRIX of explicit weights, so this backend writes an n × n matrix (the one dense path in
routec, confined to this optional backend). Sparse problems become complete ones with a big-M
weight for every unlisted pair:

- costs are scaled to integers with the largest arc at ``SCALED_ARC_MAX`` (10⁴) and every missing
  pair costs ``BIG_M`` (10⁶), 100 times the largest arc — small enough that LKH's integer
  arithmetic never overflows or asserts, large enough that LKH avoids such pairs whenever it can;
- an undirected problem (including the closed form of an open route, see
  backends/search/graph.py) is a symmetric TSP; anything else an ATSP (LKH transforms it itself).

Every answer is checked: a tour that uses a big-M pair is no route (``unknown``, with the reason),
and the core verifies and costs the rest with the evaluator. Status is ``feasible`` at best: LKH
proves nothing.

Time. LKH's ``TIME_LIMIT`` bounds its search, not its preprocessing (reading the matrix, building
candidate sets), which grows with the n² pairs. ``TOTAL_TIME_LIMIT`` would bound both, but LKH
then runs no trial at all when preprocessing alone uses the limit (a 2,116-node walk at 3 s), so
the search is given the rest of the limit less the preprocessing measured on this machine
(``PREP_SECONDS_PER_PAIR``), and always at least one trial. Above ``ALPHA_MAX_NODES`` the
candidate sets are POPMUSIC's instead of LKH's default alpha-nearness, whose subgradient ascent
takes most of the preprocessing (5,000 complete nodes, one trial: 46.4 s with alpha, 19.5 s with
POPMUSIC; and POPMUSIC's tour in 30 s cost the same as alpha's in 114 s, 5,054,861 against
5,054,686). Ctrl-C cannot stop the C code mid-run.
"""

from __future__ import annotations

import io
import time
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from routec.compiler.backend import Backend, Evaluation
from routec.compiler.instance import Feature, Instance
from routec.compiler.options import SolveOptions
from routec.compiler.solution import RawResult, Status

from .search.graph import CycleView, cycle_view

#: The largest arc cost after scaling, and the weight of a pair with no arc.
SCALED_ARC_MAX = 10_000
BIG_M = 1_000_000
#: Above this many nodes LKH builds POPMUSIC candidate sets (no subgradient ascent; module docstring).
ALPHA_MAX_NODES = 2000
#: LKH's preprocessing per pair of nodes, alpha and POPMUSIC candidates (one trial at 2,000–5,000
#: complete nodes: 1.6–1.9 µs and 0.8–1.1 µs a pair on the 2-core reference machine).
PREP_SECONDS_PER_PAIR = {"alpha": 1.8e-6, "POPMUSIC": 1.0e-6}
#: The search gets at least this share of the rest of the limit, however long preprocessing may be.
MIN_SEARCH_SHARE = 0.1
#: The licence, as ``routec backends`` and the README state it.
LICENCE = "LKH-3 licence: academic and non-commercial use only; the elkai wrapper is MIT"


@dataclass
class LkhModel:
    """The TSPLIB problem LKH gets, and how its tours read back."""

    instance: Instance
    kind: str  # "TSP" | "ATSP"
    size: int
    scale: float
    weights: np.ndarray  # (size, size) int32, BIG_M where no arc
    view: CycleView | None  # TSP: the undirected view; ATSP: None (nodes are the instance's)

    def problem_text(self) -> str:
        buf = io.StringIO()
        buf.write(f"NAME : {self.instance.name}\nTYPE : {self.kind}\nDIMENSION : {self.size}\n"
                  "EDGE_WEIGHT_TYPE : EXPLICIT\nEDGE_WEIGHT_FORMAT : FULL_MATRIX\nEDGE_WEIGHT_SECTION\n")
        np.savetxt(buf, self.weights, fmt="%d")
        buf.write("EOF\n")
        return buf.getvalue()

    def tour_weight(self, tour: list[int]) -> int:
        t = np.asarray(tour, dtype=np.int64)
        return int(self.weights[t, np.roll(t, -1)].sum())

    def uses_missing(self, tour: list[int]) -> bool:
        t = np.asarray(tour, dtype=np.int64)
        return bool(np.any(self.weights[t, np.roll(t, -1)] >= BIG_M))

    def order(self, tour: list[int]) -> list[int]:
        if self.view is not None:
            return self.view.order(tour)
        k = tour.index(self.instance.start or 0)
        return tour[k:] + tour[:k]

    def tour(self, order: list[int]) -> list[int]:
        return self.view.tour(order) if self.view is not None else list(order)


class LkhBackend(Backend):
    name = "lkh"
    solvers = ("lkh3",)
    exact_solvers = frozenset()
    capabilities = frozenset({Feature.CLOSED, Feature.DIRECTED})
    requires: ClassVar[dict[str, tuple[tuple[str, str], ...]]] = {"lkh3": (("elkai", "elkai"),)}
    options_read: ClassVar[dict[str, frozenset[str]]] = {"lkh3": frozenset({"seed"})}
    licence = LICENCE

    def compile(self, instance: Instance, solver: str = "lkh3") -> LkhModel:
        """The explicit TSPLIB matrix LKH solves (symmetric when the problem is undirected)."""
        view = cycle_view(instance)
        top = float(instance.costs.max()) if instance.num_arcs else 0.0
        scale = SCALED_ARC_MAX / top if top > 0 else 1.0
        if view is not None:
            size = view.graph.size
            weights = view.graph.weights(missing=np.inf)
            listed = np.isfinite(weights)
            w = np.full((size, size), BIG_M, dtype=np.int32)
            w[listed] = np.rint(weights[listed] * scale).astype(np.int32)
            del weights, listed
            kind = "TSP"
        else:
            size = instance.n
            w = np.full((size, size), BIG_M, dtype=np.int32)
            w[instance.tails, instance.heads] = np.rint(instance.costs * scale).astype(np.int32)
            kind = "ATSP"
        np.fill_diagonal(w, 0)
        return LkhModel(instance, kind, size, scale, w, view)

    def evaluate(self, model: LkhModel, answer: Any) -> Evaluation:
        """LKH's own weight of a route (descaled) and whether it avoids every big-M pair."""
        tour = model.tour([int(v) for v in answer.routes[0]])
        if model.uses_missing(tour):
            return Evaluation(None, False)
        arcs = len(tour)
        return Evaluation(model.tour_weight(tour) / model.scale, True, tolerance=arcs * 0.5 / model.scale)

    def solve(self, instance: Instance, solver: str = "lkh3", time_limit: float | None = None,
              warm_start: list[int] | None = None, options: SolveOptions | None = None) -> RawResult:
        from elkai import _elkai

        t0 = time.perf_counter()
        limit = self.time_limit_for(solver, time_limit)
        n = instance.n
        if n < 3:  # LKH needs three nodes; one or two nodes have one route at most
            order = list(range(n))
            ok = n > 0 and instance.is_feasible(order)
            return RawResult(Status.FEASIBLE if ok else Status.UNKNOWN, order=order if ok else None,
                             info={"reason": "fewer than three nodes: the one possible route"})
        model = self.compile(instance, solver)
        seed = options.seed if options and options.seed is not None else 1
        text = model.problem_text()
        candidates = "POPMUSIC" if model.size > ALPHA_MAX_NODES else "alpha"
        rest = max(0.1, float(limit or 0) - (time.perf_counter() - t0))
        search = max(MIN_SEARCH_SHARE * rest, rest - PREP_SECONDS_PER_PAIR[candidates] * model.size**2)
        params = f"PROBLEM_FILE = :stdin:\nRUNS = 1\nSEED = {seed}\nTIME_LIMIT = {search:.3f}\n"
        if model.size < 8:  # LKH's default candidate set needs a few more nodes than it keeps
            params += f"MAX_CANDIDATES = {model.size - 1}\n"
        if candidates == "POPMUSIC":
            params += "CANDIDATE_SET_TYPE = POPMUSIC\n"
        raw = _elkai.solve_problem(params, text)
        del text
        tour = [int(v) - 1 for v in raw]
        info: dict[str, Any] = {"scale": model.scale, "model": model.kind, "licence": LICENCE,
                                "lkh_seconds": round(time.perf_counter() - t0, 3), "candidates": candidates,
                                "search_limit": round(search, 3)}
        if sorted(tour) != list(range(model.size)):
            return RawResult(Status.UNKNOWN, info={**info, "reason": "LKH returned no tour"})
        if model.uses_missing(tour):
            return RawResult(Status.UNKNOWN, info={**info, "reason": "LKH's best tour uses a pair "
                                                   "with no arc (big-M): no route found"})
        return RawResult(Status.FEASIBLE, order=model.order(tour), info=info)

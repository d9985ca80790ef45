"""The exact MIP backend: ``mip:highs`` (default) and ``mip:gurobi``, both proving optimality.

Model (backends/mip/model.py): binaries over the listed edges only — undirected edge variables
with degree 2 for symmetric instances, arc variables with in = out = 1 otherwise; closed tours
only (the core hands open routes and fixed ends over as tours through its dummy nodes). Subtours are removed by DFJ cuts added lazily:

- HiGHS has no lazy-constraint callback, so ``mip:highs`` first cuts the LP relaxation until it
  violates no DFJ cut and no blossom it finds (undirected models, combs.py), then solves the MIP,
  cuts every subtour of the integer points met, and re-solves until the optimum is one tour (the
  last solve's optimum is then the route's optimum, since every cut is valid for every route).
  Slack root cuts wait in a pool between rounds (cutpool.py); the incumbent fixes columns by
  reduced cost after every LP.
- ``mip:gurobi`` runs one branch-and-cut with a lazy-constraint callback on each incumbent.

Why the solve loops use highspy / gurobipy and not Pyomo: the loops need things that are direct
there and roundabout through Pyomo — switching HiGHS between the LP relaxation (root cuts from a
Stoer–Wagner separation) and the MIP, adding sparse cut rows between solves, and gurobipy's
lazy-constraint callback (not reachable through Pyomo's appsi interface). Measured on the five
paper-scale instances, Pyomo + appsi would add 0.02–0.2 s of translation per instance and
0.03–0.14 s per solve on top of the same HiGHS run — small, but for no gain. ``compile`` still
returns a Pyomo ConcreteModel — the complete single-commodity flow model that ``export`` writes
as .lp / .mps for any MIP solver — built from the same arrays as the solve loops.

Always a route to report (backends/mip_incumbent.py): before the MIP, a first route is built
(the sparse-graph path search, then 2-opt / Or-opt); during it, every integer solution's subtours
are patched into a route and improved. The best verified one is the MIP start of each solve, is
kept in ``self.incumbent`` (what the core reports after a second Ctrl-C), and is returned as
FEASIBLE, with the best bound, when time runs out or Ctrl-C stops the solve (HiGHS interrupt
callbacks, Gurobi ``terminate``). "optimal" still means proven: the MIP's optimum is one tour,
or a bound reaches the incumbent's cost.

Gaps are 0 (absolute and relative); ``time_limit`` covers the first route, every re-solve and
every cut search; ``warm_start`` is offered as a MIP start (an infeasible one is ignored);
``bound`` is the solver's proven lower bound. Gurobi without a licence file runs on
gurobipy's bundled licence (2,000 variables and 2,000 constraints; lazy cuts do not count):
larger models are refused up front, and error 10010 is reported the same way if a found licence
turns out limited too.
"""

from __future__ import annotations

import math
import time
from typing import Any, ClassVar

from routec.compiler.backend import Backend, Evaluation
from routec.compiler.instance import Feature, Instance
from routec.compiler.solution import RawResult, Status

from . import model as mip_model
from .incumbent import LARGE_NODES, Incumbent, kick_seconds
from .precedence import build_precedence, has_positions, offer_first_route
from .solvers import GUROBI_SIZE_LIMIT, licence_file, too_large_message

#: Seconds for the first route's path search and for improving it (capped by the time limit).
CONSTRUCT_SECONDS = 0.1
IMPROVE_SECONDS = 1.0

#: What the native groups model (groups.py) encodes: selection variables, its own depot for open routes.
GROUPS_FEATURES = frozenset({Feature.GROUPS, Feature.CLOSED, Feature.OPEN, Feature.FIXED_START,
                             Feature.FIXED_END, Feature.DIRECTED})

#: The LP of every pair of a complete 2,000-node instance (2 M columns) took 3.9 GB and overran a 30 s
#: limit by 10 s, with no bound worth having; a sparse core with pricing would be the way past this.
MAX_ROUTE_COLUMNS = 1_000_000
#: The largest complete instance under that limit (n (n - 1) / 2 edges), for the refusal's message.
COMPLETE_NODES_AT_MOST = (1 + math.isqrt(1 + 8 * MAX_ROUTE_COLUMNS)) // 2

STATUS = {"optimal": Status.OPTIMAL, "feasible": Status.FEASIBLE, "infeasible": Status.INFEASIBLE,
          "unknown": Status.UNKNOWN}


class MipBackend(Backend):
    name = "mip"
    solvers = ("highs", "gurobi")
    exact_solvers = frozenset({"highs", "gurobi"})
    # Tours: closed (open routes arrive through the core's dummy node), symmetric or directed.
    # Walks: natively on symmetric instances, open or closed (walk.py); directed walks by the closure.
    # PRECEDENCE is encoded (TOUR_FEATURES) but not listed here: the conformance suite's refusal
    # check needs a refused walk or groups problem with rules to name a feature missing from this set.
    capabilities = frozenset({Feature.GROUPS, Feature.CLOSED, Feature.DIRECTED, Feature.REVISIT, Feature.OPEN,
                              Feature.FIXED_START, Feature.FIXED_END, Feature.ROBOTS, Feature.MAKESPAN,
                              Feature.PRECEDENCE})
    # Several robots: makespan natively (makespan.py, a max variable); total by the core's depot copies.
    MAKESPAN_FEATURES = frozenset({Feature.ROBOTS, Feature.MAKESPAN, Feature.OPEN, Feature.CLOSED, Feature.DIRECTED})
    WALK_FEATURES = frozenset({Feature.REVISIT, Feature.OPEN, Feature.CLOSED, Feature.FIXED_START,
                               Feature.FIXED_END})
    # Precedence: position potentials on the arc formulation (precedence.py).
    TOUR_FEATURES = frozenset({Feature.CLOSED, Feature.DIRECTED, Feature.PRECEDENCE})

    def solver_encodes(self, features: frozenset[Feature], solver: str) -> bool:
        # Gurobi has no groups or walk model: Noon–Bean and the shortest-path closure bring both to
        # the tour model it solves (highs keeps the native groups.py and walk.py models).
        if solver == "gurobi" and features & {Feature.GROUPS, Feature.REVISIT}:
            return False
        return self.encodes(features)

    def encodes(self, features: frozenset[Feature]) -> bool:
        if Feature.ROBOTS in features:  # total: one tour through depot copies (compiler/reductions/robots.py)
            return Feature.MAKESPAN in features and features <= self.MAKESPAN_FEATURES
        if Feature.GROUPS in features:  # the groups model (groups.py): tours and open routes, no walks
            return features <= GROUPS_FEATURES
        if Feature.REVISIT in features:
            return features <= self.WALK_FEATURES
        return features <= self.TOUR_FEATURES
    requires: ClassVar[dict[str, tuple[tuple[str, str], ...]]] = {"highs": (("highspy", "highspy"),), "gurobi": (("gurobipy", "gurobipy"),)}
    export_suffixes = (".lp", ".mps")
    # --seed: HiGHS random_seed / Gurobi Seed (the first-route search is deterministic).
    options_read: ClassVar[dict[str, frozenset[str]]] = {"highs": frozenset({"seed"}), "gurobi": frozenset({"seed"})}

    def refusal(self, instance: Instance, solver: str) -> str | None:
        why = super().refusal(instance, solver)
        if why:
            return why
        columns = instance.num_arcs // (2 if instance.symmetric else 1)
        if columns > MAX_ROUTE_COLUMNS:
            return (f"its model would hold {columns:,} route columns, one per "
                    f"{'edge' if instance.symmetric else 'arc'} (at most {MAX_ROUTE_COLUMNS:,}: a complete "
                    f"instance of about {COMPLETE_NODES_AT_MOST:,} nodes); use --backend ortools or lkh")
        if solver != "gurobi" or licence_file() is not None:
            return None
        variables, constraints = mip_model.model_size(instance)
        if max(variables, constraints) > GUROBI_SIZE_LIMIT:
            return too_large_message(variables, constraints)
        return None

    def compile(self, instance: Instance, solver: str = "highs") -> Any:
        """The complete model (flow subtour elimination) as a Pyomo ConcreteModel, for any solver.

        Walks: the sparse walk model (edge multiplicities; connectivity cuts are lazy), walk.py.
        Groups: the selection model (groups.py), its cuts separated during the solve.
        """
        if instance.robots > 1:
            from .makespan import build_makespan

            return build_makespan(instance)
        if instance.groups:
            from .groups import GroupsModel

            return GroupsModel(instance)
        if instance.revisit:
            from .walk import build_walk

            return build_walk(instance)
        from .export import pyomo_model

        if instance.precedence:  # the positions also eliminate subtours: a complete model
            return pyomo_model(build_precedence(instance))
        return pyomo_model(mip_model.build(instance, "flow"))

    def conformance_models(self, instance: Instance, solver: str) -> list[Any]:
        """The Pyomo flow model users get, and the DFJ and MTZ formulations (DFJ is the one solved)."""
        if instance.groups or instance.robots > 1:
            return [self.compile(instance, solver)]
        if instance.revisit:
            return [self.compile(instance, solver)]
        if instance.precedence:
            return [self.compile(instance, solver), build_precedence(instance)]
        return [self.compile(instance, solver), mip_model.build(instance, "dfj"), mip_model.build(instance, "mtz")]

    def evaluate(self, model: Any, answer) -> Evaluation:
        from .evaluate import evaluate_formulation, evaluate_pyomo
        from .walk import WalkModel, evaluate_walk

        if isinstance(model, WalkModel):
            return evaluate_walk(model, answer)
        from .makespan import MakespanModel, evaluate_makespan

        if isinstance(model, MakespanModel):
            return evaluate_makespan(model, answer)
        from .groups import GroupsModel

        if isinstance(model, GroupsModel):
            return Evaluation(*model.evaluate(answer))
        order = list(answer.routes[0])
        if has_positions(model) or has_positions(getattr(model, "_routec_formulation", None)):
            from .precedence import evaluate_precedence, evaluate_precedence_pyomo

            return (evaluate_precedence if isinstance(model, mip_model.Formulation) else evaluate_precedence_pyomo)(model, order)
        if isinstance(model, mip_model.Formulation):
            return evaluate_formulation(model, order)
        return evaluate_pyomo(model, order)

    def export(self, instance: Instance, path: str) -> dict[str, int]:
        """Write the complete flow model to ``path`` (.lp or .mps); return its size figures."""
        if instance.groups:
            from routec.compiler.errors import BackendUnavailable

            raise BackendUnavailable("mip writes no model file for groups yet: its cuts are separated during the solve")
        from .export import write_model

        if instance.robots > 1:  # the makespan model (the total objective arrives as one tour)
            from .makespan import build_makespan

            return write_model(build_makespan(instance), path)
        if instance.revisit:
            from .walk import build_walk, with_flow

            return write_model(with_flow(build_walk(instance)).form, path)
        return write_model(build_precedence(instance) if instance.precedence else mip_model.build(instance, "flow"), path)

    def solve(self, instance, solver="highs", time_limit=None, warm_start=None, options=None) -> RawResult:
        t0 = time.perf_counter()
        self.incumbent = None
        if instance.robots > 1:
            return self._solve_makespan(instance, time_limit, options)
        if instance.groups:
            return self._solve_groups(instance, time_limit)
        if instance.revisit:
            return self._solve_walk(instance, time_limit)
        if instance.n == 0:
            return RawResult(Status.INFEASIBLE, bound=float("inf"))
        if instance.n == 1:
            return RawResult(Status.OPTIMAL, order=[0], bound=0.0, info={"reason": "one node"})
        form = build_precedence(instance) if instance.precedence else mip_model.build(instance, "dfj")
        if form.num_route == 0:  # two or more nodes and no arc between them
            return RawResult(Status.INFEASIBLE, bound=float("inf"), info={"reason": "no arcs"})
        best = Incumbent(form, on_better=self._record)
        if warm_start is not None:
            best.offer(warm_start)  # an infeasible warm start is ignored
        if instance.precedence:
            offer_first_route(instance, best)
        search, improve = self._construction_budget(time_limit, instance.n, len(instance.costs))
        now = time.perf_counter()
        best.construct(search_until=now + search, improve_until=now + improve)
        from .solvers import solve_gurobi, solve_highs

        run = solve_gurobi if solver == "gurobi" else solve_highs
        remaining = None if time_limit is None else max(0.0, time_limit - (time.perf_counter() - t0))
        seed = options.seed if options is not None else None
        out = run(form, time_limit=remaining, incumbent=best, seed=seed)
        status, order, bound = STATUS[out.kind], out.order, out.bound
        if status is Status.INFEASIBLE and best.order is not None:  # a verified route beats the claim
            status, order, bound = Status.FEASIBLE, best.order, None
            out.info["reason"] = "the solver claimed infeasible, but a verified route exists"
        return RawResult(status, order=order if status.has_route else None, bound=bound, info=out.info)

    def _solve_walk(self, instance: Instance, time_limit: float | None) -> RawResult:
        from routec.compiler.interrupt import stop_requested
        from routec.compiler.plan import Plan

        from .walk import build_walk, solve_walk

        model = build_walk(instance)
        kind, walk, bound, info = solve_walk(model, time_limit, stop_requested)
        info = {**info, "model": "walk (edge multiplicities)", "columns": model.form.num_cols,
                "rows": model.form.num_rows}
        status = STATUS[kind]
        plan = Plan.of_walk(walk) if walk is not None else None
        return RawResult(status, plan=plan, bound=bound, info=info)

    def _solve_makespan(self, instance: Instance, time_limit: float | None, options) -> RawResult:
        """Makespan of several robots: a first plan (the total objective's route search), then the MIP."""
        from dataclasses import replace

        from routec.compiler.plan import Plan
        from routec.compiler.reductions.robots import RobotsToTour

        from .makespan import solve_makespan

        t0 = time.perf_counter()
        reduction = RobotsToTour()
        tour, state = reduction.apply(replace(instance, objective="total"))
        first = Incumbent(mip_model.build(tour, "dfj"))
        search, improve = self._construction_budget(time_limit, tour.n, len(tour.costs))
        now = time.perf_counter()
        first.construct(search_until=now + search, improve_until=now + improve)
        start = None if first.order is None else reduction.invert(Plan.of_route(first.order), state)
        if start is not None and instance.violations(start):
            start = None
        if start is not None and instance.robots < instance.n - 1:  # balanced: a tight U and MIP start
            from ..search.minmax import balance

            budget = instance.n / 50 if time_limit is None else min(instance.n / 50, 0.2 * time_limit)
            balanced, _ = balance(instance, start, time.perf_counter() + budget)
            if not instance.violations(balanced) and instance.cost(balanced) < instance.cost(start):
                start = balanced
        remaining = None if time_limit is None else max(0.0, time_limit - (time.perf_counter() - t0))
        seed = options.seed if options is not None else None
        kind, plan, bound, info = solve_makespan(instance, start, remaining, seed)
        return RawResult(STATUS[kind], plan=plan, bound=bound, info=info)

    def _solve_groups(self, instance: Instance, time_limit: float | None) -> RawResult:
        from .groups import solve_groups_highs

        out = solve_groups_highs(instance, time_limit)
        status = STATUS[out.kind]
        return RawResult(status, order=out.order if status.has_route else None, bound=out.bound, info=out.info)

    def _record(self, order: list[int]) -> None:
        """Every better verified route, for the core to report after a second Ctrl-C."""
        self.incumbent = order

    @staticmethod
    def _construction_budget(time_limit: float | None, n: int = 0, arcs: int | None = None) -> tuple[float, float]:
        """Seconds for the first route's path search and for its local search.

        Small next to the MIP: on complete graphs the search succeeds in milliseconds; on sparse
        ones it may fail, and then the patched integer solutions of the first MIP round serve.
        From ``LARGE_NODES`` on, the large search (backends/search/large.py) builds the incumbent
        — MIP start and fallback — and gets n / 250 seconds (2–15), at most a quarter of the limit
        (on sparse graphs no reduced cost is near the gap, so a better start fixes nothing; the
        patched integer points of the MIP rounds soon beat it, and the rounds need the time);
        below it, the local search is followed by ``kick_seconds(n, arcs)`` of chained LK (incumbent.kicked).
        """
        improve = IMPROVE_SECONDS + kick_seconds(n, arcs) if n < LARGE_NODES else min(15.0, max(2.0, n / 250))
        if time_limit is None:
            return CONSTRUCT_SECONDS, improve
        return min(CONSTRUCT_SECONDS, 0.1 * time_limit), min(improve, (0.2 if n < LARGE_NODES else 0.25) * time_limit)

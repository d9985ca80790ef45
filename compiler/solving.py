"""Run a backend and verify its answer with the evaluator before anyone sees it.

The path of every solve, for every backend:

1. the backend runs here and takes the instance — natively or through a chain of reductions
   (compiler/reductions/) — or the solve is refused (BackendUnavailable: exit 3);
2. an empty problem, or one the static analysis proves has no route, is answered here at once
   (``infeasible``), the same way for every backend;
3. the backend solves the reduced instance; its answer is inverted through the chain and judged
   by the evaluator on the original instance (VerificationError when it contradicts a claim).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from typing import Any

from .errors import BackendUnavailable, VerificationError
from .instance import COST_ATOL, Instance
from .interrupt import interruptible
from .options import SolveOptions
from .plan import Plan
from .registry import get_backend
from .solution import RawResult, Solution, Status

DEFAULT_BACKEND = "mip:highs"
#: Backends whose search starts from a warm start (the others say they did not use it).
WARM_STARTED = frozenset({"mip:highs", "mip:gurobi", "ortools:routing", "nl:leap", "nl:local"})


@dataclass(frozen=True)
class Prepared:
    """A backend ready to run: the solver, the chain of reductions and the instance it gets."""

    backend: Any
    solver: str
    chain: Any  # reductions.chain.Chain
    reduced: Instance
    states: list[Any]
    original: Instance  # the instance as given, before the reductions

    def invert(self, plan: Plan) -> Plan:
        return self.chain.invert(plan, self.states)


def check_runnable(instance: Instance, spec: str, options: SolveOptions | None = None):
    """The backend and solver for ``spec``, or BackendUnavailable saying why it cannot run here."""
    prep = prepare(instance, spec, options)
    return prep.backend, prep.solver


def _check_backend(instance: Instance, spec: str, options: SolveOptions | None = None):
    """Availability, features (natively or by reduction) and options: BackendUnavailable if not."""
    backend, solver = get_backend(spec)
    reason = backend.available(solver)
    if reason:
        raise BackendUnavailable(f"{backend.name}:{solver} is not available here: {reason}")
    refusal = backend.feature_refusal(instance)
    if refusal:
        raise BackendUnavailable(f"{backend.name}:{solver} refuses this problem: {refusal}")
    unread = backend.unsupported_options(solver, options)
    if unread:
        reads = sorted(backend.options_read.get(solver, ()))
        raise BackendUnavailable(
            f"{backend.name}:{solver} has no use for {', '.join('--' + o for o in sorted(unread))}; "
            f"it reads {', '.join('--' + o for o in reads) or 'no solver options'}")
    return backend, solver


def _chain_for(backend, solver: str, features):
    """The reductions that bring ``features`` to what ``solver``'s model encodes (none: natively)."""
    from .reductions.chain import Chain, find_chain

    def encodes(f):
        return backend.solver_encodes(f, solver)

    if encodes(features):
        return Chain(())
    chain = find_chain(features, encodes)
    if chain is None:  # the family takes it (feature_refusal passed), this solver does not
        raise BackendUnavailable(f"{backend.name}:{solver} refuses this problem: no model of {solver} and no "
                                 f"reduction takes {', '.join(sorted(f.value for f in features))}")
    return chain


def prepare(instance: Instance, spec: str, options: SolveOptions | None = None) -> Prepared:
    """Check ``spec`` can run, choose the reductions and apply them; refuse with the reason."""

    backend, solver = _check_backend(instance, spec, options)
    features = instance.features
    chain = _chain_for(backend, solver, features)
    reduced, states = chain.apply(instance) if instance.n else (instance, [])
    if instance.n and not backend.solver_encodes(reduced.features, solver):  # a wrong symbolic plan: a core bug
        raise VerificationError(f"the reductions {chain.names} left {backend.name} features it does not "
                                f"encode: {sorted(f.value for f in reduced.features - backend.capabilities)}")
    limit = backend.max_nodes(solver)
    if limit is not None and reduced.n > limit:
        extra = f" ({reduced.n - instance.n} added by {', '.join(chain.names)})" if reduced.n > instance.n else ""
        raise BackendUnavailable(f"{backend.name}:{solver} refuses this problem: it takes at most {limit} "
                                 f"nodes; this problem has {reduced.n}{extra}")
    size = backend.refusal(reduced, solver)
    if size:
        raise BackendUnavailable(f"{backend.name}:{solver} refuses this problem: {size}")
    return Prepared(backend, solver, chain, reduced, states, instance)


def solve(
    instance: Instance,
    backend: str = DEFAULT_BACKEND,
    time_limit: float | None = None,
    warm_start: list[int] | Plan | None = None,
    options: SolveOptions | None = None,
    static_check: bool = True,
) -> Solution:
    """Solve with ``backend`` ("name" or "name:solver"); the result's cost is the evaluator's.

    ``static_check=False`` lets the backend itself face a problem the analysis proves has no route
    (the agreement tests use it to check the backends' own proofs).
    """
    if time_limit is not None and not (isinstance(time_limit, (int, float)) and math.isfinite(time_limit)
                                       and time_limit >= 0):
        raise ValueError(f"time_limit must be a finite number of seconds >= 0. Got {time_limit!r}.")
    prep = prepare(instance, backend, options)
    be, solver = prep.backend, prep.solver
    t0 = time.perf_counter()
    verdict = _static_verdict(instance) if static_check or instance.n == 0 else None
    if verdict is not None:
        return verify(instance, verdict, be.name, solver, time.perf_counter() - t0)
    limit = be.time_limit_for(solver, time_limit)
    start = _reduced_warm_start(instance, prep, warm_start)
    with interruptible() as stop:
        try:
            raw = be.solve(prep.reduced, solver, time_limit=limit, warm_start=start, options=options)
        except KeyboardInterrupt:  # a second Ctrl-C: the backend did not get to answer
            raw = _incumbent_result(prep.reduced, be)
    interrupted = stop.stopped
    elapsed = time.perf_counter() - t0
    raw = _inverted(raw, prep)
    info = {**raw.info}
    if interrupted:
        info["interrupted"] = True
    if limit is not None:
        info.setdefault("time_limit", limit)
    if warm_start is not None:  # said, never silently dropped: backends that use one say "used"
        info.setdefault("warm_start", "used" if start is not None and f"{be.name}:{solver}" in WARM_STARTED else
                        "not used by this backend" if start is not None else "not mapped through the reductions")
    if prep.chain.steps:
        info["reductions"] = prep.chain.names
    return verify(instance, replace(raw, info=info), be.name, solver, elapsed)


def _static_verdict(instance: Instance) -> RawResult | None:
    """``infeasible`` at once when the problem is empty or the analysis proves no route exists."""
    from .analysis import analyze

    analysis = analyze(instance)
    if analysis.reasons:
        return RawResult(Status.INFEASIBLE, info={"reason": f"no {analysis.kind} can exist: "
                                                            + "; ".join(analysis.reasons)})
    return None


def _reduced_warm_start(instance: Instance, prep: Prepared, warm_start) -> list[int] | None:
    """A warm start (an order of the original instance) in the reduced instance's terms, when simple."""
    if warm_start is None:
        return None
    plan = warm_start if isinstance(warm_start, Plan) else Plan.of_route(list(warm_start))
    if not prep.chain.steps:
        return list(plan.routes[0]) if plan.robots == 1 and plan.walks is None else None
    from .reductions.open_to_closed import OpenToClosed

    if len(prep.chain.steps) == 1 and isinstance(prep.chain.steps[0], OpenToClosed) and plan.robots == 1:
        # the reduced tour runs from the dummy through the route (and the second dummy, if any)
        extra = list(range(instance.n, prep.reduced.n))
        order = list(plan.routes[0])
        return [extra[0], *order, *extra[1:]]
    return None


def _inverted(raw: RawResult, prep: Prepared) -> RawResult:
    """The backend's answer in terms of the original instance."""
    plan = raw.plan if raw.plan is not None else (Plan.of_route(raw.order) if raw.order is not None else None)
    if not prep.chain.steps:
        return replace(raw, plan=plan, order=None)
    inexact = prep.chain.inexact(prep.states)
    if inexact:
        raw = _without_claims(raw, inexact)
    bound = raw.bound
    if bound is not None and math.isfinite(bound):
        bound = prep.chain.invert_bound(bound, prep.states)
    if plan is None:
        return replace(raw, plan=None, order=None, bound=bound)
    back, faithful = prep.chain.invert_checked(plan, prep.states)
    if not faithful and raw.status is Status.OPTIMAL:
        # every faithful plan is cheaper than every unfaithful one (base.py): an unfaithful proven
        # optimum proves that the problem as written has no plan
        return replace(raw, status=Status.INFEASIBLE, plan=None, order=None, bound=None,
                       info={**raw.info, "reason": "the reduced problem's optimum stands for no route "
                                                   f"({', '.join(prep.chain.names)})"})
    if not faithful and raw.status is Status.FEASIBLE and not prep.original.is_feasible(back):
        # a heuristic's answer of the reduced problem that stands for no route (e.g. a Noon–Bean
        # tour that splits a group): nothing found, not a backend bug
        return replace(raw, status=Status.UNKNOWN, plan=None, order=None, bound=bound,
                       info={**raw.info, "reason": "the backend's best answer of the reduced problem is no route "
                                                   f"of this one ({', '.join(prep.chain.names)})"})
    return replace(raw, plan=back, order=None, bound=bound)


def _without_claims(raw: RawResult, inexact: list[str]) -> RawResult:
    """A backend's answer through a reduction that is not exact (base.py ``inexact``): its route
    stands, its proofs do not — optimal becomes feasible, infeasible unknown, and no bound."""
    why = (f"solved through an inexact reduction ({'; '.join(inexact)}): no optimality, infeasibility "
           "or bound is claimed")
    status = {Status.OPTIMAL: Status.FEASIBLE, Status.INFEASIBLE: Status.UNKNOWN}.get(raw.status, raw.status)
    info = {**raw.info, "inexact": why}
    if status is not raw.status:
        info["reason"] = f"{raw.info.get('reason', raw.status.value)}; {why}"
    return replace(raw, status=status, bound=None, info=info)


def _incumbent_result(instance: Instance, backend) -> RawResult:
    """The best route a backend recorded before it was interrupted, if the evaluator accepts it."""
    order = getattr(backend, "incumbent", None)
    if order is not None and instance.is_feasible(order):
        return RawResult(Status.FEASIBLE, order=list(order), info={"interrupted": True})
    return RawResult(Status.UNKNOWN, info={"interrupted": True})


def verify(instance: Instance, raw: RawResult, backend: str, solver: str, elapsed: float) -> Solution:
    """Turn a backend's claims into a Solution, rejecting any claim the evaluator contradicts."""
    who = f"{backend}:{solver}"
    plan = raw.plan if raw.plan is not None else (Plan.of_route(raw.order) if raw.order is not None else None)
    cost = None
    if raw.status.has_route:
        if plan is None:
            raise VerificationError(f"{who} reported status {raw.status.value} but returned no route")
        try:
            plan = instance.canonical_plan(plan)
        except (TypeError, ValueError) as exc:
            raise VerificationError(f"{who} returned a malformed answer: {exc}") from exc
        problems = instance.violations(plan)
        if problems:
            raise VerificationError(f"{who} returned a route the evaluator rejects: {'; '.join(problems)}")
        cost = instance.cost(plan)
    elif plan is not None:
        raise VerificationError(f"{who} reported status {raw.status.value} together with a route")
    bound = raw.bound
    if bound is not None and not math.isfinite(bound):
        bound = None  # an infeasibility proof carries no bound; strict JSON has no Infinity
    if raw.status is Status.OPTIMAL:
        bound = cost if bound is None else bound
    if bound is not None and cost is not None and bound > cost + COST_ATOL + 1e-9 * abs(cost):
        raise VerificationError(f"{who} claims a lower bound {bound} above its own route's cost {cost}")
    if bound is not None and cost is not None:
        bound = min(bound, cost)  # above it only by the float noise of a reduction's inverse
    return Solution.of_plan(
        instance, plan if raw.status.has_route else None,
        backend=backend, solver=solver, status=raw.status, cost=cost, bound=bound,
        time_s=elapsed, info=dict(raw.info),
    )


def compile_model(instance: Instance, spec: str):
    """The native model ``spec``'s backend builds for ``instance`` (after the core's reductions).

    Only compiling: the solver's own size limit (say ``nl:enumerate``'s 9 nodes) does not apply.
    Returns (model, prepared) so a caller can map answers of the model back with ``prepared.invert``.
    """
    prep = prepare_model(instance, spec)
    return prep.backend.compile(prep.reduced, prep.solver), prep


def export_model(instance: Instance, spec: str, path: str) -> dict[str, int]:
    """Write ``spec``'s native model of ``instance`` to ``path``; its size figures."""
    prep = prepare_model(instance, spec)
    return prep.backend.export(prep.reduced, path)


def prepare_model(instance: Instance, spec: str) -> Prepared:
    """The reductions for ``spec``'s model of ``instance``, applied (no availability or size check)."""
    from .errors import RoutecError

    if instance.n == 0:  # answered here once, for every backend: there is nothing to model
        raise RoutecError(f"{instance.name} has no nodes: there is no model to build")

    backend, solver = get_backend(spec)
    refusal = backend.feature_refusal(instance)
    if refusal:
        raise BackendUnavailable(f"{backend.name} cannot model this problem: {refusal}")
    chain = _chain_for(backend, solver, instance.features)
    reduced, states = chain.apply(instance)
    return Prepared(backend, solver, chain, reduced, states, instance)

"""The dimod CQM backend: the position encoding as a constrained quadratic model.

Model (binary x[i,p] = node i at position p, labelled ``x_i_p``; see ``position_encoding``):

- objective: Σ_{(p,q) consecutive} Σ_{(i,j) listed} c_ij x[i,p] x[j,q] — only listed arcs, so the
  objective has (number of arcs) × (n-1 or n) quadratic terms, not n³;
- ``node_<name>``: Σ_p x[i,p] == 1 and ``pos_<p>``: Σ_i x[i,p] == 1 (one-hot rows and columns);
- ``next_<name>_<p>``: x[i,p] - Σ_{j ∈ succ(i)} x[j,q] <= 0 for each consecutive (p, q): the node
  after i is one of i's successors. With one-hot rows/columns this is exactly "only listed edges".
  It is left out where the one-hot rules already imply it: when every node that can stand at q
  (other than i) is a successor of i — so complete graphs need none, sparse graphs keep them.
- fixed ends (and the anchor of a closed tour at position 0) are constants, not variables (see
  ``position_encoding``); constraints that become constant are dropped when they hold and kept
  (with no variables) when they cannot hold, e.g. a fixed start without successors.

Solvers: ``exact`` (dimod.ExactCQMSolver: every assignment, so proofs of optimum and infeasibility;
tiny models only), ``anneal`` (dwave-samplers simulated annealing on ``dimod.cqm_to_bqm`` with the
Lagrange multiplier of ``penalty_strength``), ``leap`` (LeapHybridCQMSampler, needs credentials).
"""

from __future__ import annotations

import time
from typing import Any, ClassVar

import numpy as np
from routec.compiler.backend import Backend, Evaluation
from routec.compiler.errors import BackendUnavailable, RoutecError
from routec.compiler.instance import Feature, Instance
from routec.compiler.options import SolveOptions
from routec.compiler.solution import RawResult, Status

from . import bqm as bqm_module
from .annealing import AnnealSettings, anneal, annealing_info, remaining
from .position_encoding import PositionEncoding, enumeration_refusal, penalty_strength, write_dimod_file
from .precedence import add_rule_constraints

#: ExactCQMSolver enumerates 2^variables assignments: 16 variables take ~0.2 s here, 20 take ~4 s.
EXACT_MAX_VARIABLES = 16
EXACT_MAX_NODES = 5
DIMOD = (("dimod", "dimod"),)
SAMPLERS = (("dimod", "dimod"), ("dwave.samplers", "dwave-samplers"))
SYSTEM = (("dimod", "dimod"), ("dwave.system", "dwave-system"))


def objective_terms(inst: Instance) -> int:
    """The CQM objective's quadratic terms at most (every arc at every step), known before building it."""
    return inst.num_arcs * (inst.n if inst.closed else max(inst.n - 1, 0))


def size_refusal(inst: Instance, anneal: bool = False) -> str | None:
    """Why the model is too large to build here, or None. The objective is refused above the BQM's
    limit (``MAX_QUADRATIC_TERMS``); ``anneal`` also anneals ``cqm_to_bqm``'s BQM, whose one-hot
    penalties are the BQM backend's own size. Why: a complete 3,000-node instance's objective would
    need 27 G terms (a MemoryError after 25 s), and cqm:anneal on a 1,000-node panel ran for minutes
    past a 10 s limit."""
    limit = bqm_module.MAX_QUADRATIC_TERMS
    terms = objective_terms(inst)
    if terms > limit:
        return (f"the CQM objective of {inst.n} nodes and {inst.num_arcs:,} arcs has up to "
                f"{terms:,} quadratic terms (at most {limit:,}); use --backend ortools or mip")
    bqm_terms = bqm_module.estimated_quadratic_terms(inst) if anneal else 0
    if bqm_terms > limit:
        return (f"the BQM that cqm:anneal anneals (dimod.cqm_to_bqm) would have up to {bqm_terms:,} "
                f"quadratic terms (at most {limit:,}); use --backend ortools or mip")
    return None


def compile_cqm(inst: Instance):
    """(the CQM, its encoding). Built in bulk: the objective from numpy vectors, each constraint from one iterable."""
    import dimod

    why = size_refusal(inst)
    if why:
        raise RoutecError(why)
    enc = PositionEncoding.of(inst)
    labels = enc.labels()
    cqm = dimod.ConstrainedQuadraticModel()
    cqm.add_variables("BINARY", labels)
    obj = enc.pair_terms(inst.tails, inst.heads, inst.costs)
    objective = dimod.BinaryQuadraticModel.from_numpy_vectors(
        obj.linear, (obj.rows, obj.cols, obj.weights), obj.offset, "BINARY", variable_order=labels
    )
    cqm.set_objective(objective)

    if enc.contradiction:
        cqm.add_constraint_from_iterable([], "==", rhs=1, label="fixed_ends")
    for kind, k, ids in enc.one_hot_groups():
        name = inst.names[k] if kind == "node" else str(k)
        cqm.add_constraint_from_iterable(((labels[v], 1) for v in ids.tolist()), "==", rhs=1, label=f"{kind}_{name}")
    _add_successor_constraints(cqm, inst, enc, labels)
    add_rule_constraints(cqm, inst, enc, labels)  # precedence.py: pos(b) - pos(a) >= 1
    return cqm, enc


def _add_successor_constraints(cqm, inst: Instance, enc: PositionEncoding, labels: list[str]) -> None:
    """x[i,p] - Σ_{j ∈ succ(i)} x[j,q] <= 0 for every node i and consecutive (p, q), constants folded."""
    var = enc.var_id
    for i in range(inst.n):
        succ = inst.successors(i)
        is_succ = np.zeros(inst.n, dtype=bool)
        is_succ[succ] = True
        is_succ[i] = True  # i itself cannot be at q too: its own one-hot rule forbids it
        for p, q in enc.position_pairs():
            here = var[i, p]
            if here == -1:  # i is never at p
                continue
            nxt = var[succ, q]
            if np.any(nxt == -2):  # a successor is fixed at q: satisfied whenever i is at p
                continue
            if np.all(is_succ[var[:, q] != -1]):  # whoever stands at q is a successor: implied by pos_q
                continue
            terms = [(labels[v], -1) for v in nxt[nxt >= 0].tolist()]
            rhs = 0
            if here >= 0:
                terms.append((labels[here], 1))
            else:  # i is fixed at p: Σ x[j,q] >= 1
                rhs = -1
            cqm.add_constraint_from_iterable(terms, "<=", rhs=rhs, label=f"next_{inst.names[i]}_{p}")


def cqm_as_bqm(cqm, lagrange: float):
    """``dimod.cqm_to_bqm`` with its slack variables renamed ``slack_0``, ``slack_1``, … in order.

    dimod names slacks with random UUIDs, so two conversions of one CQM would not share an embedding,
    and a CQM file does not keep the constraints' order; converting the constraints in label order
    and numbering the slacks as they appear makes the names the same for the same model.
    """
    import dimod

    def binary(view):  # every variable of the position encoding is binary
        return dimod.BinaryQuadraticModel(view.linear, view.quadratic, view.offset, "BINARY")

    ordered = dimod.ConstrainedQuadraticModel()
    ordered.add_variables("BINARY", list(cqm.variables))
    ordered.set_objective(binary(cqm.objective))
    for label in sorted(cqm.constraints, key=str):
        c = cqm.constraints[label]
        ordered.add_constraint_from_model(binary(c.lhs), c.sense.value, rhs=c.rhs, label=label)
    bqm, _ = dimod.cqm_to_bqm(ordered, lagrange_multiplier=lagrange)
    originals = set(cqm.variables)
    slacks = [v for v in bqm.variables if v not in originals]
    bqm.relabel_variables({v: f"slack_{k}" for k, v in enumerate(slacks)}, inplace=True)
    return bqm


def model_sizes(cqm) -> dict[str, int]:
    """Size figures: variables, constraints, and nonzero linear / quadratic terms (objective + constraints)."""
    obj = cqm.objective
    linear = int(sum(1 for b in obj.linear.values() if b != 0))
    quadratic = int(obj.num_interactions)
    for comp in cqm.constraints.values():
        linear += int(comp.lhs.num_variables)
        quadratic += int(comp.lhs.num_interactions)
    return {
        "variables": int(cqm.num_variables()),
        "constraints": int(cqm.num_constraints()),
        "linear_terms": linear,
        "quadratic_terms": quadratic,
    }


def make_leap_cqm_sampler():
    """The Leap hybrid CQM sampler (network). Tests replace this factory with a local stand-in."""
    from dwave.system import LeapHybridCQMSampler

    return LeapHybridCQMSampler()


def best_route(inst: Instance, enc: PositionEncoding, sampleset) -> tuple[list[int] | None, dict[str, Any]]:
    """The cheapest sample that decodes to a route the evaluator accepts, with counts for ``info``.

    Rows the sampler marks infeasible (``is_feasible`` False) are skipped; the evaluator judges the
    rest, so a sampler's word is never taken for a route.
    """
    record = sampleset.record
    marked = np.asarray(record.is_feasible, dtype=bool) if "is_feasible" in record.dtype.names else None
    orders = enc.decode_sampleset(sampleset)
    best, best_cost, best_energy, routes = None, float("inf"), None, 0
    for k, order in enumerate(orders):
        if order is None or (marked is not None and not marked[k]) or not inst.is_feasible(order):
            continue
        routes += 1
        cost = inst.cost(order)
        if cost < best_cost:
            best, best_cost, best_energy = order, cost, float(record.energy[k])
    info: dict[str, Any] = {
        "samples": len(record),
        "sampler_feasible": int(marked.sum()) if marked is not None else None,
        "routes": routes,
    }
    if best is not None:
        info["energy"] = best_energy
    return best, info


class CqmBackend(Backend):
    name = "cqm"
    solvers = ("exact", "anneal", "leap")
    exact_solvers = frozenset({"exact"})
    service_timed = frozenset({"leap"})  # Leap sets its own minimum run time
    capabilities = frozenset({Feature.OPEN, Feature.CLOSED, Feature.FIXED_START, Feature.FIXED_END,
                              Feature.DIRECTED, Feature.PRECEDENCE})
    requires: ClassVar[dict[str, tuple[tuple[str, str], ...]]] = {"exact": DIMOD, "anneal": SAMPLERS, "leap": SYSTEM}
    export_suffixes = (".cqm",)

    def max_nodes(self, solver: str) -> int | None:
        return EXACT_MAX_NODES if solver == "exact" else None

    def available(self, solver: str) -> str | None:
        from ..leap import available_with_credentials

        return available_with_credentials(self, solver, frozenset({"leap"}))

    def refusal(self, instance: Instance, solver: str) -> str | None:
        reason = super().refusal(instance, solver)
        if reason is None and solver == "exact":
            reason = enumeration_refusal("cqm:exact", instance, EXACT_MAX_VARIABLES)
        return reason or size_refusal(instance, anneal=solver == "anneal")

    def compile(self, instance: Instance, solver: str = "exact"):
        return compile_cqm(instance)[0]

    def conformance_models(self, instance: Instance, solver: str) -> list:
        """The CQM with its position encoding (which variable means "node i at position p")."""
        return [compile_cqm(instance)]

    def evaluate(self, model, answer) -> Evaluation:
        """The CQM's own objective and feasibility of the route's assignment; ``model`` = (cqm, encoding)."""
        cqm, enc = model
        sample = enc.encode(list(answer.routes[0]))
        if sample is None:  # the fixed ends rule this order out before any constraint
            return Evaluation(None, False)
        return Evaluation(float(cqm.objective.energy(sample)), bool(cqm.check_feasible(sample)))

    def export(self, instance: Instance, path: str) -> dict[str, int]:
        """Write dimod's CQM file (``ConstrainedQuadraticModel.from_file`` reads it back)."""
        cqm = self.compile(instance)
        write_dimod_file(cqm, path)
        return model_sizes(cqm)

    #: The SolveOptions each solver reads (the core refuses the others rather than ignore them).
    options_read: ClassVar[dict[str, frozenset[str]]] = {
        "exact": frozenset(),
        "anneal": frozenset({"seed", "reads", "sweeps", "penalty"}),
        "leap": frozenset(),
    }

    def unsupported_options(self, solver: str, options: SolveOptions | None) -> set[str]:
        """The options given that ``solver`` would not use."""
        return (options.given() if options else set()) - self.options_read.get(solver, frozenset())

    def solve(self, instance, solver="exact", time_limit=None, warm_start=None,
              options: SolveOptions | None = None) -> RawResult:
        started = time.perf_counter()  # the time limit covers building the models too
        cqm, enc = compile_cqm(instance)
        sizes = model_sizes(cqm)
        impossible = [c for c in cqm.constraints if cqm.constraints[c].lhs.num_variables == 0]
        if impossible:  # only constraints that cannot hold are kept without variables
            return RawResult(Status.INFEASIBLE, bound=float("inf"), info={"reason": f"constraint {impossible[0]}", **sizes})
        if cqm.num_variables() == 0:  # one assignment: the fixed ends decide the whole route
            order = enc.decode({})
            if order is None or not instance.is_feasible(order):
                return RawResult(Status.INFEASIBLE, bound=float("inf"), info=sizes)
            return RawResult(Status.OPTIMAL, order=order, info=sizes)
        if solver == "exact":
            return self._solve_exact(instance, cqm, enc, sizes)
        if solver == "anneal":
            return self._solve_anneal(instance, cqm, enc, sizes, time_limit, started, options)
        return self._solve_leap(instance, cqm, enc, sizes, time_limit)

    def _solve_exact(self, inst, cqm, enc, sizes) -> RawResult:
        import dimod

        sampleset = dimod.ExactCQMSolver().sample_cqm(cqm)
        order, info = best_route(inst, enc, sampleset)
        if order is None:
            return RawResult(Status.INFEASIBLE, bound=float("inf"), info={**info, **sizes})
        return RawResult(Status.OPTIMAL, order=order, info={**info, **sizes})

    def _solve_anneal(self, inst, cqm, enc, sizes, time_limit, started, options) -> RawResult:
        proven = penalty_strength(inst)
        lagrange = options.penalty if options is not None and options.penalty is not None else proven
        bqm = cqm_as_bqm(cqm, lagrange)  # deterministic slack names: the same seed, the same samples
        sampleset = anneal(bqm, remaining(time_limit, started), AnnealSettings.of(options))
        order, info = best_route(inst, enc, sampleset)
        info.update(sizes, lagrange_multiplier=lagrange, proven_penalty=proven, bqm_variables=bqm.num_variables,
                    **annealing_info(sampleset))
        if order is None:
            return RawResult(Status.UNKNOWN, info={"reason": "no feasible sample", **info})
        return RawResult(Status.FEASIBLE, order=order, info=info)

    def _solve_leap(self, inst, cqm, enc, sizes, time_limit) -> RawResult:
        try:
            sampler = make_leap_cqm_sampler()
            minimum = float(sampler.min_time_limit(cqm))
            limit = minimum if time_limit is None else max(float(time_limit), minimum)
            sampleset = sampler.sample_cqm(cqm, time_limit=limit, label=f"routec {inst.name}")
            sampleset.resolve()
        except Exception as exc:  # network, credentials, solver limits: say so, don't crash
            raise BackendUnavailable(f"cqm:leap failed: {exc}") from exc
        order, info = best_route(inst, enc, sampleset)
        info.update(sizes, time_limit=limit)
        for key in ("problem_id", "run_time", "charge_time", "qpu_access_time"):
            if key in sampleset.info:
                info[key] = sampleset.info[key]
        if order is None:
            return RawResult(Status.UNKNOWN, info={"reason": "no feasible sample", **info})
        return RawResult(Status.FEASIBLE, order=order, info=info)

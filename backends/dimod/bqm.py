"""The dimod BQM backend: the position encoding with every rule as a penalty (QUBO).

Energy over binary x[i,p] (node i at position p, labelled ``x_i_p``; see ``position_encoding``)::

    E(x) = Σ_{(p,q) consecutive} Σ_{(i,j) listed} c_ij x[i,p] x[j,q]          (route cost)
         + A Σ_i (1 - Σ_p x[i,p])² + A Σ_p (1 - Σ_i x[i,p])²                  (one-hot rows, columns)
         + A Σ_{(p,q) consecutive} Σ_{i≠j, (i,j) not listed} x[i,p] x[j,q]   (forbidden steps)

Fixed ends (and the anchor of a closed tour) are constants, as in the CQM. A step i → i needs no
term: it already breaks row i's one-hot rule.

The penalty bound, proven: with A = ``penalty_strength`` = U + 1, where U ≥ every feasible route's
cost (``route_cost_upper_bound``), EVERY infeasible assignment has energy ≥ A > U ≥ the energy of
every feasible one. (Costs are ≥ 0 so the cost part is ≥ 0; each penalty is A times a non-negative
integer and at least one is ≥ 1 when a rule is broken; on a feasible assignment every penalty is 0
and the cost part is the route's cost.) Consequences used by ``bqm:exact``: the ground state is a
route whenever one exists, and a ground energy ≥ A proves that no route exists.

The penalties make the BQM dense: about 2n³ quadratic terms whatever the arcs (the CQM needs
arcs × n). ``compile`` refuses above ``MAX_QUADRATIC_TERMS``.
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

from .annealing import AnnealSettings, anneal, annealing_info, remaining
from .position_encoding import (
    PENALTY_MARGIN,
    PositionEncoding,
    Terms,
    enumeration_refusal,
    penalty_strength,
    write_dimod_file,
)
from .precedence import rule_penalty

#: ExactSolver enumerates 2^variables states: 20 variables take ~0.7 s here (and ~1M rows of memory).
EXACT_MAX_VARIABLES = 20
EXACT_MAX_NODES = 5
#: The QPU needs an embedding of this dense BQM (n² variables): measured with routec embed, a clique
#: embedding holds 13 nodes (169 variables) on the full Advantage / Advantage2 graphs and minorminer
#: none beyond 13 in 60 s (bench/RESULTS.md); a real QPU lacks a few qubits, so 13 is the ceiling.
QPU_MAX_NODES = 13
QPU_READS = 1000
#: dimod keeps each interaction twice (~16 bytes each way): 20M terms are ~0.7 GB of model.
MAX_QUADRATIC_TERMS = 20_000_000

DIMOD = (("dimod", "dimod"),)
SAMPLERS = (("dimod", "dimod"), ("dwave.samplers", "dwave-samplers"))
SYSTEM = (("dimod", "dimod"), ("dwave.system", "dwave-system"))


def estimated_quadratic_terms(inst: Instance) -> int:
    """An upper bound on the BQM's quadratic terms, known before building it."""
    n = inst.n
    steps = n if inst.closed else max(n - 1, 0)
    return steps * n * max(n - 1, 0) + n * n * max(n - 1, 0) + len(inst.precedence) * n * (n + 1) // 2


def compile_bqm(inst: Instance, strength: float | None = None):
    """(the BQM, its encoding, A). Built in one go from numpy vectors.

    ``strength`` is the penalty weight A; the default is the proven bound ``penalty_strength``. A
    weaker one may let an infeasible state have the lowest energy (the penalty study measures how often).
    """
    import dimod

    estimate = estimated_quadratic_terms(inst)
    if estimate > MAX_QUADRATIC_TERMS:
        raise RoutecError(
            f"the BQM of {inst.n} nodes has up to {estimate:,} quadratic terms; refused above "
            f"{MAX_QUADRATIC_TERMS:,} — use the CQM (routec compile --target cqm), which stays sparse"
        )
    enc = PositionEncoding.of(inst)
    if strength is None:
        strength = penalty_strength(inst)
    parts = [enc.pair_terms(inst.tails, inst.heads, inst.costs)]
    allowed = np.eye(inst.n, dtype=bool)
    allowed[inst.tails, inst.heads] = True
    fi, fj = np.nonzero(~allowed)
    parts.append(enc.pair_terms(fi, fj, np.full(len(fi), strength)))
    parts.extend(one_hot_penalty(enc.num_free, ids, strength) for _, _, ids in enc.one_hot_groups())
    if inst.precedence:
        parts.append(rule_penalty(enc, inst, strength))  # precedence.py: same proven A
    offset = sum(t.offset for t in parts) + (strength if enc.contradiction else 0.0)
    bqm = dimod.BinaryQuadraticModel.from_numpy_vectors(
        np.sum([t.linear for t in parts], axis=0) if enc.num_free else np.zeros(0),
        (
            np.concatenate([t.rows for t in parts]),
            np.concatenate([t.cols for t in parts]),
            np.concatenate([t.weights for t in parts]),
        ),
        offset,
        "BINARY",
        variable_order=enc.labels(),
    )
    return bqm, enc, strength


def one_hot_penalty(num_free: int, ids: np.ndarray, strength: float) -> Terms:
    """A(1 - Σ x)² over binary x = A(1 - Σ x + 2 Σ_{a<b} x_a x_b)."""
    lin = np.zeros(num_free)
    lin[ids] = -strength
    a, b = np.triu_indices(len(ids), 1)
    return Terms(lin, ids[a], ids[b], np.full(len(a), 2 * strength), strength)


def bqm_sizes(bqm) -> dict[str, int]:
    return {
        "variables": int(bqm.num_variables),
        "constraints": 0,
        "linear_terms": int(np.count_nonzero(bqm.to_numpy_vectors()[0])) if bqm.num_variables else 0,
        "quadratic_terms": int(bqm.num_interactions),
    }


def make_qpu_sampler(embedding: dict | None = None):
    """A D-Wave QPU behind minor-embedding (network): a fixed embedding when given (``routec embed -o``),
    else minorminer at submission time. Tests replace this factory with a local stand-in."""
    from dwave.system import DWaveSampler, EmbeddingComposite, FixedEmbeddingComposite

    if embedding is not None:
        return FixedEmbeddingComposite(DWaveSampler(), embedding=embedding)
    return EmbeddingComposite(DWaveSampler())


def embedding_gap(bqm, embedding: dict) -> str | None:
    """Why ``embedding`` cannot carry ``bqm`` (a variable without a chain), else None."""
    missing = [v for v in bqm.variables if not embedding.get(v)]
    if missing:
        return (f"the embedding has no chain for {len(missing)} of the BQM's {bqm.num_variables} variables "
                f"(first: {missing[0]}); was it written by `routec embed` for this problem and target bqm?")
    return None


def ground_route(inst: Instance, enc: PositionEncoding, sampleset) -> tuple[list[int] | None, dict[str, Any]]:
    """The cheapest sample that decodes to a route the evaluator accepts, and counts for ``info``."""
    record = sampleset.record
    best, best_cost, best_energy, routes = None, float("inf"), None, 0
    for k, order in enumerate(enc.decode_sampleset(sampleset)):
        if order is None or not inst.is_feasible(order):
            continue
        routes += 1
        cost = inst.cost(order)
        if cost < best_cost:
            best, best_cost, best_energy = order, cost, float(record.energy[k])
    info: dict[str, Any] = {"samples": len(record), "routes": routes}
    if len(record):
        info["lowest_energy"] = float(np.min(record.energy))
    if best is not None:
        info["energy"] = best_energy
    return best, info


class BqmBackend(Backend):
    name = "bqm"
    solvers = ("exact", "anneal", "qpu")
    exact_solvers = frozenset({"exact"})
    service_timed = frozenset({"qpu"})  # Leap sets its own minimum run time
    capabilities = frozenset({Feature.OPEN, Feature.CLOSED, Feature.FIXED_START, Feature.FIXED_END,
                              Feature.DIRECTED, Feature.PRECEDENCE})
    requires: ClassVar[dict[str, tuple[tuple[str, str], ...]]] = {"exact": DIMOD, "anneal": SAMPLERS, "qpu": SYSTEM}
    export_suffixes = (".bqm",)

    def max_nodes(self, solver: str) -> int | None:
        return {"exact": EXACT_MAX_NODES, "qpu": QPU_MAX_NODES}.get(solver)

    def available(self, solver: str) -> str | None:
        from ..leap import available_with_credentials

        return available_with_credentials(self, solver, frozenset({"qpu"}))

    def refusal(self, instance: Instance, solver: str) -> str | None:
        reason = super().refusal(instance, solver)
        if reason is None and solver == "exact":
            reason = enumeration_refusal("bqm:exact", instance, EXACT_MAX_VARIABLES)
        if reason is None and estimated_quadratic_terms(instance) > MAX_QUADRATIC_TERMS:
            reason = f"the BQM would have more than {MAX_QUADRATIC_TERMS:,} quadratic terms"
        return reason

    def compile(self, instance: Instance, solver: str = "exact"):
        return compile_bqm(instance)[0]

    def conformance_models(self, instance: Instance, solver: str) -> list:
        """The BQM with its position encoding and penalty strength A."""
        return [compile_bqm(instance)]

    def evaluate(self, model, answer) -> Evaluation:
        """The BQM's energy of the route's assignment; ``model`` = (bqm, encoding, strength).

        A BQM has no constraints: a state is feasible for it when its energy is below A − ½. The
        proven bound (position_encoding.py) puts every route at ≤ U = A − 1 and every other state at
        ≥ A; the float sum of the terms may land a hair to either side of those (a 4-node state
        breaking one forbidden step summed to A − 3e-14 < A, found by the conformance suite), so the
        test sits in the middle of the gap, not at its edge.
        """
        bqm, enc, strength = model
        sample = enc.encode(list(answer.routes[0]))
        if sample is None:
            return Evaluation(None, False)
        energy = float(bqm.energy(sample))
        return Evaluation(energy, energy < strength - PENALTY_MARGIN / 2)

    def export(self, instance: Instance, path: str) -> dict[str, int]:
        """Write dimod's BQM file (``BinaryQuadraticModel.from_file`` reads it back)."""
        bqm = self.compile(instance)
        write_dimod_file(bqm, path)
        return bqm_sizes(bqm)

    #: The SolveOptions each solver reads (the core refuses the others rather than ignore them).
    #: bqm:exact reads none: its infeasibility proof rests on the proven penalty bound.
    options_read: ClassVar[dict[str, frozenset[str]]] = {
        "exact": frozenset(),
        "anneal": frozenset({"seed", "reads", "sweeps", "penalty"}),
        "qpu": frozenset({"reads", "penalty", "embedding"}),
    }

    def unsupported_options(self, solver: str, options: SolveOptions | None) -> set[str]:
        """The options given that ``solver`` would not use."""
        return (options.given() if options else set()) - self.options_read.get(solver, frozenset())

    def solve(self, instance, solver="exact", time_limit=None, warm_start=None,
              options: SolveOptions | None = None) -> RawResult:
        started = time.perf_counter()  # the time limit covers building the model too
        options = options or SolveOptions()
        bqm, enc, strength = compile_bqm(instance, options.penalty if solver != "exact" else None)
        info: dict[str, Any] = {**bqm_sizes(bqm), "penalty": strength}
        if enc.contradiction:  # the fixed ends cannot both hold: every state pays the constant A
            return RawResult(Status.INFEASIBLE, bound=float("inf"), info={"reason": enc.contradiction, **info})
        if bqm.num_variables == 0:  # one assignment: the fixed ends decide the whole route
            order = enc.decode({})
            if order is None or not instance.is_feasible(order):
                return RawResult(Status.INFEASIBLE, bound=float("inf"), info=info)
            return RawResult(Status.OPTIMAL, order=order, info=info)
        if solver == "exact":
            import dimod

            sampleset = dimod.ExactSolver().sample(bqm)
        elif solver == "anneal":
            sampleset = anneal(bqm, remaining(time_limit, started), AnnealSettings.of(options))
            info.update(annealing_info(sampleset))
        else:
            sampleset = self._sample_qpu(instance, bqm, options)
            info.update(reads=len(sampleset.record), fixed_embedding=options.embedding is not None)
        order, found = ground_route(instance, enc, sampleset)
        info.update(found)
        if solver == "exact":
            return self._exact_verdict(order, info, strength)
        if order is None:
            return RawResult(Status.UNKNOWN, info={"reason": "no feasible sample", **info})
        return RawResult(Status.FEASIBLE, order=order, info=info)

    @staticmethod
    def _sample_qpu(instance: Instance, bqm, options: SolveOptions):
        if options.embedding is not None:
            gap = embedding_gap(bqm, options.embedding)
            if gap:
                raise BackendUnavailable(f"bqm:qpu cannot use this embedding: {gap}")
        try:
            sampler = make_qpu_sampler() if options.embedding is None else make_qpu_sampler(options.embedding)
            sampleset = sampler.sample(bqm, num_reads=options.reads or QPU_READS, label=f"routec {instance.name}")
            sampleset.resolve()
        except Exception as exc:  # network, credentials, no embedding: say so, don't crash
            raise BackendUnavailable(f"bqm:qpu failed: {exc}") from exc
        return sampleset

    @staticmethod
    def _exact_verdict(order, info, strength) -> RawResult:
        """Every state was enumerated. By the penalty bound a route, if any, has energy ≤ A - 1 and
        every non-route ≥ A; so no route among all states proves infeasibility, and then the ground
        energy must be ≥ A (checked, since a violation would mean the model is wrong)."""
        if order is not None:
            return RawResult(Status.OPTIMAL, order=order, info=info)
        if info["lowest_energy"] < strength - 1e-9 * max(1.0, strength):
            raise RoutecError(f"bqm:exact: ground energy {info['lowest_energy']} < penalty {strength} without a route")
        return RawResult(Status.INFEASIBLE, bound=float("inf"), info=info)

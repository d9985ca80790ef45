"""The CQM backend: its model agrees with the evaluator on every order, its solvers with the reference."""

from __future__ import annotations

import itertools
import time

import dimod
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from routec.backends.dimod import cqm as cqm_module
from routec.backends.dimod.cqm import CqmBackend, compile_cqm, model_sizes
from routec.backends.dimod.position_encoding import PositionEncoding
from routec.compiler.errors import BackendUnavailable
from routec.compiler.instance import Instance, same_cost
from routec.compiler.solution import Status
from routec.compiler.solving import solve
from strategies import instances


def objective_energy(cqm, sample: dict) -> float:
    """The objective's energy; dimod returns 0 for an empty sample, ignoring the offset, so add it."""
    return float(cqm.objective.energy(sample)) if sample else float(cqm.objective.offset)


def make(n: int, closed: bool, arcs, start=None, end=None, costs=None) -> Instance:
    """A small named instance from a list of arcs."""
    tails = np.array([a for a, _ in arcs], dtype=np.int64)
    heads = np.array([b for _, b in arcs], dtype=np.int64)
    costs = np.ones(len(arcs)) if costs is None else np.asarray(costs, dtype=float)
    return Instance("small", tuple(f"v{k}" for k in range(n)), closed, tails, heads, costs, start=start, end=end)


def sparse_3d_instance(n: int = 194, edges: int = 393, seed: int = 7) -> Instance:
    """A connected sparse open instance on random 3D points: a nearest-neighbour path plus the shortest other edges."""
    rng = np.random.default_rng(seed)
    pts = rng.random((n, 3))
    d = np.linalg.norm(pts[:, None] - pts[None], axis=2)
    chosen = set()
    order, left = [0], set(range(1, n))
    while left:
        nxt = min(left, key=lambda j: d[order[-1], j])
        chosen.add((min(order[-1], nxt), max(order[-1], nxt)))
        order.append(nxt)
        left.remove(nxt)
    iu, ju = np.triu_indices(n, 1)
    for k in np.argsort(d[iu, ju]):
        if len(chosen) >= edges:
            break
        chosen.add((int(iu[k]), int(ju[k])))
    e = np.array(sorted(chosen))
    c = d[e[:, 0], e[:, 1]]
    return Instance(
        "sparse3d", tuple(f"v{k}" for k in range(n)), False,
        np.concatenate([e[:, 0], e[:, 1]]), np.concatenate([e[:, 1], e[:, 0]]), np.concatenate([c, c]),
        start=order[0], end=order[-1],
    )


# The model's value of every order equals the evaluator: tests/test_conformance.py (one suite, every backend).


@given(instances(max_n=4), st.data())
def test_feasible_assignments_are_exactly_the_routes(inst, data):
    """Tests that any 0/1 assignment is CQM-feasible exactly when it decodes to a route the evaluator accepts."""
    cqm, enc = compile_cqm(inst)
    x = np.array(data.draw(st.lists(st.integers(0, 1), min_size=enc.num_free, max_size=enc.num_free)), dtype=np.int64)
    sample = dict(zip(enc.labels(), x.tolist()))
    order = enc.decode_vector(x)
    assert cqm.check_feasible(sample) == (order is not None and inst.is_feasible(order))


@given(instances(max_n=6))
def test_objective_has_one_quadratic_term_per_arc_and_step(inst):
    """Tests that the objective stays sparse: at most (arcs × steps) quadratic terms, and every constraint is linear and labelled."""
    cqm, enc = compile_cqm(inst)
    assert cqm.objective.num_interactions <= inst.num_arcs * len(enc.position_pairs())
    for label, comp in cqm.constraints.items():
        assert isinstance(label, str) and label.split("_")[0] in {"node", "pos", "next", "fixed"}
        assert comp.lhs.num_interactions == 0


def test_labels_name_nodes_and_positions():
    """Tests that variables are x_i_p and constraints name the node or position they rule."""
    inst = make(3, False, [(0, 1), (1, 2), (2, 0)])
    cqm, _ = compile_cqm(inst)
    assert set(cqm.variables) == {f"x_{i}_{p}" for i in range(3) for p in range(3)}
    assert {"node_v0", "node_v2", "pos_0", "pos_2", "next_v0_0", "next_v2_1"} <= set(cqm.constraints)
    assert "next_v0_2" not in cqm.constraints  # an open route has no step after the last position


def test_closed_route_anchors_start_at_position_zero():
    """Tests that a closed tour fixes its start at position 0 (no variables for it) and steps back from n-1 to 0."""
    inst = make(3, True, [(0, 1), (1, 2), (2, 0)], start=1)
    cqm, enc = compile_cqm(inst)
    assert enc.fixed == {1: 0} and enc.num_free == 4
    assert not any(v.startswith("x_1_") or v.endswith("_0") for v in cqm.variables)
    assert "next_v2_2" in cqm.constraints  # the closing step n-1 → 0 is ruled too


# --------------------------------------------------------------------- solvers agree with the reference
@given(instances(max_n=4))
def test_exact_cqm_matches_the_reference_optimum(inst):
    """Tests that cqm:exact proves the same optimum (or infeasibility) as the exact backend, and the energy is the cost."""
    ref = solve(inst, "exact")
    got = solve(inst, "cqm:exact")
    assert got.status is ref.status
    if ref.status is Status.OPTIMAL:
        assert same_cost(got.cost, ref.cost)
        if "energy" in got.info:
            assert same_cost(got.info["energy"], ref.cost)


@pytest.mark.parametrize(
    "inst, expected",
    [
        (make(1, False, []), 0.0),
        (make(1, True, []), 0.0),
        (make(1, False, [], start=0, end=0), 0.0),
        (make(2, True, [(0, 1), (1, 0)], costs=[2.0, 3.0]), 5.0),
        (make(2, True, [(0, 1)]), None),
        (make(2, False, [(0, 1)], start=0, end=1, costs=[4.0]), 4.0),
        (make(2, False, [(1, 0)], start=0, end=1), None),
        (make(2, False, [(0, 1), (1, 0)], start=1, end=1), None),
        (make(3, False, [(1, 2), (2, 1), (1, 0), (2, 0)], start=0), None),
    ],
    ids=["open1", "closed1", "open1-fixed", "closed2", "closed2-one-way", "open2-fixed", "open2-wrong-way",
         "start-is-end", "start-without-successor"],
)
def test_tiny_instances(inst, expected):
    """Tests that n = 1, 2 and the degenerate fixed-end cases give the right optimum or a proven infeasibility."""
    got = solve(inst, "cqm:exact")
    if expected is None:
        assert got.status is Status.INFEASIBLE
        assert solve(inst, "cqm:anneal", time_limit=0.05).status in (Status.INFEASIBLE, Status.UNKNOWN)
    else:
        assert got.status is Status.OPTIMAL and same_cost(got.cost, expected)
        cqm, enc = compile_cqm(inst)
        assert same_cost(objective_energy(cqm, enc.encode(got.order)), expected)


def test_exact_refuses_too_many_variables():
    """Tests that cqm:exact refuses an instance whose encoding has more than EXACT_MAX_VARIABLES variables."""
    n = 5
    ii, jj = np.nonzero(~np.eye(n, dtype=bool))
    inst = make(n, False, list(zip(ii.tolist(), jj.tolist())))
    with pytest.raises(BackendUnavailable, match="at most 16 variables"):
        solve(inst, "cqm:exact")
    assert CqmBackend().refusal(make(5, False, list(zip(ii.tolist(), jj.tolist())), start=0), "exact") is None


@settings(max_examples=10)
@given(instances(min_n=3, max_n=5, density=1.0))
def test_anneal_finds_a_route_on_small_complete_graphs(inst):
    """Tests that cqm:anneal returns a verified route, no cheaper than the optimum, on small complete graphs."""
    ref = solve(inst, "exact")
    got = solve(inst, "cqm:anneal", time_limit=0.3)
    if ref.status is Status.OPTIMAL:
        assert got.status is Status.FEASIBLE or got.status is Status.OPTIMAL
        assert got.cost >= ref.cost - 1e-9
    else:  # start == end on an open route, say
        assert not got.status.has_route


def test_anneal_honours_the_time_limit():
    """Tests that cqm:anneal stops near its time limit rather than running all reads."""
    inst = make(5, True, [(i, j) for i in range(5) for j in range(5) if i != j])
    t0 = time.perf_counter()
    got = solve(inst, "cqm:anneal", time_limit=0.5)
    assert time.perf_counter() - t0 < 2.0
    assert got.status is Status.FEASIBLE


# --------------------------------------------------------------------- file and size
@given(inst=instances(max_n=4))
def test_file_round_trip_keeps_energies_and_feasibility(tmp_path_factory, inst):
    """Tests that the exported file reads back as a CQM with the same energies and feasibility for every order."""
    path = tmp_path_factory.mktemp("cqm") / "model.cqm"
    sizes = CqmBackend().export(inst, str(path))
    with open(path, "rb") as f:
        back = dimod.ConstrainedQuadraticModel.from_file(f)
    cqm, enc = compile_cqm(inst)
    assert sizes == model_sizes(back)
    assert set(back.constraints) == set(cqm.constraints)
    for order in itertools.permutations(range(inst.n)):
        sample = enc.encode(order)
        if sample is not None:
            assert back.check_feasible(sample) == cqm.check_feasible(sample)
            assert objective_energy(back, sample) == pytest.approx(objective_energy(cqm, sample))


def test_paper_scale_instance_compiles_sparse_and_fast():
    """Tests that a 194-node / 393-edge sparse open instance compiles in ≤ 10 s with ≤ 2 × arcs × n quadratic terms."""
    inst = sparse_3d_instance()
    t0 = time.perf_counter()
    cqm, _ = compile_cqm(inst)
    elapsed = time.perf_counter() - t0
    sizes = model_sizes(cqm)
    assert elapsed <= 10.0  # ~2-3 s on an idle core; the margin is for a busy 2-core machine
    assert sizes["quadratic_terms"] <= 2 * 393 * inst.n
    assert sizes["variables"] == (inst.n - 2) ** 2  # both ends fixed


# --------------------------------------------------------------------- Leap, with a local stand-in
class LocalStandInCQMSampler:
    """Stands in for LeapHybridCQMSampler at the sampler boundary: runs ExactCQMSolver locally, no network.

    Returns a SampleSet with ``is_feasible`` / ``is_satisfied`` fields and Leap-like ``info``, and
    records the time limit it was given. ``drop_feasible`` removes the feasible rows, as when the
    hybrid solver finds none.
    """

    MIN_TIME_LIMIT = 5.0

    def __init__(self, drop_feasible: bool = False):
        self.drop_feasible = drop_feasible
        self.calls: list[dict] = []

    def min_time_limit(self, cqm) -> float:
        return self.MIN_TIME_LIMIT

    def sample_cqm(self, cqm, time_limit=None, label=None):
        self.calls.append({"time_limit": time_limit, "label": label})
        sampleset = dimod.ExactCQMSolver().sample_cqm(cqm)
        if self.drop_feasible:
            sampleset = sampleset.filter(lambda row: not row.is_feasible)
        sampleset.info.update(problem_id="local-stand-in", run_time=int(1e6 * (time_limit or 0)))
        return sampleset


@pytest.fixture
def leap_token(monkeypatch):
    """Pretend a Leap token is configured (no network is ever opened: the sampler is a stand-in)."""
    monkeypatch.setenv("DWAVE_API_TOKEN", "local-test-token")


def test_leap_needs_credentials(monkeypatch, tmp_path):
    """Tests that cqm:leap is unavailable without a token and says what to set."""
    monkeypatch.delenv("DWAVE_API_TOKEN", raising=False)
    conf = tmp_path / "dwave.conf"
    conf.write_text("[defaults]\n")
    monkeypatch.setenv("DWAVE_CONFIG_FILE", str(conf))
    reason = CqmBackend().available("leap")
    assert reason is not None and "DWAVE_API_TOKEN" in reason
    with pytest.raises(BackendUnavailable, match="DWAVE_API_TOKEN"):
        solve(make(3, False, [(0, 1), (1, 2)]), "cqm:leap")
    monkeypatch.setenv("DWAVE_API_TOKEN", "local-test-token")
    assert CqmBackend().available("leap") is None


@pytest.mark.parametrize("asked, passed", [(None, 5.0), (2.0, 5.0), (12.5, 12.5)])
def test_leap_passes_the_time_limit_and_reads_the_sampleset(monkeypatch, leap_token, asked, passed):
    """Tests that cqm:leap sends max(time limit, minimum) to the sampler and returns its best feasible sample, verified."""
    stand_in = LocalStandInCQMSampler()
    monkeypatch.setattr(cqm_module, "make_leap_cqm_sampler", lambda: stand_in)
    inst = make(4, False, [(0, 1), (1, 2), (2, 3), (0, 2), (1, 3)], costs=[1, 1, 1, 5, 5], start=0)
    got = solve(inst, "cqm:leap", time_limit=asked)
    assert stand_in.calls[0]["time_limit"] == passed
    assert got.status is Status.FEASIBLE and got.order == [0, 1, 2, 3] and got.cost == 3.0
    assert got.info["problem_id"] == "local-stand-in" and got.info["time_limit"] == passed


def test_leap_without_feasible_sample_is_unknown(monkeypatch, leap_token):
    """Tests that a Leap answer with no feasible sample is UNKNOWN (nothing proven), not infeasible."""
    monkeypatch.setattr(cqm_module, "make_leap_cqm_sampler", lambda: LocalStandInCQMSampler(drop_feasible=True))
    got = solve(make(3, True, [(0, 1), (1, 2), (2, 0)]), "cqm:leap", time_limit=1)
    assert got.status is Status.UNKNOWN and got.route is None
    assert got.info["reason"] == "no feasible sample" and got.info["routes"] == 0


def test_leap_failure_is_reported_as_unavailable(monkeypatch, leap_token):
    """Tests that an error inside the sampler (network, bad token) surfaces as BackendUnavailable with its message."""

    class Failing(LocalStandInCQMSampler):
        def sample_cqm(self, cqm, time_limit=None, label=None):
            raise RuntimeError("invalid token")

    monkeypatch.setattr(cqm_module, "make_leap_cqm_sampler", Failing)
    with pytest.raises(BackendUnavailable, match="invalid token"):
        solve(make(3, True, [(0, 1), (1, 2), (2, 0)]), "cqm:leap")


def test_encoding_round_trips_orders():
    """Tests that encode then decode gives back every order the fixed ends allow."""
    inst = make(4, False, [], start=2)
    enc = PositionEncoding.of(inst)
    for order in itertools.permutations(range(4)):
        sample = enc.encode(order)
        assert (sample is None) == (order[0] != 2)
        if sample is not None:
            assert enc.decode(sample) == list(order)


def test_cqm_anneal_same_seed_gives_the_same_answer():
    """Tests that cqm:anneal with a seed is reproducible, and that --penalty is the Lagrange multiplier used."""
    from routec.compiler.options import SolveOptions

    rng = np.random.default_rng(2)
    arcs = [(i, j) for i in range(5) for j in range(5) if i != j and rng.random() < 0.7]
    inst = Instance("s", tuple(f"v{k}" for k in range(5)), False, np.array([a for a, _ in arcs]),
                    np.array([b for _, b in arcs]), rng.integers(1, 9, len(arcs)).astype(float))
    options = SolveOptions(seed=5, reads=30, sweeps=300, penalty=40.0)
    runs = [CqmBackend().solve(inst, "anneal", time_limit=2.0, options=options) for _ in range(2)]
    assert runs[0].order == runs[1].order and runs[0].info["routes"] == runs[1].info["routes"]
    assert runs[0].info["lagrange_multiplier"] == 40.0 and runs[0].info["reads"] == 30
    assert CqmBackend().unsupported_options("leap", options) == {"seed", "reads", "sweeps", "penalty"}


def test_models_too_large_to_build_are_refused_before_building(monkeypatch):
    """Tests that a CQM whose objective exceeds the quadratic-term limit is refused by every solver
    (and by compile, with the reason), and that cqm:anneal also refuses when the BQM it anneals
    (cqm_to_bqm's one-hot penalties) would exceed it, while the leap model is still built."""
    from routec.backends.dimod import bqm as bqm_module
    from routec.compiler.errors import RoutecError

    inst = make(5, True, [(i, (i + 1) % 5) for i in range(5)])
    monkeypatch.setattr(bqm_module, "MAX_QUADRATIC_TERMS", cqm_module.objective_terms(inst) - 1)
    for solver in ("exact", "anneal", "leap"):
        assert "CQM objective" in CqmBackend().refusal(inst, solver)
    with pytest.raises(RoutecError, match="quadratic terms"):
        compile_cqm(inst)
    monkeypatch.setattr(bqm_module, "MAX_QUADRATIC_TERMS", bqm_module.estimated_quadratic_terms(inst) - 1)
    assert cqm_module.objective_terms(inst) <= bqm_module.MAX_QUADRATIC_TERMS
    assert "cqm_to_bqm" in CqmBackend().refusal(inst, "anneal")
    assert cqm_module.size_refusal(inst) is None and compile_cqm(inst)[0].num_variables() > 0

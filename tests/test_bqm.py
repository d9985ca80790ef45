"""The BQM backend: energies equal the evaluator on routes, the penalty bound holds, solvers agree."""

from __future__ import annotations

import itertools

import dimod
import numpy as np
import pytest
from hypothesis import given, settings
from routec.backends.dimod import bqm as bqm_module
from routec.backends.dimod.bqm import BqmBackend, bqm_sizes, compile_bqm, estimated_quadratic_terms
from routec.backends.dimod.position_encoding import penalty_strength, route_cost_upper_bound
from routec.compiler.errors import BackendUnavailable, RoutecError
from routec.compiler.instance import Instance, same_cost
from routec.compiler.solution import Status
from routec.compiler.solving import solve
from strategies import instances


def make(n: int, closed: bool, arcs, start=None, end=None, costs=None) -> Instance:
    """A small named instance from a list of arcs."""
    tails = np.array([a for a, _ in arcs], dtype=np.int64)
    heads = np.array([b for _, b in arcs], dtype=np.int64)
    costs = np.ones(len(arcs)) if costs is None else np.asarray(costs, dtype=float)
    return Instance("small", tuple(f"v{k}" for k in range(n)), closed, tails, heads, costs, start=start, end=end)


def energy(bqm, sample: dict) -> float:
    """The BQM's energy; dimod returns 0 for an empty sample, ignoring the offset, so add it."""
    return float(bqm.energy(sample)) if sample else float(bqm.offset)


def all_states(bqm, enc):
    """Every state of the BQM, with its energy and the order it decodes to (None if not a permutation)."""
    if bqm.num_variables == 0:
        return [(float(bqm.offset), enc.decode({}))]
    sampleset = dimod.ExactSolver().sample(bqm)
    return list(zip(sampleset.record.energy.tolist(), enc.decode_sampleset(sampleset)))


# The model's value of every order equals the evaluator: tests/test_conformance.py (one suite, every backend).


@given(instances(max_n=4))
def test_penalty_bound_separates_every_infeasible_state_from_every_route(inst):
    """Tests the proven bound over ALL states: lowest infeasible energy ≥ A > U ≥ highest feasible energy."""
    bqm, enc, strength = compile_bqm(inst)
    upper = route_cost_upper_bound(inst)
    assert strength > upper
    feasible, infeasible = [], []
    for e, order in all_states(bqm, enc):
        (feasible if order is not None and inst.is_feasible(order) else infeasible).append(e)
    if feasible:
        assert max(feasible) <= upper + 1e-9
    if infeasible:
        assert min(infeasible) >= strength - 1e-9 * max(1.0, strength)


def test_a_state_whose_energy_sums_a_hair_below_the_penalty_is_not_a_route():
    """Tests the regression the conformance suite found: an open 3-node instance with one group,
    brought to a 4-node tour by Noon–Bean; the order (3, 0, 2, 1) breaks one forbidden step, so
    its energy is A, but the float sum of its terms came to A − 3e-14 and ``evaluate`` read it as
    feasible (energy < A)."""
    from routec.compiler.plan import Plan
    from routec.compiler.reductions.noon_bean import NoonBean

    inst = Instance("random", ("v0", "v1", "v2"), False, np.array([0, 1, 2, 2]), np.array([2, 2, 0, 1]),
                    np.array([0.16527636, 8.13270239, 0.16527636, 8.13270239]), groups=((0, 2),),
                    group_names=("g0",))
    reduced, _ = NoonBean().apply(inst)
    plan = Plan(routes=((3, 0, 2, 1),))
    assert reduced.violations(plan)
    got = BqmBackend().evaluate(compile_bqm(reduced), plan)
    assert not got.feasible and got.objective == pytest.approx(penalty_strength(reduced))


@given(instances(max_n=4))
def test_exact_bqm_matches_the_reference_optimum(inst):
    """Tests that bqm:exact proves the reference optimum (ground energy = optimum) or the same infeasibility."""
    ref = solve(inst, "exact")
    got = solve(inst, "bqm:exact")
    assert got.status is ref.status
    if ref.status is Status.OPTIMAL:
        assert same_cost(got.cost, ref.cost)
        if "lowest_energy" in got.info:
            assert same_cost(got.info["lowest_energy"], ref.cost)
    elif "lowest_energy" in got.info:
        assert got.info["lowest_energy"] >= got.info["penalty"] - 1e-9


@pytest.mark.parametrize(
    "inst, expected",
    [
        (make(1, False, []), 0.0),
        (make(1, True, []), 0.0),
        (make(2, True, [(0, 1), (1, 0)], costs=[2.0, 3.0]), 5.0),
        (make(2, True, [(0, 1)]), None),
        (make(2, False, [(0, 1)], start=0, end=1, costs=[4.0]), 4.0),
        (make(2, False, [(1, 0)], start=0, end=1), None),
        (make(2, False, [(0, 1), (1, 0)], start=1, end=1), None),
        (make(3, False, [(1, 2), (2, 1), (1, 0), (2, 0)], start=0), None),
    ],
    ids=["open1", "closed1", "closed2", "closed2-one-way", "open2-fixed", "open2-wrong-way", "start-is-end",
         "start-without-successor"],
)
def test_tiny_instances(inst, expected):
    """Tests that n = 1, 2 and the degenerate fixed-end cases give the right optimum or a proven infeasibility."""
    got = solve(inst, "bqm:exact")
    if expected is None:
        assert got.status is Status.INFEASIBLE
    else:
        assert got.status is Status.OPTIMAL and same_cost(got.cost, expected)


def test_exact_refuses_too_many_variables():
    """Tests that bqm:exact refuses more than 20 variables (n = 5 open with no fixed end has 25)."""
    inst = make(5, False, [(i, j) for i in range(5) for j in range(5) if i != j])
    with pytest.raises(BackendUnavailable, match="at most 20 variables"):
        solve(inst, "bqm:exact")


def test_size_limit_refuses_before_building(monkeypatch):
    """Tests that an instance whose BQM would exceed MAX_QUADRATIC_TERMS is refused with a pointer to the CQM."""
    inst = make(6, True, [(i, (i + 1) % 6) for i in range(6)])
    monkeypatch.setattr(bqm_module, "MAX_QUADRATIC_TERMS", estimated_quadratic_terms(inst) - 1)
    assert "quadratic terms" in BqmBackend().refusal(inst, "anneal")
    with pytest.raises(RoutecError, match="--target cqm"):
        compile_bqm(inst)


@given(instances(max_n=6))
def test_estimate_bounds_the_real_size(inst):
    """Tests that the size estimate used for refusal is never below the built BQM's quadratic terms."""
    bqm, _, _ = compile_bqm(inst)
    assert bqm.num_interactions <= estimated_quadratic_terms(inst)


@given(inst=instances(max_n=4))
def test_file_round_trip_keeps_energies(tmp_path_factory, inst):
    """Tests that the exported file reads back as a BQM with the same energy for every order."""
    path = tmp_path_factory.mktemp("bqm") / "model.bqm"
    sizes = BqmBackend().export(inst, str(path))
    with open(path, "rb") as f:
        back = dimod.BinaryQuadraticModel.from_file(f)
    bqm, enc, _ = compile_bqm(inst)
    assert sizes == bqm_sizes(back)
    for order in itertools.permutations(range(inst.n)):
        sample = enc.encode(inst.canonical(order))
        if sample is not None:
            assert energy(back, sample) == pytest.approx(energy(bqm, sample))


@settings(max_examples=10)
@given(instances(min_n=3, max_n=5, density=1.0))
def test_anneal_finds_a_route_on_small_complete_graphs(inst):
    """Tests that bqm:anneal returns a verified route, no cheaper than the optimum, on small complete graphs."""
    ref = solve(inst, "exact")
    got = solve(inst, "bqm:anneal", time_limit=0.2)
    if ref.status is Status.OPTIMAL:
        assert got.status.has_route and got.cost >= ref.cost - 1e-9
    else:
        assert not got.status.has_route


def test_anneal_finds_a_route_on_a_sparse_graph():
    """Tests that bqm:anneal and cqm:anneal find the only kind of route a sparse ring-with-chords graph allows."""
    edges = [(k, (k + 1) % 6) for k in range(6)] + [(0, 3), (1, 4)]
    arcs = edges + [(b, a) for a, b in edges]
    inst = make(6, False, arcs, start=0)
    for spec in ("bqm:anneal", "cqm:anneal"):
        got = solve(inst, spec, time_limit=0.5)
        assert got.status is Status.FEASIBLE, spec
        assert inst.is_feasible(got.order)


# --------------------------------------------------------------------- the QPU, with a local stand-in
class LocalStandInQPUSampler:
    """Stands in for EmbeddingComposite(DWaveSampler()) at the sampler boundary: no network.

    Samples with ExactSolver (tiny BQMs) and returns ``num_reads`` rows like a QPU sample set, and
    records the arguments. ``only_infeasible_above=A`` keeps just the states with energy ≥ A.
    """

    def __init__(self, only_infeasible_above: float | None = None):
        self.only_infeasible_above = only_infeasible_above
        self.calls: list[dict] = []

    def sample(self, bqm, num_reads=None, label=None, **kwargs):
        self.calls.append({"num_reads": num_reads, "label": label, **kwargs})
        sampleset = dimod.ExactSolver().sample(bqm)
        if self.only_infeasible_above is not None:  # by the penalty bound, these are the non-routes
            sampleset = sampleset.filter(lambda row: row.energy >= self.only_infeasible_above)
        sampleset = sampleset.truncate(min(num_reads or 1, len(sampleset)))
        sampleset.info.update(problem_id="local-stand-in", timing={"qpu_access_time": 0})
        return sampleset


def test_qpu_needs_credentials(monkeypatch, tmp_path):
    """Tests that bqm:qpu is unavailable without a Leap token and says what to set."""
    monkeypatch.delenv("DWAVE_API_TOKEN", raising=False)
    conf = tmp_path / "dwave.conf"
    conf.write_text("[defaults]\n")
    monkeypatch.setenv("DWAVE_CONFIG_FILE", str(conf))
    assert "DWAVE_API_TOKEN" in BqmBackend().available("qpu")
    with pytest.raises(BackendUnavailable, match="not available"):
        solve(make(3, False, [(0, 1), (1, 2)]), "bqm:qpu")


def test_qpu_reads_the_sampleset_back(monkeypatch):
    """Tests that bqm:qpu sends the BQM with num_reads and returns the best route in the sample set, verified."""
    monkeypatch.setenv("DWAVE_API_TOKEN", "local-test-token")
    stand_in = LocalStandInQPUSampler()
    monkeypatch.setattr(bqm_module, "make_qpu_sampler", lambda: stand_in)
    inst = make(4, False, [(0, 1), (1, 2), (2, 3), (0, 2), (1, 3)], costs=[1, 1, 1, 5, 5], start=0)
    got = solve(inst, "bqm:qpu")
    assert stand_in.calls[0]["num_reads"] == bqm_module.QPU_READS
    assert got.status is Status.FEASIBLE and got.order == [0, 1, 2, 3] and got.cost == 3.0


def test_qpu_without_feasible_sample_is_unknown(monkeypatch):
    """Tests that a QPU answer whose samples are all infeasible is UNKNOWN, not infeasible."""
    monkeypatch.setenv("DWAVE_API_TOKEN", "local-test-token")
    inst = make(3, True, [(0, 1), (1, 2), (2, 0)])
    stand_in = LocalStandInQPUSampler(only_infeasible_above=penalty_strength(inst))
    monkeypatch.setattr(bqm_module, "make_qpu_sampler", lambda: stand_in)
    got = solve(inst, "bqm:qpu")
    assert got.status is Status.UNKNOWN and got.info["reason"] == "no feasible sample"
    assert got.info["samples"] > 0 and got.info["routes"] == 0


def test_qpu_refuses_large_instances():
    """Tests that bqm:qpu refuses instances above QPU_MAX_NODES (no embedding would be found)."""
    n = bqm_module.QPU_MAX_NODES + 1
    inst = make(n, True, [(k, (k + 1) % n) for k in range(n)])
    assert "at most" in BqmBackend().refusal(inst, "qpu")


def test_linear_terms_count_nonzero_biases():
    """Tests that the size figures count variables and nonzero terms of the built model."""
    inst = make(3, False, [(0, 1), (1, 2)], start=0)
    bqm, enc, _ = compile_bqm(inst)
    sizes = bqm_sizes(bqm)
    assert sizes["variables"] == enc.num_free == 4
    assert sizes["quadratic_terms"] == bqm.num_interactions
    assert sizes["linear_terms"] == int(np.count_nonzero([bqm.get_linear(v) for v in bqm.variables]))


def test_stop_request_ends_annealing_with_the_best_route_so_far():
    """Tests that a stop request (the first Ctrl-C) ends bqm:anneal early and still returns a verified route."""
    import threading
    import time

    from routec.compiler.interrupt import request_stop

    inst = make(5, True, [(i, j) for i in range(5) for j in range(5) if i != j])
    timer = threading.Timer(0.3, request_stop)
    timer.start()
    t0 = time.perf_counter()
    got = solve(inst, "bqm:anneal", time_limit=30)
    timer.join()
    assert time.perf_counter() - t0 < 5
    assert got.status is Status.FEASIBLE and got.info.get("interrupted")


# ------------------------------------------------------------------ annealing controls and reproducibility
def complete5() -> Instance:
    rng = np.random.default_rng(4)
    arcs = [(i, j) for i in range(5) for j in range(5) if i != j]
    return make(5, True, arcs, costs=rng.integers(1, 9, len(arcs)))


@pytest.mark.parametrize("time_limit", [None, 0.5])
def test_same_seed_gives_the_same_answer(time_limit):
    """Tests that bqm:anneal with a seed returns the same samples and route twice, whatever the time limit."""
    from routec.compiler.options import SolveOptions

    options = SolveOptions(seed=11, reads=20, sweeps=200)
    runs = [BqmBackend().solve(complete5(), "anneal", time_limit=time_limit, options=options) for _ in range(2)]
    assert runs[0].order == runs[1].order and runs[0].order is not None
    assert runs[0].info["energy"] == runs[1].info["energy"] and runs[0].info["routes"] == runs[1].info["routes"]
    assert runs[0].info["reads"] == 20 and runs[0].info["sweeps"] == 200 and runs[0].info["seed"] == 11


def test_seed_alone_fixes_the_number_of_reads():
    """Tests that a seed without --reads switches to the reproducible regime (ANNEAL_READS reads, not time-driven)."""
    from routec.backends.dimod.annealing import ANNEAL_READS
    from routec.compiler.options import SolveOptions

    got = BqmBackend().solve(complete5(), "anneal", time_limit=1.0, options=SolveOptions(seed=3))
    assert got.info["reads"] == ANNEAL_READS and got.info["cut_short"] is False


def test_penalty_option_sets_the_strength():
    """Tests that --penalty replaces the proven bound in the model the annealer samples."""
    from routec.compiler.options import SolveOptions

    inst = complete5()
    got = BqmBackend().solve(inst, "anneal", options=SolveOptions(seed=1, reads=5, penalty=123.0))
    assert got.info["penalty"] == 123.0
    bqm, _, strength = compile_bqm(inst, 123.0)
    assert strength == 123.0 and bqm.offset == pytest.approx(123.0 * (2 * 4))  # 8 one-hot rules (anchor fixed)


def test_options_a_solver_does_not_read_are_named():
    """Tests that bqm:exact reads no options (its proof needs the proven bound) and bqm:qpu no seed."""
    from routec.compiler.options import SolveOptions

    assert BqmBackend().unsupported_options("exact", SolveOptions(penalty=2.0)) == {"penalty"}
    assert BqmBackend().unsupported_options("qpu", SolveOptions(seed=1, reads=10)) == {"seed"}
    assert BqmBackend().unsupported_options("anneal", SolveOptions(seed=1, reads=10, sweeps=5, penalty=1)) == set()


# ------------------------------------------------------------------ QUBO / Ising export
@pytest.mark.parametrize("fmt, suffix", [("coo", ".coo"), ("json", ".json"), ("bqm", ".bqm")])
def test_every_export_format_has_the_energies_of_the_model(tmp_path, fmt, suffix):
    """Tests that the COO, Ising JSON and dimod files give the compiled BQM's energy on random assignments."""
    import json

    from routec.backends.dimod.export import read_coo, write_bqm_file

    inst = complete5()
    bqm, _, _ = compile_bqm(inst)
    path = tmp_path / f"m{suffix}"
    sizes = write_bqm_file(inst, str(path), fmt)
    assert sizes["quadratic_terms"] == bqm.num_interactions
    rng = np.random.default_rng(0)
    samples = [{v: int(rng.integers(2)) for v in bqm.variables} for _ in range(20)]
    if fmt == "coo":
        back = read_coo(str(path))
        assert dimod.serialization.coo.load(path.read_text().splitlines()).num_variables == bqm.num_variables
        energies = [back.energy(s) for s in samples]
    elif fmt == "bqm":
        back = dimod.BinaryQuadraticModel.from_file(path.open("rb"))
        energies = [back.energy(s) for s in samples]
    else:
        doc = json.loads(path.read_text())
        assert doc["vartype"] == "SPIN" and doc["labels"] == list(bqm.variables)
        energies = [doc["offset"] + sum(b * (2 * s[v] - 1) for v, b in doc["h"].items())
                    + sum(w * (2 * s[u] - 1) * (2 * s[v] - 1) for u, v, w in doc["J"]) for s in samples]
    for s, e in zip(samples, energies):
        assert e == pytest.approx(bqm.energy(s), rel=1e-12, abs=1e-9)


def test_coo_numbers_are_plain_decimals():
    """Tests that COO biases never use exponent notation (dimod's COO reader would skip such lines)."""
    from routec.backends.dimod.export import plain

    for x in (1e-7, 3.5e12, -2.0, 0.1 + 0.2):
        text = plain(x)
        assert "e" not in text.lower() and float(text) == x


def test_compile_format_on_the_command_line(tmp_path, capsys):
    """Tests routec compile --target bqm --format: files by suffix, usage errors for the rest."""
    from pathlib import Path

    from routec.cli import main

    square = str(Path(__file__).resolve().parent.parent / "examples" / "square.route")
    assert main(["compile", square, "--target", "bqm", "--format", "coo", "-o", str(tmp_path / "q.coo")]) == 0
    assert (tmp_path / "q.coo").read_text().startswith("# vartype=BINARY")
    assert main(["compile", square, "--target", "bqm", "--format", "json", "-o", str(tmp_path / "q.coo")]) == 2
    assert main(["compile", square, "--target", "cqm", "--format", "coo", "-o", str(tmp_path / "q.coo")]) == 2
    capsys.readouterr()


def test_solve_sampler_flags_on_the_command_line(tmp_path, capsys):
    """Tests solve --seed/--reads/--sweeps/--penalty: the same seed, the same JSON route; refusals and bad values."""
    import json
    from pathlib import Path

    from routec.cli import main

    square = str(Path(__file__).resolve().parent.parent / "examples" / "square.route")
    args = ["solve", square, "-b", "bqm:anneal", "--seed", "3", "--reads", "20", "--sweeps", "100", "--penalty", "9",
            "--json"]
    outs = []
    for _ in range(2):
        assert main(args) == 0
        outs.append(json.loads(capsys.readouterr()[0]))
    assert outs[0]["route"] == outs[1]["route"] and outs[0]["cost"] == outs[1]["cost"]
    assert main(["solve", square, "-b", "bqm:exact", "--penalty", "9"]) == 3  # exact reads no options
    assert "no use for --penalty" in capsys.readouterr()[1]
    bad = tmp_path / "emb.json"
    bad.write_text("{")
    assert main(["solve", square, "-b", "bqm:anneal", "--embedding", str(bad)]) == 1
    assert "emb.json:1:2" in capsys.readouterr()[1]
    for flag, value in (("--reads", "0"), ("--sweeps", "x"), ("--penalty", "nan"), ("--penalty", "-1")):
        with pytest.raises(SystemExit) as stopped:
            main(["solve", square, "-b", "bqm:anneal", flag, value])
        assert stopped.value.code == 2
    capsys.readouterr()


def test_export_formats_write_the_reduced_model(tmp_path, capsys):
    """Tests that --format coo of a groups problem holds the same variables as the .bqm compile writes (after the reductions)."""
    from pathlib import Path

    from routec.backends.dimod.export import read_coo
    from routec.cli import main

    groups = str(Path(__file__).resolve().parent.parent / "examples" / "groups_bracket.route")
    assert main(["compile", groups, "--target", "bqm", "-o", str(tmp_path / "g.bqm")]) == 0
    assert main(["compile", groups, "--target", "bqm", "--format", "coo", "-o", str(tmp_path / "g.coo")]) == 0
    capsys.readouterr()
    whole = dimod.BinaryQuadraticModel.from_file((tmp_path / "g.bqm").open("rb"))
    coo = read_coo(str(tmp_path / "g.coo"))
    assert set(coo.variables) == set(whole.variables) and coo.num_interactions == whole.num_interactions

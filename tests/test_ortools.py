"""The OR-Tools routing backend: its model agrees with the evaluator, its routes are valid and good."""

from __future__ import annotations

import threading
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from interrupting import interrupt_solve
from routec.backends.ortools import lns as ortools_lns
from routec.backends.ortools import OrtoolsBackend
from routec.backends.ortools.first import circuit_route
from routec.backends.ortools.lns import CircuitLns, solve_until_stopped
from routec.backends.ortools.model import SCALED_ARC_MAX, cost_scale, scaled_costs
from routec.backends.search.paths import find_route
from routec.compiler.instance import Instance, same_cost
from routec.compiler.interrupt import request_stop
from routec.compiler.registry import get_backend
from routec.compiler.solution import Status
from routec.compiler.solving import solve
from routec.compiler.solving import export_model
from strategies import handed, brute_force, instances

pytest.importorskip("ortools")

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
FAST = 0.1  # seconds per solve in property tests
#: Solving tests run half the profile's examples (each solve takes FAST seconds).
SOLVE_EXAMPLES = max(10, settings.default.max_examples // 2)


def make(n, arcs, closed=False, start=None, end=None, directed=False) -> Instance:
    """An instance from (a, b, cost) triples; undirected unless ``directed``."""
    tails, heads, costs = [], [], []
    for a, b, c in arcs:
        tails.append(a), heads.append(b), costs.append(c)
        if not directed:
            tails.append(b), heads.append(a), costs.append(c)
    return Instance(
        name="t", names=tuple(f"v{k}" for k in range(n)), closed=closed,
        tails=np.array(tails, dtype=np.int64), heads=np.array(heads, dtype=np.int64),
        costs=np.array(costs, dtype=float), start=start, end=end,
    )


def exact_optimum(inst: Instance) -> float | None:
    sol = solve(inst, "exact")
    return sol.cost if sol.status is Status.OPTIMAL else None


def test_backend_declares_a_heuristic_with_every_feature():
    """Tests that ortools is registered as a heuristic routing solver supporting every feature."""
    backend, solver = get_backend("ortools")
    assert isinstance(backend, OrtoolsBackend)
    assert solver == "routing" and backend.solvers == ("routing",)
    assert "routing" not in backend.exact_solvers
    assert backend.available("routing") is None


# The model cost of every order equals the evaluator: tests/test_conformance.py (one suite, every backend).


@given(inst=instances(max_n=7))
def test_domains_hold_exactly_the_listed_arcs(inst):
    """Tests that each NextVar domain allows a node-to-node step iff that arc is listed."""
    inst = handed(inst, "ortools")
    model = OrtoolsBackend().compile(inst, "routing")
    if model.empty_domains:  # a node with no way on: the model fails, and no order exists either
        assert brute_force(inst) is None
        return
    for i in range(inst.n):
        if i == model.depot:
            continue
        var = model.routing.NextVar(model.manager.NodeToIndex(i))
        for j in range(inst.n):
            if j != i and j != model.depot:
                assert bool(var.Contains(model.manager.NodeToIndex(j))) == inst.has_arc(i, j)


@settings(max_examples=SOLVE_EXAMPLES)
@given(inst=instances(max_n=7))
def test_routes_are_valid_and_never_beat_the_optimum(inst):
    """Tests that a solve finds a route exactly when one exists, never cheaper than the optimum."""
    best = exact_optimum(inst)
    sol = solve(inst, "ortools", time_limit=FAST)  # the core verifies the route
    if best is None:  # the static analysis proves some (infeasible at once), the search the rest
        assert sol.status in (Status.UNKNOWN, Status.INFEASIBLE) and sol.order is None
    else:
        assert sol.status is Status.FEASIBLE
        assert sol.cost >= best - 1e-6


def test_finds_the_optimum_on_tiny_instances():
    """Tests that with a short time limit all of 20 feasible tiny instances are solved optimally.

    One closed 7-node solve first, unchecked: the first in a process pays the lazy imports and the
    start-up of the routing solver and CP-SAT's neighbourhood search inside its 0.1 s (run alone,
    this test failed 19 / 20 on every commit tried: its first instance, 7 nodes, closed)."""
    solve(make(7, [(a, b, 1.0 + a + b) for a in range(7) for b in range(a + 1, 7)], closed=True), "ortools",
          time_limit=FAST)
    rng = np.random.default_rng(7)
    hits = total = 0
    while total < 20:
        n = int(rng.integers(3, 8))
        pairs = [(a, b, float(rng.random() * 10)) for a in range(n) for b in range(a + 1, n) if rng.random() < 0.7]
        inst = make(n, pairs, closed=bool(rng.integers(2)))
        best = brute_force(inst)
        if best is None:
            continue
        total += 1
        hits += same_cost(solve(inst, "ortools", time_limit=FAST).cost, best)
    assert hits == 20


@pytest.mark.parametrize(
    "inst, cost",
    [
        (make(1, [], closed=False), 0.0),
        (make(1, [], closed=True), 0.0),
        (make(2, [(0, 1, 2.5)], closed=False), 2.5),
        (make(2, [(0, 1, 2.5)], closed=True), 5.0),
        (make(2, [(1, 0, 1.5), (0, 1, 4.0)], closed=True, directed=True), 5.5),
        (make(2, [(1, 0, 1.5)], closed=False, directed=True), 1.5),
        (make(3, [(0, 1, 1), (1, 2, 1), (0, 2, 5)], closed=False, start=1), 6.0),
        (make(3, [(0, 1, 1), (1, 2, 1), (0, 2, 5)], closed=False, end=0), 2.0),
    ],
    ids=["open1", "closed1", "open2", "closed2", "closed2-directed", "open2-directed", "fixed-start", "fixed-end"],
)
def test_small_edge_cases_reach_their_optimum(inst, cost):
    """Tests n = 1 and n = 2, open and closed, directed arcs and fixed ends."""
    sol = solve(inst, "ortools", time_limit=FAST)
    assert sol.status is Status.FEASIBLE and same_cost(sol.cost, cost)


def test_no_route_gives_unknown_at_once():
    """Tests that a graph without a Hamiltonian path ends at once: proven by the analysis, or by the search."""
    star = make(4, [(0, 1, 1), (0, 2, 1), (0, 3, 1)])
    sol = solve(star, "ortools", time_limit=5)
    assert sol.status is Status.INFEASIBLE and sol.order is None and sol.time_s < 1
    assert "no route can exist" in sol.info["reason"]
    searched = solve(star, "ortools", time_limit=5, static_check=False)
    assert searched.status is Status.UNKNOWN and searched.time_s < 1
    assert "no route exists" in searched.info["reason"]


def test_warm_start_is_used_and_a_bad_one_is_rejected():
    """Tests that a valid warm start seeds the search and an invalid one is reported and ignored."""
    ring = make(5, [(k, (k + 1) % 5, 1.0 + k) for k in range(5)], closed=True)
    good = solve(ring, "ortools", time_limit=FAST, warm_start=[0, 1, 2, 3, 4])
    assert good.info["first_route"] == "warm start" and good.info["warm_start"] == "used"
    bad = solve(ring, "ortools", time_limit=FAST, warm_start=[0, 2, 1, 3, 4])
    assert bad.info["warm_start"] == "rejected by the model" and bad.status is Status.FEASIBLE


def test_cost_scale_keeps_arcs_inside_the_documented_range():
    """Tests that the largest scaled arc lies in (SCALED_ARC_MAX / 10, SCALED_ARC_MAX], and 0 costs get scale 1."""
    for top in (1e-7, 0.3, 1.0, 7.25, 123456.0):
        scaled = top * cost_scale(np.array([0.0, top]))
        assert SCALED_ARC_MAX / 10 < scaled <= SCALED_ARC_MAX * (1 + 1e-12)
    assert cost_scale(np.array([0.0, 0.0])) == 1


def test_export_writes_a_summary_and_returns_sizes(tmp_path):
    """Tests that export writes the text summary in one piece and reports the model's size."""
    inst = make(3, [(0, 1, 1.0), (1, 2, 2.0)], closed=False, start=0)
    path = tmp_path / "model.txt"
    figures = export_model(inst, "ortools", str(path))  # the open path arrives as a tour (2 dummies)
    text = path.read_text()
    assert "2 added by the core's reductions" in text and "cost scale: 100000000" in text
    assert figures["nodes"] == 5 and figures["routing_nodes"] == 5
    assert list(tmp_path.iterdir()) == [path]


def test_path_search_finds_routes_on_a_sparse_grid():
    """Tests that the depth-first search finds a Hamiltonian path on a 6 × 6 grid graph with fixed ends."""
    k = 6
    arcs = [(r * k + c, r * k + c + 1, 1.0) for r in range(k) for c in range(k - 1)]
    arcs += [(r * k + c, (r + 1) * k + c, 1.0) for r in range(k - 1) for c in range(k)]
    grid = make(k * k, arcs, start=0, end=k - 1)
    found = find_route(grid)
    assert found.order is not None and grid.is_feasible(found.order)


@given(inst=instances(max_n=6), data=st.data())
def test_circuit_model_of_every_order_matches_the_evaluator(inst, data):
    """Tests that the CP-SAT circuit model accepts an order iff the evaluator does, at its scaled cost."""
    from ortools.sat.python import cp_model

    inst = handed(inst, "ortools")
    if inst.n < 2:
        return  # a closed 1-node route uses no arc: the LNS is never run on it
    scale = cost_scale(inst.costs)
    lns = CircuitLns(inst, scaled_costs(inst.costs, scale).tolist())
    order = data.draw(st.permutations(range(inst.n)))
    cycle = list(order)
    used = set(zip(cycle, cycle[1:] + cycle[:1]))
    for (a, b), lit in zip(lns.pairs, lns.lits):
        lns.model.Add(lit == int((a, b) in used))
    solver = cp_model.CpSolver()
    solver.parameters.num_workers = 1
    status = solver.Solve(lns.model)
    if inst.is_feasible(order):
        assert status == cp_model.OPTIMAL
        assert abs(solver.ObjectiveValue() / scale - inst.cost(order)) <= inst.n * 0.5 / scale + 1e-9
        assert inst.canonical(lns.order_from(solver, order[0])) == inst.canonical(order)
    else:
        assert status == cp_model.INFEASIBLE


def test_small_instances_stop_early_with_a_proven_route():
    """Tests that a 12-node instance ends long before its limit, at the brute-force optimum, with the proof noted."""
    rng = np.random.default_rng(3)
    pts = rng.random((12, 2))
    pairs = [(a, b, float(np.hypot(*(pts[a] - pts[b])))) for a in range(12) for b in range(a + 1, 12)
             if rng.random() < 0.5 or b == a + 1]
    inst = make(12, pairs, closed=False)
    sol = solve(inst, "ortools", time_limit=20)
    assert sol.time_s < 5 and sol.status is Status.FEASIBLE and "proven_optimal" in sol.info
    assert same_cost(sol.cost, solve(inst, "exact").cost)


def test_neighbourhood_search_improves_a_paper_route():
    """Tests that the CP-SAT neighbourhood search lowers door106's first route and keeps it valid."""
    inst = _paper("door106")
    first, _ = circuit_route(inst, 10)
    lns = CircuitLns(inst, scaled_costs(inst.costs, cost_scale(inst.costs)).tolist())
    seen: list[list[int]] = []
    result = lns.improve(first, time.perf_counter() + 1.0, lambda: False, seen.append)
    assert inst.is_feasible(result.order) and inst.cost(result.order) < inst.cost(first)
    assert result.improvements == len(seen) >= 1 and seen[-1] == result.order


def test_a_running_cp_sat_solve_stops_soon_after_the_request():
    """Tests that solve_until_stopped ends a 30 s CP-SAT solve within 1 s of stop() turning true."""
    from ortools.sat.python import cp_model

    inst = _paper("hemisphere194")
    lns = CircuitLns(inst, scaled_costs(inst.costs, cost_scale(inst.costs)).tolist())
    solver = cp_model.CpSolver()
    solver.parameters.max_time_in_seconds = 30
    solver.parameters.num_workers = 1
    solver.parameters.catch_sigint_signal = False
    t0 = time.perf_counter()
    solve_until_stopped(solver, lns.model, lambda: time.perf_counter() - t0 > 0.5)
    assert time.perf_counter() - t0 < 1.5


def test_ctrl_c_during_the_cp_sat_phase_returns_within_two_seconds(monkeypatch):
    """Tests that a stop request while the CP-SAT neighbourhood search runs ends the solve within 2 s."""
    inst = _paper("bear149")
    phases: list[str] = []
    original = ortools_lns.CircuitLns.improve

    def tracked(self, *args, **kwargs):
        phases.append("lns started")
        return original(self, *args, **kwargs)

    monkeypatch.setattr(ortools_lns.CircuitLns, "improve", tracked)
    asked: list[float] = []

    def interrupt():
        asked.append(time.perf_counter())
        request_stop()

    timer = threading.Timer(2.0, interrupt)
    timer.start()
    try:
        sol = solve(inst, "ortools", time_limit=30)
    finally:
        timer.cancel()
    assert phases == ["lns started"] and sol.info.get("interrupted")
    assert sol.status is Status.FEASIBLE and len(sol.order) == inst.n
    assert time.perf_counter() - asked[0] < 2.0


def test_sigint_during_the_cp_sat_phase_prints_the_route():
    """Tests that SIGINT to `routec solve` in the CP-SAT phase prints a verified route and exits 130 within 2 s."""
    # start-up (≈1.5 s), DFS (< 0.1 s), then the CP-SAT phase runs to 48 s
    run = interrupt_solve(EXAMPLES / "paper" / "bear149.route", "ortools", after_s=4)
    assert run.returncode == 130 and "Traceback" not in run.stderr
    assert run.data["status"] == "feasible" and run.data["interrupted"] and len(run.data["route"]) == 149
    assert run.seconds_to_stop < 2.0


def test_path_search_stops_when_asked():
    """Tests that the depth-first search gives up at once, without a proof, when stop() is true."""
    k = 12
    arcs = [(r * k + c, r * k + c + 1, 1.0) for r in range(k) for c in range(k - 1)]
    arcs += [(r * k + c, (r + 1) * k + c, 1.0) for r in range(k - 1) for c in range(k)]
    grid = make(k * k, arcs, start=0, end=1)  # a corner to its neighbour: hard for a DFS
    t0 = time.perf_counter()
    found = find_route(grid, stop=lambda: time.perf_counter() - t0 > 0.2)
    assert time.perf_counter() - t0 < 1.0 and not found.proven_none


def _paper(name: str) -> Instance:
    """A paper-scale part as the OR-Tools backend gets it: a tour through the core's dummy node."""
    import routec

    return handed(routec.lower(routec.load(str(EXAMPLES / "paper" / f"{name}.route"))), "ortools")


@pytest.mark.parametrize("route", ["closed", "open", "open from v3 to v7"])
def test_a_complete_directed_matrix_starts_from_its_nearest_neighbour_route(route):
    """Tests that a complete directed instance's first route is the nearest-neighbour order (a route
    by construction; the look-ahead DFS found none on a 1,000-node matrix in 20 s), ends respected."""
    import numpy as np
    from routec.backends.ortools.backend import nearest_neighbour_route
    from routec.compiler.instance import Instance
    from routec.compiler.solving import solve

    n = 30
    rng = np.random.default_rng(7)
    ii, jj = np.nonzero(~np.eye(n, dtype=bool))
    start, end = (3, 7) if route.startswith("open from") else (None, None)
    inst = Instance("ra", tuple(f"v{k}" for k in range(n)), route == "closed", ii, jj,
                    rng.integers(1, 100, len(ii)).astype(float), start=start, end=end)
    assert inst.complete and not inst.symmetric
    order = nearest_neighbour_route(inst)
    assert inst.is_feasible(order) and sorted(order) == list(range(n))
    if start is not None:
        assert order[0] == start and order[-1] == end
    sol = solve(inst, "ortools", time_limit=2)
    assert sol.status.value == "feasible" and inst.is_feasible(sol.order)

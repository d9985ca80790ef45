"""The MIP backend: its model agrees with the evaluator, and mip:highs / mip:gurobi prove the optimum."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from interrupting import interrupt_solve
from routec.backends.mip import model as mip_model
from routec.backends.mip import MipBackend
from routec.backends.mip.heuristic import ModelGraph, improve, patch
from routec.backends.mip.incumbent import Incumbent
from routec.backends.mip.solvers import GUROBI_SIZE_LIMIT, licence_file, new_highs
from routec.compiler.backend import missing_modules
from routec.compiler.errors import BackendUnavailable, RoutecError
from routec.compiler.instance import Instance, same_cost
from routec.compiler.interrupt import interruptible, request_stop
from routec.compiler.lower import lower
from routec.compiler.solution import Status
from routec.compiler.solving import solve
from routec.compiler.solving import export_model
from strategies import handed, brute_force, instances

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
HAS_GUROBI = missing_modules((("gurobipy", "gurobipy"),)) is None
SOLVERS = ["mip:highs", pytest.param("mip:gurobi", marks=pytest.mark.skipif(not HAS_GUROBI, reason="no gurobipy"))]
PIP_LICENCE = HAS_GUROBI and licence_file() is None


def make(n: int, arcs: list[tuple[int, int, float]], closed: bool, directed: bool = False, start=None, end=None):
    """A small instance from (i, j, cost) triples; undirected ones contribute both arcs."""
    if not directed:
        arcs = arcs + [(j, i, c) for i, j, c in arcs]
    t, h, c = (np.array(v, dtype=float if k == 2 else np.int64) for k, v in enumerate(zip(*arcs))) if arcs else (
        np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0))
    return Instance(name="small", names=tuple(f"v{k}" for k in range(n)), closed=closed,
                    tails=t, heads=h, costs=c, start=start, end=end)


def dense(n: int, seed: int = 0, closed: bool = True) -> Instance:
    """Every ordered pair of n random points in a 1000 × 1000 square, rounded Euclidean costs."""
    p = np.random.default_rng(seed).random((n, 2)) * 1000
    i, j = np.nonzero(~np.eye(n, dtype=bool))
    return Instance(name=f"dense{n}", names=tuple(f"v{k}" for k in range(n)), closed=closed,
                    tails=i, heads=j, costs=np.rint(np.linalg.norm(p[i] - p[j], axis=1)))


def highs_objective_with_route_fixed(form: mip_model.Formulation, values: np.ndarray) -> float | None:
    """The model's optimum with every route variable fixed to ``values`` (None when infeasible)."""
    if form.num_cols == 0:
        return 0.0
    from routec.backends.mip.solvers import highs_model

    h = highs_model(form)
    k = np.arange(form.num_route, dtype=np.int32)
    h.changeColsBounds(len(k), k, values, values)
    h.run()
    if h.getModelStatus().name != "kOptimal":
        return None
    return h.getInfo().objective_function_value


# ------------------------------------------------------------------ optimum agreement
@pytest.mark.parametrize("spec", SOLVERS)
@given(inst=instances(max_n=7))
def test_reaches_the_exact_optimum(spec, inst):
    """Tests that the solver proves the same optimum, or the same infeasibility, as Held–Karp."""
    ref = solve(inst, "exact")
    got = solve(inst, spec, time_limit=30)
    if ref.status is Status.INFEASIBLE:
        assert got.status is Status.INFEASIBLE
    else:
        assert got.status is Status.OPTIMAL
        assert same_cost(got.cost, ref.cost)
        assert same_cost(got.bound, ref.cost)


# ------------------------------------------------------------------ encoding agreement
# The model of every order equals the evaluator: tests/test_conformance.py (one suite, every backend).


@given(inst=instances(min_n=2, max_n=6))
def test_counted_size_is_the_built_size(inst):
    """Tests that the licence check's cheap count equals the built DFJ model's size."""
    inst = handed(inst, "mip")
    form = mip_model.build(inst, "dfj")
    assert mip_model.model_size(inst) == (form.num_cols, form.num_rows)


# ------------------------------------------------------------------ small cases by hand
@pytest.mark.parametrize("spec", SOLVERS)
@pytest.mark.parametrize(
    "inst, cost",
    [
        (make(1, [], closed=True), 0.0),
        (make(1, [], closed=False, start=0, end=0), 0.0),
        (make(2, [(0, 1, 3.0)], closed=True), 6.0),  # a → b → a uses the edge both ways
        (make(2, [(0, 1, 3.0), (1, 0, 5.0)], closed=True, directed=True), 8.0),
        (make(2, [(0, 1, 3.0)], closed=True, directed=True), None),  # no way back
        (make(2, [(0, 1, 3.0)], closed=False, end=0), 3.0),
        (make(2, [(0, 1, 3.0)], closed=False, directed=True, start=1), None),
        (make(2, [], closed=False), None),
        (make(3, [(0, 1, 1.0), (1, 2, 1.0)], closed=True), None),
        (make(3, [(0, 1, 1.0), (1, 2, 1.0)], closed=False, start=1), None),
    ],
)
def test_tiny_and_edge_cases(spec, inst, cost):
    """Tests n = 1 and n = 2, open and closed, against hand-computed optima (None = no route)."""
    got = solve(inst, spec, time_limit=10)
    if cost is None:
        assert got.status is Status.INFEASIBLE and brute_force(inst) is None
    else:
        assert got.status is Status.OPTIMAL and same_cost(got.cost, cost)


# ------------------------------------------------------------------ export
@given(inst=instances(max_n=6), suffix=st.sampled_from([".lp", ".mps"]))
def test_exported_file_solves_to_the_optimum(tmp_path_factory, inst, suffix):
    """Tests that the .lp / .mps file, read back by HiGHS with no callback, has the exact optimum."""
    path = tmp_path_factory.mktemp("mip") / f"model{suffix}"
    sizes = export_model(inst, "mip", str(path))
    assert set(sizes) == {"variables", "binary_variables", "constraints", "nonzeros"}
    assert [p.name for p in path.parent.iterdir()] == [path.name]  # no temporary file left behind
    h = new_highs()
    h.readModel(str(path))
    h.run()
    best = brute_force(inst)
    if best is None:
        assert h.getModelStatus().name == "kInfeasible"
    else:
        assert h.getModelStatus().name == "kOptimal"
        assert same_cost(h.getInfo().objective_function_value, best)


def test_export_refuses_other_suffixes(tmp_path):
    """Tests that export names the accepted suffixes instead of guessing a format."""
    with pytest.raises(RoutecError, match=r"\.lp or \.mps"):
        MipBackend().export(make(3, [(0, 1, 1.0)], closed=True), str(tmp_path / "model.txt"))
    assert list(tmp_path.iterdir()) == []


def test_compile_returns_a_pyomo_model():
    """Tests that compile gives a Pyomo ConcreteModel with one variable per formulation column."""
    import pyomo.environ as pyo

    inst = make(4, [(0, 1, 1.0), (1, 2, 1.0), (2, 3, 1.0), (3, 0, 1.0)], closed=True)
    model = MipBackend().compile(inst, "highs")
    assert isinstance(model, pyo.ConcreteModel)
    assert len(model.v) == mip_model.build(inst, "flow").num_cols


# ------------------------------------------------------------------ licence, time, warm start
@pytest.mark.skipif(not PIP_LICENCE, reason="needs gurobipy on its bundled size-limited licence")
def test_size_limited_licence_is_reported_not_raised():
    """Tests that a model over the pip licence's limit is BackendUnavailable, up front and at solve time."""
    inst = dense(80)
    assert mip_model.model_size(inst)[0] > GUROBI_SIZE_LIMIT
    with pytest.raises(BackendUnavailable, match="GRB_LICENSE_FILE.*mip:highs"):
        solve(inst, "mip:gurobi")
    with pytest.raises(BackendUnavailable, match="size-limited"):
        MipBackend().solve(inst, "gurobi")  # past the refusal: Gurobi's own error 10010
    assert MipBackend().refusal(inst, "highs") is None


def test_time_limit_is_honoured_overall():
    """Tests that the time limit covers every re-solve and a warm start is returned when nothing better is proven."""
    inst = dense(150, seed=3)
    warm = list(range(inst.n))
    t0 = time.perf_counter()
    got = solve(inst, "mip:highs", time_limit=0.3, warm_start=warm)
    assert time.perf_counter() - t0 < 2.0
    assert got.status in (Status.FEASIBLE, Status.OPTIMAL)
    assert got.cost <= inst.cost(warm)
    assert got.bound is None or got.bound <= got.cost


@pytest.mark.parametrize("spec", SOLVERS)
def test_warm_start_keeps_the_optimum(spec):
    """Tests that a feasible warm start, or an infeasible one (ignored), leaves the proven optimum unchanged."""
    inst = dense(12, seed=1)
    best = solve(inst, "exact").cost
    for warm in (list(range(12)), [0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10]):
        got = solve(inst, spec, warm_start=warm)
        assert got.status is Status.OPTIMAL and same_cost(got.cost, best)


# ------------------------------------------------------------------ always a route to report
def two_matching(form: mip_model.Formulation) -> np.ndarray | None:
    """An integer solution of the degree rows alone (no subtour cut): usually several subtours."""
    from routec.backends.mip.solvers import highs_model

    h = highs_model(form)
    h.run()
    if h.getModelStatus().name != "kOptimal":
        return None
    return np.asarray(h.getSolution().col_value)


@given(inst=instances(min_n=3, max_n=9))
def test_patched_subtours_and_local_search_give_routes(inst):
    """Tests that joining an integer solution's subtours, then 2-opt / Or-opt, gives routes the evaluator accepts."""
    inst = handed(inst, "mip")
    form = mip_model.build(inst, "dfj")
    x = two_matching(form) if form.num_route else None
    if x is None:
        return
    graph = ModelGraph.of(form)
    walk = patch(graph, mip_model.cycles(form, np.rint(x)))
    if walk is None:  # no two-arc exchange joins them: nothing is claimed
        return
    assert sorted(walk) == list(range(form.num_nodes))
    order = mip_model.tour_order(form, [walk])
    assert inst.violations(order) == [] and same_cost(inst.cost(order), graph.walk_cost(walk))
    better = mip_model.tour_order(form, [improve(graph, walk, time.perf_counter() + 5)])
    assert inst.violations(better) == [] and inst.cost(better) <= inst.cost(order) + 1e-9


@given(inst=instances(min_n=2, max_n=6), data=st.data())
def test_incumbent_keeps_only_cheaper_verified_routes(inst, data):
    """Tests that the incumbent takes a route only if the evaluator accepts it and it is cheaper."""
    inst = handed(inst, "mip")
    seen = []
    best = Incumbent(mip_model.build(inst, "dfj"), on_better=seen.append)
    costs = []
    for _ in range(4):
        order = data.draw(st.lists(st.integers(0, inst.n - 1), min_size=inst.n, max_size=inst.n))
        kept = best.offer(order)
        assert kept == (inst.is_feasible(order) and inst.cost(order) < min(costs, default=float("inf")))
        if kept:
            costs.append(inst.cost(order))
    assert len(seen) == len(costs) and (not seen or seen[-1] == best.order)
    assert best.cost == min(costs, default=float("inf"))


def test_chained_lk_improves_the_first_route_of_a_dense_instance():
    """Tests that the incumbent's chained LK (dense graphs) turns the identity order of 120 random
    points into a verified route well below it, and reports every better route it keeps."""
    inst = dense(120, seed=3)
    seen = []
    best = Incumbent(mip_model.build(inst, "dfj"), on_better=seen.append)
    assert best.offer(list(range(inst.n)))
    start = best.cost
    assert best.kicked(time.perf_counter() + 0.5)
    assert inst.is_feasible(best.order) and same_cost(best.cost, inst.cost(best.order))
    assert best.cost < 0.5 * start  # a random order of 120 points is about 5× the optimum
    assert len(seen) >= 2 and seen[-1] == best.order


def test_time_out_on_a_sparse_instance_still_reports_a_route():
    """Tests that door106, where the path search alone finds nothing, has a route at a 1.5 s limit."""
    import routec

    inst = lower(routec.load(str(EXAMPLES / "paper" / "door106.route")))
    t0 = time.perf_counter()
    got = solve(inst, "mip:highs", time_limit=1.5)
    assert time.perf_counter() - t0 < 1.5 * 1.1 + 0.5
    assert got.status in (Status.FEASIBLE, Status.OPTIMAL) and len(got.route) == 106
    assert got.bound is not None and got.bound <= got.cost


def test_time_limit_holds_on_a_hard_instance(tsplib_dir):
    """Tests that a 2 s limit on kroA200 (8 s to prove) returns a route within 2.2 s + 0.5 s."""
    from routec.dsl.tsplib import load_tsplib

    inst = lower(load_tsplib(tsplib_dir / "kroA200.tsp"))
    t0 = time.perf_counter()
    got = solve(inst, "mip:highs", time_limit=2)
    assert time.perf_counter() - t0 < 2.2 + 0.5
    assert got.status is Status.FEASIBLE and got.info["reason"] == "time limit"
    assert 0 < got.gap < 0.2


def test_ctrl_c_prints_the_best_route_so_far(tsplib_dir):
    """Tests that Ctrl-C 3 s into a long mip:highs solve prints a verified route, status feasible, exit 130."""
    from routec.dsl.tsplib import load_tsplib

    path = tsplib_dir / "kroA200.tsp"  # 8 s to prove
    run = interrupt_solve(path, "mip:highs", after_s=3, time_limit=120)
    data = run.data
    assert run.returncode == 130 and "Traceback" not in run.stderr and "best found so far" in run.stderr
    assert data["status"] == "feasible" and data["interrupted"]
    inst = lower(load_tsplib(path))
    order = [inst.index(name) for name in data["route"]]
    assert inst.violations(order) == [] and same_cost(inst.cost(order), data["cost"])
    assert run.seconds_to_stop < 5  # HiGHS checks for the interrupt about every second


@pytest.mark.parametrize("spec", SOLVERS)
def test_stop_request_returns_the_incumbent(spec):
    """Tests that a stop requested before the MIP runs returns the first route, as FEASIBLE, and records it."""
    inst = dense(40, seed=2)
    backend = MipBackend()
    with interruptible():
        request_stop()
        raw = backend.solve(inst, spec.split(":")[1], time_limit=60)
    assert raw.status is Status.FEASIBLE and raw.info["reason"] == "interrupted"
    assert inst.is_feasible(raw.order) and raw.order == backend.incumbent


def test_contradictory_highs_answer_is_not_trusted():
    """Tests the case where HiGHS, given a MIP start, said "optimal" at 26 with bound 15 (true optimum 25)."""
    tails = [0, 0, 0, 1, 1, 1, 1, 2, 2, 2, 3, 3, 3, 4, 4, 4, 5, 5, 6, 6, 6, 6, 6]
    heads = [1, 3, 5, 0, 2, 4, 6, 3, 4, 6, 0, 1, 4, 2, 3, 5, 3, 6, 0, 1, 2, 4, 5]
    costs = [5, 7, 5, 8, 5, 9, 1, 0, 1, 0, 7, 1, 5, 2, 9, 4, 7, 5, 2, 7, 3, 7, 6]
    inst = make(7, list(zip(tails, heads, map(float, costs))), closed=True, directed=True)
    got = solve(inst, "mip:highs")
    assert got.status is Status.OPTIMAL and same_cost(got.cost, 25.0) and same_cost(solve(inst, "exact").cost, 25.0)


def _two_triangles() -> Instance:
    """Two triangles joined by two edges: a cycle exists; the triangles are its natural subtours."""
    pairs = [(0, 1), (1, 2), (2, 0), (3, 4), (4, 5), (5, 3), (2, 3), (0, 5)]
    ii = [a for a, _ in pairs] + [b for _, b in pairs]
    jj = [b for _, b in pairs] + [a for a, _ in pairs]
    costs = [1.0] * 6 + [5.0, 5.0] + [1.0] * 6 + [5.0, 5.0]
    return Instance(name="tri", names=tuple(f"v{k}" for k in range(6)), closed=True, tails=ii, heads=jj, costs=costs)


def test_separation_cuts_a_disconnected_support_graph():
    """Tests that an LP point made of two triangles yields the triangle cut (x(δ(S)) = 0 < 2)."""
    f = mip_model.build(_two_triangles(), "dfj")
    x = np.zeros(f.num_cols)
    for k, (a, b) in enumerate(zip(f.route_tails.tolist(), f.route_heads.tolist())):
        if {a, b} <= {0, 1, 2} or {a, b} <= {3, 4, 5}:
            x[k] = 1.0
    sets = mip_model.fractional_cut_sets(f, x)
    assert sets and all(set(s) in ({0, 1, 2}, {3, 4, 5}) for s in sets)


def test_separation_finds_a_fractional_cut_through_the_shrunk_graph():
    """Tests that a connected fractional point whose triangles are joined by 0.5 + 0.5 is cut."""
    f = mip_model.build(_two_triangles(), "dfj")
    x = np.zeros(f.num_cols)
    for k, (a, b) in enumerate(zip(f.route_tails.tolist(), f.route_heads.tolist())):
        if {a, b} <= {0, 1, 2} or {a, b} <= {3, 4, 5}:
            x[k] = 0.75
        elif {a, b} in ({2, 3}, {0, 5}):
            x[k] = 0.5
    sets = mip_model.fractional_cut_sets(f, x)
    assert any(set(s) in ({0, 1, 2}, {3, 4, 5}) for s in sets)


@given(instances(min_n=3, max_n=7, closed=True, directed=False), st.data())
def test_every_separated_set_is_violated(inst, data):
    """Tests that every set the separation returns really has x(δ(S)) < 2 for the LP point given."""
    f = mip_model.build(inst, "dfj")
    if f.num_route == 0:
        return
    x = np.zeros(f.num_cols)
    x[: f.num_route] = data.draw(st.lists(st.sampled_from([0.0, 0.25, 0.5, 1.0]), min_size=f.num_route,
                                          max_size=f.num_route))
    for s in mip_model.fractional_cut_sets(f, x):
        inside = np.zeros(f.num_nodes, bool)
        inside[s] = True
        crossing = inside[f.route_tails] != inside[f.route_heads]
        assert float(x[: f.num_route][crossing].sum()) < 2.0 - 1e-6

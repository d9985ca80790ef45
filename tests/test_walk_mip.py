"""The sparse walk MIP (backends/mip/walk.py) and its first walk (walk_heuristic.py) on meshed-part
shapes: LP cuts that are violated, and a first walk as good as the ortools backend's search."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from routec.backends.mip.walk import build_walk, lp_cut_sets, solve_walk
from routec.backends.mip.walk_heuristic import first_walk, greedy_walk
from routec.compiler.instance import Instance
from routec.compiler.plan import Plan


def walk_instance(n: int, edges: list[tuple[int, int, float]], closed: bool = True) -> Instance:
    t = [a for a, b, _ in edges] + [b for a, b, _ in edges]
    h = [b for a, b, _ in edges] + [a for a, b, _ in edges]
    c = [w for *_, w in edges] * 2
    return Instance("w", tuple(f"v{k}" for k in range(n)), closed, t, h, c, revisit=True)


def grid(side: int, unit: bool = False, seed: int = 0, closed: bool = False) -> Instance:
    rng = np.random.default_rng(seed)
    edges = []
    for r, c in itertools.product(range(side), range(side)):
        v = r * side + c
        for w, ok in ((v + 1, c + 1 < side), (v + side, r + 1 < side)):
            if ok:
                edges.append((v, w, 1.0 if unit else float(rng.uniform(1, 3))))
    return walk_instance(side * side, edges, closed)


def crossing(model, nodes, x) -> float:
    inside = np.zeros(model.form.num_nodes, bool)
    inside[list(nodes)] = True
    m = len(model.edge_tails)
    return float(x[:m][inside[model.edge_tails] != inside[model.edge_heads]].sum())


@given(st.integers(0, 10_000), st.booleans())
def test_every_lp_cut_set_is_violated(seed, closed):
    """Tests that each set lp_cut_sets returns is a proper node set the point crosses less than
    twice, for random points on the edges of a 5 × 5 grid walk (disconnected supports and
    connected fractional ones)."""
    model = build_walk(grid(5, seed=seed, closed=closed))
    rng = np.random.default_rng(seed)
    x = np.zeros(model.form.num_cols)
    m = len(model.edge_tails)
    x[:m] = rng.choice([0.0, 0.0, 0.25, 0.5, 1.0, 2.0], size=m)
    for nodes in lp_cut_sets(model, x, None):
        assert 0 < len(nodes) < model.form.num_nodes
        assert crossing(model, nodes, x) < 2 - 1e-9


def test_a_fractional_point_with_a_thin_cut_gets_that_cut():
    """Tests that a connected LP point whose two halves are joined by 0.5 + 0.5 (cut 1 < 2) gets a
    cut separating them, not silence: above 300 nodes the LP used to be cut by components only."""
    # two 4-cycles at x = 1 each (degrees 2), joined by two edges at 0.5
    edges = [(0, 1, 1.0), (1, 2, 1.0), (2, 3, 1.0), (3, 0, 1.0), (4, 5, 1.0), (5, 6, 1.0), (6, 7, 1.0),
             (7, 4, 1.0), (0, 4, 1.0), (2, 6, 1.0)]
    model = build_walk(walk_instance(8, edges))
    x = np.zeros(model.form.num_cols)
    for k, (a, b) in enumerate(zip(model.edge_tails.tolist(), model.edge_heads.tolist())):
        x[k] = 0.5 if {a, b} in ({0, 4}, {2, 6}) else 1.0
    sets = lp_cut_sets(model, x, None)
    assert any(set(s) in ({0, 1, 2, 3}, {4, 5, 6, 7}) for s in sets)


def test_the_first_walk_is_near_the_proven_optimum():
    """Tests that on a 12 × 12 grid walk with varied costs the first walk (greedy, then the closure
    search) is verified and within 2 % of the walk MIP's proven optimum, far below the greedy
    walk (18 %–25 % above it on such grids; the closure search reached 0.0–0.3 % when measured)."""
    import time

    inst = grid(12, seed=3)
    greedy = inst.cost(Plan.of_walk(greedy_walk(inst)))
    plan = Plan.of_walk(first_walk(inst, time.perf_counter() + 20))
    status, walk, _, _ = solve_walk(build_walk(inst), 60.0, lambda: False)
    assert status == "optimal" and inst.is_feasible(plan)
    best = inst.cost(Plan.of_walk(walk))
    assert best - 1e-9 <= inst.cost(plan) <= 1.02 * best < greedy


@pytest.mark.parametrize("closed", [True, False])
def test_the_walk_mip_proves_a_random_grid_walk(closed):
    """Tests that the walk MIP proves a 10 × 10 grid walk with varied costs optimal within its
    limit, its walk verified. Before lp_cut_sets the LP rounds re-added rows for the components of
    the edges above 0.5 that the point already met, and this instance stayed in them until the
    limit (30,223 / 14,070 rows in 30 s, no integer round)."""
    inst = grid(10, seed=0, closed=closed)
    status, walk, _, info = solve_walk(build_walk(inst), 30.0, lambda: False)
    assert status == "optimal", info
    assert inst.is_feasible(Plan.of_walk(walk))
    assert info["lp_rounds"] >= 1 and info["rounds"] >= 1


def test_ctrl_c_during_the_first_walk_prints_a_verified_walk(tmp_path):
    """Tests that Ctrl-C while the walk MIP's first walk is being searched (a 900-viewpoint walk:
    18 s of search at a 120 s limit) stops within seconds with a verified walk, exit 130 — the
    search is handed the solve's stop (it used to run to its own deadline)."""
    import subprocess
    import sys

    from interrupting import interrupt_solve

    path = tmp_path / "walk900.route"
    subprocess.run([sys.executable, "-m", "routec", "generate", "panel", "--nodes", "900", "--edges", "2250",
                    "--seed", "1", "-o", str(path)], check=True)
    path.write_text(path.read_text().replace("route open\n", "route open\nrevisit allowed\n", 1))
    run = interrupt_solve(path, "mip:highs", after_s=4, time_limit=120)
    assert run.returncode == 130 and "Traceback" not in run.stderr
    assert run.data["status"] == "feasible" and run.data["interrupted"] and run.data["walk"]
    assert run.seconds_to_stop < 4


def test_a_stop_during_an_integer_round_stops_highs_inside_it(monkeypatch):
    """Tests that the solve's stop (Ctrl-C) reaches a running integer round of the walk MIP: the
    stop comes as HiGHS starts the round, HiGHS ends it at its next check (status Interrupt), and
    the answer is the first walk, feasible and verified, "interrupted". The rounds used to run to
    their time limit, deaf to Ctrl-C."""
    import highspy
    from routec.backends.mip import solvers

    inst = grid(10, seed=0)
    stopped = [False]
    statuses = []
    original = solvers._run_checked

    def stop_then_run(h, f, start):
        stopped[0] = True
        original(h, f, start)
        statuses.append(h.getModelStatus())

    monkeypatch.setattr(solvers, "_run_checked", stop_then_run)
    status, walk, _, info = solve_walk(build_walk(inst), 30.0, lambda: stopped[0])
    assert statuses == [highspy.HighsModelStatus.kInterrupt]
    assert status == "feasible" and info["reason"] == "interrupted" and info["rounds"] == 1
    assert inst.is_feasible(Plan.of_walk(walk))

"""Tests that the GTSP search on the group order (backends/search/gtsp.py) finds the groups DP's optimum
on small instances of every kind the ortools groups backend takes, and stops on request with its best.

The reference is backends/groups_dp.py (Held–Karp over groups × last node), which shares no code with
the search; every route is judged by compiler/evaluator.py. Searches are bounded by a count of stop
checks, not by the clock, so no test depends on the machine's load.
"""

from __future__ import annotations

import itertools
import threading
import time
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st
from routec.backends.groups_dp import held_karp_groups
from routec.backends.search.gtsp import GtspModel, search_gtsp
from routec.compiler import evaluator
from routec.compiler.instance import Instance, same_cost
from routec.compiler.interrupt import interruptible, request_stop
from strategies import instances

#: Stop checks a search on a small instance gets (a few thousand moves; well under a second).
SMALL_BUDGET = 3000
FAR = 1e9  # a deadline that never comes: the stop budget ends the search


def budget(calls: int):
    """A stop callable that says stop from its ``calls``-th call on (a clock-free time limit)."""
    count = itertools.count()
    return lambda: next(count) >= calls


@st.composite
def grouped(draw, max_n: int = 7) -> Instance:
    """A random instance (open or closed, sparse or dense, directed or not, fixed ends or not) with groups."""
    inst = draw(instances(min_n=2, max_n=max_n))
    labels = draw(st.lists(st.integers(-1, inst.n // 2), min_size=inst.n, max_size=inst.n))
    groups = [tuple(v for v in range(inst.n) if labels[v] == g) for g in range(inst.n // 2 + 1)]
    groups = [g for g in groups if len(g) >= 2]
    assume(groups)
    return replace(inst, groups=tuple(groups), group_names=tuple(f"g{k}" for k in range(len(groups))))


def random_gtsp(n: int, sets: int, seed: int = 0, closed: bool = True) -> Instance:
    """A complete Euclidean instance (rounded costs) whose nodes join the nearest of ``sets`` random centres."""
    rng = np.random.default_rng(seed)
    pts = rng.random((n, 2)) * 1000
    ii, jj = np.nonzero(~np.eye(n, dtype=bool))
    costs = np.rint(np.hypot(*(pts[ii] - pts[jj]).T))
    label = np.argmin(np.hypot(*(pts[:, None, :] - pts[rng.choice(n, sets, replace=False)][None]).transpose(2, 0, 1)),
                      axis=1)
    groups = tuple(tuple(int(v) for v in np.flatnonzero(label == g)) for g in range(sets))
    groups = tuple(g for g in groups if len(g) >= 2)
    return Instance("gtsp", tuple(f"v{k}" for k in range(n)), closed, ii, jj, costs, groups=groups,
                    group_names=tuple(f"g{k}" for k in range(len(groups))))


@given(grouped())
def test_search_finds_the_dp_optimum_on_small_instances(inst):
    """Tests that the search's route costs the DP's optimum, and that it finds none only when none exists."""
    plan, best, _ = held_karp_groups(inst)
    found = search_gtsp(inst, FAR, stop=budget(SMALL_BUDGET), seed=1)
    if plan is None:
        assert found.route is None
        return
    assert found.route is not None, "the DP has a route, the search none"
    assert not evaluator.violations(inst, found.route), evaluator.violations(inst, found.route)
    assert same_cost(evaluator.cost(inst, found.route), best), (evaluator.cost(inst, found.route), best)
    assert same_cost(found.cost, evaluator.cost(inst, found.route))  # its own cost is the evaluator's


@pytest.mark.parametrize("closed", [True, False])
@pytest.mark.parametrize("directed", [False, True])
def test_search_matches_the_dp_on_a_dozen_groups(closed, directed):
    """Tests the optimum on 36 nodes in 12 groups (open and closed, symmetric and directed)."""
    inst = random_gtsp(36, 12, seed=3, closed=closed)
    if directed:  # perturb every arc on its own: an asymmetric instance
        rng = np.random.default_rng(4)
        inst = replace(inst, costs=inst.costs + rng.integers(0, 50, len(inst.costs)))
        assert not inst.symmetric
    _, best, _ = held_karp_groups(inst)
    found = search_gtsp(inst, FAR, stop=budget(20_000), seed=0)
    assert not evaluator.violations(inst, found.route)
    assert same_cost(evaluator.cost(inst, found.route), best), (evaluator.cost(inst, found.route), best)


def test_fixed_start_and_end_decide_their_groups_members():
    """Tests that a fixed start and end in groups are the route's ends, and the optimum is kept."""
    base = random_gtsp(24, 8, seed=5, closed=False)
    start, end = base.groups[0][-1], base.groups[1][0]
    inst = replace(base, start=start, end=end)
    _, best, _ = held_karp_groups(inst)
    found = search_gtsp(inst, FAR, stop=budget(SMALL_BUDGET), seed=0)
    assert found.route[0] == start and found.route[-1] == end
    assert not evaluator.violations(inst, found.route)
    assert same_cost(evaluator.cost(inst, found.route), best)


def test_sparse_graph_routes_use_listed_arcs_only():
    """Tests that on a ring with chords (most arcs missing) the route found uses listed arcs and is optimal."""
    n = 16
    ring = [(k, (k + 1) % n, 10.0) for k in range(n)] + [(k, (k + 3) % n, 25.0) for k in range(0, n, 2)]
    tails = [a for a, b, _ in ring] + [b for a, b, _ in ring]
    heads = [b for a, b, _ in ring] + [a for a, b, _ in ring]
    costs = [c for *_, c in ring] * 2
    groups = tuple((2 * g, 2 * g + 1) for g in range(n // 2))
    inst = Instance("ring", tuple(f"v{k}" for k in range(n)), True, np.array(tails), np.array(heads),
                    np.array(costs), groups=groups, group_names=tuple(f"g{k}" for k in range(len(groups))))
    plan, best, _ = held_karp_groups(inst)
    assert plan is not None
    found = search_gtsp(inst, FAR, stop=budget(SMALL_BUDGET), seed=0)
    assert not evaluator.violations(inst, found.route)
    assert same_cost(evaluator.cost(inst, found.route), best)


def test_missing_arcs_cost_more_than_any_route():
    """Tests that the model's price of a missing arc exceeds every tour of real arcs (so none is kept)."""
    inst = random_gtsp(20, 6, seed=6)
    model = GtspModel(inst)
    real = model.c[model.c < model.big]
    assert model.big > model.k * real.max()


def test_stop_returns_the_best_route_so_far_within_a_fraction_of_a_second_of_cpu():
    """Tests that once the stop check says stop, the search returns its best route after < 0.5 s of CPU."""
    inst = random_gtsp(200, 40, seed=7)
    count = itertools.count()
    stopped_at: list[float] = []

    def stop() -> bool:
        if next(count) < 5000:
            return False
        if not stopped_at:
            stopped_at.append(time.process_time())
        return True

    found = search_gtsp(inst, FAR, stop=stop)
    assert stopped_at and time.process_time() - stopped_at[0] < 0.5
    assert found.route is not None and not evaluator.violations(inst, found.route)


def test_ctrl_c_ends_the_ortools_groups_solve_with_a_verified_route():
    """Tests that request_stop (the first Ctrl-C) ends a 60 s ortools groups solve early with a feasible route."""
    pytest.importorskip("ortools")
    from routec.backends.ortools.groups import solve_groups_ortools

    inst = random_gtsp(150, 30, seed=8)
    timer = threading.Timer(1.0, request_stop)
    t0 = time.perf_counter()
    with interruptible():
        timer.start()
        try:
            order, info = solve_groups_ortools(inst, 60.0)
        finally:
            timer.cancel()
    assert time.perf_counter() - t0 < 30, "the solve ran on after the stop request"
    assert info.get("reason") == "interrupted"
    assert order is not None and not evaluator.violations(inst, order)


def test_ctrl_c_ends_the_routing_model_search():
    """Tests that the routing model's own search (the fallback) stops at a stop request, not at its 60 s limit."""
    pytest.importorskip("ortools")
    from routec.backends.ortools.groups import routing_search

    inst = random_gtsp(150, 30, seed=9)
    t0 = time.perf_counter()
    with interruptible():
        request_stop()
        routing_search(inst, 60.0)
    assert time.perf_counter() - t0 < 30


def test_the_routing_model_searches_when_the_gtsp_search_finds_no_route(monkeypatch):
    """Tests that solve_groups_ortools falls back to the routing model's search and verifies its route."""
    pytest.importorskip("ortools")
    from routec.backends.ortools.groups import solve_groups_ortools
    from routec.backends.search import gtsp
    from routec.backends.search.gtsp import GtspResult

    monkeypatch.setattr(gtsp, "search_gtsp", lambda *a, **k: GtspResult(None, float("inf"), 0, 0))
    inst = random_gtsp(20, 6, seed=10)
    order, info = solve_groups_ortools(inst, 1.0)
    assert "routing" in info["model"]
    assert order is not None and not evaluator.violations(inst, order)


@pytest.mark.parametrize("store", ["BlockCosts", "SparseCosts"])
@given(inst=grouped())
def test_sparse_costs_read_as_the_dense_matrix(store, inst):
    """Tests that the model over either sparse store (costs.py: large instances; the sorted keys
    when the blocks would not fit their budget) sees every cost, nearness and direction exactly as
    the dense one does."""
    from routec.backends.search import costs

    dense = GtspModel(inst, sparse=False)
    with pytest.MonkeyPatch.context() as patch:
        if store == "SparseCosts":
            patch.setattr(costs, "BLOCK_FLOOR", 0)
            patch.setattr(costs, "BLOCKS_PER_ARC", 0)
        sparse = GtspModel(inst, sparse=True)
    assert type(sparse.c).__name__ == store
    size = dense.c.shape[0]
    i, j = np.meshgrid(np.arange(size), np.arange(size), indexing="ij")
    assert np.array_equal(sparse.c[i, j], dense.c)
    assert np.array_equal(sparse.c[np.ix_([0, size - 1], [size - 1, 0])], dense.c[np.ix_([0, size - 1], [size - 1, 0])])
    assert sparse.c[0, size - 1] == dense.c[0, size - 1]
    assert np.array_equal(sparse.near, dense.near)
    assert (sparse.directed, sparse.big, sparse.k) == (dense.directed, dense.big, dense.k)


@pytest.mark.parametrize("closed", [True, False])
def test_search_over_sparse_costs_matches_the_dp(closed, monkeypatch):
    """Tests the optimum of 36 nodes in 12 groups with the costs kept sparse (as above 5,000 nodes)."""
    from routec.backends.search import gtsp

    monkeypatch.setattr(gtsp, "DENSE_NODES", 0)
    inst = random_gtsp(36, 12, seed=3, closed=closed)
    _, best, _ = held_karp_groups(inst)
    found = search_gtsp(inst, FAR, stop=budget(20_000), seed=0)
    assert GtspModel(inst).sparse
    assert not evaluator.violations(inst, found.route)
    assert same_cost(evaluator.cost(inst, found.route), best), (evaluator.cost(inst, found.route), best)


def ring_of_groups(m: int) -> Instance:
    """m groups of two members around a ring: each member joined to both members of the next group."""
    ii, jj = [], []
    for g in range(m):
        for a in (2 * g, 2 * g + 1):
            for b in (2 * ((g + 1) % m), 2 * ((g + 1) % m) + 1):
                ii += [a, b]
                jj += [b, a]
    ii, jj = np.asarray(ii), np.asarray(jj)
    costs = 1.0 + (ii + jj) % 3  # members differ, so the choice matters
    groups = tuple((2 * g, 2 * g + 1) for g in range(m))
    return Instance("ring", tuple(f"v{k}" for k in range(2 * m)), True, ii, jj, costs, groups=groups,
                    group_names=tuple(f"g{k}" for k in range(m)))


def test_ortools_groups_above_the_dense_limit_searches_sparse_costs(monkeypatch):
    """Tests that a groups instance too large for a dense matrix (here: the limit lowered to 10 nodes)
    is searched over sparse costs for the whole time, without the dense routing model, and its
    route is verified."""
    from routec.backends.ortools import groups as og
    from routec.backends.search import gtsp

    monkeypatch.setattr(og, "DENSE_NODE_LIMIT", 10)
    monkeypatch.setattr(gtsp, "DENSE_NODES", 10)
    monkeypatch.setattr(og, "build_groups", lambda inst: pytest.fail("the dense routing model was built"))
    inst = ring_of_groups(12)
    order, info = og.solve_groups_ortools(inst, 1.0)
    assert order is not None and not evaluator.violations(inst, order)
    assert info["model"].startswith("GTSP")


def test_groups_solve_of_5000_plus_nodes_answers_in_time_without_a_dense_matrix():
    """Tests that 5,200 candidate nodes (2,600 groups) get an answer from the default backend within
    its time limit, not the dense matrix's refusal (a meshed part with several poses per patch has
    this size; the groups MIP's node cuts once took 20 s of a 2 s limit there)."""
    import routec

    inst = ring_of_groups(2600)
    started = time.perf_counter()
    solution = routec.solve(inst, time_limit=2.0)
    assert time.perf_counter() - started < 8.0
    assert solution.status.value in ("feasible", "unknown")
    if solution.route is not None:
        assert solution.status.value == "feasible"


def patch_grid(rows: int, cols: int, poses: int, seed: int = 0, closed: bool = False) -> Instance:
    """A meshed part's shape: patches on a rows × cols grid, ``poses`` candidate poses per patch
    (one group each) scattered around the patch; every pose of a patch joined to every pose of each
    grid neighbour (as routec mesh joins candidates), at Euclidean cost. A serpentine route exists."""
    rng = np.random.default_rng(seed)
    patch = [(r, c) for r in range(rows) for c in range(cols)]
    pts = np.array([(r + 0.3 * rng.standard_normal(), c + 0.3 * rng.standard_normal(), rng.random())
                    for r, c in patch for _ in range(poses)])
    ii, jj = [], []
    for p, (r, c) in enumerate(patch):
        for q in ([p + 1] if c + 1 < cols else []) + ([p + cols] if r + 1 < rows else []):
            for a in range(p * poses, (p + 1) * poses):
                for b in range(q * poses, (q + 1) * poses):
                    ii += [a, b]
                    jj += [b, a]
    ii, jj = np.asarray(ii), np.asarray(jj)
    costs = np.linalg.norm(pts[ii] - pts[jj], axis=1)
    groups = tuple(tuple(range(p * poses, (p + 1) * poses)) for p in range(len(patch)))
    return Instance("grid", tuple(f"v{k}" for k in range(len(pts))), closed, ii, jj, costs, groups=groups,
                    group_names=tuple(f"patch{p}" for p in range(len(patch))))


@pytest.mark.parametrize("closed", [False, True])
def test_a_sparse_cluster_graph_starts_from_its_own_hamiltonian_cycle(closed):
    """Tests the cluster-graph start: 300 patches with 4 poses each (1,200 nodes, a sparse cluster
    graph) get a route of real arcs at once — before it, ico4 meshed this way (297 patches) got no
    route from ortools or mip:highs in 30 s — and the search keeps one no dearer."""
    from routec.backends.search.gtsp import cluster_cycle, sparse_clusters

    inst = patch_grid(15, 20, 4, seed=1, closed=closed)
    model = GtspModel(inst)
    assert sparse_clusters(model)
    nodes = cluster_cycle(model, time.perf_counter() + 30, 0, lambda: False)
    assert nodes is not None and sorted(model.cluster_of[nodes].tolist()) == list(range(model.k))
    assert model.tour_cost(nodes) < model.big
    found = search_gtsp(inst, FAR, stop=budget(200), seed=0)
    assert found.route is not None and not evaluator.violations(inst, found.route)
    assert evaluator.cost(inst, found.route) <= model.tour_cost(nodes) + 1e-9


@given(st.integers(6, 40), st.integers(1, 3), st.integers(0, 10_000), st.booleans())
def test_the_cluster_cycle_visits_each_cluster_once_over_real_arcs(k, poses, seed, one_way):
    """Tests ``cluster_cycle`` on random sparse cluster graphs around a planted cycle (some member
    arcs one-way): when it returns a tour, it holds one member of every cluster and only real arcs."""
    from routec.backends.search.gtsp import cluster_cycle

    rng = np.random.default_rng(seed)
    ring = rng.permutation(k).tolist()
    pairs = {tuple(sorted((ring[i], ring[(i + 1) % k]))) for i in range(k)}
    for _ in range(k // 2):
        a, b = (int(x) for x in rng.integers(0, k, 2))
        if a != b:
            pairs.add(tuple(sorted((a, b))))
    ii, jj = [], []
    for p, q in sorted(pairs):
        for a in range(p * poses, (p + 1) * poses):
            for b in range(q * poses, (q + 1) * poses):
                ii.append(a)
                jj.append(b)
                if not one_way or rng.random() < 0.7:
                    ii.append(b)
                    jj.append(a)
    ii, jj = np.asarray(ii), np.asarray(jj)
    groups = tuple(tuple(range(p * poses, (p + 1) * poses)) for p in range(k))
    inst = Instance("r", tuple(f"v{x}" for x in range(k * poses)), True, ii, jj, 1.0 + rng.random(len(ii)),
                    groups=groups, group_names=tuple(f"g{p}" for p in range(k)))
    model = GtspModel(inst)
    nodes = cluster_cycle(model, time.perf_counter() + 2, seed, lambda: False)
    if nodes is not None:
        assert sorted(model.cluster_of[nodes].tolist()) == list(range(model.k))
        assert model.tour_cost(nodes) < model.big
        assert not evaluator.violations(inst, nodes.tolist())


def test_ortools_routes_a_large_grid_of_patches_with_several_poses():
    """Tests the backend end to end on 600 patches × 5 poses (3,000 nodes, open): a verified route
    within its 4 s limit."""
    import routec

    inst = patch_grid(20, 30, 5, seed=2)
    started = time.perf_counter()
    solution = routec.solve(inst, backend="ortools", time_limit=4.0)
    assert time.perf_counter() - started < 10.0
    assert solution.status.value == "feasible" and not evaluator.violations(inst, [inst.index(v) for v in solution.route])


def test_a_directed_tour_stuck_one_missing_arc_from_its_mirror_image_is_turned_round():
    """Tests the regression the long profile found: 7 nodes, two groups, open, directed; with seed 1
    every random insertion ended at the mirror image of the one route (one missing arc), which no
    2-opt or single-cluster move reaches, so the search returned no route."""
    inst = Instance("random", tuple(f"v{i}" for i in range(7)), False,
                    np.array([0, 1, 1, 2, 2, 3, 3, 5, 5, 5, 5, 6, 6]), np.array([3, 0, 2, 4, 6, 0, 1, 2, 3, 4, 6, 2, 4]),
                    np.array([4.0, 1.0, 3.0, 1.0, 6.0, 8.0, 9.0, 2.0, 9.0, 7.0, 5.0, 2.0, 2.0]),
                    groups=((0, 2, 5), (1, 4)), group_names=("g0", "g1"))
    _, best, _ = held_karp_groups(inst)
    found = search_gtsp(inst, FAR, stop=budget(SMALL_BUDGET), seed=1)
    assert found.route == [3, 1, 2, 6] and same_cost(evaluator.cost(inst, found.route), best)


def one_way_dearer(inst: Instance, seed: int) -> Instance:
    """The same graph with every arc towards the lower-numbered node up to 30 % dearer: a directed model."""
    rng = np.random.default_rng(seed)
    t, h = np.asarray(inst.tails), np.asarray(inst.heads)
    return replace(inst, costs=np.where(h < t, 1.0 + 0.3 * rng.random(len(t)), 1.0) * np.asarray(inst.costs))


def near_and_full(inst: Instance) -> tuple[GtspModel, GtspModel]:
    near, full = GtspModel(inst), GtspModel(inst)
    full.adj = None
    assert near.adj is not None
    return near, full


@given(st.integers(0, 10_000), st.integers(0, 40), st.booleans())
def test_neighbour_places_price_every_insertion_without_two_missing_arcs(seed, removed, directed):
    """Tests ``best_insertion`` on a sparse cluster graph: pricing only the edges with an end in a
    joined cluster finds the cheapest place and member of all, whenever that place has at most one
    missing arc (it needs one real arc, so one end joined), also when the tour has missing arcs."""
    inst = patch_grid(8, 8, 3, seed=seed % 50)
    if directed:
        inst = one_way_dearer(inst, seed)
    near, full = near_and_full(inst)
    rng = np.random.default_rng(seed)
    order = rng.permutation(near.k)
    gone, kept = order[:removed], order[removed:]
    nodes = np.asarray([near.members[c][rng.integers(len(near.members[c]))] for c in kept], dtype=np.int64)
    for cluster in gone.tolist()[:5] or [int(order[0])]:
        rest = nodes if cluster in gone else nodes[near.cluster_of[nodes] != cluster]
        _, _, got = near.best_insertion(rest, cluster)
        i, member, best = full.best_insertion(rest, cluster)
        a, b = rest[i], rest[(i + 1) % len(rest)]
        if (full.c[a, member] >= full.big) + (full.c[member, b] >= full.big) <= 1:
            assert got == pytest.approx(best, abs=1e-9), (cluster, got, best)


@given(st.integers(0, 10_000), st.booleans())
def test_neighbour_two_opt_leaves_no_improving_move_with_a_real_new_edge(seed, directed):
    """Tests ``two_opt`` on a sparse cluster graph: after it, brute force over every pair of tour
    edges finds no improving reversal one of whose two new edges is a real arc (the neighbour
    pairs it prices hold all of them), on random tours full of missing arcs."""
    inst = patch_grid(8, 8, 2, seed=seed % 50)
    if directed:
        inst = one_way_dearer(inst, seed)
    model = GtspModel(inst)
    rng = np.random.default_rng(seed)
    t = np.asarray([model.members[c][0] for c in rng.permutation(model.k)], dtype=np.int64)
    t = model.two_opt(t, lambda: False)
    k, c = len(t), model.c
    assert sorted(model.cluster_of[t].tolist()) == list(range(model.k))
    for i, j in itertools.combinations(range(k), 2):
        if j - i < 2 or (i == 0 and j == k - 1):
            continue
        new = [(t[i], t[j]), (t[i + 1], t[(j + 1) % k])]
        if all(c[a, b] >= model.big for a, b in new):
            continue
        turned = t.copy()
        turned[i + 1 : j + 1] = turned[i + 1 : j + 1][::-1]
        assert model.tour_cost(turned) >= model.tour_cost(t) - model.eps, (i, j)


def test_relinked_names_the_clusters_whose_tour_neighbours_changed():
    """Tests the don't-look bits of the sparse-graph improve: a reversed stretch changes the
    neighbours of its two ends and of the nodes beside it only (as a pair on an undirected model;
    on a directed one every cluster inside turns round too)."""
    inst = patch_grid(8, 8, 2, seed=0)
    model = GtspModel(inst)
    t = np.asarray([model.members[c][0] for c in range(model.k)], dtype=np.int64)
    turned = t.copy()
    turned[10:20] = turned[10:20][::-1]
    assert model._relinked(t, turned) == sorted(model.cluster_of[t[[9, 10, 19, 20]]].tolist())
    directed = GtspModel(one_way_dearer(inst, 0))
    assert directed.directed
    assert directed._relinked(t, turned) == sorted(directed.cluster_of[t[9:21]].tolist())


def test_the_neighbour_moves_have_an_off_switch(monkeypatch):
    """Tests ``ROUTEC_GTSP_NEAR=0`` (the benchmarks' anchor): every place is priced again."""
    inst = patch_grid(8, 8, 2, seed=0)
    assert GtspModel(inst).adj is not None
    monkeypatch.setenv("ROUTEC_GTSP_NEAR", "0")
    assert GtspModel(inst).adj is None
    assert GtspModel(inst).sparse_graph


@pytest.mark.parametrize("closed", [False, True])
def test_neighbour_moves_on_a_directed_part_keep_a_verified_route(closed):
    """Tests the search end to end on a sparse cluster graph whose moves cost more one way (a
    directed model: 2-opt's reversals price the turned arcs): the route it returns is one, and no
    dearer than its cluster-graph start."""
    from routec.backends.search.gtsp import cluster_cycle

    inst = one_way_dearer(patch_grid(10, 10, 3, seed=2, closed=closed), 2)
    model = GtspModel(inst)
    assert model.directed and model.adj is not None
    start = cluster_cycle(model, time.perf_counter() + 30, 0, lambda: False)
    found = search_gtsp(inst, FAR, stop=budget(400), seed=0)
    assert found.route is not None and not evaluator.violations(inst, found.route)
    assert evaluator.cost(inst, found.route) <= model.tour_cost(start) + 1e-9


@pytest.mark.parametrize("group", [(3, 6), (1, 3)])
def test_small_instances_are_now_and_then_rebuilt_from_few_clusters(group):
    """Tests the regressions the long profile found this session: 7 nodes, one group, closed,
    directed; with some seeds every run ended at 27.419, 0.3 % above the DP's 27.348 (ruins of at
    most two clusters and restarts by insertion fell back into one basin). Larger ruins and
    random-order restarts on small instances reach the optimum with every seed."""
    t = np.array([0, 0, 0, 0, 0, 1, 1, 1, 1, 1, 2, 2, 2, 2, 3, 3, 3, 3, 3, 4, 4, 4, 5, 5, 5, 5, 5, 6, 6, 6])
    h = np.array([1, 2, 4, 5, 6, 0, 2, 4, 5, 6, 0, 1, 5, 6, 0, 1, 2, 5, 6, 1, 2, 5, 0, 1, 2, 4, 6, 0, 3, 5])
    c = np.array([6.82798908, 8.2007575, 4.28572904, 7.58705461, 8.78480185, 1.02319922, 8.49768337, 3.93927333,
                  4.79683924, 1.4633457, 6.98426345, 2.91978616, 8.7113915, 2.75374377, 5.61809719, 3.99656221,
                  6.12909492, 1.9663924, 1.80287541, 7.46860386, 7.52223418, 5.66977874, 9.21079677, 2.05775048,
                  8.50901125, 1.68987311, 9.64357721, 6.23692728, 6.06883788, 9.70558763])
    inst = Instance("random", tuple(f"v{k}" for k in range(7)), True, t, h, c, groups=(group,), group_names=("g0",))
    _, best, _ = held_karp_groups(inst)
    for seed in range(4):
        found = search_gtsp(inst, FAR, stop=budget(SMALL_BUDGET), seed=seed)
        assert found.route is not None and same_cost(evaluator.cost(inst, found.route), best), seed


def changed_near(model: GtspModel, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """(ref, nodes): a re-opted tour of random order, and it after one random 2-opt reversal or one
    cluster moved elsewhere — what a ruin-and-recreate step hands the windowed re-opt."""
    rng = np.random.default_rng(seed)
    ref, _ = model.reopt(np.asarray([model.members[c][0] for c in rng.permutation(model.k)], dtype=np.int64))
    nodes = ref.copy()
    i, j = sorted(rng.choice(np.arange(1, model.k), 2, replace=False).tolist())
    if rng.random() < 0.5:
        nodes[i : j + 1] = nodes[i : j + 1][::-1]
    else:
        nodes = np.insert(np.delete(nodes, i), j - 1, model.members[model.cluster_of[nodes[i]]][-1])
    return ref, nodes


@given(st.integers(0, 10_000), st.booleans())
def test_windowed_reopt_repicks_each_window_best_between_its_fixed_neighbours(seed, directed):
    """Tests ``reopt_near`` on a sparse cluster graph: its windows are disjoint stretches with a
    fixed neighbour on each side that hold every position within WINDOW_MARGIN of a cluster whose
    tour neighbours changed; only their members change, each window's are the cheapest of all
    member choices between its fixed neighbours (brute force), and the tour never gets dearer."""
    from routec.backends.search import gtsp

    inst = patch_grid(8, 8, 2, seed=seed % 50)
    if directed:
        inst = one_way_dearer(inst, seed)
    model = GtspModel(inst)
    assert model.adj is not None
    ref, nodes = changed_near(model, seed)
    k, margin = model.k, 1
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(gtsp, "WINDOW_MARGIN", margin)
        windows = model._windows(nodes, ref)
        out, cost = model.reopt_near(nodes, ref)
    if windows is None:  # a directed reversal of most of the tour relinks most of it: all re-picked
        assert directed and np.array_equal(out, model.reopt(nodes)[0])
        return
    covered = np.zeros(k, bool)
    for lo, width in windows:
        pos = (lo + np.arange(width)) % k
        assert not covered[pos].any()
        covered[pos] = True
    for lo, width in windows:  # each stretch ends at positions no window holds
        assert not covered[(lo - 1) % k] and not covered[(lo + width) % k]
    at = np.empty(k, dtype=np.int64)
    at[model.cluster_of[nodes]] = np.arange(k)
    for p in at[model._relinked(ref, nodes)]:
        assert covered[(p + np.arange(-margin, margin + 1)) % k].all()
    assert np.array_equal(model.cluster_of[out], model.cluster_of[nodes])
    assert np.array_equal(out[~covered], nodes[~covered])
    assert cost == pytest.approx(model.tour_cost(out)) and cost <= model.tour_cost(nodes) + 1e-9
    c = model.c
    for lo, width in windows:
        if width > 10:  # brute force: 2 ** width choices (a directed reversal relinks its whole stretch)
            continue
        pos = (lo + np.arange(width)) % k
        ends = nodes[(lo - 1) % k], nodes[(lo + width) % k]
        choices = itertools.product(*(model.members[cl] for cl in model.cluster_of[nodes[pos]]))
        best = min(window_cost(c, ends, choice) for choice in choices)
        assert window_cost(c, ends, out[pos]) == pytest.approx(best, abs=1e-9)


def window_cost(c, ends, choice) -> float:
    """The cost of the path ends[0] → choice … → ends[1]."""
    return sum(c[a, b] for a, b in itertools.pairwise([ends[0], *choice, ends[1]]))


def test_windowed_reopt_falls_back_to_the_whole_layered_path(monkeypatch):
    """Tests when ``reopt_near`` re-picks every member: without a reference tour, when the change
    touches most of the tour, on a dense cluster graph, and with ``ROUTEC_GTSP_WINDOW=0``."""
    inst = patch_grid(12, 12, 2, seed=3)
    model = GtspModel(inst)
    ref, nodes = changed_near(model, 3)
    full, full_cost = model.reopt(nodes)
    assert model._windows(nodes, ref) is not None
    shuffled = nodes[np.random.default_rng(0).permutation(model.k)]
    assert model._windows(shuffled, ref) is None
    out, cost = model.reopt_near(nodes, None)
    assert np.array_equal(out, full) and cost == pytest.approx(full_cost)
    monkeypatch.setenv("ROUTEC_GTSP_NEAR", "0")  # prices every move as on a dense cluster graph
    assert GtspModel(inst)._windows(nodes, ref) is None
    monkeypatch.setenv("ROUTEC_GTSP_NEAR", "1")
    monkeypatch.setenv("ROUTEC_GTSP_WINDOW", "0")
    assert GtspModel(inst)._windows(nodes, ref) is None


def test_the_acceptance_threshold_falls_with_the_time_left():
    """Tests ``_time_left``: the share of the search's time to come (0 past the deadline, 1 without one)."""
    from routec.backends.search.gtsp import _time_left

    now = time.perf_counter()
    assert _time_left(now - 10.0, now + 10.0) == pytest.approx(0.5, abs=0.01)
    assert _time_left(now - 10.0, now - 1.0) == 0.0
    assert _time_left(now, float("inf")) == 1.0

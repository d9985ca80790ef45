"""Blossom (2-matching comb) cuts for the undirected tour model: they lift the root LP bound.

Why: past the subtour bound, the LP optimum of a TSP is mostly a fractional 2-matching — odd
cycles of half edges joined by edges at 1 — and HiGHS' own cuts rarely see it, so each MIP round
branches over it. A blossom with handle H and an odd set T of teeth (edges of δ(H)) states

    x(δ(H) \\ T) + Σ_{e ∈ T} (1 − x_e) ≥ 1,

valid for every integer point with degree 2 and 0/1 edges: were it 0, exactly the |T| teeth
would cross H, an odd number, yet x(δ(H)) = 2|H| − 2 x(E(H)) is even. So it holds for every
Hamiltonian cycle of any graph — dummy nodes of open routes and fixed ends included, since those
arrive here as plain closed tours. It needs no disjoint teeth (a comb's teeth are edges here).

Separation is heuristic: the odd-component handles (Padberg–Hong; Grötschel–Holland) — the
connected components of the edges with t < x < 1 − t for a few t — and, when none of those is
violated, the sides of the minimum cuts of Gusfield's flow tree on each fractional component
(weights min(x, 1 − x), after Letchford–Reinelt–Theis). For a handle the best teeth are the
edges of δ(H) above 1/2, with the one nearest 1/2 flipped when their number is even. Each cut
returned is checked against ``x``; finding none proves nothing, and the proof never needs it.
"""

from __future__ import annotations

import numpy as np

from .model import INF, Formulation, _components

#: A cut must be violated by more than this to be returned (LP values carry float noise).
MIN_VIOLATION = 1e-4
EPS = 1e-6
#: Handles are the components of the edges with t < x < 1 − t, for each t here.
THRESHOLDS = (EPS, 0.1, 0.3)


def serves(f: Formulation) -> bool:
    """True when blossoms are valid for ``f``: undirected 0/1 edge columns with degree-2 rows only."""
    if f.directed or f.num_route == 0 or f.num_nodes < 4:
        return False
    return max(f.col_upper[: f.num_route]) <= 1.0


def blossom_cuts(f: Formulation, x: np.ndarray, limit: int = 200,
                 flow: bool = True) -> list[tuple[np.ndarray, np.ndarray, float, float]]:
    """Violated blossom inequalities at the LP point ``x``, as rows (index, value, lower, upper).

    The component handles first; only when none of them is violated, the minimum-cut sides
    (costlier: one max flow per node of each fractional component).
    """
    if not serves(f):
        return []
    xs = np.asarray(x[: f.num_route], dtype=float)
    frac = (xs > EPS) & (xs < 1 - EPS)
    if not frac.any():
        return []
    families = (_component_handles(f, xs), _flow_handles(f, xs, frac)) if flow else (_component_handles(f, xs),)
    for handles in families:
        cuts = []
        for handle in handles:
            cut = _best_teeth(f, xs, handle)
            if cut is not None:
                cuts.append(cut)
                if len(cuts) >= limit:
                    break
        if cuts:
            return cuts
    return []


def _component_handles(f: Formulation, xs: np.ndarray) -> list[frozenset[int]]:
    """The components of the edges with t < x < 1 − t, for each t of ``THRESHOLDS``."""
    n, t, h = f.num_nodes, f.route_tails, f.route_heads
    handles: dict[frozenset[int], None] = {}
    for cut_off in THRESHOLDS:
        mid = (xs > cut_off) & (xs < 1 - cut_off)
        if not mid.any():
            continue
        comp = _components(n, t, h, mid)
        touched = np.zeros(n, bool)
        touched[t[mid]] = touched[h[mid]] = True
        for c in np.unique(comp[touched]):
            members = np.flatnonzero(comp == c)
            if 3 <= len(members) <= n - 3:
                handles[frozenset(members.tolist())] = None
    return list(handles)


def _flow_handles(f: Formulation, xs: np.ndarray, frac: np.ndarray):
    """The minimum-cut sides of the fractional components, lazily (each costs one max flow)."""
    n, t, h = f.num_nodes, f.route_tails, f.route_heads
    seen: set[frozenset[int]] = set()
    for side in _flow_tree_sides(n, t[frac], h[frac], np.minimum(xs[frac], 1 - xs[frac])):
        key = frozenset(side)
        if 3 <= len(key) <= n - 3 and key not in seen:
            seen.add(key)
            yield key


def _best_teeth(f: Formulation, xs: np.ndarray, handle: frozenset[int]):
    """The most violated blossom with this handle, as a row, or None when none is violated."""
    n, t, h = f.num_nodes, f.route_tails, f.route_heads
    inside = np.zeros(n, bool)
    inside[list(handle)] = True
    crossing = np.flatnonzero(inside[t] != inside[h])
    if len(crossing) < 3:  # a blossom needs three teeth (no edge out: a subtour cut's business)
        return None
    vals = xs[crossing]
    teeth = vals > 0.5
    slack = np.minimum(vals, 1 - vals)
    violation_sum = float(slack.sum())
    if teeth.sum() % 2 == 0:  # flip the edge that costs least to move in or out of T
        k = int(np.argmin(np.abs(1 - 2 * vals)))
        violation_sum += abs(1 - 2 * vals[k])
        teeth[k] = not teeth[k]
    if teeth.sum() < 3 or violation_sum > 1 - MIN_VIOLATION:  # one tooth: a weaker subtour cut
        return None
    return blossom_row(f, sorted(handle), crossing[teeth].tolist())


def blossom_row(f: Formulation, handle: list[int], teeth: list[int]) -> tuple[np.ndarray, np.ndarray, float, float]:
    """The blossom of ``handle`` and edge columns ``teeth`` (odd, in δ(H)), in its sparsest form.

    Three forms are the same inequality given the degree rows: x(δ(H)\\T) − x(T) ≥ 1 − |T|, and
    x(E(S)) + x(T) ≤ |S| + (|T| − 1)/2 for S = H or its complement (both sides share δ(H)).
    """
    n, t, h = f.num_nodes, f.route_tails, f.route_heads
    k = len(teeth)
    inside = np.zeros(n, bool)
    inside[handle] = True
    crossing = np.flatnonzero(inside[t] != inside[h])
    is_tooth = np.isin(crossing, teeth)
    forms = [(crossing, np.where(is_tooth, -1.0, 1.0), float(1 - k), INF)]
    for side, size in ((inside, len(handle)), (~inside, n - len(handle))):
        within = np.flatnonzero(side[t] & side[h])
        idx = np.concatenate([within, np.asarray(teeth, np.int64)])
        forms.append((idx, np.ones(len(idx)), -INF, float(size + (k - 1) // 2)))
    return min(forms, key=lambda r: len(r[0]))


#: Components of the fractional edges up to this size also get their minimum-cut sides as handles.
FLOW_TREE_MAX = 400


def _flow_tree_sides(n: int, a: np.ndarray, b: np.ndarray, w: np.ndarray):
    """Per component of the edges (a, b) (weights w = min(x, 1 − x)), the source sides of Gusfield's
    k − 1 minimum cuts: the cuts of an equivalent-flow tree, among which Letchford, Reinelt and
    Theis find the most violated blossom. Components of the fractional edges are small (odd
    cycles of half edges and their neighbours), so a plain augmenting-path max flow serves."""
    comp = _components(n, a, b, np.ones(len(a), bool))
    used = np.zeros(n, bool)
    used[a] = used[b] = True
    for c in np.unique(comp[used]):
        nodes = np.flatnonzero(comp == c)
        k = len(nodes)
        if k < 4 or k > FLOW_TREE_MAX:
            continue
        local = {int(v): i for i, v in enumerate(nodes)}
        cap: list[dict[int, float]] = [{} for _ in range(k)]
        for u, v, c_uv in zip(a[comp[a] == c].tolist(), b[comp[a] == c].tolist(), w[comp[a] == c].tolist()):
            i, j = local[u], local[v]
            cap[i][j] = cap[i].get(j, 0.0) + c_uv
            cap[j][i] = cap[j].get(i, 0.0) + c_uv
        parent = [0] * k
        for s in range(1, k):
            tgt = parent[s]
            seen = _min_cut_side(cap, s, tgt)
            for i in range(s + 1, k):
                if parent[i] == tgt and i in seen:
                    parent[i] = s
            yield nodes[sorted(seen)].tolist()


def _min_cut_side(cap: list[dict[int, float]], s: int, t: int) -> set[int]:
    """The source side of a minimum s–t cut (Edmonds–Karp on the symmetric capacities ``cap``)."""
    from collections import deque

    flow: list[dict[int, float]] = [{} for _ in cap]

    def residual(u: int, v: int) -> float:
        return cap[u][v] - flow[u].get(v, 0.0)

    while True:
        pred = {s: s}
        queue = deque([s])
        while queue and t not in pred:
            u = queue.popleft()
            for v in cap[u]:
                if v not in pred and residual(u, v) > EPS:
                    pred[v] = u
                    queue.append(v)
        if t not in pred:
            return set(pred)
        push, v = float("inf"), t
        while v != s:
            push = min(push, residual(pred[v], v))
            v = pred[v]
        v = t
        while v != s:
            u = pred[v]
            flow[u][v] = flow[u].get(v, 0.0) + push
            flow[v][u] = flow[v].get(u, 0.0) - push
            v = u

"""Comb cuts for the sparse walk MIP (graphical TSP): they lift the LP bound past connectivity.

Why: on 1,000-viewpoint meshed parts the walk LP cut only by connectivity sits 0.2–0.4 % below
the best walks known (fan disk 263.88 against LKH-3's 265.02), and HiGHS' branch and bound spends
the minute closing that. Past connectivity the LP optimum is mostly odd cycles of fractional
edges joined by edges at 1 — the picture blossoms cut for tours (combs.py). The tours' blossom
form rests on 0/1 edges and degree 2, which walks do not have; the comb in its tight-triangular
form does not:

    x(δ(H)) + Σ_j x(δ(T_j)) ≥ 3k + 1

for a handle H and k ≥ 3 (odd) pairwise disjoint teeth T_j, each meeting H and its complement.
Cornuéjols, Fonlupt and Naddef (1985) show it valid (and facet-defining) for the graphical TSP:
it holds for every connected edge multiset with even degrees, so for every closed walk — the
open walks' dummy node included, which only restricts the walks. Here every tooth is an edge
{u, v} (u ∈ H, v ∉ H), so x(δ(T)) = deg(u) + deg(v) − 2·x_uv reads from the edge columns alone.

Separation is heuristic, after the tours' odd-component handles (Padberg–Hong): a handle is a
component of the edges whose value is t away from an integer, for a few t; its teeth are the
crossing edges whose slack x(δ(T)) − 2 is below 1 (each lowers the left side's excess by 1 − slack),
cheapest first, no two sharing an end, one dropped if they are even. Each cut returned is
checked against the point; finding none proves nothing, and the proof never needs them.
"""

from __future__ import annotations

import numpy as np

from .model import INF, _components

#: A cut must be violated by more than this to be returned (LP values carry float noise).
MIN_VIOLATION = 1e-4
#: Handles are the components of the edges at least t away from an integer, for each t here.
THRESHOLDS = (1e-6, 0.1, 0.3)


def comb_cuts(edge_tails: np.ndarray, edge_heads: np.ndarray, num_nodes: int, x: np.ndarray,
              limit: int = 200) -> list[tuple[np.ndarray, np.ndarray, float, float]]:
    """Violated combs with edge teeth at the point ``x`` (edge multiplicities first), as rows
    (index, value, lower, upper) over the edge columns."""
    t, h = np.asarray(edge_tails, np.int64), np.asarray(edge_heads, np.int64)
    xs = np.asarray(x[: len(t)], float)
    degree = np.zeros(num_nodes)
    np.add.at(degree, t, xs)
    np.add.at(degree, h, xs)
    off = np.abs(xs - np.rint(xs))
    slack = degree[t] + degree[h] - 2 * xs - 2  # x(δ({u, v})) − 2 of every edge as a tooth
    rows, seen = [], set()
    for cut_off in THRESHOLDS:
        mid = off > cut_off
        if not mid.any():
            continue
        comp = _components(num_nodes, t, h, mid)
        touched = np.zeros(num_nodes, bool)
        touched[t[mid]] = touched[h[mid]] = True
        for c in np.unique(comp[touched]).tolist():
            handle = np.flatnonzero(comp == c)
            key = frozenset(handle.tolist())
            if len(handle) < 2 or len(handle) > num_nodes - 2 or key in seen:
                continue
            seen.add(key)
            row = _best_comb(t, h, num_nodes, xs, slack, handle)
            if row is not None:
                rows.append(row)
                if len(rows) >= limit:
                    return rows
    return rows


def _best_comb(t, h, num_nodes: int, xs: np.ndarray, slack: np.ndarray, handle: np.ndarray):
    """The most violated comb found for this handle, as a row, or None."""
    inside = np.zeros(num_nodes, bool)
    inside[handle] = True
    crossing = np.flatnonzero(inside[t] != inside[h])
    teeth: list[int] = []
    used: set[int] = set()
    for e in crossing[np.argsort(slack[crossing], kind="stable")].tolist():
        if slack[e] >= 1:
            break
        a, b = int(t[e]), int(h[e])
        if a not in used and b not in used:
            used.update((a, b))
            teeth.append(e)
    if len(teeth) % 2 == 0 and teeth:
        teeth.pop()  # the dearest
    if len(teeth) < 3:
        return None
    # left − right = x(δ(H)) − 1 + Σ (slack_j − 1)
    excess = float(xs[crossing].sum()) - 1 + float((slack[teeth] - 1).sum())
    if excess > -MIN_VIOLATION:
        return None
    return comb_row(t, h, num_nodes, handle, teeth)


def comb_row(t, h, num_nodes: int, handle, teeth: list[int]) -> tuple[np.ndarray, np.ndarray, float, float]:
    """x(δ(H)) + Σ_j x(δ(T_j)) ≥ 3k + 1 for the handle's nodes and the tooth edges ``teeth``."""
    inside = np.zeros(num_nodes, bool)
    inside[np.asarray(handle, np.int64)] = True
    parts = [np.flatnonzero(inside[t] != inside[h])]
    ends = np.concatenate([t[teeth], h[teeth]])
    near = np.flatnonzero(np.isin(t, ends) | np.isin(h, ends))  # the edges at some tooth's end
    a, b = t[near], h[near]
    for e in teeth:  # δ({u, v}): the edges at u or v but not between them
        u, v = t[e], h[e]
        at_u, at_v = (a == u) | (b == u), (a == v) | (b == v)
        parts.append(near[at_u ^ at_v])
    idx, count = np.unique(np.concatenate(parts), return_counts=True)
    return idx, count.astype(float), 3.0 * len(teeth) + 1, INF

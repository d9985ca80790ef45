"""Lowering: a validated `Problem` becomes an index-based `Instance` (costs from the metric)."""

from __future__ import annotations

import numpy as np

from .edge_table import EdgeTable
from .errors import Diagnostic, InputError
from .instance import Instance
from .ir import Problem
from .metrics import pair_distances
from .validate import validate_once


def lower(problem: Problem) -> Instance:
    """Validate (unless already done), then build the instance; node k is the k-th node declared."""
    diagnostics = validate_once(problem)
    if diagnostics:
        raise InputError(diagnostics)
    names = problem.node_names
    index = {name: k for k, name in enumerate(names)}
    n = len(names)
    points = np.full((n, 3), np.nan)
    for k, node in enumerate(problem.nodes):
        if node.point is not None:
            points[k] = node.point

    if problem.complete:
        ii, jj = np.nonzero(~np.eye(n, dtype=bool))
        tails, heads = ii.astype(np.int64), jj.astype(np.int64)
        with np.errstate(over="ignore", invalid="ignore"):
            costs = pair_distances(problem.metric, points[tails], points[heads])
        bad = np.flatnonzero(~np.isfinite(costs))
        if len(bad):
            a, b = names[tails[bad[0]]], names[heads[bad[0]]]
            raise InputError([Diagnostic(
                f"the {problem.metric} distance from {a} to {b} is too large to represent "
                f"({len(bad)} pairs overflow); scale the coordinates down", problem.span_of("edges"))])
    else:
        src, dst, given, directed = _edge_arrays(problem.edges, index)
        cost = given.copy()
        missing = np.flatnonzero(np.isnan(given))  # only these are measured (a TSPLIB matrix gives every cost)
        with np.errstate(over="ignore", invalid="ignore"):
            cost[missing] = pair_distances(problem.metric, points[src[missing]], points[dst[missing]])
        bad = np.flatnonzero(~np.isfinite(cost))
        if len(bad):
            raise InputError([Diagnostic(
                f"the {problem.metric} distance of {problem.edges[k].source} -- {problem.edges[k].target} "
                "is too large to represent; scale the coordinates down", problem.edges[k].span) for k in bad[:20]])
        arcs = _complete_arcs(n, src, dst, cost) if not directed.any() else None
        if arcs is None:
            back = ~directed
            arcs = np.concatenate([src, dst[back]]), np.concatenate([dst, src[back]]), np.concatenate([cost, cost[back]])
        tails, heads, costs = arcs

    groups = tuple(tuple(index[m] for m in g.members) for g in problem.groups)
    group_index = {g.name: members for g, members in zip(problem.groups, groups)}

    def operand(name: str) -> tuple[int, ...]:
        return group_index[name] if name in group_index else (index[name],)

    views = None
    if any(nd.view is not None for nd in problem.nodes):
        views = np.full((n, 3), np.nan)
        for k, node in enumerate(problem.nodes):
            if node.view is not None:
                views[k] = node.view
    return Instance(
        name=problem.name,
        names=names,
        closed=problem.route == "closed",
        tails=tails,
        heads=heads,
        costs=costs,
        # one robot: its depot is where it starts (the language accepts ``depot`` as ``start``)
        start=(index[problem.start] if problem.start is not None
               else index[problem.depot] if problem.depot is not None and problem.robots == 1 else None),
        end=index[problem.end] if problem.end is not None else None,
        points=points if any(nd.point is not None for nd in problem.nodes) else None,
        title=problem.title,
        revisit=problem.revisit,
        groups=groups,
        group_names=tuple(g.name for g in problem.groups),
        precedence=tuple((operand(p.before), operand(p.after)) for p in problem.precedence),
        robots=problem.robots,
        depot=index[problem.depot] if problem.depot is not None else None,
        objective=problem.objective,
        views=views,
    )


def _edge_arrays(edges, index: dict[str, int]) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Sources, targets, given costs (NaN: from the metric) and directedness of the listed edges."""
    if isinstance(edges, EdgeTable):
        src, dst = edges.indexed(index)
        return src, dst, edges.costs, np.full(len(edges), edges.directed)
    m = len(edges)
    src = np.fromiter((index[e.source] for e in edges), np.int64, m)
    dst = np.fromiter((index[e.target] for e in edges), np.int64, m)
    given = np.fromiter((np.nan if e.cost is None else e.cost for e in edges), np.float64, m)
    directed = np.fromiter((e.directed for e in edges), bool, m)
    return src, dst, given, directed


def _complete_arcs(n: int, src: np.ndarray, dst: np.ndarray, cost: np.ndarray):
    """Every pair's two arcs already sorted by (tail, head), when the undirected edges are each pair
    once (a TSPLIB matrix), else None. Why: the instance then need not sort them — at 5,000 nodes
    a 25 M-key sort, 5 s and 1 GB of temporaries."""
    if n < 2 or len(src) != n * (n - 1) // 2:
        return None
    matrix = np.full((n, n), np.nan)
    matrix[src, dst] = cost
    matrix[dst, src] = cost
    # the off-diagonal entries row by row: tails ascending, heads ascending within a tail
    costs = matrix.reshape(-1)[1:].reshape(n - 1, n + 1)[:, :-1].reshape(-1)
    if np.isnan(costs).any():  # a pair listed twice, so another missing: the instance reports it
        return None
    tails = np.repeat(np.arange(n, dtype=np.int64), n - 1)
    heads = np.tile(np.arange(n - 1, dtype=np.int64), n)
    heads += heads >= tails
    return tails, heads, costs

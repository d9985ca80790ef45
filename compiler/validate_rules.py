"""The v1 rules of the language: names, nodes and their points and views, ends, edges.

Each rule takes the problem and the shared ``Context`` and yields ``Diagnostic``s; ``validate``
runs them all (compiler/validate.py). Messages are the ones listed in docs/language.md.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field

from .edge_table import EdgeTable
from .errors import Diagnostic
from .ir import METRICS, Group, Problem, Span

NAME_RE = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")


def at(span: Span | None) -> str:
    """" (first at f:1:2)", for a duplicate's message."""
    return f" (first at {span})" if span else ""


@dataclass
class Context:
    """What several rules need, computed once: the declared nodes and the groups by name."""

    declared: dict[str, Span | None] = field(default_factory=dict)  # first declaration of each node
    has_point: dict[str, bool] = field(default_factory=dict)
    groups: dict[str, Group] = field(default_factory=dict)  # first group of each name
    group_of: dict[str, str] = field(default_factory=dict)  # node -> the first group listing it

    @classmethod
    def of(cls, problem: Problem) -> Context:
        ctx = cls()
        for node in problem.nodes:
            if node.name not in ctx.declared:
                ctx.declared[node.name] = node.span
                ctx.has_point[node.name] = node.point is not None
        for group in problem.groups:
            ctx.groups.setdefault(group.name, group)
            for member in group.members:
                ctx.group_of.setdefault(member, group.name)
        return ctx


Rule = Callable[[Problem, Context], Iterator[Diagnostic]]


def check_header(problem: Problem, ctx: Context) -> Iterator[Diagnostic]:
    """The problem's name, route kind and metric (the parser guarantees them; the API does not)."""
    if not NAME_RE.match(problem.name or ""):
        yield Diagnostic(f"problem name {problem.name!r} is not an identifier", problem.span_of("problem"))
    if problem.route not in ("open", "closed"):
        yield Diagnostic(f"route must be open or closed, got {problem.route!r}", problem.span_of("route"))
    if problem.metric not in METRICS:
        yield Diagnostic(f"unknown metric {problem.metric!r}; expected one of {', '.join(METRICS)}",
                         problem.span_of("metric"))


def _direction_problem(view: tuple[float, float, float]) -> str | None:
    if not all(math.isfinite(c) for c in view):
        return "has a view with a component that is not a finite number"
    if not any(view):
        return "has the view (0, 0, 0); a viewing direction cannot be zero"
    return None


def check_nodes(problem: Problem, ctx: Context) -> Iterator[Diagnostic]:
    """Node names (identifiers, not `view`, no duplicates), finite points, views on points only."""
    seen: set[str] = set()
    for node in problem.nodes:
        if not NAME_RE.match(node.name):
            yield Diagnostic(f"node name {node.name!r} is not an identifier", node.span)
        elif node.name == "view":
            yield Diagnostic("a node cannot be called `view`: it is the keyword of a viewing direction, "
                             "written after a node's point, as in `a (0, 0, 1) view (0, 0, -1)`", node.span)
        if node.name in seen:
            yield Diagnostic(f"duplicate node {node.name}{at(ctx.declared[node.name])}", node.span)
            continue
        seen.add(node.name)
        if node.point is not None and not all(math.isfinite(c) for c in node.point):
            yield Diagnostic(f"node {node.name} has a coordinate that is not a finite number", node.span)
        if node.view is not None:
            if node.point is None:
                yield Diagnostic(f"node {node.name} has a view but no point: a viewing direction belongs "
                                 "to a position, as in `a (0, 0, 1) view (0, 0, -1)`", node.span)
            problem_text = _direction_problem(node.view)
            if problem_text:
                yield Diagnostic(f"node {node.name} {problem_text}", node.span)


def check_ends(problem: Problem, ctx: Context) -> Iterator[Diagnostic]:
    """`start` and `end` name declared nodes; `end` only on open routes; two distinct ends."""
    for key in ("start", "end"):
        name = getattr(problem, key)
        if name is not None and name not in ctx.declared:
            yield Diagnostic(f"unknown node {name} in {key}", problem.span_of(key))
    if problem.route == "closed" and problem.end is not None:
        yield Diagnostic("end is only for open routes; a closed route returns to its first node",
                         problem.span_of("end"))
    if (problem.route == "open" and problem.start is not None and problem.start == problem.end
            and len(ctx.declared) >= 2):
        yield Diagnostic(f"start and end are both {problem.start}; an open route of 2 or more nodes has "
                         "two ends", problem.span_of("end"))


def check_complete(problem: Problem, ctx: Context) -> Iterator[Diagnostic]:
    """`edges complete` needs every point and no listed edges."""
    if not problem.complete:
        return
    missing = [n for n, p in ctx.has_point.items() if not p]
    if missing:
        yield Diagnostic(f"edges complete needs a point on every node; {', '.join(missing[:5])} "
                         f"{'has' if len(missing) == 1 else 'have'} none", problem.span_of("edges"))
    if problem.edges:
        yield Diagnostic("edges complete cannot be combined with listed edges", problem.span_of("edges"))


def check_edges(problem: Problem, ctx: Context) -> Iterator[Diagnostic]:
    """Known ends, no self-loops, finite costs >= 0, a cost or two points, no pair twice."""
    if isinstance(problem.edges, EdgeTable):
        yield from _check_table(problem.edges, problem.span_of("edges"), ctx)
        return
    declared, has_point = ctx.declared, ctx.has_point
    arcs: dict[tuple[str, str], Span | None] = {}
    for edge in problem.edges:
        src_span, dst_span, cost_span = edge.parts
        known = True
        for name, span in ((edge.source, src_span), (edge.target, dst_span)):
            if name not in declared:
                yield Diagnostic(f"unknown node {name}", span or edge.span)
                known = False
        op = "->" if edge.directed else "--"
        if edge.source == edge.target:
            yield Diagnostic(f"self-loop {edge.source} {op} {edge.target}: a route never moves from a node "
                             "to itself", edge.span)
            continue
        if edge.cost is not None and not (math.isfinite(edge.cost) and edge.cost >= 0):
            yield Diagnostic(f"cost of {edge.source} {op} {edge.target} must be a finite number >= 0, got "
                             f"{edge.cost}", cost_span or edge.span)
        if known and edge.cost is None:
            pointless = [n for n in (edge.source, edge.target) if not has_point[n]]
            if pointless:
                yield Diagnostic(f"edge {edge.source} {op} {edge.target} has no cost and {pointless[0]} has "
                                 "no point to measure from; give the edge a cost (': 1.5') or the node a "
                                 "point", edge.span)
        pairs = [(edge.source, edge.target)] + ([] if edge.directed else [(edge.target, edge.source)])
        clash = next((p for p in pairs if p in arcs), None)
        if clash is not None:
            kind = "arc" if edge.directed else "edge"
            yield Diagnostic(f"duplicate {kind} {edge.source} {op} {edge.target}: {clash[0]} -> {clash[1]} is "
                             f"already listed{at(arcs[clash])}", edge.span)
            continue
        for p in pairs:
            arcs[p] = edge.span


def _check_table(table: EdgeTable, span: Span | None, ctx: Context) -> Iterator[Diagnostic]:
    """``check_edges`` on an EdgeTable, vectorized: the same rules, the first few offenders named."""
    import numpy as np

    used = np.zeros(len(table.names), bool)
    used[table.sources] = used[table.targets] = True
    for k in np.flatnonzero(used):
        if table.names[k] not in ctx.declared:
            yield Diagnostic(f"unknown node {table.names[k]}", span)
    op = "->" if table.directed else "--"
    for k in np.flatnonzero(table.sources == table.targets)[:5]:
        e = table[k]
        yield Diagnostic(f"self-loop {e.source} {op} {e.target}: a route never moves from a node to itself", span)
    for k in np.flatnonzero(~(np.isfinite(table.costs) & (table.costs >= 0)))[:5]:
        e = table[k]
        yield Diagnostic(f"cost of {e.source} {op} {e.target} must be a finite number >= 0, got {e.cost}", span)
    n = max(len(table.names), 1)
    if not table.directed:
        lo, hi = np.minimum(table.sources, table.targets), np.maximum(table.sources, table.targets)
        pairs = lo * n + hi
        if len(pairs) < 2 or (np.all(lo < hi) and np.all(pairs[1:] > pairs[:-1])):
            return  # each pair once, already in order (a TSPLIB matrix): no sort of both directions needed
    keys = table.sources * n + table.targets
    if not table.directed:
        keys = np.concatenate([keys, table.targets * n + table.sources])
    keys = np.sort(keys)
    for key in keys[1:][keys[1:] == keys[:-1]][:5]:
        a, b = table.names[key // n], table.names[key % n]
        yield Diagnostic(f"duplicate {'arc' if table.directed else 'edge'} {a} {op} {b}", span)


V1_RULES: tuple[Rule, ...] = (check_header, check_nodes, check_ends, check_complete, check_edges)

"""Human-readable text for ``routec show`` and ``routec solve``."""

from __future__ import annotations

from routec.compiler.analysis import Analysis
from routec.compiler.instance import Instance
from routec.compiler.ir import Problem
from routec.compiler.solution import Solution


def _route_line(names: list[str], closed: bool, width: int = 12) -> str:
    shown = names if len(names) <= 2 * width else names[:width] + ["…"] + names[-width:]
    line = " -> ".join(shown)
    return line + (f" -> {names[0]}" if closed and len(names) >= 2 else "")


def size_text(inst: Instance) -> str:
    """"106 nodes, 184 edges (368 arcs)": edges as the README counts them, arcs as the models do.

    An edge is an undirected pair usable both ways at the same cost; an asymmetric or directed
    instance has arcs only.
    """
    if inst.symmetric:
        return f"{inst.n} nodes, {inst.num_arcs // 2} edges ({inst.num_arcs} arcs)"
    return f"{inst.n} nodes, {inst.num_arcs} arcs (directed / asymmetric)"


def answer_kind(inst: Instance) -> str:
    """"open route", "closed walk", "plan of 3 robots" …: what an answer to ``inst`` is."""
    if inst.robots > 1:
        return f"{'closed' if inst.closed else 'open'} plan of {inst.robots} robots"
    return f"{'closed' if inst.closed else 'open'} {'walk' if inst.revisit else ('tour' if inst.closed else 'route')}"


def variant_lines(inst: Instance) -> list[str]:
    """One line per v2 statement in force (revisits, groups, precedence, robots)."""
    out = []
    if inst.revisit:
        out.append("  revisits: allowed — a walk may pass inspected viewpoints again; each node is inspected "
                   "at its first visit")
    if inst.groups:
        out.append(f"  groups: {len(inst.groups)} (one node of each inspected; "
                   f"{inst.n - sum(len(g) for g in inst.groups)} nodes required)")
    if inst.precedence:
        out.append(f"  precedence: {len(inst.precedence)} rules")
    if inst.robots > 1:
        out.append(f"  robots: {inst.robots} from depot {inst.names[inst.depot]}; objective {inst.objective}")
    return out


def backend_lines(rows: dict[str, str]) -> list[str]:
    """How each backend takes the problem: natively, by which reductions, or why it refuses."""
    width = max((len(k) for k in rows), default=0)
    return ["  backends:"] + [f"    {spec:<{width}}  {how}" for spec, how in rows.items()]


def show_text(path: str, problem: Problem, inst: Instance, a: Analysis, backends: dict[str, str] | None = None) -> str:
    kind = answer_kind(inst)
    lines = [
        f"{path}: problem {inst.name}" + (f' — "{inst.title}"' if inst.title else ""),
        f"  {kind}; {size_text(inst)}",
        f"  metric {problem.metric}; points on {0 if inst.points is None else int((~_nan_rows(inst)).sum())} nodes",
        f"  degree (distinct neighbours): min {a.min_degree}, max {a.max_degree}, mean {a.mean_degree:.2f}",
        f"  components: {a.weak_components} connected, {a.strong_components} strongly connected",
    ]
    ends = []
    if inst.start is not None:
        ends.append(f"start {inst.names[inst.start]}" + (" (where the tour is reported to begin)" if inst.closed else ""))
    if inst.end is not None:
        ends.append(f"end {inst.names[inst.end]}")
    lines.append(f"  endpoints: {', '.join(ends) if ends else 'free'}")
    lines.extend(variant_lines(inst))
    if a.leaves and not inst.revisit:  # a walk may come back from a leaf
        more = f" and {len(a.leaves) - 8} more" if len(a.leaves) > 8 else ""
        lines.append(f"  single-neighbour nodes (must be route ends): {', '.join(a.leaves[:8])}{more}")
    if a.reasons:
        lines.append(f"  verdict: no {a.kind} can exist:")
        lines.extend(f"    - {r}" for r in a.reasons)
    else:
        lines.append(f"  verdict: no static rule rules a {a.kind} out (a solver decides)")
    if backends:
        lines.extend(backend_lines(backends))
    return "\n".join(lines)


def _nan_rows(inst: Instance):
    import numpy as np

    return np.isnan(inst.points).any(axis=1)


def solution_text(sol: Solution) -> str:
    head = f"{sol.problem}: {sol.status.value} ({sol.backend}:{sol.solver}, {sol.time_s:.3f} s)"
    if sol.routes is None:
        reason = sol.info.get("reason")
        return head + "\n  no route" + (f": {reason}" if reason else "")
    lines = [head, f"  cost  {sol.cost:.6g}" + (f"  ({sol.objective})" if len(sol.routes) > 1 else "")]
    if sol.bound is not None:
        gap = sol.gap
        lines.append(f"  bound {sol.bound:.6g}" + (f"  gap {gap:.2%}" if gap is not None else ""))
    if sol.info.get("inexact"):
        lines.append(f"  note  {sol.info['inexact']}")
    for r, route in enumerate(sol.routes):
        who = f"robot {r + 1} " if len(sol.routes) > 1 else ""
        cost = f" (cost {sol.robot_costs[r]:.6g})" if len(sol.routes) > 1 and sol.robot_costs else ""
        lines.append(f"  {who}route {_route_line(route, closed=False)}{cost}")
        if sol.walks is not None and sol.walks[r] != route:
            passes = len(sol.walks[r]) - len(route)
            lines.append(f"  {who}walk  {_route_line(sol.walks[r], closed=False)}  ({passes} passes over "
                         "inspected viewpoints)")
    return "\n".join(lines)


def crosscheck_text(report) -> str:
    """The crosscheck table: one row per backend run, then the skipped ones with their reasons."""
    header = ("backend", "kind", "status", "cost", "bound", "time s", "verdict")
    rows = []
    for r in report.rows:
        s = r.solution
        rows.append((
            r.spec, "exact" if r.exact else "heuristic",
            s.status.value if s else "error",
            f"{s.cost:.6f}" if s and s.cost is not None else "-",
            f"{s.bound:.6f}" if s and s.bound is not None else "-",
            f"{s.time_s:.3f}" if s else "-",
            r.verdict if s else f"{r.verdict}: {r.error}",
        ))
    widths = [max(len(str(x)) for x in col) for col in zip(header, *rows)]
    fmt = "  ".join(f"{{:<{w}}}" for w in widths)
    lines = [report.headline(), fmt.format(*header), fmt.format(*("-" * w for w in widths))]
    lines += [fmt.format(*row) for row in rows]
    for spec, why in report.skipped:
        lines.append(f"skipped {spec}: {why}")
    return "\n".join(lines)

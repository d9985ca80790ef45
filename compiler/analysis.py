"""Static analysis: prove "no route can exist" where a simple argument does, with the reason.

Every rule here is a necessary condition for a Hamiltonian path or cycle over the listed arcs, so
a reason is never claimed wrongly (a hypothesis test checks this against the exact backend). When
no rule fires, nothing is claimed: a route may or may not exist.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .instance import Instance


def strongly_connected_components(n: int, succ: list[list[int]]) -> list[int]:
    """Component id per node (iterative Tarjan); ids are in reverse topological order."""
    index = [-1] * n
    low = [0] * n
    on_stack = [False] * n
    comp = [-1] * n
    stack: list[int] = []
    counter = 0
    ncomp = 0
    for root in range(n):
        if index[root] != -1:
            continue
        work = [(root, 0)]
        while work:
            v, i = work.pop()
            if i == 0:
                index[v] = low[v] = counter
                counter += 1
                stack.append(v)
                on_stack[v] = True
            recurse = False
            for k in range(i, len(succ[v])):
                w = succ[v][k]
                if index[w] == -1:
                    work.append((v, k + 1))
                    work.append((w, 0))
                    recurse = True
                    break
                if on_stack[w]:
                    low[v] = min(low[v], index[w])
            if recurse:
                continue
            if low[v] == index[v]:
                while True:
                    w = stack.pop()
                    on_stack[w] = False
                    comp[w] = ncomp
                    if w == v:
                        break
                ncomp += 1
            if work:
                u = work[-1][0]
                low[u] = min(low[u], low[v])
    return comp


@dataclass(frozen=True)
class Analysis:
    """Size, degrees, connectivity and the verdict of the static rules."""

    nodes: int
    arcs: int
    symmetric: bool
    min_degree: int
    max_degree: int
    mean_degree: float
    weak_components: int
    strong_components: int
    leaves: tuple[str, ...]  # nodes with exactly one neighbour
    reasons: tuple[str, ...] = field(default=())
    #: What the answer is: "route" (every node once), "walk" (revisits allowed) or "plan" (robots).
    kind: str = "route"

    @property
    def no_route(self) -> bool:
        return bool(self.reasons)


def _names(inst: Instance, ks) -> str:
    ks = list(ks)
    s = ", ".join(inst.names[k] for k in ks[:5])
    return s + (f" and {len(ks) - 5} more" if len(ks) > 5 else "")


def _csr(n: int, tails: np.ndarray, heads: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The arcs ``tails -> heads`` grouped by tail: row pointers and heads."""
    ptr = np.zeros(n + 1, np.int64)
    np.cumsum(np.bincount(tails, minlength=n), out=ptr[1:])
    return ptr, heads[np.argsort(tails, kind="stable")]


def _reached(ptr: np.ndarray, adj: np.ndarray, root: int) -> np.ndarray:
    """Which nodes the arcs (``adj[ptr[v]:ptr[v + 1]]`` leave v) reach from ``root``: a breadth-first
    search, one numpy step a level."""
    n = len(ptr) - 1
    seen = np.zeros(n, bool)
    seen[root] = True
    frontier = np.array([root], np.int64)
    while len(frontier):
        starts, lens = ptr[frontier], ptr[frontier + 1] - ptr[frontier]
        first = np.cumsum(lens) - lens  # where each frontier node's arcs start in the gathered array
        nxt = adj[np.repeat(starts - first, lens) + np.arange(lens.sum())]
        fresh = np.zeros(n, bool)
        fresh[nxt[~seen[nxt]]] = True
        frontier = np.flatnonzero(fresh)
        seen[frontier] = True
    return seen


def _lists(n: int, tails: np.ndarray, heads: np.ndarray) -> list[list[int]]:
    out: list[list[int]] = [[] for _ in range(n)]
    for a, b in zip(tails.tolist(), heads.tolist()):
        out[a].append(b)
    return out


def analyze(inst: Instance) -> Analysis:
    n = inst.n
    t, h = inst.tails, inst.heads
    if inst.complete:  # every pair both ways: degrees n - 1, one strongly connected piece (a TSPLIB matrix)
        outdeg = indeg = nb = np.full(n, n - 1)
        comp = weak = [0] * n
        return _analysis(inst, nb, comp, weak, _reasons(inst, outdeg, indeg, nb, comp, weak, None))
    outdeg = np.bincount(t, minlength=n)
    indeg = np.bincount(h, minlength=n)
    # distinct neighbours regardless of direction
    lo, hi = np.minimum(t, h), np.maximum(t, h)
    pairs = np.sort(lo * max(n, 1) + hi)  # sorted and deduplicated by hand: np.unique hashes, 5x slower here
    pairs = pairs[np.r_[True, pairs[1:] != pairs[:-1]]] if len(pairs) else pairs
    nb = np.bincount(np.concatenate([pairs // max(n, 1), pairs % max(n, 1)]), minlength=n) if n else np.zeros(0, int)
    # The usual case, one strongly connected piece, is settled by two vectorized searches; Tarjan's
    # Python loop (2 s on a complete 1,000-node instance) runs only when it is not.
    succ: list[list[int]] | None = None
    # (the instance's arcs are already grouped by tail: its own row pointers serve the forward search)
    if n and _reached(inst._succ_ptr, h, 0).all() and _reached(*_csr(n, h, t), 0).all():
        comp = weak = [0] * n
    else:
        succ = _lists(n, t, h)
        comp = strongly_connected_components(n, succ)
        both_t, both_h = np.concatenate([t, h]), np.concatenate([h, t])
        if n and _reached(*_csr(n, both_t, both_h), 0).all():
            weak = [0] * n
        else:  # on the symmetric closure an SCC is a weak component
            weak = strongly_connected_components(n, _lists(n, both_t, both_h))
    return _analysis(inst, nb, comp, weak, _reasons(inst, outdeg, indeg, nb, comp, weak, succ))


def _analysis(inst: Instance, nb: np.ndarray, comp: list[int], weak: list[int], reasons: list[str]) -> Analysis:
    n = inst.n
    return Analysis(
        nodes=n,
        arcs=inst.num_arcs,
        symmetric=inst.symmetric,
        min_degree=int(nb.min()) if n else 0,
        max_degree=int(nb.max()) if n else 0,
        mean_degree=float(nb.mean()) if n else 0.0,
        weak_components=len(set(weak)),
        strong_components=len(set(comp)),
        leaves=tuple(inst.names[k] for k in np.flatnonzero(nb == 1)),
        reasons=tuple(reasons),
        kind="plan" if inst.robots > 1 else ("walk" if inst.revisit else "route"),
    )


def _reasons(inst, outdeg, indeg, nb, comp, weak, succ) -> list[str]:
    n = inst.n
    if n == 0:
        return ["the problem has no nodes to visit"]
    if inst.groups or inst.robots > 1:
        return []  # the rules below assume one robot inspects every node; they would not be sound
    if n == 1:
        return []
    out: list[str] = []
    lonely = np.flatnonzero(nb == 0)
    if len(lonely):
        out.append(f"{_names(inst, lonely)} {'has' if len(lonely) == 1 else 'have'} no edges at all")
    if len(set(weak)) > 1:
        groups: dict[int, int] = {}
        for v, c in enumerate(weak):
            groups.setdefault(c, v)
        a, b = list(groups.values())[:2]
        out.append(f"the graph is not connected: no path joins {inst.names[a]} and {inst.names[b]} "
                   f"({len(groups)} separate pieces)")
        return out  # everything else follows from this
    if inst.revisit:  # a walk may cross nodes again: only reachability matters
        return out + (_strong_reasons(inst, comp) if inst.closed else _chain_reasons(inst, comp, succ))
    if inst.closed:
        return out + _closed_reasons(inst, nb, comp)
    return out + _open_reasons(inst, outdeg, indeg, nb, comp, succ)


def _closed_reasons(inst, nb, comp) -> list[str]:
    out = _strong_reasons(inst, comp)
    if inst.n >= 3:
        leaves = np.flatnonzero(nb == 1)
        if len(leaves):
            out.append(f"{_names(inst, leaves)} {'has' if len(leaves) == 1 else 'have'} a single neighbour; "
                       "a closed route of 3 or more nodes enters and leaves every node through two")
    return out


def _strong_reasons(inst, comp) -> list[str]:
    out = []
    if len(set(comp)) > 1:
        # find a node that cannot reach another: pick the two nodes in different components
        first = {}
        for v, c in enumerate(comp):
            first.setdefault(c, v)
        src = first[max(first)]  # a source component (highest id in Tarjan's reverse-topological order)
        dst = first[min(first)]  # a sink component
        what = "walk" if inst.revisit else "route"
        out.append(f"the arcs are not strongly connected: a closed {what} must return, but "
                   f"{inst.names[src]} cannot be reached from {inst.names[dst]}")
    return out


def _open_reasons(inst, outdeg, indeg, nb, comp, succ) -> list[str]:
    return _chain_reasons(inst, comp, succ) + _degree_reasons(inst, outdeg, indeg, nb)


def _chain_reasons(inst, comp, succ) -> list[str]:
    """A route or walk crosses the strongly connected components once each, in topological order:
    the condensation must be a chain, the start in its first link and the end in its last."""
    out = []
    names = inst.names
    what = "walk" if inst.revisit else "route"
    ncomp = len(set(comp))
    order = list(range(ncomp - 1, -1, -1))  # Tarjan ids are reverse topological
    if ncomp == 1:
        return out
    links = {(comp[a], comp[b]) for a in range(inst.n) for b in succ[a] if comp[a] != comp[b]}
    rep = {}
    for v, c in enumerate(comp):
        rep.setdefault(c, v)
    for c1, c2 in zip(order, order[1:]):
        if (c1, c2) not in links:
            out.append(f"no order of the arcs' one-way parts works: after reaching {names[rep[c1]]} "
                   f"the {what} can never get back, and {names[rep[c2]]} cannot follow from it")
            break
    if inst.start is not None and ncomp > 1 and comp[inst.start] != order[0]:
        out.append(f"the {what} must start at {names[inst.start]}, but then {names[rep[order[0]]]} "
                   "can never be reached")
    if inst.end is not None and ncomp > 1 and comp[inst.end] != order[-1]:
        out.append(f"the {what} must end at {names[inst.end]}, but {names[rep[order[-1]]]} "
                   "can only be reached after it")
    return out


def _degree_reasons(inst, outdeg, indeg, nb) -> list[str]:
    out = []
    names = inst.names
    no_in = [v for v in np.flatnonzero(indeg == 0) if v != inst.start]
    if inst.start is not None and no_in:
        out.append(f"{_names(inst, no_in)} cannot be entered (no arc leads in), so it must be the first "
                   f"node, but the route starts at {names[inst.start]}")
    elif len(no_in) > 1:
        out.append(f"{_names(inst, no_in)} cannot be entered (no arc leads in); only one node can come first")
    no_out = [v for v in np.flatnonzero(outdeg == 0) if v != inst.end]
    if inst.end is not None and no_out:
        out.append(f"{_names(inst, no_out)} cannot be left (no arc leads out), so it must be the last "
                   f"node, but the route ends at {names[inst.end]}")
    elif len(no_out) > 1:
        out.append(f"{_names(inst, no_out)} cannot be left (no arc leads out); only one node can come last")

    fixed = {v for v in (inst.start, inst.end) if v is not None}
    leaves = [v for v in np.flatnonzero(nb == 1) if v not in fixed]
    if inst.n >= 3 and len(leaves) > 2 - len(fixed):
        if fixed:
            out.append(f"{_names(inst, leaves)} {'has' if len(leaves) == 1 else 'have'} a single neighbour "
                       f"and so must be an end of the route, but the route's ends are fixed "
                       f"({', '.join(names[v] for v in sorted(fixed))})")
        else:
            out.append(f"{_names(inst, leaves)} each have a single neighbour and so must each be an end "
                       "of the route, but a route has only two ends")
    return out


def no_route_reasons(inst: Instance) -> list[str]:
    """Why no route can exist, in words; empty when no rule proves it."""
    return list(analyze(inst).reasons)

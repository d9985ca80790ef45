"""A good first walk for the walk MIP: greedy construction, then tour search on the closure.

1. Greedy: from the start, a shortest path to the nearest node not yet inspected, until all are.
   One sparse Dijkstra per inspection; it always succeeds when a walk exists.
2. Improvement: a tour of the shortest-path closure (compiler/reductions/revisit_closure.py:
   exact up to its MAX_NODES, the near closure above), searched as the ``ortools`` backend
   searches a walk (backends/search/large.py: chained Lin–Kernighan on the dense closure, from its
   own greedy-edge tour; on the sparse near closure from the greedy walk's inspection order);
   each leg then expands back into its moves. The greedy walk stays the answer if no tour is
   cheaper. A sparse
   closure of each node's 10 nearest used to stand in for it, searched by windows: on a fan disk
   meshed to 1,010 viewpoints that first walk was 6 % dearer than the ``ortools`` one.

Memory: the closure's n² arcs and n × n predecessors up to its MAX_NODES (2,000), as for the
closure backends; the near closure's O(n · NEAREST) arcs above. The MIP itself stays sparse (peaks
of 450–560 MiB for whole 60 s solves at 1,000 viewpoints, below the previous 600–690: bench/RESULTS.md).
"""

from __future__ import annotations

import time

import numpy as np
from routec.compiler.instance import Instance
from routec.compiler.plan import first_visits

#: Share of the MIP's time limit the improvement may use (and a cap without a limit), seconds,
#: and at most this many seconds per node: the search runs to its deadline, and a small walk is
#: proven by the MIP long before (a 7-node tray spent 5 s of a 20 s limit here). At 1,000
#: viewpoints and 60 s, 20 s here instead of 10 s cut the reported gaps by 0.06–0.3 points (fan
#: disk 0.97 → 0.68 %) at the same bounds: the walk, not HiGHS' bound, was the larger part.
IMPROVE_SHARE, IMPROVE_CAP = 0.35, 20.0
IMPROVE_PER_NODE = 0.02


def first_walk(inst: Instance, deadline: float | None, stop=None) -> list[int] | None:
    """A verified walk of ``inst`` (symmetric, revisits allowed), or None when none exists;
    ``stop()`` (Ctrl-C) ends the improvement early."""
    walk = greedy_walk(inst)
    if walk is None or not inst.is_feasible(_plan(walk)):  # verified, or no first walk at all
        return None
    if inst.n < 5:
        return walk
    now = time.perf_counter()
    cap = min(IMPROVE_CAP, IMPROVE_PER_NODE * inst.n)
    budget = cap if deadline is None else min(cap, IMPROVE_SHARE * max(0.0, deadline - now))
    if budget <= 0.05:
        return walk
    better = improve_walk(inst, walk, now + budget, stop)
    if better is not None and inst.is_feasible(_plan(better)) and inst.cost(_plan(better)) < inst.cost(_plan(walk)):
        return better
    return walk


def _plan(walk):
    from routec.compiler.plan import Plan

    return Plan.of_walk(walk)


def _graph(inst: Instance):
    from scipy.sparse import csr_matrix

    return csr_matrix((inst.costs, (inst.tails, inst.heads)), shape=(inst.n, inst.n))


def _leg(pred: np.ndarray, a: int, b: int) -> list[int]:
    """The nodes after ``a`` on the shortest a → b path, ending with b (pred: row of a)."""
    out, v = [], b
    while v != a:
        out.append(int(v))
        v = pred[v]
    return out[::-1]


def greedy_walk(inst: Instance) -> list[int] | None:
    """From the start, by a shortest path to the nearest node not yet inspected, until all are."""
    from scipy.sparse.csgraph import dijkstra

    n, graph = inst.n, _graph(inst)
    here = inst.start if inst.start is not None else 0
    walk, seen = [here], np.zeros(n, bool)
    seen[here] = True
    last = inst.end if not inst.closed else None
    while not seen.all():
        dist, pred = dijkstra(graph, indices=here, return_predecessors=True)
        cand = np.where(seen, np.inf, dist)
        if last is not None and seen.sum() < n - 1:
            cand[last] = np.inf  # the fixed end comes last
        target = int(np.argmin(cand))
        if not np.isfinite(cand[target]):
            return None
        leg = _leg(pred, here, target)
        walk.extend(leg)
        seen[leg] = True
        here = target
    home = walk[0] if inst.closed and n > 1 else last  # closed: back to the first; open: to the end
    if home is not None and here != home:
        dist, pred = dijkstra(graph, indices=here, return_predecessors=True)
        if not np.isfinite(dist[home]):
            return None
        leg = _leg(pred, here, home)
        walk.extend(leg[:-1] if inst.closed else leg)  # a closed walk's move back onto its first node is implied
    return walk


def improve_walk(inst: Instance, walk: list[int], deadline: float, stop=None) -> list[int] | None:
    """A cheaper walk with the same rules, or None: the walk's inspection order as a tour of the
    shortest-path closure, searched as the ``ortools`` backend searches a walk's closure."""
    from routec.compiler.plan import Plan
    from routec.compiler.reductions.open_to_closed import OpenToClosed
    from routec.compiler.reductions.revisit_closure import RevisitClosure

    from ..search.large import search_route

    closure = RevisitClosure()
    if closure.refusal(inst) is not None:
        return None
    reduced, state = closure.apply(inst)
    tour_inst, ends = (reduced, None) if reduced.closed else OpenToClosed().apply(reduced)
    initial = None
    if closure.inexact(state) is not None:
        # The near closure is sparse: the search's own start there may take long or fail. On the
        # exact closure its greedy-edge tour leads chained LK to walks 0.1–0.2 % cheaper than
        # this walk's order (bench/RESULTS.md), so it starts from that.
        order = list(first_visits(walk))
        initial = order if ends is None else [reduced.n, *order] + list(range(reduced.n + 1, tour_inst.n))
    found = search_route(tour_inst, deadline, stop=stop, initial=initial)
    if found.order is None:
        return None
    plan = Plan.of_route(found.order)
    if ends is not None:
        plan = OpenToClosed().invert(plan, ends)
    return list(closure.invert(plan, state).walks[0])

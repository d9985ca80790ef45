"""An undirected view of a routing instance whose Hamiltonian cycles are exactly its routes.

Why: the large-scale search (Pósa rotation–extension, 2-opt, Or-opt) works on undirected cycles —
a 2-opt move reverses a piece of the tour, which is only free when every edge costs the same both
ways. Most inspection problems are undirected but open (a path, maybe with fixed ends), and the core
may hand a backend a closed instance whose one dummy node has directed zero-cost arcs to the
allowed first nodes and from the allowed last nodes. Both are turned into an undirected graph:

- a closed symmetric instance is its own graph;
- the ends of a path are joined through a hub: with first nodes F and last nodes L, F = L gives
  one hub h joined to F; |F| = 1 (F = {s}) gives two hubs, h₁ joined to s and h₂ only, h₂ joined to
  L — h₁ has degree 2, so every cycle runs h₂ h₁ s …, which read from h₁ is a path from s; |L| = 1
  is the mirror image. Any other (F, L) pair (two different sets of several nodes) has no such
  undirected form, and ``cycle_view`` returns None so the caller uses its directed search.

Memory is linear in the edges: per node a dict neighbour → cost. Nothing here is n².
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from routec.compiler.instance import Instance


@dataclass
class CycleGraph:
    """An undirected graph on nodes 0..size-1; ``cost[u][v]`` is the edge cost (both ways)."""

    size: int
    cost: list[dict[int, float]]
    #: The neighbours a move tries from each node (``candidates``); None: every edge.
    lists: list[list[int]] | None = None
    #: ``candidates(k)`` once built, per k: the first cycle and the search both ask for them.
    _picked: dict[int, CycleGraph] = field(default_factory=dict, repr=False, compare=False)

    @property
    def neighbours(self) -> list[list[int]]:
        return self.lists if self.lists is not None else [list(c) for c in self.cost]

    def tour_cost(self, tour: list[int] | np.ndarray) -> float:
        t = [int(v) for v in tour]
        return float(sum(self.cost[a][b] for a, b in zip(t, t[1:] + t[:1])))

    def mean_degree(self) -> float:
        return sum(len(c) for c in self.cost) / max(1, self.size)

    def candidates(self, k: int) -> CycleGraph:
        """The same graph whose moves try only each node's ``k`` cheapest edges (either end's pick).

        Why: on a dense graph (a shortest-path closure, a complete matrix) every move would look at
        every other node; good tours use short edges, and every edge stays available to close a move.
        A hub joined to many nodes at cost 0 keeps them all in its list: each of them picks it first.
        """
        if k not in self._picked:
            chosen: list[set[int]] = [set() for _ in range(self.size)]
            for u, nbrs in enumerate(self.cost):
                for v in _cheapest(nbrs, k):
                    chosen[u].add(v)
                    chosen[v].add(u)
            self._picked[k] = CycleGraph(self.size, self.cost, [sorted(c) for c in chosen])
        return self._picked[k]

    def is_cycle(self, tour: list[int] | np.ndarray) -> bool:
        t = [int(v) for v in tour]
        if len(t) != self.size or len(set(t)) != self.size:
            return False
        return all(b in self.cost[a] for a, b in zip(t, t[1:] + t[:1]))


def _cheapest(nbrs: dict[int, float], k: int) -> list[int]:
    """The ``k`` cheapest keys of ``nbrs``, ties taken in insertion order (as a stable sort would; numpy's
    partition when the node has many edges)."""
    if len(nbrs) <= 4 * k:
        return sorted(nbrs, key=nbrs.__getitem__)[:k]
    keys = np.fromiter(nbrs.keys(), np.int64, len(nbrs))
    values = np.fromiter(nbrs.values(), np.float64, len(nbrs))
    kth = np.partition(values, k - 1)[k - 1]
    below = np.flatnonzero(values < kth)
    pick = np.concatenate([below, np.flatnonzero(values == kth)[: k - len(below)]])
    return keys[pick].tolist()


@dataclass
class CycleView:
    """The graph, and how a Hamiltonian cycle of it reads as an order of the instance."""

    graph: CycleGraph
    #: Graph node → instance node, or -1 for a hub this view added.
    node_of: list[int]
    #: The graph node an order is read from (the hub of a path, else the closed route's start).
    begin: int
    #: "free": either direction is the same route; "tail": the second hub h2 comes last (the
    #: cycle reads h1 s … l h2); "head": h2 comes right after h1 (h1 h2 f … e).
    kind: str = "free"
    h2: int | None = None

    def order(self, tour: list[int] | np.ndarray) -> list[int]:
        """The instance order a Hamiltonian cycle of the graph stands for."""
        t = [int(v) for v in tour]
        k = t.index(self.begin)
        t = t[k:] + t[:k]
        if (self.kind == "tail" and t[-1] != self.h2) or (self.kind == "head" and t[1] != self.h2):
            t = [t[0]] + t[1:][::-1]
        return [self.node_of[v] for v in t if self.node_of[v] >= 0]

    def tour(self, order: list[int]) -> list[int]:
        """The graph cycle of an instance order (the inverse of ``order``)."""
        index = {v: g for g, v in enumerate(self.node_of) if v >= 0}
        t = [index[int(v)] for v in order]
        if self.node_of[self.begin] >= 0 and self.begin in t:  # a closed order may start anywhere
            k = t.index(self.begin)
            t = t[k:] + t[:k]
        if self.node_of[self.begin] < 0:  # the hub is ours, not a node of the instance
            t = [self.begin] + t
        if self.kind == "tail":
            t.append(self.h2)
        elif self.kind == "head":
            t.insert(t.index(self.begin) + 1, self.h2)
        return t


def cycle_view(inst: Instance) -> CycleView | None:
    """The undirected view of ``inst`` (module docstring), or None when it has none."""
    n = inst.n
    if n < 3:
        return None
    tails, heads, costs = inst.tails, inst.heads, inst.costs
    if inst.closed:
        if inst.symmetric:
            return _view(n, tails, heads, costs, [], begin=inst.start or 0)
        hub = _hub_node(inst)
        if hub is None:
            return None
        rest = (tails != hub) & (heads != hub)
        out_of, into = tails == hub, heads == hub
        firsts = dict(zip(heads[out_of].tolist(), costs[out_of].tolist()))
        lasts = dict(zip(tails[into].tolist(), costs[into].tolist()))
        return _with_hubs(n, tails[rest], heads[rest], costs[rest], firsts, lasts, hub)
    if not inst.symmetric:
        return None
    firsts = {inst.start: 0.0} if inst.start is not None else {v: 0.0 for v in range(n)}
    lasts = {inst.end: 0.0} if inst.end is not None else {v: 0.0 for v in range(n)}
    return _with_hubs(n, tails, heads, costs, firsts, lasts, None)


def _hub_node(inst: Instance) -> int | None:
    """The one node whose arcs are not all mirrored at equal cost, if every other arc is."""
    rev = inst.arc_ids(inst.heads, inst.tails)
    bad = (rev < 0) | (inst.costs[np.maximum(rev, 0)] != inst.costs)
    if not bad.any():
        return None
    ends = np.concatenate([inst.tails[bad], inst.heads[bad]])
    values, counts = np.unique(ends, return_counts=True)
    hub = int(values[np.argmax(counts)])
    if inst.dummies and hub not in inst.dummies:  # only a node the core added may be the hub
        return None
    if np.all((inst.tails[bad] == hub) | (inst.heads[bad] == hub)):
        return hub
    return None


def _with_hubs(n, tails, heads, costs, firsts: dict[int, float], lasts: dict[int, float],
               hub: int | None) -> CycleView | None:
    """Join the path ends F = ``firsts`` and L = ``lasts`` through one or two new hub nodes.

    ``hub`` is the instance node standing for the hub (a closed instance's dummy), else None.
    """
    size = n if hub is not None else n + 1  # graph node of the first hub
    h1 = hub if hub is not None else n
    if set(firsts) == set(lasts) and all(firsts[v] == lasts[v] for v in firsts):
        extra = [(h1, v, c) for v, c in firsts.items()]
        return _view(size, tails, heads, costs, extra, begin=h1, node_of_hub={h1: hub})
    if len(firsts) == 1 or len(lasts) == 1:
        mirrored = len(firsts) != 1
        one, many = (lasts, firsts) if mirrored else (firsts, lasts)
        (s, cs), = one.items()
        h2 = size if hub is not None else n + 1
        extra = [(h1, s, cs), (h1, h2, 0.0)] + [(h2, v, c) for v, c in many.items() if v != s]
        view = _view(h2 + 1, tails, heads, costs, extra, begin=h1, node_of_hub={h1: hub, h2: None})
        view.kind, view.h2 = ("head" if mirrored else "tail"), h2
        return view
    return None


def _view(size, tails, heads, costs, extra, begin: int, node_of_hub=None) -> CycleView:
    node_of_hub = node_of_hub or {}
    total = max([size] + [max(a, b) + 1 for a, b, _ in extra])
    # Every caller's arcs come in mirrored pairs at one cost, so a node's edges are its out-arcs:
    # one dict per node straight from the arcs sorted by tail (heads ascending, as a loop would insert).
    if len(tails) > 1 and np.any(tails[1:] < tails[:-1]):
        by_tail = np.lexsort((heads, tails))
        tails, heads, costs = tails[by_tail], heads[by_tail], costs[by_tail]
    bounds = np.searchsorted(tails, np.arange(total + 1)).tolist()
    head_list, cost_list = heads.tolist(), costs.tolist()
    cost: list[dict[int, float]] = [dict(zip(head_list[bounds[v]:bounds[v + 1]], cost_list[bounds[v]:bounds[v + 1]]))
                                    for v in range(total)]
    for a, b, c in extra:
        cost[a][b] = c
        cost[b][a] = c
    node_of = list(range(total))
    for g, v in node_of_hub.items():
        node_of[g] = -1 if v is None else v
    return CycleView(CycleGraph(total, cost), node_of, begin)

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

Memory is linear in the edges: per node a mapping neighbour → cost — a dict, or on a complete
graph (a complete TSPLIB matrix, a walk's closure) a ``CompleteRow`` reading a row of the n × n
matrix kept beside it for the vectorized reads (``candidates``, lower bounds). A dict costs ~90
bytes an edge (2.3 GB at 5,000 complete nodes), the matrix 8.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field

import numpy as np
from routec.compiler.instance import Instance

#: Complete graphs up to this many nodes hold their rows as lists of floats (chained LK ~10 % faster
#: than through a memoryview of the matrix, measured at 1,500 nodes).
LIST_ROWS_MAX = 2000


class CompleteRow(Mapping):
    """Node ``node``'s edges in a complete graph: every other node, costs read from a list.

    It reads exactly as the dict ``{v: cost}`` of the sparse view (ascending keys, KeyError for the
    node itself), at list speed: chained LK's inner loop reads ``cost[a][b]`` millions of times.
    """

    __slots__ = ("costs", "node")

    def __init__(self, costs: list[float] | memoryview, node: int) -> None:
        self.costs = costs
        self.node = node

    def __getitem__(self, v: int) -> float:
        if v == self.node or v < 0:
            raise KeyError(v)
        try:
            return self.costs[v]
        except IndexError:
            raise KeyError(v) from None

    def __contains__(self, v: object) -> bool:
        return isinstance(v, (int, np.integer)) and v != self.node and 0 <= v < len(self.costs)

    def __iter__(self) -> Iterator[int]:
        return itertools.chain(range(self.node), range(self.node + 1, len(self.costs)))

    def __len__(self) -> int:
        return len(self.costs) - 1

    def values(self) -> list[float]:  # type: ignore[override]
        row = self.costs if isinstance(self.costs, list) else self.costs.tolist()
        return row[: self.node] + row[self.node + 1 :]


@dataclass
class CycleGraph:
    """An undirected graph on nodes 0..size-1; ``cost[u][v]`` is the edge cost (both ways)."""

    size: int
    cost: list[dict[int, float]]
    #: The neighbours a move tries from each node (``candidates``); None: every edge.
    lists: list[list[int]] | None = None
    #: On a complete graph: the n × n costs (inf on the diagonal), which ``cost`` reads as rows.
    matrix: np.ndarray | None = field(default=None, repr=False, compare=False)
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
            if self.matrix is not None:
                lists = _matrix_candidates(self.matrix, k)
            else:
                chosen: list[set[int]] = [set() for _ in range(self.size)]
                for u, nbrs in enumerate(self.cost):
                    for v in _cheapest(nbrs, k):
                        chosen[u].add(v)
                        chosen[v].add(u)
                lists = [sorted(c) for c in chosen]
            self._picked[k] = CycleGraph(self.size, self.cost, lists, self.matrix)
        return self._picked[k]

    def alpha_candidates(self, k: int, upper: float, deadline: float) -> CycleGraph | None:
        """The same graph whose moves try each node's ``k`` alpha-nearest edges (alpha.py), on a
        complete graph; None without a matrix or when alpha.py finds no spanning 1-tree."""
        from .alpha import alpha_candidates

        if self.matrix is None:
            return None
        lists = alpha_candidates(self.matrix, k, upper, deadline)
        return None if lists is None else CycleGraph(self.size, self.cost, lists, self.matrix)

    def two_cheapest(self) -> list[tuple[float, float]]:
        """Each node's two cheapest edge costs (fewer when it has fewer edges), ascending."""
        if self.matrix is not None:  # complete, so at least three nodes (``_view``)
            return [tuple(pair) for pair in np.sort(np.partition(self.matrix, 1, axis=1)[:, :2], axis=1).tolist()]
        out = []
        for nbrs in self.cost:
            if len(nbrs) > 64:  # a dense graph's node: numpy's partition, not a sort of every edge
                out.append(tuple(np.sort(np.partition(np.fromiter(nbrs.values(), np.float64, len(nbrs)), 1)[:2]).tolist()))
            else:
                out.append(tuple(sorted(nbrs.values())[:2]))
        return out

    def weights(self, missing: float) -> np.ndarray:
        """The n × n cost matrix, ``missing`` where there is no edge (the diagonal too)."""
        if self.matrix is not None:
            w = self.matrix.copy()
            np.fill_diagonal(w, missing)
            return w
        w = np.full((self.size, self.size), missing, dtype=np.float64)
        for a, nbrs in enumerate(self.cost):
            if nbrs:
                w[a, np.fromiter(nbrs.keys(), np.int64, len(nbrs))] = np.fromiter(nbrs.values(), np.float64, len(nbrs))
        return w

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


def _matrix_candidates(matrix: np.ndarray, k: int, rows_at_once: int = 512) -> list[list[int]]:
    """``candidates``' lists read from a complete graph's matrix: per row the ``k`` cheapest columns,
    ties to the lower index (as ``_cheapest`` takes a row's keys in ascending order), both ends' picks."""
    size = len(matrix)
    k = min(k, size - 1)
    tails, heads = [], []
    for lo in range(0, size, rows_at_once):  # in blocks: the masks below are as large as the block
        block = matrix[lo : lo + rows_at_once]
        kth = np.partition(block, k - 1, axis=1)[:, k - 1 : k]
        below = block < kth
        tied = block == kth
        room = k - below.sum(axis=1, keepdims=True)
        pick = below | (tied & (np.cumsum(tied, axis=1) <= room))
        r, c = np.nonzero(pick)
        tails.append(r + lo)
        heads.append(c)
    t, h = np.concatenate(tails), np.concatenate(heads)
    both_t, both_h = np.concatenate([t, h]), np.concatenate([h, t])
    keys = np.unique(both_t * size + both_h)
    bounds = np.searchsorted(keys // size, np.arange(size + 1)).tolist()
    heads_sorted = (keys % size).tolist()
    return [heads_sorted[bounds[v] : bounds[v + 1]] for v in range(size)]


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
    node_of = list(range(total))
    for g, v in node_of_hub.items():
        node_of[g] = -1 if v is None else v
    matrix = _complete_matrix(total, tails, heads, costs, extra)
    if matrix is not None:
        return CycleView(CycleGraph(total, _rows(matrix), matrix=matrix), node_of, begin)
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
    return CycleView(CycleGraph(total, cost), node_of, begin)


def _complete_matrix(total, tails, heads, costs, extra) -> np.ndarray | None:
    """The graph's n × n costs (inf on the diagonal) when it is complete, else None.

    Only when any added (hub) edges meet the last node: each row's keys in ascending order are then
    the order ``_view``'s dicts would hold them in, so every tie is broken as on the dict rows.
    """
    if total < 3 or len(tails) + 2 * len(extra) != total * (total - 1) or any(total - 1 not in (a, b) for a, b, _ in extra):
        return None
    matrix = np.full((total, total), np.inf)
    matrix[tails, heads] = costs
    for a, b, c in extra:
        matrix[a, b] = matrix[b, a] = c
    return matrix if np.isfinite(matrix).sum() == total * (total - 1) else None


def _rows(matrix: np.ndarray) -> list[CompleteRow]:
    """The complete graph's rows: lists of floats up to ``LIST_ROWS_MAX`` nodes, else views of the
    matrix (a float object per edge would be 25 M of them, 600 MB, at 5,000 nodes)."""
    if len(matrix) <= LIST_ROWS_MAX:
        return [CompleteRow(matrix[u].tolist(), u) for u in range(len(matrix))]
    return [CompleteRow(memoryview(matrix[u]), u) for u in range(len(matrix))]

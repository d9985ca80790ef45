"""The lowered, index-based problem every backend compiles from — and THE evaluator.

Node index k is the k-th node declared. Arcs are stored sparsely as three parallel arrays sorted by
(tail, head); an undirected edge contributes both arcs. ``cost(order)`` and ``violations(order)``
are the only place a route is judged: every number routec reports comes from here.
"""

from __future__ import annotations

import enum
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from .errors import RoutecError

#: Above this many nodes ``dense_costs`` refuses instead of allocating n² floats.
DENSE_NODE_LIMIT = 5000

#: Costs are floats; two costs closer than this (relative to their size) are the same cost.
COST_RTOL = 1e-9
COST_ATOL = 1e-6


def same_cost(a: float, b: float) -> bool:
    """The project's one float tolerance for comparing route costs."""
    return bool(np.isclose(a, b, rtol=COST_RTOL, atol=COST_ATOL))


class Feature(str, enum.Enum):
    """What a problem needs from a backend; backends declare the set they support."""

    OPEN = "open route"
    CLOSED = "closed route"
    FIXED_START = "fixed start"
    FIXED_END = "fixed end"
    DIRECTED = "directed or asymmetric arcs"
    REVISIT = "revisits (walks)"
    GROUPS = "alternative viewpoints (groups)"
    PRECEDENCE = "precedence"
    ROBOTS = "several robots"
    MAKESPAN = "makespan objective"


@dataclass(frozen=True, eq=False)
class Instance:
    name: str
    names: tuple[str, ...]
    closed: bool
    tails: np.ndarray
    heads: np.ndarray
    costs: np.ndarray
    start: int | None = None
    end: int | None = None
    points: np.ndarray | None = None  # (n, 3); NaN rows where a node has no point
    title: str | None = None
    # --- v2 (defaults are v1's meaning)
    revisit: bool = False
    #: Alternative viewpoints: node indices per group (exactly one inspected); others are required.
    groups: tuple[tuple[int, ...], ...] = ()
    group_names: tuple[str, ...] = ()
    #: (before, after) pairs of node-index tuples: a node is a 1-tuple, a group its members.
    precedence: tuple[tuple[tuple[int, ...], tuple[int, ...]], ...] = ()
    robots: int = 1
    depot: int | None = None
    objective: str = "total"  # "total" | "makespan"
    views: np.ndarray | None = None  # (n, 3) viewing directions; NaN rows where none is given
    #: Nodes a reduction added (no place in space, zero-cost links such as the open-route dummy):
    #: heuristics that measure nearness by arc cost leave them out of their neighbourhoods.
    dummies: tuple[int, ...] = ()
    _index: dict[str, int] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        n = len(self.names)
        tails = np.asarray(self.tails, dtype=np.int64)
        heads = np.asarray(self.heads, dtype=np.int64)
        costs = np.asarray(self.costs, dtype=np.float64)
        if not (tails.shape == heads.shape == costs.shape) or tails.ndim != 1:
            raise ValueError("tails, heads and costs must be 1-D arrays of one length")
        if len(tails) and (tails.min() < 0 or heads.min() < 0 or max(tails.max(), heads.max()) >= n):
            raise ValueError("arc endpoints must be node indices in range")
        if np.any(tails == heads):
            raise ValueError("self-loops are not arcs")
        if not np.all(np.isfinite(costs)) or np.any(costs < 0):
            raise ValueError("arc costs must be finite and >= 0")
        keys = tails * max(n, 1) + heads
        if len(keys) > 1 and np.all(keys[1:] > keys[:-1]):  # already in order, each arc once (a copy's arcs)
            order = np.arange(len(keys))  # still a copy: the caller's arrays must not alias the instance's
        else:
            order = np.argsort(keys, kind="stable")
            keys = keys[order]
            if len(keys) > 1 and np.any(keys[1:] == keys[:-1]):
                raise ValueError("an arc is listed twice")
        for attr, value in (("tails", tails[order]), ("heads", heads[order]), ("costs", costs[order])):
            value.setflags(write=False)
            object.__setattr__(self, attr, value)
        keys.setflags(write=False)
        object.__setattr__(self, "_keys", keys)
        object.__setattr__(self, "_index", {name: k for k, name in enumerate(self.names)})

    # ----------------------------------------------------------------- structure
    @property
    def n(self) -> int:
        return len(self.names)

    @property
    def num_arcs(self) -> int:
        return len(self.tails)

    def index(self, name: str) -> int:
        return self._index[name]

    def arc_ids(self, i: np.ndarray | Sequence[int], j: np.ndarray | Sequence[int]) -> np.ndarray:
        """Position of each arc (i[k], j[k]) in the arc arrays, or -1 where it is not listed."""
        i = np.asarray(i, dtype=np.int64)
        j = np.asarray(j, dtype=np.int64)
        keys = i * max(self.n, 1) + j
        pos = np.searchsorted(self._keys, keys)
        pos = np.minimum(pos, max(len(self._keys) - 1, 0))
        found = (len(self._keys) > 0) & (self._keys[pos] == keys) if len(self._keys) else np.zeros(keys.shape, bool)
        return np.where(found, pos, -1)

    def has_arc(self, i: int, j: int) -> bool:
        return bool(self.arc_ids([i], [j])[0] >= 0)

    def arc_cost(self, i: int, j: int) -> float:
        """Cost of arc i → j; ``inf`` when it is not listed."""
        k = self.arc_ids([i], [j])[0]
        return float(self.costs[k]) if k >= 0 else float("inf")

    @cached_property
    def _succ_ptr(self) -> np.ndarray:
        return np.searchsorted(self.tails, np.arange(self.n + 1))

    def successors(self, i: int) -> np.ndarray:
        """Heads of the arcs leaving ``i``, ascending."""
        return self.heads[self._succ_ptr[i] : self._succ_ptr[i + 1]]

    @cached_property
    def _pred(self) -> tuple[np.ndarray, np.ndarray]:
        order = np.lexsort((self.tails, self.heads))
        return np.searchsorted(self.heads[order], np.arange(self.n + 1)), self.tails[order]

    def predecessors(self, j: int) -> np.ndarray:
        """Tails of the arcs entering ``j``, ascending."""
        ptr, tails = self._pred
        return tails[ptr[j] : ptr[j + 1]]

    @property
    def complete(self) -> bool:
        """Every ordered pair of distinct nodes is an arc (a complete matrix: TSPLIB, ``edges complete``)."""
        return self.n >= 2 and self.num_arcs == self.n * (self.n - 1)  # arcs are distinct, never loops

    @cached_property
    def symmetric(self) -> bool:
        """Every arc has its reverse at the same cost (an undirected problem)."""
        if self.complete:  # arcs sorted by (tail, head): arc (i, j) sits at i (n - 1) + j - [j > i]
            t, h = self.tails, self.heads
            return bool(np.array_equal(self.costs[h * (self.n - 1) + t - (t > h)], self.costs))
        # the reversed arcs, sorted (a radix sort of int64 keys): symmetric when they are the arcs again
        reversed_keys = self.heads * max(self.n, 1) + self.tails
        order = np.argsort(reversed_keys, kind="stable")
        return bool(np.array_equal(reversed_keys[order], self._keys) and np.array_equal(self.costs[order], self.costs))

    @cached_property
    def features(self) -> frozenset[Feature]:
        f = {Feature.CLOSED if self.closed else Feature.OPEN}
        if not self.closed and self.start is not None:
            f.add(Feature.FIXED_START)
        if not self.closed and self.end is not None:
            f.add(Feature.FIXED_END)
        if not self.symmetric:
            f.add(Feature.DIRECTED)
        if self.revisit:
            f.add(Feature.REVISIT)
        if self.groups:
            f.add(Feature.GROUPS)
        if self.precedence:
            f.add(Feature.PRECEDENCE)
        if self.robots > 1:
            f.add(Feature.ROBOTS)
            if self.objective == "makespan":
                f.add(Feature.MAKESPAN)
        return frozenset(f)

    def edges(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """For a symmetric instance: each undirected edge once, as (i < j) arrays and costs."""
        if not self.symmetric:
            raise RoutecError("edges() is defined for symmetric instances only; use the arcs")
        keep = self.tails < self.heads
        return self.tails[keep], self.heads[keep], self.costs[keep]

    def dense_costs(self, missing: float = np.inf, max_nodes: int = DENSE_NODE_LIMIT) -> np.ndarray:
        """The n × n cost matrix, ``missing`` where no arc is listed (the diagonal too)."""
        if self.n > max_nodes:
            raise RoutecError(
                f"a dense cost matrix of {self.n} nodes needs {self.n**2 * 8 / 2**30:.1f} GiB; "
                f"refused above {max_nodes} nodes — use the sparse arc arrays"
            )
        c = np.full((self.n, self.n), missing, dtype=np.float64)
        c[self.tails, self.heads] = self.costs
        return c

    # ----------------------------------------------------------------- the evaluator
    def route_pairs(self, order: Sequence[int]) -> tuple[np.ndarray, np.ndarray]:
        """The consecutive (from, to) pairs a route uses, with the closing pair of a closed route."""
        o = np.asarray(order, dtype=np.int64)
        if self.closed and len(o) >= 2:
            return o, np.roll(o, -1)
        return o[:-1], o[1:]

    def cost(self, answer) -> float:
        """The plan's objective (a plan, or a plain order for one robot); ``inf`` if it uses an unlisted move."""
        from .evaluator import cost

        return cost(self, answer)

    def violations(self, answer) -> list[str]:
        """Every rule the plan (or plain order) breaks, in words; empty when it is feasible."""
        from .evaluator import violations

        return violations(self, answer)

    def is_feasible(self, answer) -> bool:
        return not self.violations(answer)

    def canonical(self, order: Sequence[int]) -> list[int]:
        """The route as reported: a closed tour rotated to begin at ``start`` (else node 0)."""
        o = [int(v) for v in order]
        if self.closed and o:
            first = self.start if self.start is not None else 0
            if first in o:
                k = o.index(first)
                o = o[k:] + o[:k]
        return o

    def canonical_plan(self, plan):
        """The plan as reported: a closed one-robot tour rotated to begin at ``start`` (else node 0).

        A walk is never rotated: a closed walk's first visits are counted from where it begins.
        """
        from .plan import Plan

        if self.robots > 1:  # robots listed by their first inspected node: plans equal up to robot order
            return _robots_in_order(plan)
        if self.robots != 1 or plan.walks is not None or not self.closed:
            return plan
        return Plan((tuple(self.canonical(plan.routes[0])),))

    # ----------------------------------------------------------------- endpoint rules (once)
    def first_candidates(self) -> list[int]:
        """The nodes a one-robot route may begin with: the start (closed: else node 0), or any."""
        if self.n == 0:
            return []
        fixed = self.start if self.start is not None else self.depot
        if fixed is not None:
            return [fixed]
        return [0] if self.closed else list(range(self.n))

    def last_candidates(self) -> list[int]:
        """The nodes a one-robot open route may end with: the end, or any. Closed: predecessors of the first."""
        if self.n == 0:
            return []
        if self.closed:
            first = self.first_candidates()[0]
            return [first] if self.n == 1 else [int(u) for u in self.predecessors(first)]
        return [self.end] if self.end is not None else list(range(self.n))


def _robots_in_order(plan):
    """The plan with its robots sorted by the first node each inspects after the depot (walks along)."""
    from .plan import Plan

    def key(r: int) -> tuple:
        route = plan.routes[r]
        return (len(route) < 2, int(route[1]) if len(route) >= 2 else -1, r)

    order = sorted(range(len(plan.routes)), key=key)
    routes = tuple(tuple(plan.routes[r]) for r in order)
    walks = None if plan.walks is None else tuple(tuple(plan.walks[r]) for r in order)
    return Plan(routes, walks)

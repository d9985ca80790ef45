"""The position encoding shared by the CQM and BQM backends: binary x[i,p] = "node i is at position p".

A route is an n × n permutation matrix. Fixed ends are not variables at all: when node s must be at
position 0 (an open route's ``start``, or the anchor of a closed tour, which breaks the n-fold
rotational symmetry — any tour can be rotated to begin there), x[s,0] is the constant 1 and the rest
of row s and column 0 are the constant 0. Leaving them out (rather than adding equality
constraints) shrinks the model by 2n-1 variables per fixed node, which is what makes the exact
enumerators (2^variables assignments) usable at n = 4–5, and keeps the ground truth in one place:
this module's ``value_of``.

Everything here is numpy over index arrays so that the 194-node instances build in bulk; the models
themselves are assembled by ``cqm.py`` and ``bqm.py`` from the terms returned here.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from routec.compiler.instance import Instance

#: Markers in ``PositionEncoding.var_id`` for the variables that are constants.
FIXED_ZERO = -1
FIXED_ONE = -2


def variable_label(i: int, p: int) -> str:
    """The label of x[i,p] in every compiled model: node index i (declaration order), position p."""
    return f"x_{i}_{p}"


def parse_label(label: str) -> tuple[int, int]:
    """(i, p) from ``x_i_p``."""
    _, i, p = label.split("_")
    return int(i), int(p)


@dataclass(frozen=True, eq=False)
class Terms:
    """A quadratic function over the encoding's free variables: Σ linear·x + Σ w·x_a·x_b + offset."""

    linear: np.ndarray  # (num_free,) float
    rows: np.ndarray  # quadratic term variable ids (int64)
    cols: np.ndarray
    weights: np.ndarray
    offset: float


@dataclass(frozen=True, eq=False)
class PositionEncoding:
    """Which x[i,p] are free variables, which are constants, and how routes map to samples."""

    n: int
    closed: bool
    #: node → the position it is fixed at.
    fixed: dict[int, int]
    #: (n, n) array: variable id of x[i,p] if free (≥ 0), else FIXED_ZERO / FIXED_ONE.
    var_id: np.ndarray
    #: Free variables in id order, as (node, position) arrays.
    free_nodes: np.ndarray
    free_positions: np.ndarray
    #: Why no assignment can satisfy the fixing (start == end on 2+ nodes), else None.
    contradiction: str | None = None

    @classmethod
    def of(cls, inst: Instance) -> PositionEncoding:
        n = inst.n
        fixed: dict[int, int] = {}
        contradiction = None
        if inst.closed:
            if n >= 1:
                fixed[inst.start if inst.start is not None else 0] = 0
        else:
            if inst.start is not None:
                fixed[inst.start] = 0
            if inst.end is not None:
                if inst.end in fixed and fixed[inst.end] != n - 1:
                    contradiction = (
                        f"the start {inst.names[inst.end]} is also the end of an open route of {n} nodes"
                    )
                else:
                    fixed[inst.end] = n - 1
        var_id = np.zeros((n, n), dtype=np.int64)
        free = np.ones((n, n), dtype=bool)
        for node, pos in fixed.items():
            free[node, :] = False
            free[:, pos] = False
        nodes, positions = np.nonzero(free)  # row-major: ids ordered by (node, position)
        var_id[:] = FIXED_ZERO
        var_id[nodes, positions] = np.arange(len(nodes))
        for node, pos in fixed.items():
            var_id[node, pos] = FIXED_ONE
        return cls(n, inst.closed, fixed, var_id, nodes, positions, contradiction)

    # ----------------------------------------------------------------- structure
    @property
    def num_free(self) -> int:
        return len(self.free_nodes)

    def labels(self) -> list[str]:
        """Labels of the free variables, in id order."""
        return [f"x_{i}_{p}" for i, p in zip(self.free_nodes.tolist(), self.free_positions.tolist())]

    def free_nodes_set(self) -> np.ndarray:
        """Nodes not fixed anywhere (each needs a one-hot rule over its free positions)."""
        return np.setdiff1d(np.arange(self.n), np.fromiter(self.fixed, np.int64, len(self.fixed)))

    def free_positions_set(self) -> np.ndarray:
        """Positions not taken by a fixed node."""
        return np.setdiff1d(np.arange(self.n), np.fromiter(self.fixed.values(), np.int64, len(self.fixed)))

    def position_pairs(self) -> list[tuple[int, int]]:
        """Consecutive positions (p, q) a route steps between: p → p+1, and n-1 → 0 when closed (n ≥ 2)."""
        pairs = [(p, p + 1) for p in range(self.n - 1)]
        if self.closed and self.n >= 2:
            pairs.append((self.n - 1, 0))
        return pairs

    # ----------------------------------------------------------------- building terms
    def pair_terms(self, tails: np.ndarray, heads: np.ndarray, weights: np.ndarray) -> Terms:
        """Σ_{(p,q) consecutive} Σ_k w_k x[tails_k, p] x[heads_k, q], with constants substituted."""
        pp = np.array([p for p, _ in self.position_pairs()], dtype=np.int64)
        qq = np.array([q for _, q in self.position_pairs()], dtype=np.int64)
        m, k = len(pp), len(tails)
        a = self.var_id[np.tile(tails, m), np.repeat(pp, k)]
        b = self.var_id[np.tile(heads, m), np.repeat(qq, k)]
        w = np.tile(np.asarray(weights, dtype=np.float64), m)
        both = (a >= 0) & (b >= 0)
        lin = np.zeros(self.num_free)
        one_a = (a == FIXED_ONE) & (b >= 0)
        one_b = (b == FIXED_ONE) & (a >= 0)
        np.add.at(lin, b[one_a], w[one_a])
        np.add.at(lin, a[one_b], w[one_b])
        offset = float(w[(a == FIXED_ONE) & (b == FIXED_ONE)].sum())
        return Terms(lin, a[both], b[both], w[both], offset)

    def one_hot_groups(self) -> list[tuple[str, int, np.ndarray]]:
        """Every "exactly one" rule: ("node", i, var ids of row i) and ("pos", p, var ids of column p).

        Fixed nodes and fixed positions have no rule: their row/column is already a constant one-hot.
        """
        groups: list[tuple[str, int, np.ndarray]] = []
        for i in self.free_nodes_set().tolist():
            row = self.var_id[i]
            groups.append(("node", i, row[row >= 0]))
        for p in self.free_positions_set().tolist():
            col = self.var_id[:, p]
            groups.append(("pos", p, col[col >= 0]))
        return groups

    # ----------------------------------------------------------------- routes ↔ samples
    def value_of(self, x: np.ndarray) -> np.ndarray:
        """The full n × n 0/1 matrix from a vector of free-variable values (id order)."""
        full = np.zeros((self.n, self.n), dtype=np.int64)
        free = self.var_id >= 0
        full[free] = np.asarray(x, dtype=np.int64)[self.var_id[free]]
        full[self.var_id == FIXED_ONE] = 1
        return full

    def encode(self, order: Sequence[int]) -> dict[str, int] | None:
        """The sample that puts ``order[p]`` at position p; None if the fixed ends forbid that order.

        ``order`` must be a permutation of range(n) (an order of the nodes).
        """
        if sorted(int(v) for v in order) != list(range(self.n)) or self.contradiction:
            return None
        for p, i in enumerate(order):
            if self.var_id[i, p] == FIXED_ZERO:
                return None
        x = np.zeros(self.num_free, dtype=np.int64)
        ids = self.var_id[np.asarray(order, dtype=np.int64), np.arange(self.n)]
        x[ids[ids >= 0]] = 1
        return dict(zip(self.labels(), x.tolist()))

    def decode(self, sample: Mapping[str, float]) -> list[int] | None:
        """The order a sample encodes, or None when its x is not a permutation matrix."""
        x = np.array([sample[label] for label in self.labels()], dtype=np.int64) if self.num_free else np.zeros(0)
        return self.decode_vector(x)

    def decode_vector(self, x: np.ndarray) -> list[int] | None:
        if self.contradiction:
            return None
        full = self.value_of(x)
        if not (np.all(full.sum(axis=0) == 1) and np.all(full.sum(axis=1) == 1)):
            return None
        return np.argmax(full, axis=0).tolist()

    def decode_sampleset(self, sampleset) -> list[list[int] | None]:
        """Decode every row of a dimod SampleSet (record order), vectorised: exact solvers return 2^20 rows."""
        rows = len(sampleset.record)
        if self.contradiction:
            return [None] * rows
        full = np.zeros((rows, self.n, self.n), dtype=np.int8)
        if self.num_free:
            cols = np.array([sampleset.variables.index(v) for v in self.labels()], dtype=np.int64)
            full[:, self.free_nodes, self.free_positions] = np.asarray(sampleset.record.sample)[:, cols]
        for node, pos in self.fixed.items():
            full[:, node, pos] = 1
        ok = np.all(full.sum(axis=1) == 1, axis=1) & np.all(full.sum(axis=2) == 1, axis=1)
        orders = np.argmax(full, axis=1)  # (rows, positions) → node
        return [orders[k].tolist() if ok[k] else None for k in range(rows)]


# --------------------------------------------------------------------- the penalty bound
def route_cost_upper_bound(inst: Instance) -> float:
    """U ≥ the cost of every feasible route: a route leaves each node at most once and enters each
    node at most once, so it costs at most Σ_i (largest arc out of i) and at most Σ_j (largest arc
    into j). The smaller of the two sums is U (0 when there are no arcs)."""
    if inst.num_arcs == 0:
        return 0.0
    out_max = np.zeros(inst.n)
    in_max = np.zeros(inst.n)
    np.maximum.at(out_max, inst.tails, inst.costs)
    np.maximum.at(in_max, inst.heads, inst.costs)
    return float(min(out_max.sum(), in_max.sum()))


#: A's margin above U: every route's energy is ≤ A − PENALTY_MARGIN, every other state's ≥ A.
PENALTY_MARGIN = 1.0


def penalty_strength(inst: Instance) -> float:
    """A = U + 1: the weight of every penalty (BQM) and the Lagrange multiplier of ``cqm_to_bqm``.

    Why it separates feasible from infeasible assignments: every cost is ≥ 0, so the objective part
    of the energy is ≥ 0 everywhere and equals the route's cost (≤ U) on a feasible assignment,
    where every penalty is 0. Each penalty is A times a non-negative integer ((1-Σx)² of a one-hot
    rule, a product x·x of a forbidden step, or the squared slack-adjusted violation dimod builds for
    an integer-coefficient inequality), and an infeasible assignment breaks at least one rule, so its
    energy is ≥ A = U + 1 > U ≥ every feasible energy. The margin of 1 (not a factor) keeps the
    separation clear of float rounding on any cost scale.
    """
    return route_cost_upper_bound(inst) + PENALTY_MARGIN


def enumeration_refusal(spec: str, instance: Instance, max_variables: int) -> str | None:
    """Why an exact enumerator (2^variables assignments) refuses ``instance``, or None."""
    free = PositionEncoding.of(instance).num_free
    if free > max_variables:
        return (f"{spec} enumerates 2^variables assignments and takes at most {max_variables} "
                f"variables; this problem needs {free}")
    return None


def write_dimod_file(model, path: str) -> None:
    """Write a dimod model's ``to_file`` stream to ``path``, whole or not at all."""
    import shutil

    from routec.compiler.atomic import atomic_path

    with atomic_path(path) as tmp, open(tmp, "wb") as out:
        shutil.copyfileobj(model.to_file(), out)

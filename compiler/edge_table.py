"""Listed edges held as arrays: a matrix's every pair (TSPLIB) without an ``Edge`` object per pair.

A complete 1,000-node TSPLIB instance lists 499,500 edges. As ``Edge`` objects they took 1.5 s to
build, 1.9 s to validate and 0.5 s to lower, all before a solve's clock started. An ``EdgeTable``
reads as the tuple of ``Edge`` it stands for (made on demand, so the formatter and every other
reader of ``Problem.edges`` work unchanged), while validation and lowering read its arrays.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence

import numpy as np

from .ir import Edge


class EdgeTable(Sequence):
    """Edges ``names[sources[k]] -- names[targets[k]]`` (or ``->``) at ``costs[k]``, all given costs."""

    __slots__ = ("_hash", "costs", "directed", "names", "sources", "targets")

    def __init__(self, names: Sequence[str], sources: np.ndarray, targets: np.ndarray, costs: np.ndarray,
                 directed: bool):
        self.names = tuple(names)
        self.sources = np.asarray(sources, np.int64)
        self.targets = np.asarray(targets, np.int64)
        self.costs = np.asarray(costs, np.float64)
        self.directed = bool(directed)
        self._hash: int | None = None
        if not (self.sources.shape == self.targets.shape == self.costs.shape and self.sources.ndim == 1):
            raise ValueError("an EdgeTable needs sources, targets and costs of one length")

    @classmethod
    def of_matrix(cls, matrix: np.ndarray, names: Sequence[str], directed: bool) -> EdgeTable:
        """Every pair of a square cost matrix: i < j for undirected edges, every i != j for arcs."""
        n = len(names)
        ii, jj = np.nonzero(~np.eye(n, dtype=bool)) if directed else np.triu_indices(n, 1)
        return cls(names, ii, jj, matrix[ii, jj], directed)

    def __len__(self) -> int:
        return len(self.sources)

    def __getitem__(self, k):
        if isinstance(k, slice):
            return tuple(self[i] for i in range(*k.indices(len(self))))
        return Edge(self.names[self.sources[k]], self.names[self.targets[k]], self.directed, float(self.costs[k]))

    def __iter__(self) -> Iterator[Edge]:
        names, directed = self.names, self.directed
        for i, j, c in zip(self.sources.tolist(), self.targets.tolist(), self.costs.tolist()):
            yield Edge(names[i], names[j], directed, c)

    def __eq__(self, other) -> bool:
        if isinstance(other, EdgeTable):
            if self.names == other.names and self.directed == other.directed:
                return (np.array_equal(self.sources, other.sources) and np.array_equal(self.targets, other.targets)
                        and np.array_equal(self.costs, other.costs))
            return tuple(self) == tuple(other)
        if isinstance(other, tuple):
            return len(other) == len(self) and tuple(self) == other
        return NotImplemented

    def __hash__(self) -> int:
        if self._hash is None:
            self._hash = hash((self.names, self.directed, self.sources.tobytes(), self.targets.tobytes(),
                               self.costs.tobytes()))
        return self._hash

    def __repr__(self) -> str:
        return f"EdgeTable({len(self)} {'arcs' if self.directed else 'edges'} over {len(self.names)} nodes)"

    def indexed(self, index: dict[str, int]) -> tuple[np.ndarray, np.ndarray]:
        """Sources and targets as the positions ``index`` gives the names (the problem's node order)."""
        remap = np.fromiter((index[name] for name in self.names), np.int64, len(self.names))
        return remap[self.sources], remap[self.targets]

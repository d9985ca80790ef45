"""Union–find over nodes 0..n-1, shared by the search (greedy fragments) and the MIP (components of a support graph)."""

from __future__ import annotations


class DisjointSets:
    """Disjoint sets with path halving; ``union`` hangs the first root under the second."""

    __slots__ = ("parent",)

    def __init__(self, n: int):
        self.parent = list(range(n))

    def find(self, x: int) -> int:
        parent = self.parent
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    def union(self, a: int, b: int) -> bool:
        """Join the sets of ``a`` and ``b``; False when they were one set already."""
        ra, rb = self.find(a), self.find(b)
        if ra == rb:
            return False
        self.parent[ra] = rb
        return True

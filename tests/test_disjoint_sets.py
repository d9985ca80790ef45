"""The shared union–find (backends/disjoint_sets.py) against a breadth-first search."""

from __future__ import annotations

from hypothesis import given
from hypothesis import strategies as st
from routec.backends.disjoint_sets import DisjointSets


@given(st.integers(1, 30).flatmap(lambda n: st.tuples(
    st.just(n), st.lists(st.tuples(st.integers(0, n - 1), st.integers(0, n - 1)), max_size=40))))
def test_the_sets_are_the_components_and_union_says_whether_it_joined(case):
    """Tests that find labels the graph's components and union is True exactly when two components meet."""
    n, edges = case
    sets, adj = DisjointSets(n), [set() for _ in range(n)]
    for a, b in edges:
        before = {frozenset(c) for c in _components(n, adj)}
        joined = sets.union(a, b)
        adj[a].add(b)
        adj[b].add(a)
        assert joined == (before != {frozenset(c) for c in _components(n, adj)})
    for comp in _components(n, adj):
        assert len({sets.find(v) for v in comp}) == 1
    assert len({sets.find(v) for v in range(n)}) == len(_components(n, adj))


def _components(n, adj):
    seen, out = set(), []
    for s in range(n):
        if s in seen:
            continue
        comp, stack = [], [s]
        seen.add(s)
        while stack:
            v = stack.pop()
            comp.append(v)
            for w in adj[v] - seen:
                seen.add(w)
                stack.append(w)
        out.append(comp)
    return out

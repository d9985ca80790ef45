"""Static analysis: each rule fires on its textbook case with a reason in words."""

import pytest
from hypothesis import given
from hypothesis import strategies as st
from routec.compiler.analysis import analyze, strongly_connected_components
from routec.compiler.instance import Instance


def inst(n, arcs, closed=False, start=None, end=None, undirected=True):
    t = [a for a, b in arcs] + ([b for a, b in arcs] if undirected else [])
    h = [b for a, b in arcs] + ([a for a, b in arcs] if undirected else [])
    return Instance("t", tuple(f"v{k}" for k in range(n)), closed, t, h, [1.0] * len(t), start=start, end=end)


@pytest.mark.parametrize(
    "instance, words",
    [
        (inst(4, [(0, 1), (2, 3)]), "not connected"),
        (inst(3, [(0, 1)]), "no edges at all"),
        (inst(4, [(0, 1), (0, 2), (0, 3)]), "only two ends"),
        (inst(3, [(0, 1), (1, 2)], start=1), "must be an end"),
        (inst(3, [(0, 1), (1, 2)], closed=True), "single neighbour"),
        (inst(3, [(0, 1), (1, 2), (2, 0)], closed=True, undirected=False) and
         inst(3, [(0, 1), (1, 2)], closed=True, undirected=False), "not strongly connected"),
        (inst(3, [(0, 1), (0, 2)], undirected=False), "cannot be left"),
        (inst(3, [(1, 0), (2, 0)], undirected=False), "cannot be entered"),
        (inst(2, [(0, 1)], start=1, undirected=False), "must start at v1"),
        (inst(0, []), "no nodes"),
    ],
)
def test_rule_fires_with_reason(instance, words):
    """Tests that each "no route can exist" rule fires on its case and says why."""
    reasons = analyze(instance).reasons
    assert reasons and any(words in r for r in reasons), reasons


@pytest.mark.parametrize(
    "instance",
    [
        inst(1, []),
        inst(3, [(0, 1), (1, 2)]),
        inst(3, [(0, 1), (1, 2)], start=0, end=2),
        inst(3, [(0, 1), (1, 2), (2, 0)], closed=True, undirected=False),
        inst(2, [(0, 1)], closed=True),
    ],
)
def test_no_rule_fires_when_a_route_exists(instance):
    """Tests that instances with a route get no verdict."""
    assert analyze(instance).reasons == ()


def test_degree_and_component_figures():
    """Tests that show's figures (degrees, components, leaves) are right on a small graph."""
    a = analyze(inst(4, [(0, 1), (1, 2), (2, 3), (3, 1)]))
    assert (a.min_degree, a.max_degree, a.weak_components, a.strong_components) == (1, 3, 1, 1)
    assert a.leaves == ("v0",)


@given(st.integers(1, 14).flatmap(lambda n: st.tuples(
    st.just(n), st.sets(st.tuples(st.integers(0, n - 1), st.integers(0, n - 1)).filter(lambda e: e[0] != e[1]),
                        max_size=3 * n), st.booleans(), st.booleans())))
def test_the_vectorized_connectivity_counts_what_tarjan_counts(case):
    """Tests that analyze's two searches and its Tarjan fallback give Tarjan's component counts on any digraph."""
    n, arcs, undirected, closed = case
    if undirected:  # one arc each way per edge
        arcs = {(min(a, b), max(a, b)) for a, b in arcs}
    instance = inst(n, sorted(arcs), closed=closed, undirected=undirected)
    succ = [list(map(int, instance.successors(v))) for v in range(n)]
    both = [sorted(set(succ[v]) | set(map(int, instance.predecessors(v)))) for v in range(n)]
    got = analyze(instance)
    assert got.strong_components == len(set(strongly_connected_components(n, succ)))
    assert got.weak_components == len(set(strongly_connected_components(n, both)))

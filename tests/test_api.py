"""The Python API as the README shows it: routec.load / compile / solve / crosscheck, Node, seeds."""

import math
import subprocess
import sys
from pathlib import Path

import pytest

import routec

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
DOOR = EXAMPLES / "paper" / "door106.route"


def test_node_takes_2d_points_like_the_language():
    """Tests that routec.Node("a", (0, 0)) means z = 0, as `a (0, 0)` does in a file."""
    assert routec.Node("a", (0, 0)).point == (0.0, 0.0, 0.0)
    assert routec.Node("a", [1, 2, 3]).point == (1.0, 2.0, 3.0)
    text_node = routec.parse("problem p\nroute open\nnodes { a (0, 0) }\nedges complete\n").nodes[0]
    assert routec.Node("a", (0, 0)) == text_node


@pytest.mark.parametrize("point", [(1,), (1, 2, 3, 4), "ab", 5])
def test_node_refuses_points_that_are_not_2_or_3_numbers(point):
    """Tests that a malformed point is a ValueError naming the node, not a numpy broadcast error later."""
    with pytest.raises(ValueError, match="node 'a' point"):
        routec.Node("a", point)


def test_node_view_is_three_numbers_as_in_the_language():
    """Tests that a viewing direction takes (x, y, z) only, as `view (0, 0, -1)` does in a file."""
    assert routec.Node("a", (0, 0), (0, 0, -1)).view == (0.0, 0.0, -1.0)
    with pytest.raises(ValueError, match="node 'a' view must be 3 numbers"):
        routec.Node("a", (0, 0), (0, 1))


def test_problem_built_from_2d_nodes_solves():
    """Tests that a Problem of 2D API nodes lowers and solves like the same file."""
    nodes = tuple(routec.Node(n, p) for n, p in (("a", (0, 0)), ("b", (1, 0)), ("c", (1, 1)), ("d", (0, 1))))
    p = routec.Problem(name="sq", route="closed", nodes=nodes, complete=True)
    assert routec.solve(p, "exact").cost == pytest.approx(4.0)


@pytest.mark.parametrize("target, kind", [("nl", "Model"), ("cqm", "ConstrainedQuadraticModel"),
                                          ("bqm", "BinaryQuadraticModel")])
def test_compile_returns_the_models_of_door106(target, kind):
    """Tests that compiling ignores solver size limits (nl:enumerate ≤ 9, cqm:exact ≤ 5): 106 nodes compile."""
    model = routec.compile(routec.load(DOOR), target)
    assert type(model).__name__ == kind


@pytest.mark.parametrize("target", ["mip", "ortools"])
def test_compile_reduces_what_a_backend_does_not_encode(target):
    """Tests that compiling door106 (an open route) for a closed-tour backend goes through the core's reductions."""
    assert routec.compile(routec.load(DOOR), target) is not None


def test_compile_without_target_is_the_instance():
    """Tests that routec.compile(problem) is the lowered Instance."""
    inst = routec.compile(routec.load(EXAMPLES / "square.route"))
    assert isinstance(inst, routec.Instance) and inst.n == 5


def test_crosscheck_is_exported():
    """Tests that routec.crosscheck runs on a Problem and reports agreement of exact backends."""
    report = routec.crosscheck(routec.load(EXAMPLES / "square.route"), ["exact", "mip:highs"], time_limit=10)
    assert report.optimum == pytest.approx(3 + 2**0.5) and not report.disagreeing


@pytest.mark.parametrize("limit", [math.nan, math.inf, -1.0, 0, "5", True])
def test_bad_time_limits_are_refused(limit):
    """Tests that the API refuses nan, inf, non-positive and non-numeric time limits before solving."""
    p = routec.load(EXAMPLES / "square.route")
    with pytest.raises(ValueError, match="time_limit"):
        routec.solve(p, "exact", time_limit=limit)
    with pytest.raises(ValueError, match="time_limit"):
        routec.crosscheck(p, ["exact"], time_limit=limit)


def test_solve_refuses_a_non_integer_seed():
    """Tests that seed= takes an integer only."""
    with pytest.raises(ValueError, match="seed"):
        routec.solve(routec.load(EXAMPLES / "square.route"), "exact", seed=1.5)


def test_solve_takes_a_problem_or_instance_only():
    """Tests that passing a file name instead of a Problem is a TypeError that says what is expected."""
    with pytest.raises(TypeError, match="routec.Problem"):
        routec.solve(str(EXAMPLES / "square.route"))


def test_import_routec_loads_neither_networkx_nor_jsonschema():
    """Tests that the builder and the schema validators import their packages only when used."""
    code = "import sys, routec; print(sorted(m for m in ('networkx', 'jsonschema', 'lark') if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


# ------------------------------------------------------------------------------------------- seeds
def _generated(nodes: int, edges: int, seed: int = 1):
    from routec.generate import generate_text

    return routec.parse(generate_text("panel", nodes, edges, seed=seed, route="open", name="panel"))


@pytest.mark.parametrize("spec", ["ortools", "mip:highs"])
def test_the_same_seed_gives_the_same_answer(spec):
    """Tests that two solves with one seed return the same route and cost (OR-Tools, HiGHS)."""
    problem = _generated(24, 60)
    first = routec.solve(problem, spec, time_limit=5, seed=11)
    again = routec.solve(problem, spec, time_limit=5, seed=11)
    assert first.status.has_route and (first.route, first.cost) == (again.route, again.cost)


def test_the_seed_reaches_highs(monkeypatch):
    """Tests that seed= is HiGHS's random_seed option in every HiGHS model the solve makes (the
    branch and cut's LP and root dive included)."""
    from routec.backends.mip import solvers

    made = []
    real = solvers.new_highs

    def spy():
        made.append(real())
        return made[-1]

    monkeypatch.setattr(solvers, "new_highs", spy)
    routec.solve(_generated(12, 24), "mip:highs", seed=1234)
    values = [h.getOptionValue("random_seed") for h in made]
    values = [v[1] if isinstance(v, tuple) else v for v in values]  # highspy ≥ 1.8 returns (status, value)
    assert values and set(values) == {1234}


def test_the_seed_reaches_gurobi(monkeypatch):
    """Tests that seed= reaches Gurobi's solve (set there as Params.Seed)."""
    pytest.importorskip("gurobipy")
    from routec.backends.mip import solvers

    seen = []
    real = solvers.solve_gurobi

    def spy(*args, **kwargs):
        seen.append(kwargs.get("seed"))
        return real(*args, **kwargs)

    monkeypatch.setattr(solvers, "solve_gurobi", spy)
    routec.solve(_generated(12, 24), "mip:gurobi", seed=99)
    assert seen == [99]


def test_the_seed_reaches_every_random_step_of_ortools(monkeypatch):
    """Tests that seed= reaches the DFS tie-breaks and the CP-SAT neighbourhood search of OR-Tools."""
    from routec.backends.ortools import backend as ob
    from routec.backends.ortools import lns

    seeds: dict[str, list] = {"dfs": [], "lns": []}
    real_find, real_improve = ob.find_route, lns.CircuitLns.improve

    def find(*args, **kwargs):
        seeds["dfs"].append(kwargs.get("seed"))
        return real_find(*args, **kwargs)

    def improve(self, *args, **kwargs):
        seeds["lns"].append(kwargs.get("seed"))
        return real_improve(self, *args, **kwargs)

    monkeypatch.setattr(ob, "find_route", find)
    monkeypatch.setattr(lns.CircuitLns, "improve", improve)
    routec.solve(_generated(24, 60), "ortools", time_limit=2, seed=7)
    assert seeds["dfs"] == [7] and seeds["lns"] and set(seeds["lns"]) == {7}


def test_a_backend_that_reads_no_seed_refuses_it():
    """Tests that a seed given to a solver with no randomness is refused (exit 3), not silently ignored."""
    with pytest.raises(routec.BackendUnavailable, match="seed"):
        routec.solve(routec.load(EXAMPLES / "square.route"), "exact", seed=1)


def test_the_readme_python_examples_run(monkeypatch):
    """Tests that every ```python block of the README runs as written (from the checkout's root)."""
    import re

    readme = (EXAMPLES.parent / "README.md").read_text(encoding="utf-8")
    blocks = re.findall(r"```python\n(.*?)```", readme, flags=re.DOTALL)
    assert len(blocks) >= 2
    monkeypatch.chdir(EXAMPLES.parent)
    scope: dict = {}
    for block in blocks:
        exec(compile(block, "README.md", "exec"), scope)  # noqa: S102 - the README is ours
    assert scope["solution"].status.has_route and scope["report"].agree

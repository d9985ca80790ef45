"""Complete instances as arrays: the EdgeTable, TSPLIB's size limits per kind, and the MIP's column refusal."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from routec.compiler.edge_table import EdgeTable
from routec.compiler.errors import InputError
from routec.compiler.ir import Node, Problem
from routec.compiler.lower import lower
from routec.compiler.validate import validate
from routec.dsl.tsplib import MAX_DIRECTED_NODES, MAX_NODES, parse_tsplib


def _problem(edges, n: int) -> Problem:
    return Problem("t", "closed", nodes=tuple(Node(f"v{k}") for k in range(n)), edges=edges)


@given(st.integers(3, 9), st.booleans(), st.integers(0, 2**31))
def test_a_table_reads_validates_and_lowers_as_the_edges_it_stands_for(n, directed, seed):
    """Tests that an EdgeTable equals its tuple of Edge, and that the two lower to the same instance."""
    rng = np.random.default_rng(seed)
    m = np.round(rng.random((n, n)) * 10, 1)
    table = EdgeTable.of_matrix(m if directed else m + m.T, [f"v{k}" for k in range(n)], directed)
    edges = tuple(table)
    assert table == edges and len(table) == (n * (n - 1) if directed else n * (n - 1) // 2)
    assert table[1:3] == edges[1:3] and table[-1] == edges[-1] and hash(table) == hash(EdgeTable.of_matrix(
        m if directed else m + m.T, [f"v{k}" for k in range(n)], directed))
    a, b = lower(_problem(table, n)), lower(_problem(edges, n))
    assert np.array_equal(a.tails, b.tails) and np.array_equal(a.heads, b.heads) and np.array_equal(a.costs, b.costs)


def test_a_bad_table_gets_the_tuples_diagnostics():
    """Tests that self-loops, bad costs, duplicates and unknown names in a table are each reported."""
    names = ["v0", "v1", "v2", "ghost"]
    table = EdgeTable(names, np.array([0, 1, 1, 0, 2, 0]), np.array([1, 1, 2, 2, 3, 1]),
                      np.array([1.0, 2.0, -1.0, np.inf, 1.0, 5.0]), directed=False)
    messages = [d.message for d in validate(_problem(table, 3))]
    assert any("unknown node ghost" in s for s in messages)
    assert any("self-loop v1 -- v1" in s for s in messages)
    assert any("cost of v1 -- v2 must be a finite number >= 0" in s for s in messages)
    assert any("cost of v0 -- v2 must be a finite number >= 0, got inf" in s for s in messages)
    assert any("duplicate edge v0 -- v1" in s for s in messages)


def _coords(n: int, kind: str = "TSP") -> str:
    rng = np.random.default_rng(n)
    body = "\n".join(f"{k + 1} {x} {y}" for k, (x, y) in enumerate(rng.integers(0, 10_000, (n, 2)).tolist()))
    return f"NAME : r{n}\nTYPE : {kind}\nDIMENSION : {n}\nEDGE_WEIGHT_TYPE : EUC_2D\nNODE_COORD_SECTION\n{body}\nEOF\n"


def test_a_symmetric_tsp_above_the_directed_limit_is_read():
    """Tests that a 1,500-node TSP is read (its 1.1 M pairs as one table) and an ATSP of that size is refused."""
    assert MAX_DIRECTED_NODES < 1500 <= MAX_NODES
    problem = parse_tsplib(_coords(1500), "r.tsp")
    assert isinstance(problem.edges, EdgeTable) and len(problem.edges) == 1500 * 1499 // 2
    inst = lower(problem)
    assert inst.n == 1500 and inst.symmetric
    with pytest.raises(InputError) as info:
        parse_tsplib(_coords(1500, "ATSP"), "r.atsp")
    assert f"limit of {MAX_DIRECTED_NODES} nodes for TYPE ATSP" in info.value.diagnostics[0].message


def test_a_gtsp_above_the_directed_limit_is_read():
    """Tests that a symmetric GTSP of 1,200 nodes (GTSPLIB's largest have 1,084 and 1,173) is read with its sets."""
    from routec.dsl.tsplib.gtsp import parse_gtsp

    text = _coords(1200).replace("TYPE : TSP", "TYPE : GTSP\nGTSP_SETS : 240").replace("EOF\n", "")
    text += "GTSP_SET_SECTION\n" + "".join(f"{s + 1} " + " ".join(str(5 * s + k + 1) for k in range(5)) + " -1\n"
                                          for s in range(240)) + "EOF\n"
    problem = parse_gtsp(text, "g.gtsp")
    assert isinstance(problem.edges, EdgeTable) and len(problem.groups) == 240
    assert lower(problem).n == 1200


def test_the_mip_refuses_a_model_of_every_pair_above_its_column_limit(tmp_path):
    """Tests that mip:highs refuses a complete 1,500-node TSP with exit 3, naming the backends that take it."""
    path = tmp_path / "r1500.tsp"
    path.write_text(_coords(1500))
    run = subprocess.run([sys.executable, "-m", "routec", "solve", str(path), "--backend", "mip:highs",
                          "--time-limit", "5"], capture_output=True, text=True, timeout=120, check=False)
    assert run.returncode == 3 and "1,124,250 route columns" in run.stderr and "--backend ortools" in run.stderr
    assert "Traceback" not in run.stderr

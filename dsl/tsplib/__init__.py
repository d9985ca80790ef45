"""TSPLIB95 front end: ``.tsp`` / ``.atsp`` files to and from `Problem`, and ``.tour`` files.

    problem = load_tsplib("att48.tsp")           # closed route, v1..v48, every pair with its ATT cost
    text = format_tsplib(problem, "tsp")         # EXPLICIT FULL_MATRIX, exact costs
    order = read_tour(Path("att48.opt.tour").read_text())   # 0-based node indices

Reading follows Reinelt's TSPLIB 95 definitions (tsplib_dist.py); every error is an InputError
with the file, line and column of the offending token. Writing refuses what TSPLIB cannot say
(sparse graphs, open routes, fractional costs without ``scale``) with a RoutecError.
"""

from __future__ import annotations

from .read import MAX_DIRECTED_NODES, MAX_NODES, load_tsplib, parse_tsplib, problem_name
from .tour import format_tour, load_tour, read_tour, write_tour
from .write import format_tsplib, write_tsplib

__all__ = [
    "MAX_DIRECTED_NODES", "MAX_NODES", "format_tour", "format_tsplib", "load_tour", "load_tsplib", "parse_tsplib",
    "problem_name", "read_tour", "write_tour", "write_tsplib",
]

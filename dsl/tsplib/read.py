"""TSPLIB95 text → `Problem`: TYPE TSP and ATSP, every coordinate rule and EXPLICIT layout.

The Problem lists every pair with its integer TSPLIB cost as an explicit edge (undirected for TSP,
both arcs for ATSP), so the rest of routec needs to know nothing about TSPLIB's rounding rules.
Nodes are ``v1`` .. ``vN``, keeping TSPLIB's numbering; points come from NODE_COORD_SECTION or,
for EXPLICIT instances, from DISPLAY_DATA_SECTION.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from routec.compiler.edge_table import EdgeTable
from routec.compiler.instance import DENSE_NODE_LIMIT
from routec.compiler.ir import Node, Problem, Span

from .dist import DISTANCES, EXPLICIT_FORMATS, distance_matrix, layout, weight_count
from .scan import NUMBER_RE, Diagnostics, Field, Section, decode, scan, tokens, whole_number

#: Nodes of a symmetric instance (TSP, GTSP) at most: every pair is an edge (12.5 M at 5,000), held
#: as arrays (compiler/edge_table.py) and read by the search as one matrix (backends/search/graph.py);
#: Instance.dense_costs' limit too. Beyond this an implicit metric is needed, not an edge list.
MAX_NODES = DENSE_NODE_LIMIT
#: Nodes of a directed one (ATSP, AGTSP, SOP) at most: its matrix lists n² arcs, twice the pairs.
MAX_DIRECTED_NODES = 1000

TYPES = ("TSP", "ATSP")


@dataclass(frozen=True)
class Dialect:
    """What a TSPLIB-family format adds to the TSP/ATSP core (GTSPLIB's sets: dsl/tsplib/gtsp.py).

    ``read_extra(fields, sections, n, names, diags)`` reads the dialect's own keys and sections
    into more ``Problem`` keyword arguments, reporting into ``diags`` before they are raised.
    """

    types: dict[str, bool]  # TYPE word → directed
    spec_keys: frozenset[str] = frozenset()
    sections: frozenset[str] = frozenset()
    read_extra: Callable[..., dict] | None = None


TSP_DIALECT = Dialect({"TSP": False, "ATSP": True})
SPEC_KEYS = frozenset({
    "NAME", "TYPE", "COMMENT", "DIMENSION", "EDGE_WEIGHT_TYPE", "EDGE_WEIGHT_FORMAT",
    "NODE_COORD_TYPE", "DISPLAY_DATA_TYPE",
})
SECTIONS = frozenset({
    "NODE_COORD_SECTION", "EDGE_WEIGHT_SECTION", "DISPLAY_DATA_SECTION",
    # Known but outside TSP/ATSP: refused rather than ignored, since they change the problem.
    "FIXED_EDGES_SECTION", "DEPOT_SECTION", "DEMAND_SECTION", "EDGE_DATA_SECTION", "TOUR_SECTION",
})
_UNSUPPORTED_SECTIONS = SECTIONS - {"NODE_COORD_SECTION", "EDGE_WEIGHT_SECTION", "DISPLAY_DATA_SECTION"}
NODE_COORD_TYPES = {"TWOD_COORDS": 2, "THREED_COORDS": 3, "NO_COORDS": 0}
DISPLAY_DATA_TYPES = ("COORD_DISPLAY", "TWOD_DISPLAY", "NO_DISPLAY")


def problem_name(raw: str | None, filename: str) -> str:
    """NAME as an identifier: ``ulysses16.tsp`` → ``ulysses16``; falls back to the file's stem."""
    base = (raw or "").strip()
    if not base and not filename.startswith("<"):
        base = Path(filename).name
    for suffix in (".opt.tour", ".tour", ".atsp", ".tsp", ".gtsp"):
        if base.lower().endswith(suffix):
            base = base[: -len(suffix)]
            break
    name = re.sub(r"[^A-Za-z0-9_]", "_", base)
    if not name:
        return "tsplib"
    return f"_{name}" if name[0].isdigit() else name


def _word(f: Field | None, diags: Diagnostics, allowed: tuple[str, ...] | dict, what: str) -> str | None:
    """The first word of a field, upper-cased, if it is one of ``allowed``; else an error."""
    if f is None:
        return None
    word, *rest = f.value.split(maxsplit=1)
    span = Span(f.value_span.file, f.value_span.line, f.value_span.column)
    if word.upper() not in allowed:
        diags.error(f"unknown {what} {word}; expected one of {', '.join(allowed)}", span)
        return None
    if rest and not rest[0].startswith("("):  # "TSP (M.~Hofmeister)": a remark in parentheses is fine
        diags.error(f"unexpected {rest[0].split()[0]!r} after {what} {word}", f.value_span)
        return None
    return word.upper()


def _dimension(f: Field | None, diags: Diagnostics, type_span: Span | None, kind: str | None,
               directed: bool) -> int | None:
    if f is None:
        diags.error("missing DIMENSION (the number of nodes)", type_span)
        return None
    value = f.value.strip()
    n = whole_number(value)
    if n is None or n < 1:
        diags.error(f"DIMENSION must be a whole number of nodes >= 1, got {value!r}", f.value_span)
        return None
    limit = MAX_DIRECTED_NODES if directed else MAX_NODES
    if n > limit:
        diags.error(f"DIMENSION {value} is above routec's limit of {limit} nodes for TYPE {kind or '?'} "
                    "(every pair becomes an edge)", f.value_span)
        return None
    return n


def _points(section: Section, n: int, dims: int, why: str, diags: Diagnostics) -> tuple[np.ndarray, list[Span | None]]:
    """``id x y [z]`` lines: an (n, dims) array (NaN for nodes not listed) and each node's span."""
    coords = np.full((n, dims), np.nan)
    spans: list[Span | None] = [None] * n
    before = len(diags)
    for lineno, text in section.lines:
        toks = tokens(text)
        (id_tok, id_col) = toks[0]
        id_span = diags.at(lineno, id_col, len(id_tok))
        if len(toks) != 1 + dims:
            found = len(toks) - 1
            tok, col = toks[1 + dims] if found > dims else toks[-1]
            diags.error(f"a {section.key} line needs a node id and {dims} coordinates ({why}); "
                        f"found {found} coordinate{'s' * (found != 1)}", diags.at(lineno, col, len(tok)))
            continue
        k = whole_number(id_tok)
        if k is None:
            diags.error(f"node id {id_tok!r} is not a whole number", id_span)
            continue
        if not 1 <= k <= n:
            diags.error(f"node id {id_tok} is out of range: DIMENSION {n} numbers the nodes 1..{n}", id_span)
            continue
        if spans[k - 1] is not None:
            diags.error(f"node {k} is listed twice in {section.key} (first at line {spans[k - 1].line})", id_span)
            continue
        spans[k - 1] = id_span
        bad = [(t, c) for t, c in toks[1:] if not NUMBER_RE.match(t)]
        for t, c in bad:
            diags.error(f"coordinate {t!r} is not a number", diags.at(lineno, c, len(t)))
        if not bad:
            values = [float(t) for t, _ in toks[1:]]
            if not all(np.isfinite(values)):
                diags.error(f"a coordinate of node {k} is too large to be a finite number", id_span)
            coords[k - 1] = values
    missing = [k + 1 for k in range(n) if spans[k] is None]
    if missing and len(diags) == before:
        shown = ", ".join(map(str, missing[:5])) + (" ..." if len(missing) > 5 else "")
        diags.error(f"{section.key} gives {n - len(missing)} of the {n} nodes of DIMENSION {n}; "
                    f"missing node{'s' * (len(missing) != 1)} {shown}", section.span)
    return coords, spans


def _explicit(section: Section, n: int, fmt: str, symmetric: bool, diags: Diagnostics) -> np.ndarray | None:
    """EDGE_WEIGHT_SECTION read as one flat stream of numbers, placed by ``fmt``'s layout."""
    stream = section.stream(diags)
    toks = stream.tokens
    before = len(diags)
    for k in [k for k, t in enumerate(toks) if not NUMBER_RE.match(t)]:
        diags.error(f"weight {toks[k]!r} is not a number", stream.span(k))
    expected = weight_count(fmt, n)
    if len(toks) != expected:
        where = stream.span(expected) if len(toks) > expected else section.span
        diags.error(f"EDGE_WEIGHT_SECTION has {len(toks)} numbers; {fmt} of DIMENSION {n} needs {expected}", where)
    if len(diags) > before:
        return None
    values = np.fromiter(map(float, toks), np.float64, len(toks))
    rows, cols = layout(fmt, n)
    off_diagonal = rows != cols
    for k in np.flatnonzero(off_diagonal & ~(np.isfinite(values) & (values >= 0)))[:10]:
        diags.error(f"weight {toks[k]} must be a finite number >= 0", stream.span(int(k)))
    if len(diags) > before:
        return None
    m = np.full((n, n), np.nan)
    m[rows, cols] = values
    if fmt != "FULL_MATRIX":
        m[cols, rows] = values
    elif symmetric:
        asym = np.argwhere((m != m.T) & ~np.eye(n, dtype=bool))
        if len(asym):
            i, j = asym[asym[:, 0] > asym[:, 1]][0]
            diags.error(f"TYPE TSP needs a symmetric matrix, but row {i + 1} column {j + 1} is {m[i, j]:g} "
                        f"and row {j + 1} column {i + 1} is {m[j, i]:g} (an asymmetric instance is TYPE : ATSP)",
                        stream.span(int(i * n + j)))
            return None
    np.fill_diagonal(m, 0.0)
    return m


def parse_tsplib(text: str | bytes, filename: str = "<tsplib>", dialect: Dialect = TSP_DIALECT) -> Problem:
    """A TSPLIB TSP or ATSP file as a closed-route Problem over all pairs; InputError on bad input."""
    if isinstance(text, bytes):
        text = decode(text, filename)
    diags = Diagnostics(filename, text)
    fields, sections = scan(text, diags, SPEC_KEYS | dialect.spec_keys, SECTIONS | dialect.sections,
                            repeatable=frozenset({"COMMENT"}))
    one = {key: f[0] for key, f in fields.items()}
    for key in _UNSUPPORTED_SECTIONS & sections.keys():
        diags.error(f"{key} is not supported: routec reads TSP and ATSP instances", sections[key].span)

    type_span = one["TYPE"].key_span if "TYPE" in one else None
    kind = _word(one.get("TYPE"), diags, tuple(dialect.types), "TYPE")
    if "TYPE" not in one:
        diags.error(f"missing TYPE ({' or '.join(dialect.types)})", Span(filename, 1, 1))
    n = _dimension(one.get("DIMENSION"), diags, type_span or Span(filename, 1, 1), kind,
                   directed=kind is None or dialect.types[kind])
    weight_types = (*DISTANCES, "EXPLICIT")
    wtype = _word(one.get("EDGE_WEIGHT_TYPE"), diags, weight_types, "EDGE_WEIGHT_TYPE")
    if "EDGE_WEIGHT_TYPE" not in one:
        diags.error(f"missing EDGE_WEIGHT_TYPE (one of {', '.join(weight_types)})", type_span or Span(filename, 1, 1))
    fmt = _word(one.get("EDGE_WEIGHT_FORMAT"), diags, (*EXPLICIT_FORMATS, "FUNCTION"), "EDGE_WEIGHT_FORMAT")
    coord_type = _word(one.get("NODE_COORD_TYPE"), diags, NODE_COORD_TYPES, "NODE_COORD_TYPE")
    _word(one.get("DISPLAY_DATA_TYPE"), diags, DISPLAY_DATA_TYPES, "DISPLAY_DATA_TYPE")

    wsec, nsec = sections.get("EDGE_WEIGHT_SECTION"), sections.get("NODE_COORD_SECTION")
    dsec = sections.get("DISPLAY_DATA_SECTION")
    matrix: np.ndarray | None = None
    points: np.ndarray | None = None
    point_spans: list[Span | None] = []
    if wtype == "EXPLICIT":
        if fmt is None and "EDGE_WEIGHT_FORMAT" not in one:
            diags.error(f"EXPLICIT weights need EDGE_WEIGHT_FORMAT (one of {', '.join(EXPLICIT_FORMATS)})",
                        one["EDGE_WEIGHT_TYPE"].value_span)
        elif fmt == "FUNCTION":
            diags.error("EDGE_WEIGHT_FORMAT FUNCTION is for coordinate rules, not EXPLICIT weights",
                        one["EDGE_WEIGHT_FORMAT"].value_span)
        if wsec is None:
            diags.error("EXPLICIT weights need an EDGE_WEIGHT_SECTION", one["EDGE_WEIGHT_TYPE"].value_span)
        elif n is not None and fmt in EXPLICIT_FORMATS:
            matrix = _explicit(wsec, n, fmt, kind is not None and not dialect.types[kind], diags)
        dims = NODE_COORD_TYPES.get(coord_type or "TWOD_COORDS", 2)
        point_sec = nsec if nsec is not None else dsec
        if point_sec is not None and n is not None and dims:
            why = "NODE_COORD_TYPE " + (coord_type or "TWOD_COORDS") if point_sec is nsec else "DISPLAY_DATA 2D"
            points, point_spans = _points(point_sec, n, dims if point_sec is nsec else 2, why, diags)
    elif wtype is not None:
        dims = DISTANCES[wtype][0]
        if fmt not in (None, "FUNCTION"):
            diags.error(f"EDGE_WEIGHT_FORMAT {fmt} is only for EXPLICIT weights, not {wtype}",
                        one["EDGE_WEIGHT_FORMAT"].value_span)
        if coord_type is not None and NODE_COORD_TYPES[coord_type] != dims:
            diags.error(f"NODE_COORD_TYPE {coord_type} contradicts EDGE_WEIGHT_TYPE {wtype}, which needs {dims}D "
                        "coordinates", one["NODE_COORD_TYPE"].value_span)
        if wsec is not None:
            diags.error(f"EDGE_WEIGHT_SECTION given, but EDGE_WEIGHT_TYPE {wtype} computes the weights from "
                        "coordinates", wsec.span)
        if nsec is None:
            diags.error(f"EDGE_WEIGHT_TYPE {wtype} needs a NODE_COORD_SECTION", one["EDGE_WEIGHT_TYPE"].value_span)
        elif n is not None:
            before = len(diags)
            points, point_spans = _points(nsec, n, dims, f"EDGE_WEIGHT_TYPE {wtype}", diags)
            if len(diags) == before:
                matrix = distance_matrix(wtype, points)
                if not np.all(np.isfinite(matrix)):
                    diags.error(f"the {wtype} distances overflow: the coordinates are too large", nsec.span)
    names = [f"v{k}" for k in range(1, (n or 0) + 1)]
    extra = dialect.read_extra(one, sections, n, names, diags) if dialect.read_extra else {}
    diags.raise_if_any()
    assert matrix is not None and n is not None and kind is not None  # every gap above was reported

    if points is not None and points.shape[1] == 2:
        points = np.column_stack([points, np.zeros(n)])
    nodes = tuple(
        Node(name, None if points is None else tuple(points[k].tolist()), span=point_spans[k] if point_spans else None)
        for k, name in enumerate(names)
    )
    comments = [f.value for f in fields.get("COMMENT", [])]
    spans = {"route": one["TYPE"].key_span, "edges": (wsec.span if wsec else one["EDGE_WEIGHT_TYPE"].value_span)}
    for key, where in (("problem", "NAME"), ("title", "COMMENT")):
        if where in one:
            spans[key] = one[where].value_span
    if nsec is not None or dsec is not None:
        spans["nodes"] = (nsec or dsec).span  # type: ignore[union-attr]
    spans.update(extra.pop("spans", {}))
    return Problem(
        name=problem_name(one["NAME"].value if "NAME" in one else None, filename),
        route="closed",
        nodes=nodes,
        edges=EdgeTable.of_matrix(matrix, names, directed=dialect.types[kind]),
        title="; ".join(comments) if comments else None,
        spans=spans,
        **extra,
    )


def load_tsplib(path: str | Path) -> Problem:
    """Read a ``.tsp`` / ``.atsp`` file (or ``.hcp``, dsl/tsplib/hcp.py); errors name the file, line and column."""
    from ..parser import read_input_bytes  # the same size guard and read errors as .route files

    if str(path).lower().endswith(".hcp"):
        from .hcp import load_hcp  # Hamiltonian cycle graphs: edges at unit cost, no matrix

        return load_hcp(path)

    return parse_tsplib(read_input_bytes(path), str(path))

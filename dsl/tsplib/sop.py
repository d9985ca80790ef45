"""TSPLIB95 sequential ordering (``.sop``) files to and from `Problem`.

The convention (TSPLIB95, as shipped; ../shared/data/README-v2.md): ``TYPE : SOP``, EXPLICIT
FULL_MATRIX weights whose EDGE_WEIGHT_SECTION starts by repeating DIMENSION; ``-1`` in row i,
column j says that node j must come before node i (so there is no arc i → j); every other entry is
the cost of arc i → j. A solution is a path from node 1 to node n with no return arc.

Reading gives an open route ``start v1`` / ``end vN`` with one directed arc per finite entry and
one `Precedence` per ``-1``, pointing at that ``-1``. The rules ``v1 before x`` and ``x before vN``
that every SOP file spells out (column 1 and row n are all ``-1``) say nothing that start and end
do not already say, so they are left out: a 380-node file then lists its own rules only. Writing
puts them back. Everything is built with numpy from the flat token stream: a file of n nodes costs
O(n²) once, never a Python loop over the matrix.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from routec.compiler.edge_table import EdgeTable
from routec.compiler.errors import RoutecError
from routec.compiler.instance import Instance
from routec.compiler.ir import Node, Precedence, Problem, Span

from .read import MAX_DIRECTED_NODES, problem_name
from .scan import NUMBER_RE, Diagnostics, Section, decode, scan, tokens, whole_number

SPEC_KEYS = frozenset({"NAME", "TYPE", "COMMENT", "DIMENSION", "EDGE_WEIGHT_TYPE", "EDGE_WEIGHT_FORMAT"})
SECTIONS = frozenset({"EDGE_WEIGHT_SECTION", "NODE_COORD_SECTION", "DISPLAY_DATA_SECTION",
                      "FIXED_EDGES_SECTION", "DEPOT_SECTION", "DEMAND_SECTION", "EDGE_DATA_SECTION",
                      "TOUR_SECTION"})
#: TSPLIB's own "no arc" weight (row 1, column n of every SOP file): written for arcs that no
#: feasible route can use, so that a sparse problem whose missing arcs are all unusable still fits.
UNUSABLE = 1000000


def _field(one: dict, key: str, diags: Diagnostics, allowed: str, filename: str) -> None:
    """``key`` must be present and its first word must be ``allowed`` (SOP files have one layout)."""
    if key not in one:
        diags.error(f"missing {key} (a SOP file has {key} : {allowed})", Span(filename, 1, 1))
        return
    word = one[key].value.split()[0].upper()
    if word != allowed:
        diags.error(f"{key} {word} is not supported in a .sop file; expected {allowed}", one[key].value_span)


def _matrix(section: Section, n: int, diags: Diagnostics) -> np.ndarray | None:
    """The n × n weights: the section's numbers after the repeated DIMENSION (also read without it)."""
    stream = section.stream(diags)
    toks = stream.tokens
    skip = 0
    if len(toks) == n * n + 1:
        skip = 1
        if whole_number(toks[0]) != n:
            diags.error(f"EDGE_WEIGHT_SECTION of a SOP file starts by repeating DIMENSION {n}, got {toks[0]!r}",
                        stream.span(0))
            return None
    elif len(toks) != n * n or whole_number(toks[0]) == n:  # n² numbers starting with n: one is missing
        where = stream.span(n * n + 1) if len(toks) > n * n + 1 else section.span
        diags.error(f"EDGE_WEIGHT_SECTION has {len(toks)} numbers; DIMENSION {n} needs {n} and then "
                    f"{n * n} weights", where)
        return None
    bad = [k for k in range(skip, len(toks)) if not NUMBER_RE.match(toks[k])]
    for k in bad[:10]:
        diags.error(f"weight {toks[k]!r} is not a number", stream.span(k))
    if bad:
        return None
    m = np.fromiter(map(float, toks[skip:]), np.float64, n * n).reshape(n, n)
    wrong = np.argwhere(~np.isfinite(m) | ((m < 0) & (m != -1)))
    for i, j in wrong[:10].tolist():
        diags.error(f"weight {toks[skip + i * n + j]} must be -1 (a precedence) or a finite number >= 0",
                    stream.span(skip + i * n + j))
    diagonal = np.flatnonzero(np.diag(m) == -1)
    for i in diagonal[:10].tolist():
        diags.error(f"-1 on the diagonal would make node {i + 1} come before itself",
                    stream.span(skip + i * n + i))
    if len(wrong) or len(diagonal):
        return None
    return m


def _precedence_spans(section: Section, skip: int, n: int, cells: np.ndarray, filename: str) -> list[Span]:
    """The span of each ``-1`` cell (flat index), tokenising only the lines that hold one."""
    starts, lines = [], []
    count = 0
    for lineno, text in section.lines:
        toks = tokens(text)
        starts.append(count)
        lines.append((lineno, toks))
        count += len(toks)
    starts_arr = np.asarray(starts)
    rows = np.searchsorted(starts_arr, cells + skip, side="right") - 1
    out = []
    for cell, row in zip((cells + skip).tolist(), rows.tolist()):
        lineno, toks = lines[row]
        tok, col = toks[cell - starts[row]]
        out.append(Span(filename, lineno, col, lineno, col + len(tok)))
    return out


def _name(raw: str | None, filename: str) -> str:
    """NAME (or the file's name) as an identifier, without the ``.sop`` suffix: ``br17.10``."""
    base = (raw or "").strip() or ("" if filename.startswith("<") else Path(filename).name)
    if base.lower().endswith(".sop"):
        base = base[:-4]
    return problem_name(base, filename)


def parse_sop(text: str | bytes, filename: str = "<sop>") -> Problem:
    """A TSPLIB SOP file as an open-route Problem from v1 to vN with its precedence rules."""
    if isinstance(text, bytes):
        text = decode(text, filename)
    diags = Diagnostics(filename, text)
    fields, sections = scan(text, diags, SPEC_KEYS, SECTIONS, repeatable=frozenset({"COMMENT"}))
    one = {key: f[0] for key, f in fields.items()}
    for key in sorted(sections.keys() - {"EDGE_WEIGHT_SECTION"}):
        diags.error(f"{key} is not supported in a .sop file (weights only)", sections[key].span)
    _field(one, "TYPE", diags, "SOP", filename)
    _field(one, "EDGE_WEIGHT_TYPE", diags, "EXPLICIT", filename)
    _field(one, "EDGE_WEIGHT_FORMAT", diags, "FULL_MATRIX", filename)
    n = None
    if "DIMENSION" not in one:
        diags.error("missing DIMENSION (the number of nodes)", Span(filename, 1, 1))
    else:
        n = whole_number(one["DIMENSION"].value)
        if n is None or not 1 <= n <= MAX_DIRECTED_NODES:
            diags.error(f"DIMENSION must be a whole number of nodes from 1 to {MAX_DIRECTED_NODES}, "
                        f"got {one['DIMENSION'].value.strip()!r}", one["DIMENSION"].value_span)
            n = None
    wsec = sections.get("EDGE_WEIGHT_SECTION")
    if wsec is None:
        diags.error("missing EDGE_WEIGHT_SECTION", Span(filename, 1, 1))
    m = _matrix(wsec, n, diags) if wsec is not None and n is not None else None
    diags.raise_if_any()
    assert m is not None and n is not None and wsec is not None

    names = [f"v{k}" for k in range(1, n + 1)]
    off = ~np.eye(n, dtype=bool)
    ii, jj = np.nonzero(off & (m >= 0))
    edges = EdgeTable(names, ii, jj, m[ii, jj], directed=True)
    # -1 at (i, j): j before i; those with j = start or i = end only restate the ends.
    implied = np.zeros((n, n), dtype=bool)
    implied[:, 0] = True
    implied[n - 1, :] = True
    pi, pj = np.nonzero(off & (m == -1) & ~implied)
    skip = len(wsec.stream(diags).tokens) - n * n
    spans = _precedence_spans(wsec, skip, n, pi * n + pj, filename)
    rules = tuple(Precedence(names[j], names[i], s, (s, s))
                  for i, j, s in zip(pi.tolist(), pj.tolist(), spans))
    comments = [f.value for f in fields.get("COMMENT", [])]
    stmt = {"route": one["TYPE"].key_span, "edges": wsec.span, "precedence": wsec.span,
            "start": wsec.span, "end": wsec.span}
    if "NAME" in one:
        stmt["problem"] = one["NAME"].value_span
    return Problem(
        name=_name(one["NAME"].value if "NAME" in one else None, filename),
        route="open",
        nodes=tuple(Node(name) for name in names),
        edges=edges,
        title="; ".join(comments) if comments else None,
        start=names[0],
        end=names[-1],
        precedence=rules,
        spans=stmt,
    )


def load_sop(path: str | Path) -> Problem:
    """Read a ``.sop`` file; errors name the file, line and column."""
    from ..parser import read_input_bytes  # the same size guard and read errors as .route files

    return parse_sop(read_input_bytes(path), str(path))


# ------------------------------------------------------------------------------------------ writing
def _order_closure(n: int, pairs: list[tuple[int, int]]) -> np.ndarray:
    """reach[a, b]: a must come before b, directly or through other rules (boolean closure)."""
    reach = np.zeros((n, n), dtype=bool)
    for a, b in pairs:
        reach[a, b] = True
    for k in range(n):  # Warshall, vectorised per pivot
        reach |= reach[:, k : k + 1] & reach[k : k + 1, :]
    return reach


def _rules(source: Problem | Instance, inst: Instance) -> list[tuple[int, int]]:
    """(before, after) node indices; read from the Problem itself when given one (names → indices)."""
    if isinstance(source, Problem):
        if source.groups:
            raise RoutecError(f"TSPLIB SOP cannot say groups; keep {inst.name} as a .route file")
        return [(inst.index(p.before), inst.index(p.after)) for p in source.precedence]
    return [(a[0], b[0]) for a, b in inst.precedence]


def format_sop(source: Problem | Instance, *, scale: float | None = None) -> str:
    """SOP text of an open route with fixed start and end, complete up to arcs no route can use.

    Node 1 is the start, node n the end, the others keep their order. Refused (RoutecError, with
    the reason): closed routes, free ends, revisits, groups, several robots, an arc that a route
    could use but the problem does not list, and fractional costs without ``scale``.
    """
    from .write import as_instance

    inst = as_instance(source)
    if inst.closed or inst.start is None or inst.end is None:
        raise RoutecError(f"a SOP file is a path from its first node to its last, but {inst.name} "
                          "is not an open route with both start and end fixed")
    for flag, what in ((inst.revisit, "revisits"), (inst.groups, "groups"), (inst.robots > 1, "several robots")):
        if flag:
            raise RoutecError(f"TSPLIB SOP cannot say {what}; keep {inst.name} as a .route file")
    n = inst.n
    if n < 2:
        raise RoutecError(f"a SOP file needs a start and an end node; {inst.name} has {n} node")
    middle = [k for k in range(n) if k not in (inst.start, inst.end)]
    perm = [inst.start, *middle, inst.end]  # file position → instance node
    where = np.empty(n, dtype=np.int64)
    where[perm] = np.arange(n)
    costs = inst.dense_costs()[np.ix_(perm, perm)]
    pairs = [(int(where[a]), int(where[b])) for a, b in _rules(source, inst)]
    pairs += [(0, k) for k in range(1, n)] + [(k, n - 1) for k in range(n - 1)]
    before = _order_closure(n, pairs)
    w = costs.copy()
    if scale is not None:
        if not (np.isfinite(scale) and scale > 0):
            raise RoutecError(f"scale must be a finite number > 0, got {scale}")
        w = np.floor(w * scale + 0.5)
    finite = np.isfinite(w)
    fractional = finite & (w != np.round(w))
    if np.any(fractional):
        i, j = np.argwhere(fractional)[0]
        raise RoutecError(f"TSPLIB weights are integers, but {inst.name}'s {inst.names[perm[i]]} -> "
                          f"{inst.names[perm[j]]} costs {float(w[i, j])!r}; pass --scale S (scale=S in the API, e.g. 1000)")
    rule = np.zeros((n, n), dtype=bool)
    for a, b in pairs:
        rule[b, a] = True  # row b, column a: a comes before b
    missing = ~finite & ~np.eye(n, dtype=bool) & ~rule
    usable = missing & ~before.T  # i → j is unusable when j must come before i
    usable[0, n - 1] = usable[0, n - 1] and n == 2  # start → end skips every other node
    if np.any(usable):
        i, j = np.argwhere(usable)[0]
        raise RoutecError(f"TSPLIB SOP describes complete graphs, but {inst.name} has no arc "
                          f"{inst.names[perm[i]]} -> {inst.names[perm[j]]} that a route could use; "
                          "keep it as a .route file, or add the arc")
    w[missing] = UNUSABLE
    w[rule] = -1
    np.fill_diagonal(w, 0)
    ints = w.astype(np.int64)
    width = max(len(str(int(ints.max()))), 2)
    row_format = " ".join([f"%{width}d"] * n)
    header = [f"NAME : {problem_name(inst.name, '<instance>')}", "TYPE : SOP"]
    if inst.title:
        header.append(f"COMMENT : {' '.join(inst.title.split())}")
    if scale is not None:
        header.append(f"COMMENT : routec: costs multiplied by {scale:g} and rounded to the nearest integer")
    if any(inst.names[p] != f"v{k}" for k, p in enumerate(perm, start=1)):
        header.append("COMMENT : routec: nodes " + " ".join(inst.names[p] for p in perm))
    header += [f"DIMENSION : {n}", "EDGE_WEIGHT_TYPE : EXPLICIT", "EDGE_WEIGHT_FORMAT : FULL_MATRIX"]
    rows = [row_format % tuple(row) for row in ints.tolist()]
    return "\n".join([*header, "EDGE_WEIGHT_SECTION", str(n), *rows, "EOF"]) + "\n"


def write_sop(path: str | Path, source: Problem | Instance, *, scale: float | None = None) -> None:
    """Write ``format_sop`` to ``path`` atomically."""
    from routec.compiler.atomic import write_text

    write_text(path, format_sop(source, scale=scale))

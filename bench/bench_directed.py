"""Directed complete instances (ATSP): ``ortools`` against LKH-3 and against its previous path, in one run.

    python bench/bench_directed.py                      # generated 400- and 1,000-node matrices + TSPLIB's ATSP files
    python bench/bench_directed.py --seconds 10 --only unif1000 ftv170

Instances:
- generated FULL_MATRIX ATSP files (written to --workdir), three kinds of cost:
  ``unif`` uniform random integers 1..999 (the assignment bound is tight), ``eucp`` Euclidean
  distances each stretched by a random 0–20 % (near-metric, one-way), ``rbg`` stacker-crane-like
  (the Manhattan distance from job i's end to job j's start on a 30 × 30 grid: small integers, many ties);
- every ../shared/data/tsplib ``*.atsp`` file of at least 48 nodes, when present (optimum in optima.csv).

Per instance and backend one ``routec solve FILE --backend B --time-limit S --json`` process
(bench_scale.run_isolated: wall time and peak memory are that process's). Columns: ``ortools`` (the
directed search, backends/ortools/directed.py), ``ortools before`` (``ROUTEC_DIRECTED_SEARCH=0``: the
routing model's guided local search, the path every directed instance took before) and ``lkh``
(LKH-3 through elkai, the reference; skipped when it is not installed). Costs are the evaluator's.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import tempfile
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import bench_scale

TSPLIB = bench_scale.SHARED / "tsplib"
GENERATED = tuple((kind, n) for n in (400, 1000) for kind in ("unif", "eucp", "rbg"))
#: The "before" column: the routing model's path (the default), or the directed search without its
#: reversal moves (``--anchor or3opt``).
ANCHORS = {"routing": {"ROUTEC_DIRECTED_SEARCH": "0"}, "or3opt": {"ROUTEC_DIRECTED_REVERSALS": "0"}}


def atsp_text(kind: str, n: int, seed: int) -> str:
    rng = np.random.default_rng(seed)
    if kind == "unif":
        m = rng.integers(1, 1000, (n, n))
    elif kind == "eucp":
        p = rng.random((n, 2)) * 1000
        d = np.sqrt(((p[:, None] - p[None]) ** 2).sum(-1))
        m = np.rint(d * (1 + 0.2 * rng.random((n, n)))).astype(int)
    else:
        ends, starts = rng.integers(0, 30, (n, 2)), rng.integers(0, 30, (n, 2))
        m = np.abs(ends[:, None, :] - starts[None, :, :]).sum(-1)
    np.fill_diagonal(m, 9999)
    rows = "".join(" ".join(map(str, r)) + "\n" for r in m.tolist())
    return (f"NAME : {kind}{n}\nTYPE : ATSP\nDIMENSION : {n}\nEDGE_WEIGHT_TYPE : EXPLICIT\n"
            f"EDGE_WEIGHT_FORMAT : FULL_MATRIX\nEDGE_WEIGHT_SECTION\n{rows}EOF\n")


def instances(workdir: Path) -> list[tuple[str, Path, int, float | None]]:
    """(name, file, nodes, optimum or None) of every instance of the run."""
    out = []
    for kind, n in GENERATED:
        path = workdir / f"{kind}{n}.atsp"
        if not path.exists():
            path.write_text(atsp_text(kind, n, seed=n))
        out.append((f"{kind}{n}", path, n, None))
    optima = bench_scale.published_optima()
    for path in sorted(TSPLIB.glob("*.atsp")):
        text = path.read_text(errors="replace")
        dim = next((int(line.split(":")[1]) for line in text.splitlines() if line.startswith("DIMENSION")), 0)
        if dim >= 48:
            out.append((path.stem, path, dim, optima.get(path.stem)))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--only", nargs="*")
    ap.add_argument("--workdir")
    ap.add_argument("--no-lkh", action="store_true")
    ap.add_argument("--no-before", action="store_true")
    ap.add_argument("--anchor", choices=sorted(ANCHORS), default="routing",
                    help="what the before column runs: the routing model's path, or Or-3opt without reversals")
    args = ap.parse_args()
    workdir = Path(args.workdir or tempfile.mkdtemp(prefix="bench_directed_"))
    workdir.mkdir(parents=True, exist_ok=True)
    try:
        import elkai  # noqa: F401
        lkh = not args.no_lkh
    except ImportError:
        lkh = False
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores; "
          f"limit {args.seconds:g} s; python {platform.python_version()}")
    print("| instance | nodes | optimum | LKH cost (s) | ortools cost (s, MiB) | / LKH | / optimum | "
          "before: cost (s, MiB) | before / LKH |")
    print("|---|---|---|---|---|---|---|---|---|")
    for name, path, nodes, optimum in instances(workdir):
        if args.only and name not in args.only:
            continue
        now = bench_scale.run_isolated(path, "ortools", args.seconds)
        before = {} if args.no_before else bench_scale.run_isolated(path, "ortools", args.seconds,
                                                                        env=ANCHORS[args.anchor])
        ref = bench_scale.run_isolated(path, "lkh", args.seconds) if lkh else {}
        print("| " + " | ".join([name, str(nodes), _num(optimum), _cell(ref), _cell(now, True), _ratio(now, ref),
                                 _ratio(now, {"cost": optimum}), _cell(before, True), _ratio(before, ref)]) + " |",
              flush=True)


def _num(x: float | None) -> str:
    return "–" if x is None else f"{x:.0f}"


def _cell(answer: dict, memory: bool = False) -> str:
    if not answer:
        return "–"
    if answer.get("cost") is None:
        return str(answer.get("status"))
    extra = f", {answer['peak_mib']:.0f}" if memory and answer.get("peak_mib") else ""
    return f"{answer['cost']:.0f} ({answer['wall_s']:.1f}{extra})"


def _ratio(answer: dict, ref: dict) -> str:
    if not answer or not ref or answer.get("cost") is None or ref.get("cost") is None:
        return "–"
    return f"{answer['cost'] / ref['cost']:.4f}"


if __name__ == "__main__":
    main()

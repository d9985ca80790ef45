"""Scale benchmark: 1,000–5,000 viewpoints, LKH-3 as the reference, peak memory per solve.

    python bench/bench_scale.py                   # the full table (about 25 minutes on 2 cores)
    python bench/bench_scale.py --only panel1000 --no-mip
    python bench/bench_scale.py --append bench/RESULTS.md
    python bench/bench_scale.py --parts 1000 --lkh-seconds 30 --ortools-anchor   # meshed CAD parts

Instances (written to --workdir, default a temporary folder):
- generated inspection problems (``routec generate SURFACE --nodes N --edges 2.5 N``, open routes,
  a planted route known to exist);
- 3-regular Hamiltonian-cycle graphs with a planted cycle (a random perfect matching added to a
  random cycle, written as TSPLIB ``.hcp``), and ../shared/data/hcp/alb1000.hcp when present;
- complete random EUC_2D instances (TSPLIB's kind), opt-in: ``--only rand1000 rand2000 rand2500 rand3000 rand5000``;
- ``--parts N``: every CAD part of examples/parts (and ../shared/data/meshes) meshed to about N
  viewpoints by ``routec mesh`` — a route where the mesher finds one, else a walk (``revisit
  allowed``: the search runs on the shortest-path closure) — with ``ortools`` over several seeds
  and, with ``--ortools-anchor``, the previous search in the same run (``ROUTEC_MATCHING_START=0``:
  every first cycle from Pósa, as before the 2-matching start).

Every solve is a separate ``routec solve FILE --backend B --time-limit S --json`` process, so the
figures are what a user gets (parse, lower, reductions, solve, verification) and its peak
resident memory is that process's own (``os.wait4``). The costs are the evaluator's.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
SHARED = HERE.parent.parent / "shared" / "data"


@dataclass(frozen=True)
class Case:
    name: str
    kind: str  # "generate" | "cubic" | "euclid" | "file" | "mesh" (path: a mesh file, meshed to `nodes` viewpoints)
    nodes: int
    edges: int = 0
    surface: str = "panel"
    path: str | None = None
    ortools_seconds: float = 60.0
    default: bool = True  # in the run without --only


CASES = (
    Case("panel500", "generate", 500, 1250, "panel", ortools_seconds=10.0, default=False),
    Case("panel1000", "generate", 1000, 2500, "panel", ortools_seconds=10.0),
    Case("blob1000", "generate", 1000, 2500, "blob", ortools_seconds=10.0),
    # More of the same kind (sparse 1,000-viewpoint problems), not in the default run: --only NAME…
    *(Case(f"{s}1000", "generate", 1000, 2500, s, ortools_seconds=10.0, default=False)
      for s in ("hemisphere", "band", "tube", "saddle")),
    Case("spot1000", "mesh", 1000, path=str(SHARED / "meshes" / "spot.obj"), ortools_seconds=10.0, default=False),
    Case("ico1000", "mesh", 1000, path=str(SHARED / "meshes" / "ico4.obj"), ortools_seconds=10.0, default=False),
    Case("panel2000", "generate", 2000, 5000, "panel"),
    Case("alb1000", "file", 1000, path=str(SHARED / "hcp" / "alb1000.hcp")),
    Case("cubic2000", "cubic", 2000),
    Case("cubic5000", "cubic", 5000),
    Case("panel5000", "generate", 5000, 12500, "panel"),
    # Complete instances (TSPLIB's kind: every pair an edge), opt-in; above 1,414 nodes mip:highs refuses.
    Case("rand1000", "euclid", 1000, ortools_seconds=10.0, default=False),
    Case("rand2000", "euclid", 2000, default=False),
    Case("rand2500", "euclid", 2500, default=False),
    Case("rand3000", "euclid", 3000, default=False),
    Case("rand5000", "euclid", 5000, default=False),
)


def euclid_tsp(name: str, n: int, seed: int) -> str:
    """``n`` cities uniform on a 100,000 square as TSPLIB EUC_2D text: a complete instance."""
    xy = np.random.default_rng(seed).integers(0, 100_000, (n, 2))
    body = "".join(f"{k + 1} {x} {y}\n" for k, (x, y) in enumerate(xy.tolist()))
    return f"NAME : {name}\nTYPE : TSP\nDIMENSION : {n}\nEDGE_WEIGHT_TYPE : EUC_2D\nNODE_COORD_SECTION\n{body}EOF\n"


def cubic_hcp(n: int, seed: int) -> str:
    """A random 3-regular graph with a planted Hamiltonian cycle, as TSPLIB HCP text."""
    rng = np.random.default_rng(seed)
    while True:
        cycle = rng.permutation(n)
        edges = {tuple(sorted((int(cycle[k]), int(cycle[(k + 1) % n])))) for k in range(n)}
        matching = rng.permutation(n).reshape(-1, 2)
        extra = {tuple(sorted((int(a), int(b)))) for a, b in matching}
        if len(extra) == n // 2 and not extra & edges:
            break
    lines = [f"NAME : cubic{n}", "COMMENT : 3-regular, planted Hamiltonian cycle (routec bench_scale)",
             "TYPE : HCP", f"DIMENSION : {n}", "EDGE_DATA_FORMAT : EDGE_LIST", "EDGE_DATA_SECTION"]
    lines += [f"{a + 1} {b + 1}" for a, b in sorted(edges | extra)]
    return "\n".join(lines + ["-1", "EOF"]) + "\n"


def materialise(case: Case, workdir: Path) -> Path | None:
    if case.kind == "file":
        return Path(case.path) if case.path and Path(case.path).exists() else None
    if case.kind == "euclid":
        out = workdir / f"{case.name}.tsp"
        if not out.exists():
            out.write_text(euclid_tsp(case.name, case.nodes, seed=case.nodes))
        return out
    if case.kind == "cubic":
        out = workdir / f"{case.name}.hcp"
        if not out.exists():
            out.write_text(cubic_hcp(case.nodes, seed=case.nodes))
        return out
    out = workdir / f"{case.name}.route"
    if case.kind == "mesh":
        if not (case.path and Path(case.path).exists()):
            return None
        if not out.exists():
            subprocess.run([sys.executable, "-m", "routec", "mesh", case.path, "-o", str(out),
                            "--target-nodes", str(case.nodes)], check=True)
        return out
    if not out.exists():
        subprocess.run([sys.executable, "-m", "routec", "generate", case.surface, "--nodes", str(case.nodes),
                        "--edges", str(case.edges), "-o", str(out)], check=True)
    return out


def solve(path: Path, backend: str, seconds: float, seed: int | None = None) -> dict:
    """One ``routec solve`` process: its JSON answer plus wall time and peak memory (MiB)."""
    cmd = [sys.executable, "-m", "routec", "solve", str(path), "--backend", backend,
           "--time-limit", str(seconds), "--json"] + ([] if seed is None else ["--seed", str(seed)])
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    out, err = proc.communicate()
    wall = time.perf_counter() - t0
    peak = _peak_of_last_child()
    try:
        answer = json.loads(out)
    except json.JSONDecodeError:  # no answer: a refusal (exit 3: a size or a missing package) or an error
        last = (err.strip().splitlines() or [""])[-1].removeprefix("routec: ")
        kind = "refused" if proc.returncode == 3 else "error"
        answer = {"status": f"{kind} (exit {proc.returncode}): {last}"}
    answer["wall_s"] = wall
    answer["peak_mib"] = peak
    answer["cpu_s"] = _cpu_of_children()
    return answer


def _peak_of_last_child() -> float:
    """Peak RSS (MiB) of this process's children: ``run_isolated`` makes the solve the only one."""
    import resource

    return resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0


def _cpu_of_children() -> float:
    """CPU seconds (user + system) of this process's children: on a loaded machine the honest
    measure of the work a solve did, next to its wall time."""
    import resource

    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


#: The anchor of ``--mip-anchor``: mip:highs with routec's branch and cut off, i.e. HiGHS' MIP in
#: rounds — the path every tour took before the tree (backends/mip/solvers.py).
ROUNDS_ENV = {"ROUTEC_MIP_TREE_NODES": "0"}


def run_isolated(path: Path, backend: str, seconds: float, env: dict | None = None,
                 seed: int | None = None) -> dict:
    """``solve`` inside a fresh helper process, so that its peak memory is its own."""
    code = (f"import json,sys; sys.path.insert(0, {str(HERE)!r}); import bench_scale as b; "
            f"print(json.dumps(b.solve(__import__('pathlib').Path({str(path)!r}), {backend!r}, {seconds!r}, "
            f"{seed!r})))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False,
                         env={**os.environ, **(env or {})})
    try:
        return json.loads(out.stdout.strip().splitlines()[-1])
    except (json.JSONDecodeError, IndexError):
        return {"status": f"error: {out.stderr.strip()[-200:]}", "wall_s": None, "peak_mib": None}


def fmt(x, digits=2) -> str:
    if x is None:
        return "–"
    if isinstance(x, float):
        return f"{x:.{digits}f}"
    return str(x)


def row(case: Case, path: Path, args) -> dict:
    from routec.compiler.lower import lower
    from routec.dsl import load

    inst = lower(load(path))
    edges = inst.num_arcs // 2 if inst.symmetric else inst.num_arcs
    out = {"instance": case.name, "nodes": inst.n, "edges": edges}
    if not args.no_lkh:
        out["lkh"] = run_isolated(path, "lkh", args.lkh_seconds)
    out["ortools"] = run_isolated(path, "ortools", case.ortools_seconds)
    if not args.no_mip:
        out["mip"] = run_isolated(path, "mip:highs", args.mip_seconds)
        if args.mip_anchor:
            out["rounds"] = run_isolated(path, "mip:highs", args.mip_seconds, ROUNDS_ENV)
    return out


def table(rows: list[dict]) -> str:
    head = ("| instance | nodes | edges | LKH cost | LKH s | ortools cost | ortools s (limit) | ortools / LKH "
            "| mip:highs status | gap | mip s wall (cpu) | peak MiB ortools / mip |")
    lines = [head, "|" + "---|" * 12]
    for r in rows:
        lk, ot, mp = r.get("lkh", {}), r["ortools"], r.get("mip", {})
        ratio = (ot["cost"] / lk["cost"]) if ot.get("cost") and lk.get("cost") else None
        limit = r.get("ortools_limit")
        lines.append(
            f"| {r['instance']} | {r['nodes']} | {r['edges']} | {fmt(lk.get('cost'))} | {fmt(lk.get('wall_s'), 1)} "
            f"| {fmt(ot.get('cost'))} | {fmt(ot.get('wall_s'), 1)} ({fmt(limit, 0)}) | {fmt(ratio, 4)} "
            f"| {mp.get('status', '–')} | {fmt(mp.get('gap'), 5)} | {fmt(mp.get('wall_s'), 1)} ({fmt(mp.get('cpu_s'), 1)}) "
            f"| {fmt(ot.get('peak_mib'), 0)} / {fmt(mp.get('peak_mib'), 0)} |")
        if "rounds" in r:
            rd = r["rounds"]
            lines[-1] += (f" {rd.get('status', '–')} {fmt(rd.get('cost'), 5)}, gap {fmt(rd.get('gap'), 5)}, "
                          f"{fmt(rd.get('wall_s'), 1)} s |")
    if any("rounds" in r for r in rows):
        lines[0] += " mip:highs rounds (anchor): status, cost, gap, s |"
        lines[1] += "---|"
    return "\n".join(lines)


def machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    return f"{os.cpu_count()} cores, {cpu}, Python {platform.python_version()}, load average {load:.1f} at start"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--only", nargs="*", default=None, help="instance names to run (default: all)")
    p.add_argument("--workdir", default=None, help="where generated instances go (default: a temporary folder)")
    p.add_argument("--lkh-seconds", type=float, default=120.0)
    p.add_argument("--mip-seconds", type=float, default=60.0)
    p.add_argument("--no-lkh", action="store_true")
    p.add_argument("--no-mip", action="store_true")
    p.add_argument("--append", metavar="RESULTS.md", default=None, help="append the table as a section")
    p.add_argument("--mip-anchor", action="store_true",
                   help="also run mip:highs with the branch and cut off (HiGHS' MIP rounds), in the same run")
    p.add_argument("--parts", nargs="*", type=int, default=None, metavar="N",
                   help="instead: every CAD part meshed to about N viewpoints (routes and walks)")
    p.add_argument("--ortools-seconds", type=float, default=10.0, help="ortools limit of --parts")
    p.add_argument("--seeds", nargs="*", type=int, default=[0, 1], help="ortools seeds of --parts")
    p.add_argument("--ortools-anchor", action="store_true",
                   help="--parts: also run ortools as before the 2-matching start (ROUTEC_MATCHING_START=0), in the same run")
    p.add_argument("--anchor-env", default=None, metavar="VAR=VALUE",
                   help="--ortools-anchor: the anchor's environment instead (e.g. ROUTEC_ALPHA=0: cheapest-edge candidates)")
    p.add_argument("--tsplib", action="store_true",
                   help="instead: mip:highs on every ../shared/data/tsplib instance (TSP and ATSP) up to 200 nodes")
    args = p.parse_args(argv)
    if args.tsplib:
        return tsplib_table(args, argv)
    if args.parts:
        return parts_table(args, argv)
    workdir = Path(args.workdir or tempfile.mkdtemp(prefix="routec-scale-"))
    workdir.mkdir(parents=True, exist_ok=True)
    started = machine()
    rows = []
    for case in CASES:
        if (args.only and case.name not in args.only) or (not args.only and not case.default):
            continue
        path = materialise(case, workdir)
        if path is None:
            print(f"skip {case.name}: {case.path} is absent", file=sys.stderr)
            continue
        r = row(case, path, args)
        r["ortools_limit"] = case.ortools_seconds
        rows.append(r)
        print(table(rows[-1:]).splitlines()[-1], flush=True)
    text = table(rows)
    print(text)
    if args.append:
        cmd = "python bench/bench_scale.py " + " ".join(argv if argv is not None else sys.argv[1:])
        section = (f"\n## Scale: 1,000–5,000 viewpoints (bench/bench_scale.py)\n\n`{cmd.strip()}` — {started}; "
                   f"LKH-3 (elkai) limit {args.lkh_seconds:g} s, mip:highs limit {args.mip_seconds:g} s, "
                   "each solve a separate `routec solve --json` process (peak = its max RSS).\n\n" + text + "\n")
        with open(args.append, "a", encoding="utf-8") as f:
            f.write(section)
    return 0


#: The anchor of ``--ortools-anchor``: the large search before the 2-matching start (the figures of
#: "Chained Lin–Kernighan on dense graphs" in RESULTS.md took ``ROUTEC_CHAINED_LK=0``, the one before).
ANCHOR_ENV = {"ROUTEC_MATCHING_START": "0"}


def part_files() -> list[Path]:
    parts = sorted((HERE.parent / "examples" / "parts").glob("*.stl"))
    return parts + sorted((SHARED / "meshes").glob("*.obj"))


def seeded_costs(path: Path, args, reference: float | None, env: dict | None = None) -> tuple[str, float | None]:
    """``ortools`` on ``path`` once per seed: the costs as text, and the worst over ``reference``."""
    got = [run_isolated(path, "ortools", args.ortools_seconds, env, seed=s).get("cost") for s in args.seeds]
    ratio = max(got) / reference if None not in got and reference else None
    return " / ".join(fmt(c, 3) for c in got), ratio


def parts_table(args, argv) -> int:
    """Every CAD part meshed to about N viewpoints: LKH-3, then ``ortools`` over the seeds (and the
    anchor), each a ``routec solve`` process; the ratio is the worst seed's cost over LKH-3's."""
    from routec.dsl import load

    workdir = Path(args.workdir or tempfile.mkdtemp(prefix="routec-parts-"))
    workdir.mkdir(parents=True, exist_ok=True)
    started = machine()
    head = "| part | viewpoints | kind | LKH-3 cost | ortools cost, seeds " + " / ".join(map(str, args.seeds)) + \
        " | ortools / LKH-3 (worst seed) |"
    lines = [head, "|---|---|---|---|---|---|"]
    anchor_env = dict([args.anchor_env.split("=", 1)]) if args.anchor_env else ANCHOR_ENV
    if args.ortools_anchor:
        what = args.anchor_env or "Pósa start"
        lines = [head + f" {what} (anchor): cost | anchor / LKH-3 (worst) |", lines[1] + "---|---|"]
    worst: list[float] = []
    skipped: list[str] = []
    for target in args.parts:
        for part in part_files():
            out = workdir / f"{part.stem}{target}.route"
            if not out.exists():
                meshed = subprocess.run([sys.executable, "-m", "routec", "mesh", str(part), "-o", str(out),
                                         "--target-nodes", str(target)], check=False, capture_output=True, text=True)
                if meshed.returncode != 0:  # e.g. a coarse mesh has no patch size giving N viewpoints
                    why = (meshed.stderr.strip().splitlines() or ["?"])[-1].removeprefix("routec: error: ")
                    print(f"skip {part.name}: {why}", file=sys.stderr, flush=True)
                    skipped.append(f"{part.name} ({why})")
                    continue
            problem = load(out)
            kind, nodes = ("walk" if problem.revisit else "route"), len(problem.nodes)
            lkh = {} if args.no_lkh else run_isolated(out, "lkh", args.lkh_seconds)
            now, ratio = seeded_costs(out, args, lkh.get("cost"))
            if ratio is not None:
                worst.append(ratio)
            lines.append(f"| {part.name} | {nodes} | {kind} | {fmt(lkh.get('cost'), 3)} | {now} | {fmt(ratio, 4)} |")
            if args.ortools_anchor:
                before, before_ratio = seeded_costs(out, args, lkh.get("cost"), anchor_env)
                lines[-1] += f" {before} | {fmt(before_ratio, 4)} |"
            print(lines[-1], flush=True)
    summary = (f"worst ortools / LKH-3 over {len(worst)} parts: {max(worst):.4f}" if worst else "no LKH-3 reference")
    if skipped:
        summary += "; not meshed: " + "; ".join(skipped)
    text = "\n".join(lines) + "\n\n" + summary
    print(text)
    if args.append:
        cmd = "python bench/bench_scale.py " + " ".join(argv if argv is not None else sys.argv[1:])
        with open(args.append, "a", encoding="utf-8") as f:
            f.write(f"\n## Scale: meshed CAD parts (bench/bench_scale.py --parts)\n\n`{cmd.strip()}` — {started}; "
                    f"LKH-3 limit {args.lkh_seconds:g} s, ortools {args.ortools_seconds:g} s a seed; every solve "
                    f"a `routec solve` process, costs from the evaluator.\n\n{text}\n")
    return 0


def tsplib_instances() -> list[Path]:
    """Every TSPLIB instance of ../shared/data/tsplib, symmetric (.tsp) and asymmetric (.atsp)."""
    folder = SHARED / "tsplib"
    return sorted([*folder.glob("*.tsp"), *folder.glob("*.atsp")], key=lambda p: p.stem.lower())


def published_optima() -> dict[str, float]:
    path = SHARED / "tsplib" / "optima.csv"
    if not path.exists():
        return {}
    with open(path, newline="") as fh:
        return {r["name"]: float(r["optimum"]) for r in csv.DictReader(fh) if r.get("optimum")}


def tsplib_table(args, argv) -> int:
    """mip:highs on every TSPLIB instance (TSP and ATSP) of up to 200 nodes: status, time, gap, and
    whether the evaluator's cost is TSPLIB's published optimum."""
    from routec.dsl import load

    started = machine()
    optima = published_optima()
    lines = ["| instance | type | nodes | mip:highs status | cost | published | s wall (cpu) | gap |",
             "|---|---|---|---|---|---|---|---|"]
    if args.mip_anchor:
        lines = [lines[0] + " rounds status | rounds s wall (cpu) | rounds / tree |", lines[1] + "---|---|---|"]
    slow, wrong, over10 = [], [], []
    for path in tsplib_instances():
        n = len(load(path).nodes)
        if n > 200 or (args.only and path.stem not in args.only):
            continue
        r = run_isolated(path, "mip:highs", args.mip_seconds)
        optimum = optima.get(path.stem)
        cost = r.get("cost")
        if r.get("status") != "optimal":
            slow.append(path.stem)
        elif optimum is not None and (cost is None or abs(cost - optimum) > 1e-6 * max(1.0, optimum)):
            wrong.append(path.stem)
        if (r.get("wall_s") or 0) > 10:
            over10.append(f"{path.stem} {r['wall_s']:.1f} s")
        published = "–" if optimum is None else (f"{optimum:g} = opt" if path.stem not in wrong else f"{optimum:g} ≠")
        kind = "ATSP" if path.suffix == ".atsp" else "TSP"
        lines.append(f"| {path.stem} | {kind} | {n} | {r.get('status')} | {fmt(cost)} | {published} "
                     f"| {fmt(r.get('wall_s'), 1)} ({fmt(r.get('cpu_s'), 1)}) | {fmt(r.get('gap'), 5)} |")
        if args.mip_anchor:
            a = run_isolated(path, "mip:highs", args.mip_seconds, ROUNDS_ENV)
            ratio = a["wall_s"] / r["wall_s"] if a.get("wall_s") and r.get("wall_s") else None
            lines[-1] += f" {a.get('status')} | {fmt(a.get('wall_s'), 1)} ({fmt(a.get('cpu_s'), 1)}) | {fmt(ratio, 2)} |"
        print(lines[-1], flush=True)
    count = len(lines) - 2
    summary = (f"{count - len(slow)} of {count} proven within {args.mip_seconds:g} s"
               + (f"; not proven: {', '.join(slow)}" if slow else "")
               + (f"; proven but not at the published optimum: {', '.join(wrong)}" if wrong else "")
               + (f"; over 10 s: {', '.join(over10)}" if over10 else "; all within 10 s"))
    text = "\n".join(lines) + "\n\n" + summary
    print(text)
    if args.append:
        cmd = "python bench/bench_scale.py " + " ".join(argv if argv is not None else sys.argv[1:])
        with open(args.append, "a", encoding="utf-8") as f:
            f.write(f"\n## Scale: mip:highs on TSPLIB up to 200 nodes (bench/bench_scale.py --tsplib)\n\n"
                    f"`{cmd.strip()}` — {started}; wall time of each `routec solve` process.\n\n{text}\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())

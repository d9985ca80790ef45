"""The walk MIP's LP bound: connectivity cuts alone, then with comb cuts (backends/mip/walk_combs.py).

    python bench/bench_walk_lp.py FILE.route ... [--reference COST ...]

For each file (read with revisits allowed): the LP relaxation of the sparse walk model cut by
connectivity until no cut is found, then by combs until they tail off — the bound, LPs, rows
and seconds of each stage, the LP's fractional columns, and, given a reference cost per file
(e.g. LKH-3's walk), each bound's gap to it. These are the LP rounds `mip:highs` runs before its
integer rounds (walk.py ``cut_lp``), with no first walk and no time limit.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

import routec


def measure(path: str, reference: float | None) -> dict:
    from routec.backends.mip.solvers import highs_model
    from routec.backends.mip.walk import build_walk, cut_lp

    inst = routec.lower(replace(routec.load(path), revisit=True))
    model = build_walk(inst)
    h = highs_model(model.form)
    row = {"file": Path(path).stem, "nodes": inst.n, "edges": inst.num_arcs // 2}
    for stage, combs in (("connectivity", False), ("combs", True)):
        t0 = time.perf_counter()
        done = cut_lp(h, model, None, lambda: False, combs=combs)
        x = np.asarray(h.getSolution().col_value)
        row[stage] = {"bound": done.bound, "lps": done.lps, "rows": done.cuts + done.combs,
                      "seconds": time.perf_counter() - t0,
                      "fractional": int((np.abs(x - np.rint(x)) > 1e-6).sum())}
        if reference:
            row[stage]["gap"] = (reference - done.bound) / reference
    return row


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("files", nargs="+")
    ap.add_argument("--reference", nargs="*", type=float, default=[], help="a reference cost per file, in order")
    args = ap.parse_args()
    refs = args.reference + [None] * (len(args.files) - len(args.reference))
    print("| walk | nodes | edges | connectivity: bound, LPs, rows, s | + combs: bound, LPs, rows, s "
          "| fractional columns | gap to reference: connectivity → combs |")
    print("|---|---|---|---|---|---|---|")
    for path, ref in zip(args.files, refs):
        r = measure(path, ref)
        c, k = r["connectivity"], r["combs"]
        gaps = f"{100 * c['gap']:.3f} % → {100 * k['gap']:.3f} %" if ref else "–"
        print(f"| {r['file']} | {r['nodes']} | {r['edges']} | {c['bound']:.4f}, {c['lps']}, {c['rows']}, "
              f"{c['seconds']:.2f} | {k['bound']:.4f}, {k['lps']}, {k['rows']}, {k['seconds']:.2f} "
              f"| {c['fractional']} → {k['fractional']} | {gaps} |", flush=True)


if __name__ == "__main__":
    main()

"""A HiGHS LP over the columns still free: the branch-and-cut's working model.

Why: on complete TSPLIB graphs the root's reduced costs fix 90–96 % of the columns at 0 once the
incumbent is near the optimum (kroA200: 19,086 of 19,900), yet a model that keeps them pays for
them in every simplex run (30 ms a probe there). The core LP holds only the columns not fixed
at 0, and is rebuilt when fixings have shrunk it enough to pay for a cold start. Rows are kept
here in formulation columns (one form for the pool, the tree and the rebuild) and translated to
core columns when they enter the LP; entries of columns fixed at 0 drop out, which leaves every
row valid for every route still wanted.
"""

from __future__ import annotations

import numpy as np

from .model import Formulation

Row = tuple[np.ndarray, np.ndarray, float, float]  # formulation columns, values, lower, upper
#: A row is slack (may leave the LP) when its activity is this far inside its bounds …
SLACK = 1e-6
#: … and a pooled row comes back when a point violates it by more than this.
VIOLATION = 1e-6


class CoreLP:
    """The LP of ``f``'s degree rows and cut rows over the columns with upper bound > 0."""

    def __init__(self, f: Formulation, lower: np.ndarray, upper: np.ndarray, rows: list[Row], pool: list[Row],
                 seed: int | None = None):
        self.f = f
        self.seed = seed
        self.lower, self.upper = lower, upper  # global bounds, formulation columns (shared, updated by the tree)
        self.active: list[Row] = list(rows)
        self.pool: dict[tuple[int, ...], Row] = {tuple(np.asarray(r[0]).tolist()): r for r in pool}
        self.build()

    # ------------------------------------------------------------------------------- building
    def build(self) -> None:
        """A fresh HiGHS LP over the columns not fixed at 0 (a cold start)."""
        import highspy

        from .solvers import _stop_on_request

        f = self.f
        self.cols = np.flatnonzero(self.upper > 0)
        self.pos = np.full(f.num_cols, -1, np.int64)
        self.pos[self.cols] = np.arange(len(self.cols))
        h = self._new()
        h.setOptionValue("solve_relaxation", True)
        _stop_on_request(h)
        h.addVars(len(self.cols), self.lower[self.cols], self.upper[self.cols])
        h.changeColsCost(len(self.cols), np.arange(len(self.cols), dtype=np.int32),
                         np.asarray(f.col_cost, float)[self.cols])
        base = [(np.asarray(f.row_index[f.row_start[k]:f.row_start[k + 1]], np.int64),
                 np.asarray(f.row_value[f.row_start[k]:f.row_start[k + 1]], float),
                 f.row_lower[k], f.row_upper[k]) for k in range(f.num_rows)]
        self.h = h
        self.base = 0
        self._add_to_lp(base)
        self.base = f.num_rows
        self._add_to_lp(self.active)
        self.activity: np.ndarray | None = None
        self.highspy = highspy

    def _new(self):
        from .solvers import new_highs

        h = new_highs()
        if self.seed is not None:
            h.setOptionValue("random_seed", int(self.seed))
        return h

    def size(self) -> int:
        return len(self.cols)

    def _translate(self, row: Row) -> Row:
        idx, val, lo, hi = row
        p = self.pos[np.asarray(idx, np.int64)]
        on = p >= 0
        return p[on], np.asarray(val, float)[on], float(lo), float(hi)

    def _add_to_lp(self, rows: list[Row]) -> None:
        if not rows:
            return
        core = [self._translate(r) for r in rows]
        starts = np.cumsum([0] + [len(r[0]) for r in core[:-1]]).astype(np.int32)
        index = np.concatenate([r[0] for r in core]).astype(np.int32)
        value = np.concatenate([r[1] for r in core])
        self.h.addRows(len(core), np.array([r[2] for r in core]), np.array([r[3] for r in core]),
                       len(index), starts, index, value)

    # ----------------------------------------------------------------------------------- rows
    def add(self, rows: list[Row]) -> int:
        """Add cut rows (formulation columns); entries of columns fixed at 0 globally drop out."""
        if not rows:
            return 0
        kept = []
        for idx, val, lo, hi in rows:
            idx = np.asarray(idx, np.int64)
            on = self.upper[idx] > 0
            kept.append((idx[on], np.asarray(val, float)[on], float(lo), float(hi)))
        self._add_to_lp(kept)
        self.active.extend(kept)
        for r in kept:
            self.pool.pop(tuple(r[0].tolist()), None)
        return len(kept)

    def note_lp(self) -> None:
        self.activity = np.asarray(self.h.getSolution().row_value)[self.base:].copy()

    def drop_slack(self) -> int:
        """Move the cut rows slack at the last noted LP optimum to the pool; the count moved."""
        if not self.active or self.activity is None:
            return 0
        seen = min(len(self.activity), len(self.active))
        activity = np.concatenate([self.activity[:seen], np.full(len(self.active) - seen, np.nan)])
        self.activity = None
        lo = np.array([r[2] for r in self.active])
        hi = np.array([r[3] for r in self.active])
        with np.errstate(invalid="ignore"):
            slack = np.minimum(activity - lo, hi - activity) > SLACK
        gone = np.flatnonzero(slack)
        if len(gone) == 0:
            return 0
        self.h.deleteRows(len(gone), (gone + self.base).astype(np.int32))
        for k in gone.tolist():
            r = self.active[k]
            self.pool[tuple(r[0].tolist())] = r
        self.active = [r for k, r in enumerate(self.active) if not slack[k]]
        return len(gone)

    def violated_in_pool(self, x: np.ndarray) -> list[Row]:
        """The pooled rows that ``x`` (formulation columns) violates."""
        out = []
        for r in self.pool.values():
            idx, val, lo, hi = r
            a = float(np.dot(val, x[idx]))
            if a < lo - VIOLATION or a > hi + VIOLATION:
                out.append(r)
        return out

    def run_as_mip(self, until: float, on_point) -> None:
        """HiGHS' MIP on a copy of this LP (every column integer) until ``until``; ``on_point(x)``
        gets each integer point it finds, in formulation columns. The LP itself is untouched."""
        import time

        from .solvers import _stop_on_request

        lp = self.h.getLp()
        lp.integrality_ = [self.highspy.HighsVarType.kInteger] * lp.num_col_
        m = self._new()
        m.passModel(lp)
        m.setOptionValue("time_limit", max(0.0, until - time.perf_counter()))
        _stop_on_request(m)

        def seen(e) -> None:
            full = np.zeros(self.f.num_cols)
            full[self.cols] = np.asarray(e.data_out.mip_solution)
            on_point(full)

        m.cbMipImprovingSolution += seen
        m.run()

    # -------------------------------------------------------------------------------- columns
    def set_bounds(self, cols: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> None:
        """Bounds of formulation columns; those outside the core are fixed at 0 and stay out."""
        p = self.pos[np.asarray(cols, np.int64)]
        on = p >= 0
        if on.any():
            self.h.changeColsBounds(int(on.sum()), p[on].astype(np.int32), np.asarray(lo, float)[on],
                                    np.asarray(hi, float)[on])

    def x(self) -> np.ndarray:
        """The LP point in formulation columns (0 outside the core)."""
        full = np.zeros(self.f.num_cols)
        full[self.cols] = np.asarray(self.h.getSolution().col_value)
        return full

    def reduced_costs(self) -> np.ndarray:
        """Reduced costs in formulation columns (+inf outside the core: they never enter)."""
        full = np.full(self.f.num_cols, np.inf)
        full[self.cols] = np.asarray(self.h.getSolution().col_dual)
        return full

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

import time

import numpy as np

from .cutpool import CutRows, Row, add_rows
from .model import Formulation


class CoreLP:
    """The LP of ``f``'s degree rows and cut rows over the columns with upper bound > 0 (no cut
    rows at first; they carry over a rebuild)."""

    def __init__(self, f: Formulation, lower: np.ndarray, upper: np.ndarray, seed: int | None = None):
        self.f = f
        self.seed = seed
        self.lower, self.upper = lower, upper  # global bounds, formulation columns (shared, updated by the tree)
        self.rows: CutRows | None = None
        self.build()

    # ------------------------------------------------------------------------------- building
    def build(self) -> None:
        """A fresh HiGHS LP over the columns not fixed at 0 (a cold start); the cut rows carry over."""
        from ..highs import stop_on_request

        f = self.f
        active, pool = ([], {}) if self.rows is None else (self.rows.active, self.rows.pool)
        self.cols = np.flatnonzero(self.upper > 0)
        self.pos = np.full(f.num_cols, -1, np.int64)
        self.pos[self.cols] = np.arange(len(self.cols))
        h = self._new()
        h.setOptionValue("solve_relaxation", True)
        stop_on_request(h)
        h.addVars(len(self.cols), self.lower[self.cols], self.upper[self.cols])
        h.changeColsCost(len(self.cols), np.arange(len(self.cols), dtype=np.int32),
                         np.asarray(f.col_cost, float)[self.cols])
        degree = [(np.asarray(f.row_index[f.row_start[k]:f.row_start[k + 1]], np.int64),
                   np.asarray(f.row_value[f.row_start[k]:f.row_start[k + 1]], float),
                   f.row_lower[k], f.row_upper[k]) for k in range(f.num_rows)]
        add_rows(h, [self._translate(r) for r in degree])
        self.h = h
        self.rows = CutRows(h, f.num_rows, upper=lambda: self.upper, to_model=self._translate)
        self.rows.add(list(active))
        self.rows.pool.update(pool)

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

    # ----------------------------------------------------------------------------------- rows
    def add(self, rows: list[Row]) -> int:
        """Add cut rows (formulation columns); entries of columns fixed at 0 globally drop out."""
        return self.rows.add(rows)

    def note_lp(self) -> None:
        self.rows.note_lp()

    def drop_slack(self) -> int:
        return self.rows.drop_slack()

    def violated_in_pool(self, x: np.ndarray) -> list[Row]:
        return self.rows.violated_in_pool(x)

    def run_as_mip(self, until: float, on_point) -> None:
        """HiGHS' MIP on a copy of this LP (every column integer) until ``until``; ``on_point(x)``
        gets each integer point it finds, in formulation columns. The LP itself is untouched."""
        import highspy

        from ..highs import PollDeadline, stop_on_request

        lp = self.h.getLp()
        lp.integrality_ = [highspy.HighsVarType.kInteger] * lp.num_col_
        m = self._new()
        m.passModel(lp)
        m.setOptionValue("time_limit", max(0.0, until - time.perf_counter()))
        PollDeadline(m, until)
        stop_on_request(m)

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

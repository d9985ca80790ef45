"""The cut rows of a HiGHS model beyond the formulation's own, and a pool of the dropped ones.

Why: each HiGHS MIP round restarts from scratch with every row in the model, and on 1,000-node
panels the root loop leaves ~1,500 cut rows, most of them slack at the LP optimum; HiGHS' own
root processing then takes 20 s where it takes 8 s with only the binding rows — for the same LP
bound, since slack rows do not hold it up. So the slack rows leave the model before each round
and wait in the pool; a pooled cut that a later LP point or integer point violates comes back
before any new separation. Every row is a valid inequality for every route (DFJ and blossoms),
so which of them are in the model only changes the speed, never the optimum: a round's bound is
a relaxation's bound either way, and its optimum is proven once it is a tour. Rows that cut off
an integer point of a round stay for good: dropped, they let the next round find it again.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

#: A row is slack (may leave the model) when its activity is this far inside its bounds.
SLACK = 1e-6
#: A pooled cut comes back when a point violates it by more than this.
VIOLATION = 1e-6

Row = tuple[np.ndarray, np.ndarray, float, float]  # (column index, value, lower, upper)


class CutRows:
    """Rows ``base`` … of a highspy model, in the order added, and the pool of dropped ones.

    Rows are kept in the columns of the formulation. A model over a subset of them (the branch
    and cut's core LP, core.py) passes ``upper`` (the bounds that decide which entries drop: the
    global ones, not a tree node's) and ``to_model`` (formulation row → model row).
    """

    def __init__(self, h, base: int, upper: Callable[[], np.ndarray] | None = None,
                 to_model: Callable[[Row], Row] | None = None):
        self.h = h
        self.base = base
        self.upper = upper
        self.to_model = to_model
        self.active: list[Row] = []
        self.sticky: list[bool] = []  # never dropped: it cut off an integer point
        self.pool: dict[tuple[int, ...], Row] = {}
        self.activity: np.ndarray | None = None  # row values at the last LP optimum noted

    def add(self, rows: list[Row], sticky: bool = False) -> int:
        """Add rows in one call; entries of columns fixed at 0 are dropped (they stay fixed)."""
        if not rows:
            return 0
        upper = np.asarray(self.h.getLp().col_upper_ if self.upper is None else self.upper())
        kept = []
        for idx, val, lo, hi in rows:
            idx = np.asarray(idx, np.int64)
            on = upper[idx] > 0
            kept.append((idx[on], np.asarray(val, float)[on], float(lo), float(hi)))
        add_rows(self.h, kept if self.to_model is None else [self.to_model(r) for r in kept])
        self.active.extend(kept)
        self.sticky.extend([sticky] * len(kept))
        for r in kept:
            self.pool.pop(tuple(r[0].tolist()), None)
        return len(kept)

    def note_lp(self) -> None:
        """Remember the row values of the LP optimum just found (rows added later are not slack)."""
        self.activity = np.asarray(self.h.getSolution().row_value)[self.base :].copy()

    def drop_slack(self) -> int:
        """Move the rows slack at the last noted LP optimum to the pool; the count moved."""
        if not self.active or self.activity is None:
            return 0
        seen = min(len(self.activity), len(self.active))  # rows added after that LP stay
        activity = np.concatenate([self.activity[:seen], np.full(len(self.active) - seen, np.nan)])
        self.activity = None
        lo = np.array([r[2] for r in self.active])
        hi = np.array([r[3] for r in self.active])
        with np.errstate(invalid="ignore"):
            slack = (np.minimum(activity - lo, hi - activity) > SLACK) & ~np.asarray(self.sticky, bool)
        gone = np.flatnonzero(slack)
        if len(gone) == 0:
            return 0
        self.h.deleteRows(len(gone), (gone + self.base).astype(np.int32))
        for k in gone.tolist():
            r = self.active[k]
            self.pool[tuple(r[0].tolist())] = r
        self.active = [r for k, r in enumerate(self.active) if not slack[k]]
        self.sticky = [v for k, v in enumerate(self.sticky) if not slack[k]]
        return len(gone)

    def violated_in_pool(self, x: np.ndarray) -> list[Row]:
        """The pooled cuts that the point ``x`` (formulation columns) violates."""
        return [r for r in self.pool.values() if violation(r, x) > VIOLATION]


def violation(row: Row, x: np.ndarray) -> float:
    """How far the point ``x`` lies outside the row's bounds (≤ 0 when it satisfies the row)."""
    idx, val, lo, hi = row
    a = float(np.dot(val, x[idx]))
    return max(lo - a, a - hi)


def add_rows(h, rows: list[Row]) -> None:
    """Add (index, value, lower, upper) rows to a highspy model in one call."""
    if not rows:
        return
    starts = np.cumsum([0] + [len(r[0]) for r in rows[:-1]]).astype(np.int32)
    index = np.concatenate([r[0] for r in rows]).astype(np.int32)
    value = np.concatenate([r[1] for r in rows])
    h.addRows(len(rows), np.array([r[2] for r in rows]), np.array([r[3] for r in rows]), len(index), starts,
              index, value)

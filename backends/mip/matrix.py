"""A MIP as plain lists: columns, CSR rows and names, in the shape ``solvers.highs_model`` reads.

Why one class: the route formulation (model.py) and the makespan model (makespan.py) are both
written row by row and read by the same HiGHS, Gurobi and Pyomo loaders; one store keeps them
from drifting apart. Its fields are keyword-only, so each model's own fields come first.
"""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(kw_only=True)
class MatrixModel:
    """min col_cost·x subject to row_lower ≤ A x ≤ row_upper (CSR rows), column bounds, integrality."""

    col_cost: list[float] = field(default_factory=list)
    col_lower: list[float] = field(default_factory=list)
    col_upper: list[float] = field(default_factory=list)
    col_integer: list[bool] = field(default_factory=list)
    col_names: list[str] = field(default_factory=list)
    row_start: list[int] = field(default_factory=lambda: [0])
    row_index: list[int] = field(default_factory=list)
    row_value: list[float] = field(default_factory=list)
    row_lower: list[float] = field(default_factory=list)
    row_upper: list[float] = field(default_factory=list)
    row_names: list[str] = field(default_factory=list)

    @property
    def num_cols(self) -> int:
        return len(self.col_cost)

    @property
    def num_rows(self) -> int:
        return len(self.row_lower)

    def add_col(self, name: str, cost: float, lo: float, hi: float, integer: bool) -> int:
        self.col_names.append(name)
        self.col_cost.append(float(cost))
        self.col_lower.append(float(lo))
        self.col_upper.append(float(hi))
        self.col_integer.append(integer)
        return len(self.col_cost) - 1

    def add_row(self, name: str, index, value, lo: float, hi: float) -> None:
        self.row_index.extend(int(k) for k in index)
        self.row_value.extend(float(v) for v in value)
        self.row_start.append(len(self.row_index))
        self.row_lower.append(float(lo))
        self.row_upper.append(float(hi))
        self.row_names.append(name)

    def add_cols(self, names: list[str], cost: list[float], lo: list[float], hi: list[float],
                 integer: list[bool]) -> int:
        """``add_col`` for many columns at once (lists of one length); the first new column's index."""
        first = self.num_cols
        self.col_names.extend(names)
        self.col_cost.extend(cost)
        self.col_lower.extend(lo)
        self.col_upper.extend(hi)
        self.col_integer.extend(integer)
        return first

    def add_rows(self, names: list[str], lengths: list[int], index: list[int], value: list[float],
                 lo: list[float], hi: list[float]) -> None:
        """``add_row`` for many rows at once: row r holds the next ``lengths[r]`` entries of index/value."""
        end = self.row_start[-1]
        for k in lengths:
            end += k
            self.row_start.append(end)
        self.row_index.extend(index)
        self.row_value.extend(value)
        self.row_lower.extend(lo)
        self.row_upper.extend(hi)
        self.row_names.extend(names)

    def sizes(self) -> dict[str, int]:
        binaries = sum(1 for i, lo, hi in zip(self.col_integer, self.col_lower, self.col_upper)
                       if i and lo >= 0 and hi <= 1)
        return {"variables": self.num_cols, "binary_variables": binaries, "constraints": self.num_rows,
                "nonzeros": len(self.row_index)}

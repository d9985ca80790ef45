"""A reduction rewrites an instance into a simpler one and maps answers of that one back (CVXPY-style).

``apply(instance) -> (reduced, state)``; ``invert(plan, state) -> plan`` of the original instance.
The contract every reduction is tested against (tests/test_reductions.py): every feasible faithful
plan of the reduced instance (``keeps_cost``; all of them for most reductions) inverts to a
feasible plan of the original costing ``cost_offset`` less (0 for most), every best reduced plan
is faithful, and the optima agree.

The chain (chain.py) plans symbolically on feature sets — ``accepts`` and ``features_after`` — so
that choosing reductions never builds an instance; ``refusal`` then checks the concrete instance
(sizes, combinations the symbolic view cannot see).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any, ClassVar

from ..instance import Feature, Instance
from ..plan import Plan


class Reduction(ABC):
    #: A short name for messages and ``routec show``.
    name: ClassVar[str]
    #: The features a reduced instance no longer has.
    removes: ClassVar[frozenset[Feature]]
    #: The features a reduced instance may gain (e.g. CLOSED, DIRECTED).
    adds: ClassVar[frozenset[Feature]] = frozenset()
    #: Features this reduction is not exact for (it is then never chosen).
    excludes: ClassVar[frozenset[Feature]] = frozenset()

    def accepts(self, features: frozenset[Feature]) -> bool:
        """Whether this reduction applies to (and is exact for) instances with ``features``."""
        return bool(features & self.removes) and not (features & self.excludes)

    def features_after(self, features: frozenset[Feature]) -> frozenset[Feature]:
        return (features - self.removes) | self.adds

    def refusal(self, instance: Instance) -> str | None:
        """None when ``apply`` can take this concrete instance, else why not (e.g. its size)."""
        return None

    @abstractmethod
    def apply(self, instance: Instance) -> tuple[Instance, Any]:
        """The reduced instance and what ``invert`` needs to map its answers back."""

    @abstractmethod
    def invert(self, plan: Plan, state: Any) -> Plan:
        """A plan of the reduced instance as a plan of the original one."""

    # Reductions whose reduced costs are the original ones plus a constant (Noon–Bean adds K·M)
    # and whose faithful plans are a subset of the reduced plans override these three.
    def cost_offset(self, state: Any) -> float:
        """Reduced cost − original cost of every faithful plan (0 for most reductions)."""
        return 0.0

    def keeps_cost(self, plan: Plan, state: Any) -> bool:
        """Whether ``plan`` of the reduced instance is faithful: it inverts to a feasible plan costing
        ``cost_offset`` less. Every faithful plan must cost less than every unfaithful one, so an
        unfaithful optimum proves that the original has no plan (the core reports infeasible)."""
        return True

    def inexact(self, state: Any) -> str | None:
        """None when the optima agree for this state (the contract above), else why they may not.
        A reduction may give a heuristic's view instead (the near closure above 2,000 nodes): its
        reduced plans still invert to feasible plans at their cost, but the core then claims no
        optimum, no infeasibility and no bound through it (compiler/solving.py)."""
        return None

    def invert_bound(self, bound: float, state: Any) -> float:
        """A lower bound of the reduced instance as a lower bound of the original."""
        return bound - self.cost_offset(state)

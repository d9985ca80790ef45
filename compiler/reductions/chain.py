"""Choosing and running reductions: from an instance to a form a backend encodes, and back.

The search is symbolic (feature sets only) over the registered reductions in their order of
preference, shortest chain first, so nothing is built until a chain is known to close every gap.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from itertools import combinations
from typing import Any

from ..instance import Feature, Instance
from ..plan import Plan
from .base import Reduction


def registered() -> list[Reduction]:
    """Every reduction routec knows, in order of preference (earlier ones are tried first)."""
    from .open_to_closed import OpenToClosed
    from .revisit_closure import RevisitClosure

    out: list[Reduction] = [RevisitClosure()]
    out += _extra()
    out.append(OpenToClosed())  # last: other reductions may still need the open form
    return out


def _extra() -> list[Reduction]:
    """Reductions of later variants (groups, robots), registered when their modules exist."""
    import importlib

    found: list[Reduction] = []
    for module, cls in EXTRA_REDUCTIONS:
        try:
            found.append(getattr(importlib.import_module(module), cls)())
        except ModuleNotFoundError:
            continue
    return found


#: (module, class) of reductions added by variants; a missing module is skipped.
EXTRA_REDUCTIONS: list[tuple[str, str]] = [
    ("routec.compiler.reductions.robots", "RobotsToTour"),  # before Noon–Bean, which takes one tour
    ("routec.compiler.reductions.noon_bean", "NoonBean"),
]


@dataclass(frozen=True)
class Chain:
    steps: tuple[Reduction, ...]

    @property
    def names(self) -> list[str]:
        return [r.name for r in self.steps]

    def apply(self, instance: Instance) -> tuple[Instance, list[Any]]:
        states = []
        for step in self.steps:
            instance, state = step.apply(instance)
            states.append(state)
        return instance, states

    def invert(self, plan: Plan, states: Sequence[Any]) -> Plan:
        return self.invert_checked(plan, states)[0]

    def invert_checked(self, plan: Plan, states: Sequence[Any]) -> tuple[Plan, bool]:
        """The plan of the original instance, and whether every step kept it faithful."""
        faithful = True
        for step, state in zip(reversed(self.steps), reversed(states)):
            faithful = faithful and step.keeps_cost(plan, state)
            plan = step.invert(plan, state)
        return plan, faithful

    def inexact(self, states: Sequence[Any]) -> list[str]:
        """Why each step that is not exact for its state may lose the optimum (none: exact)."""
        return [why for step, state in zip(self.steps, states) if (why := step.inexact(state))]

    def invert_bound(self, bound: float, states: Sequence[Any]) -> float:
        for step, state in zip(reversed(self.steps), reversed(states)):
            bound = step.invert_bound(bound, state)
        return bound


def find_chain(
    features: frozenset[Feature],
    encodes: Callable[[frozenset[Feature]], bool],
    reductions: Sequence[Reduction] | None = None,
) -> Chain | None:
    """The shortest chain of reductions after which ``encodes`` holds, or None."""
    pool = list(registered() if reductions is None else reductions)
    for length in range(len(pool) + 1):
        for steps in combinations(pool, length):  # chains keep the order of preference
            f = features
            for step in steps:
                if not step.accepts(f):
                    break
                f = step.features_after(f)
            else:
                if encodes(f):
                    return Chain(tuple(steps))
    return None

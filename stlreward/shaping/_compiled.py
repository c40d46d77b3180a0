"""A mixin for shapers that hold a compiled plan, so that they pickle.

Plans hold closures, which the standard pickle refuses; SB3 pickles replay buffers (and so
their shapers) in ``save_replay_buffer``. A shaper pickles as its other attributes plus the
plan's formula, algebra and sampling period, and compiles the plan again when loaded.
"""

from __future__ import annotations

from typing import Any

from stlreward.semantics import Plan, compile_formula

__all__ = ["PicklablePlan"]


class PicklablePlan:
    """Pickle ``self.plan`` as ``(formula, algebra, dt)`` and recompile it on load."""

    plan: Plan

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        plan: Plan = state.pop("plan")
        state["_plan_args"] = (plan.formula, plan.algebra, plan.dt)
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        state = dict(state)
        formula, algebra, dt = state.pop("_plan_args")
        self.__dict__.update(state)
        self.plan = compile_formula(formula, algebra, dt)

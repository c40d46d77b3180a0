"""The monitor's streaming nodes: one sub-formula's value, updated once per sample.

Each node reads the registers of its operands (the values they gave at this update) and keeps
what its window needs between updates: delay lines, two-stacks windows, running totals. Its
``delay`` is how many steps behind the newest sample its value is (the graph,
:mod:`stlreward.monitor._graph`, chooses the delays). Values of steps that do not exist yet are
computed but never read.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from typing import Any

import numpy as np

from stlreward.logic import Predicate
from stlreward.monitor._kernels import Kernel, UntilSpec, WindowSpec, _same
from stlreward.monitor._windows import TwoStacks

Registers = list[Any]


class _Node:
    """A sub-formula's value, one step per update. ``_STATE`` names what a checkpoint holds."""

    _STATE: tuple[str, ...] = ()
    delay = 0

    def step(self, r: Registers, n: Any) -> Any:
        raise NotImplementedError

    def reset(self, mask: Any) -> None:
        """Forget the envs in ``mask`` (all of them where ``mask`` is None)."""


class _Constant(_Node):
    def __init__(self, value: Any) -> None:
        self.value = value

    def step(self, r: Registers, n: Any) -> Any:
        return self.value


class _Predicate(_Node):
    def __init__(
        self,
        margin: Callable[[Any], Any],
        predicate: Any,
        strict: bool,
        source: Predicate | None = None,
    ) -> None:
        self.margin, self.predicate, self.strict = margin, predicate, strict
        self.source = source  # the compiled update writes the margin inline from it

    def step(self, r: Registers, n: Any) -> Any:
        if self.predicate is None:
            return self.margin(r[0])
        return self.predicate(self.margin(r[0]), self.strict)


class _Unary(_Node):
    def __init__(self, function: Callable[[Any], Any], arg: int, delay: int) -> None:
        self.function, self.arg, self.delay = function, arg, delay

    def step(self, r: Registers, n: Any) -> Any:
        return self.function(r[self.arg])


class _Binary(_Node):
    def __init__(self, function: Callable[[Any, Any], Any], a: int, b: int, delay: int) -> None:
        self.function, self.a, self.b, self.delay = function, a, b, delay

    def step(self, r: Registers, n: Any) -> Any:
        return self.function(r[self.a], r[self.b])


def _line(length: int, fill: Any) -> deque[Any]:
    """A delay line that always holds ``length`` values (the oldest is read)."""
    return deque([fill] * length, maxlen=length)


class _Delay(_Node):
    """The operand's value ``lag`` updates ago."""

    _STATE = ("line",)

    def __init__(self, arg: int, lag: int, delay: int, fill: Any) -> None:
        self.arg, self.lag, self.delay, self.fill = arg, lag, delay, fill
        self.line = _line(lag + 1, fill)

    def step(self, r: Registers, n: Any) -> Any:
        line = self.line
        line.append(r[self.arg])
        return line[0]

    def reset(self, mask: Any) -> None:
        if mask is None:
            self.line = _line(self.lag + 1, self.fill)


class _Previous(_Node):
    """``prev`` / ``s_prev``: the operand at t − 1, or ⊤ / ⊥ at the trace's first step."""

    _STATE = ("last",)

    def __init__(self, kernel: Kernel, arg: int, lag: int, delay: int, fill: Any) -> None:
        self.kernel, self.arg, self.lag, self.delay, self.fill = kernel, arg, lag, delay, fill
        self.last = fill

    def step(self, r: Registers, n: Any) -> Any:
        value = r[self.arg]
        if self.lag:
            value, self.last = self.last, value
        kernel = self.kernel
        if not kernel.scalar and kernel.least >= self.delay + 2:  # no env at its first step
            return value
        return kernel.where(n - self.delay >= 2, value, self.fill)

    def reset(self, mask: Any) -> None:
        if mask is None:
            self.last = self.fill


class _FutureWindow(_Node):
    """G or F over ``[t + a, t + b]``: the operand's last ``width`` values."""

    _STATE = ("window",)

    def __init__(self, spec: WindowSpec, arg: int, width: int, delay: int) -> None:
        self.spec, self.arg, self.width, self.delay = spec, arg, width, delay
        self.window = TwoStacks(spec.identity)

    def step(self, r: Registers, n: Any) -> Any:
        spec, window = self.spec, self.window
        combine = spec.combine
        window.push(spec.lift(r[self.arg]), combine)
        if len(window) > self.width:
            window.pop(combine)
        return spec.finish(window.aggregate(combine), self.width)

    def reset(self, mask: Any) -> None:
        if mask is None:
            self.window.clear()


def _steps_inside(t: Any, lo: int, hi: int | None) -> Any:
    """How many steps of the past window ``[t - hi, t - lo]`` lie in ``[0, t]``."""
    last = t - lo
    if hi is None:
        return np.maximum(last + 1, 0)
    return np.maximum(last - np.maximum(t - hi, 0) + 1, 0)


class _PastWindow(_Node):
    """H or O over ``[t - b, t - a]``, clipped to the trace (``b`` None: from its start)."""

    _STATE = ("line", "window", "total")
    line: deque[Any]
    window: TwoStacks
    total: Any

    def __init__(
        self,
        kernel: Kernel,
        spec: WindowSpec,
        arg: int,
        interval: tuple[int, int | None],
        arg_delay: int,
        delay: int,
        fill: Any,
    ) -> None:
        self.kernel, self.spec, self.arg = kernel, spec, arg
        self.lo, self.hi = interval
        self.arg_delay, self.delay, self.fill = arg_delay, delay, fill
        self.lag = delay + self.lo - arg_delay  # updates between the operand's value and t - a
        self.counted = spec.finish is not _same
        self.reset(None)

    def step(self, r: Registers, n: Any) -> Any:
        spec, kernel = self.spec, self.kernel
        value = r[self.arg]
        if self.lag:
            self.line.append(value)
            value = self.line[0]
        first = 1 + self.arg_delay + self.lag  # the update that brings the item of step 0
        if kernel.scalar or type(n) is int or kernel.least < first:
            item = kernel.lift_valid(spec, value, n >= first)
        else:  # every env past its first steps: no slot to blank
            item = spec.lift(value)
        combine = spec.combine
        if self.hi is None:
            self.total = aggregate = combine(self.total, item)
        else:
            window = self.window
            window.push(item, combine)
            if len(window) > self.hi - self.lo + 1:
                window.pop(combine)
            aggregate = window.aggregate(combine)
        count = _steps_inside(n - 1 - self.delay, self.lo, self.hi) if self.counted else None
        return spec.finish(aggregate, count)

    def reset(self, mask: Any) -> None:
        if mask is None:
            self.line = _line(self.lag + 1, self.fill)
            self.window = TwoStacks(self.spec.identity)
            self.total = self.spec.identity
            return
        identity = self.spec.identity

        def forget(item: Any) -> Any:
            return self.kernel.reset_item(item, mask, identity)

        self.window.map_items(forget)
        self.total = forget(self.total)


def _future_compose(spec: UntilSpec) -> Callable[[Any, Any], Any]:
    oplus, otimes = spec.oplus, spec.otimes

    def compose(first: Any, second: Any) -> Any:  # first ∘ second: first is the earlier step
        return otimes(first[0], second[0]), oplus(first[1], otimes(first[0], second[1]))

    return compose


def _past_compose(spec: UntilSpec) -> Callable[[Any, Any], Any]:
    oplus, otimes = spec.oplus, spec.otimes

    def compose(older: Any, newer: Any) -> Any:  # newer ∘ older
        return otimes(newer[0], older[0]), oplus(newer[1], otimes(newer[0], older[1]))

    return compose


class _UntilMaps(_Node):
    """``φ U[a,b] ψ`` in a semiring: ``G[0,a-1] φ ⊗`` the fold of the maps
    ``y ↦ ψ(τ) ⊕ (φ(τ) ⊗ y)`` over τ in ``[t+a, t+b]``, applied to ⊥ (as the offline engine)."""

    _STATE = ("maps", "line", "factor")
    maps: TwoStacks
    line: deque[Any]
    factor: TwoStacks

    def __init__(
        self, kernel: Kernel, spec: UntilSpec, a: int, b: int, lo: int, hi: int, delay: int
    ) -> None:
        self.kernel, self.spec, self.a, self.b, self.lo, self.hi = kernel, spec, a, b, lo, hi
        self.delay = delay
        self.width = hi - lo + 1
        self.compose = _future_compose(spec)
        self.identity = (kernel.full(spec.top), kernel.full(spec.bottom))
        self.reset(None)

    def step(self, r: Registers, n: Any) -> Any:
        spec, compose, maps = self.spec, self.compose, self.maps
        phi = r[self.a]
        maps.push((phi, r[self.b]), compose)
        if len(maps) > self.width:
            maps.pop(compose)
        total = maps.aggregate(compose)[1]
        if self.lo:
            factor = spec.factor
            line = self.line
            line.append(phi)
            self.factor.push(factor.lift(line[0]), factor.combine)
            if len(self.factor) > self.lo:
                self.factor.pop(factor.combine)
            prefix = factor.finish(self.factor.aggregate(factor.combine), self.lo)
            total = spec.otimes(prefix, total)
        return spec.finish(total, self.width)

    def reset(self, mask: Any) -> None:
        if mask is None:
            self.maps = TwoStacks(self.identity)
            self.line = _line(self.width + 1, self.kernel.full(self.spec.top))
            self.factor = TwoStacks(self.spec.factor.identity)


class _SinceMaps(_Node):
    """``φ S[a,b] ψ`` in a semiring: ``H[0,a-1] φ ⊗`` the fold of the maps
    ``y ↦ ψ(τ) ⊕ (φ(τ) ⊗ y)`` over τ in ``[t-b, t-a]`` (newest outermost), applied to ⊥."""

    _STATE = ("phi_line", "psi_line", "maps", "total", "factor")
    phi_line: deque[Any]
    psi_line: deque[Any]
    maps: TwoStacks
    total: Any
    factor: TwoStacks

    def __init__(
        self,
        kernel: Kernel,
        spec: UntilSpec,
        operands: tuple[int, int],
        delays: tuple[int, int],
        interval: tuple[int, int | None],
        delay: int,
    ) -> None:
        self.kernel, self.spec = kernel, spec
        self.a, self.b = operands
        self.lo, self.hi = interval
        self.delay = delay
        self.phi_lag = delay - delays[0]  # φ(t) is this many updates old
        self.psi_lag = delay + self.lo - delays[1]  # ψ(t - lo)
        self.compose = _past_compose(spec)
        self.identity = (kernel.full(spec.top), kernel.full(spec.bottom))
        self.counted = spec.finish is not _same
        self.reset(None)

    def step(self, r: Registers, n: Any) -> Any:
        spec, kernel, compose = self.spec, self.kernel, self.compose
        phi_line, psi_line = self.phi_line, self.psi_line
        phi_line.append(r[self.a])
        psi_line.append(r[self.b])
        t = n - 1 - self.delay
        # the least advanced env's step
        earliest = t if type(t) is int else kernel.least - 1 - self.delay
        item: Any = (phi_line[0], psi_line[0])  # both at step t - lo
        if earliest < self.lo:
            if kernel.scalar:
                item = self.identity
            else:
                item = kernel.reset_item(item, ~np.asarray(t >= self.lo), self.identity)
        if self.hi is None:
            self.total = aggregate = compose(self.total, item)
        else:
            self.maps.push(item, compose)
            if len(self.maps) > self.hi - self.lo + 1:
                self.maps.pop(compose)
            aggregate = self.maps.aggregate(compose)
        total = aggregate[1]
        if self.lo:
            factor = spec.factor
            phi = phi_line[len(phi_line) - 1 - self.phi_lag]
            lifted = kernel.lift_valid(factor, phi, t >= 0) if earliest < 0 else factor.lift(phi)
            self.factor.push(lifted, factor.combine)
            if len(self.factor) > self.lo:
                self.factor.pop(factor.combine)
            prefix = factor.finish(self.factor.aggregate(factor.combine), self.lo)
            total = spec.otimes(prefix, total)
        count = _steps_inside(t, self.lo, self.hi) if self.counted else None
        return spec.finish(total, count)

    def reset(self, mask: Any) -> None:
        spec, kernel = self.spec, self.kernel
        if mask is None:
            self.phi_line = _line(self.phi_lag + self.lo + 1, kernel.full(spec.top))
            self.psi_line = _line(self.psi_lag + 1, kernel.full(spec.bottom))
            self.maps = TwoStacks(self.identity)
            self.total = self.identity
            self.factor = TwoStacks(spec.factor.identity)
            return
        identity, factor_identity = self.identity, spec.factor.identity
        self.maps.map_items(lambda item: kernel.reset_item(item, mask, identity))
        self.total = kernel.reset_item(self.total, mask, identity)
        self.factor.map_items(lambda item: kernel.reset_item(item, mask, factor_identity))


class _UntilDirect(_Node):
    """Until in a semantics without a semiring's form: the algebra's own until on the window of
    the last ``hi + 1`` steps (exact, at a cost that grows with the window)."""

    _STATE = ("left", "right")
    left: deque[Any]
    right: deque[Any]

    def __init__(
        self, kernel: Kernel, a: int, b: int, interval: tuple[int, int], delay: int
    ) -> None:
        self.kernel, self.a, self.b = kernel, a, b
        self.lo, self.hi = interval
        self.delay = delay
        self.reset(None)

    def step(self, r: Registers, n: Any) -> Any:
        self.left.append(r[self.a])
        self.right.append(r[self.b])
        left = np.stack(self.left, axis=-1)
        right = np.stack(self.right, axis=-1)
        return self.kernel.algebra.until(left, right, self.lo, self.hi)[..., 0]

    def reset(self, mask: Any) -> None:
        if mask is None:
            fill = self.kernel.full(self.kernel.algebra.top)
            self.left = _line(self.hi + 1, fill)
            self.right = _line(self.hi + 1, fill)


class _Readout(_Node):
    def __init__(self, readout: Callable[[Any], Any], arg: int, delay: int) -> None:
        self.readout, self.arg, self.delay = readout, arg, delay

    def step(self, r: Registers, n: Any) -> Any:
        return self.readout(r[self.arg])

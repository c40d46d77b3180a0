"""The one children-first walk that hashing, printing, pickling and the compilers share."""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator
from typing import TypeVar

__all__ = ["children_first"]

N = TypeVar("N")


def children_first(
    root: N, operands: Callable[[N], Iterable[N]], done: Callable[[N], bool]
) -> Iterator[N]:
    """Every node under ``root`` that is not ``done``, each after its operands, left to right.

    The caller makes each node it is given done (computes what it needs from its operands')
    before it asks for the next, so a node shared by several parents is given once. The walk
    keeps its own stack: a formula of any depth (a chain of thousands of ``and``) is walked
    without recursion.
    """
    stack = [root]
    while stack:
        node = stack[-1]
        if done(node):
            stack.pop()
            continue
        pending = [child for child in operands(node) if not done(child)]
        if pending:
            stack.extend(reversed(pending))
            continue
        stack.pop()
        yield node

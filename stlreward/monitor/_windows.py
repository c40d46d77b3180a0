"""Sliding-window aggregation for the monitor: each update costs O(1) amortised, any width.

:class:`TwoStacks` keeps the last items of a stream and their aggregate under any associative
``combine`` (commutative or not, invertible or not): the newer items' running aggregate on one
stack, and on the other the suffix aggregates of the older items, rebuilt when it runs empty.
Each item is combined a constant number of times on average over its life in the window, so the
cost per update does not depend on the window's width. It needs no subtraction (sums stay exact
over infinities) and no comparison (the same steps serve a batch of envs held in arrays).

The windows hold data only; the caller passes ``combine`` on each call, so that a monitor's
state pickles without its functions.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

__all__ = ["TwoStacks"]

Combine = Callable[[Any, Any], Any]


class TwoStacks:
    """The items of a sliding window, oldest first, and their aggregate.

    Args:
        identity: the aggregate of no items (neutral for ``combine``).
    """

    __slots__ = ("back", "back_aggregate", "front", "identity")

    def __init__(self, identity: Any) -> None:
        self.identity = identity
        self.front: list[Any] = []  # front[-1]: aggregate of the oldest item .. end of front
        self.back: list[Any] = []  # items pushed since the last flip, oldest first
        self.back_aggregate = identity

    def __len__(self) -> int:
        return len(self.front) + len(self.back)

    def push(self, item: Any, combine: Combine) -> None:
        """Append the newest item."""
        self.back.append(item)
        self.back_aggregate = combine(self.back_aggregate, item) if len(self.back) > 1 else item

    def pop(self, combine: Combine) -> None:
        """Drop the oldest item."""
        if not self.front:
            back = self.back
            aggregate = back[-1]
            front = [aggregate]
            for item in reversed(back[:-1]):
                aggregate = combine(item, aggregate)
                front.append(aggregate)
            self.front = front
            self.back = []
            self.back_aggregate = self.identity
        self.front.pop()

    def aggregate(self, combine: Combine) -> Any:
        """``combine`` over the items, oldest first (the identity if there are none)."""
        if not self.front:
            return self.back_aggregate if self.back else self.identity
        if not self.back:
            return self.front[-1]
        return combine(self.front[-1], self.back_aggregate)

    def map_items(self, function: Callable[[Any], Any]) -> None:
        """Replace every stored item and aggregate ``v`` by ``function(v)`` (a reset of some envs:
        ``function`` puts the identity in their slots, and the identity is neutral in any
        aggregate)."""
        self.front = [function(v) for v in self.front]
        self.back = [function(v) for v in self.back]
        if self.back:
            self.back_aggregate = function(self.back_aggregate)

    def clear(self) -> None:
        """Drop every item."""
        self.front = []
        self.back = []
        self.back_aggregate = self.identity

"""What makes a node of a formula a value: structural equality, hashing, printing and pickling.

Every walk here keeps its own stack (a node caches its hash), so formulas of any depth — a chain
of thousands of ``and`` — compare, hash, print and pickle without recursion. The kinds of node
are in :mod:`stlreward.logic.ast`.
"""

from __future__ import annotations

from operator import methodcaller
from typing import Any

from stlreward.logic._walk import children_first
from stlreward.logic.syntax import Piece

__all__ = ["Node"]


class Node:
    """Base of every AST node; ``repr`` is the parseable text, as in metric-temporal-logic."""

    __slots__ = ("_hash",)

    def _pieces(self) -> tuple[Piece, ...]:
        """The printed form, as literal strings and child nodes (see :data:`Piece`)."""
        raise NotImplementedError

    def _atomic(self) -> bool:
        """True where the printed form needs no parentheses as an operand."""
        return False

    def _fields(self) -> tuple[Any, ...]:
        return tuple(getattr(self, name) for name in self.__match_args__)  # type: ignore[attr-defined]

    def _child_nodes(self) -> list[Node]:
        return [value for value in self._fields() if isinstance(value, Node)]

    def __str__(self) -> str:
        return _render(self)

    def __repr__(self) -> str:
        return str(self)

    def __hash__(self) -> int:
        try:
            return self._hash  # type: ignore[attr-defined, no-any-return]
        except AttributeError:
            pass
        # Children first, so that each node hashes its fields (children included) in O(1).
        for node in children_first(self, _child_nodes, _hashed):
            object.__setattr__(node, "_hash", hash((type(node), node._fields())))
        return self._hash  # type: ignore[attr-defined, no-any-return]

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Node):
            return NotImplemented
        stack: list[tuple[Node, Node]] = [(self, other)]
        while stack:
            a, b = stack.pop()
            if a is b:
                continue
            if type(a) is not type(b) or hash(a) != hash(b):
                return False
            for left, right in zip(a._fields(), b._fields(), strict=True):
                if isinstance(left, Node):
                    stack.append((left, right))
                elif left != right:
                    return False
        return True

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        # Pickle's own walk recurses once per level, so a formula of a few hundred conjuncts
        # would exceed the recursion limit: pickle the nodes as a flat list instead.
        return _rebuilt, (_flattened(self),)


_child_nodes = methodcaller("_child_nodes")


class _Ref(int):
    """A field that is the node at this index of a flattened formula (see :func:`_flattened`)."""

    __slots__ = ()


def _flattened(root: Node) -> list[tuple[type[Node], tuple[Any, ...]]]:
    """Every node of ``root`` once, children first, each child field replaced by its index."""
    index: dict[int, int] = {}
    out: list[tuple[type[Node], tuple[Any, ...]]] = []
    for node in children_first(root, _child_nodes, lambda n: id(n) in index):
        fields = tuple(
            _Ref(index[id(value)]) if isinstance(value, Node) else value for value in node._fields()
        )
        index[id(node)] = len(out)
        out.append((type(node), fields))
    return out


def _rebuilt(flat: list[tuple[type[Node], tuple[Any, ...]]]) -> Node:
    """The formula of :func:`_flattened`'s list (its last entry is the root)."""
    nodes: list[Node] = []
    for kind, fields in flat:
        nodes.append(kind(*(nodes[f] if type(f) is _Ref else f for f in fields)))
    return nodes[-1]


def _hashed(node: Node) -> bool:
    return hasattr(node, "_hash")


def _render(root: Node) -> str:
    """The text of ``root``, each node's from its children's."""
    text: dict[int, str] = {}
    for node in children_first(root, _child_nodes, lambda n: id(n) in text):
        parts = []
        for piece in node._pieces():
            if isinstance(piece, str):
                parts.append(piece)
            elif isinstance(piece, tuple):
                (child,) = piece
                parts.append(text[id(child)] if child._atomic() else f"({text[id(child)]})")
            else:
                parts.append(text[id(piece)])
        text[id(node)] = "".join(parts)
    return text[id(root)]

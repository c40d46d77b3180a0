"""The semantics by name (``semantics="agm"``, the CLI's ``--semantics``, configs).

Apart from :mod:`stlreward.semantics.algebra`: the named algebras include those built on it
(:class:`~stlreward.semantics.agm.AGM`, :class:`~stlreward.semantics.cumulative.Cumulative`),
so the names live above all of them.
"""

from __future__ import annotations

import re

from stlreward.errors import SemanticsError
from stlreward.semantics.agm import AGM
from stlreward.semantics.algebra import CLASSICAL, FILTERING, Algebra, Smooth
from stlreward.semantics.cumulative import Cumulative

__all__ = ["SEMANTICS", "resolve_semantics"]

_NAMED = {"classical": CLASSICAL, "filtering": FILTERING}
SEMANTICS = ("classical", "filtering", "smooth", "agm", "cumulative")
"""The semantics a name selects (``semantics="agm"``, the CLI's ``--semantics``, configs);
``"smooth(temperature=T)"``, the smooth algebra's name, selects it at temperature T."""
_SMOOTH_NAME = re.compile(r"smooth\(temperature=([^()]*)\)")


def resolve_semantics(semantics: str | Algebra) -> Algebra:
    """The algebra a name in :data:`SEMANTICS` selects (defaults for smooth, agm), or an Algebra.

    Example:
        >>> resolve_semantics("smooth(temperature=0.05)") == Smooth(0.05)
        True

    Raises:
        SemanticsError: an unknown name or an object that is not an Algebra.
    """
    if isinstance(semantics, Algebra):
        return semantics
    if isinstance(semantics, str):
        if semantics in _NAMED:
            return _NAMED[semantics]
        if semantics == "smooth":
            return Smooth()
        # The smooth algebra's own name, so that a config (a string) can set its temperature.
        temperature = _SMOOTH_NAME.fullmatch(semantics.replace(" ", ""))
        if temperature is not None:
            try:
                value = float(temperature.group(1))
            except ValueError:
                raise SemanticsError(
                    f"{semantics!r}: the temperature must be a number, "
                    f"received {temperature.group(1)!r}"
                ) from None
            return Smooth(value)
        if semantics == "agm":
            return AGM()
        if semantics == "cumulative":
            return Cumulative()
        raise SemanticsError(
            f"unknown semantics {semantics!r}; use one of {', '.join(map(repr, SEMANTICS))}, "
            "stlreward.Smooth(temperature=...), stlreward.AGM(scale=...), "
            "stlreward.Cumulative(part=...) or an stlreward.Algebra"
        )
    raise SemanticsError(
        f"semantics must be a name or an stlreward.Algebra, received {type(semantics).__name__}"
    )

"""Griffe extension of the reference site: the package's docstrings as mkdocstrings reads them.

The docstrings are Google style as ruff checks it (pyproject.toml), with three habits that
griffe's Google parser reads otherwise; this rewrites them before they are parsed, in the site
only (the source is unchanged):

* Sphinx roles (``:class:`~stlreward.shaping.BHNR```, ``:meth:`update```) become links to the
  object's entry in the API reference where it has one (``<autoref … optional>``: a name that is
  documented nowhere stays code, without a warning), resolved in the docstring's scope as
  Sphinx would;
* ``Example:`` sections are ``Examples:`` (griffe renders only those as doctest code);
* an ``Args:`` entry naming several parameters (``semantics, dt: as for BHNR.``) is one entry
  per parameter, with the same description.
"""

from __future__ import annotations

import html
import re
from typing import Any

import griffe

_ROLE = re.compile(
    r":(?:py:)?(?P<role>class|func|meth|mod|attr|data|exc|obj|const):`(?P<body>[^`]+)`"
)
_EXPLICIT = re.compile(r"^(?P<title>.*?)\s*<(?P<target>[^>]+)>$")
_EXAMPLE = re.compile(r"^(?P<indent>\s*)Example:\s*$", re.MULTILINE)
_SECTION = re.compile(r"^(?P<indent>\s*)(?:Args|Arguments|Parameters|Attributes):\s*$")
_NAMES_GO_ON = re.compile(r"^\*{0,2}\w+(?:\s*,\s*\*{0,2}\w+)*,$")
_GROUPED = re.compile(
    r"^(?P<names>\*{0,2}\w+(?:\s*,\s*\*{0,2}\w+)+)(?P<type>\s*\([^)]*\))?:(?P<desc>.*)$"
)


class SphinxRoles(griffe.Extension):
    """Rewrite each object's docstring once the package's object tree is complete."""

    def on_object(self, *, obj: griffe.Object, **kwargs: Any) -> None:
        if obj.docstring is None:
            return
        text = _EXAMPLE.sub(r"\g<indent>Examples:", obj.docstring.value)
        text = _split_grouped_entries(text)
        obj.docstring.value = _ROLE.sub(lambda match: _crossref(obj, match), text)

    def on_package(self, *, pkg: griffe.Module, **kwargs: Any) -> None:
        self.on_object(obj=pkg)  # on_object is not called for the package itself


def _crossref(obj: griffe.Object, match: re.Match[str]) -> str:
    body = match["body"].strip()
    explicit = _EXPLICIT.match(body)
    if explicit:
        title, target = explicit["title"], explicit["target"].strip()
    else:
        target = body.lstrip("~.")
        title = target.rsplit(".", 1)[-1] if body.startswith("~") else target
    if match["role"] in {"func", "meth"} and not title.endswith(")"):
        title += "()"
    identifier = _resolve(obj, target.lstrip("~."))
    code = f"<code>{html.escape(title)}</code>"
    if identifier is None:
        return code
    return f'<autoref identifier="{html.escape(identifier)}" optional>{code}</autoref>'


def _resolve(obj: griffe.Object, target: str) -> str | None:
    """The full path of ``target`` as seen from ``obj``'s docstring, or None if none is known."""
    first, _, rest = target.partition(".")
    try:
        found = obj.resolve(first)
    except (griffe.NameResolutionError, griffe.AliasResolutionError, griffe.CyclicAliasError):
        return target if "." in target else None
    return f"{found}.{rest}" if rest else found


def _split_grouped_entries(text: str) -> str:
    lines = text.split("\n")
    out: list[str] = []
    section_indent: int | None = None
    entry_indent: int | None = None
    index = 0
    while index < len(lines):
        line = lines[index]
        indent = len(line) - len(line.lstrip())
        header = _SECTION.match(line)
        if header:
            section_indent, entry_indent = len(header["indent"]), None
            out.append(line)
            index += 1
            continue
        if section_indent is not None and line.strip() and indent <= section_indent:
            section_indent = entry_indent = None
        if section_indent is not None and line.strip():
            if entry_indent is None:
                entry_indent = indent
            stripped = line.strip()
            # Names that go on onto the next line: "a, b,\n    c: description".
            while (
                indent == entry_indent
                and _NAMES_GO_ON.match(stripped)
                and index + 1 < len(lines)
                and lines[index + 1].strip()
            ):
                index += 1
                stripped = f"{stripped} {lines[index].strip()}"
                line = " " * indent + stripped
            grouped = _GROUPED.match(stripped) if indent == entry_indent else None
            if grouped:
                body = [line]
                index += 1
                while index < len(lines) and (
                    not lines[index].strip()
                    or len(lines[index]) - len(lines[index].lstrip()) > indent
                ):
                    body.append(lines[index])
                    index += 1
                while body and not body[-1].strip():
                    body.pop()
                    index -= 1
                for name in re.split(r"\s*,\s*", grouped["names"]):
                    out.append(f"{' ' * indent}{name}{grouped['type'] or ''}:{grouped['desc']}")
                    out.extend(body[1:])
                continue
        out.append(line)
        index += 1
    return "\n".join(out)

"""MkDocs hooks of the reference site (mkdocs.yml, ``hooks:``); see docs/documentation.md.

* The home page is README.md itself, not a copy: its links (``docs/shaping.md``) are made
  relative to the site's root.
* A link to a file of the repository outside docs/ (``examples/…``, ``benchmarks/…``), which works
  on the repository's web view, becomes the file's path in code on the site (or a link to it
  under ``repo_url`` where that is set). A link to a file that exists nowhere is left alone, so
  that the strict build reports it.
* A nav entry ending in ``/`` (``API reference: api/``) lists the pages of that folder: an API
  page is one file, e.g. docs/api/stlreward.monitor.md holding ``::: stlreward.monitor``, and
  the nav follows. A public package (its ``__init__.py`` has ``__all__``) without such a page is
  a warning, so an error of the strict build.
* The top-level guides (docs/*.md) that the nav does not name are added to its "Guides"
  section, so that a new guide shows up before anyone edits the nav.
"""

from __future__ import annotations

import logging
import os
import re
import xml.etree.ElementTree as etree
from pathlib import Path
from typing import Any

from markdown import Extension, Markdown
from markdown.treeprocessors import Treeprocessor
from mkdocs.config.defaults import MkDocsConfig
from mkdocs.structure.files import File, Files
from mkdocs.structure.pages import Page

log = logging.getLogger("mkdocs.hooks.stlreward")

ROOT = Path(__file__).resolve().parents[2]
PACKAGE = "stlreward"
HOME = "index.md"
GUIDES = "Guides"
_DIRECTIVE = re.compile(r"^:::\s*([\w.]+)", re.MULTILINE)
_SCHEME = re.compile(r"^[a-zA-Z][a-zA-Z0-9+.-]*:")

# The page being rendered: Python-Markdown's tree processors are not told which page it is.
_current: dict[str, Any] = {}


def on_config(config: MkDocsConfig) -> MkDocsConfig:
    docs = Path(config.docs_dir)
    named: set[str] = set()
    config.nav = _expand(config.nav or [], docs, named)
    _add_guides(config.nav, docs, named)
    _check_api_pages(docs)
    config.markdown_extensions.append(_RepositoryLinks(config))
    return config


def on_files(files: Files, config: MkDocsConfig) -> Files:
    if files.get_file_from_path(HOME) is None:
        files.append(File.generated(config, HOME, abs_src_path=str(ROOT / "README.md")))
    return files


def on_page_markdown(markdown: str, page: Page, config: MkDocsConfig, files: Files) -> str:
    if page.file.src_uri == HOME and page.file.abs_src_path == str(ROOT / "README.md"):
        _current["source_dir"] = ROOT
    else:
        _current["source_dir"] = (Path(config.docs_dir) / page.file.src_uri).parent
    _current["page_dir"] = (Path(config.docs_dir) / page.file.src_uri).parent
    return markdown


def _expand(nav: list[Any], docs: Path, named: set[str]) -> list[Any]:
    """The nav with every ``folder/`` entry replaced by the pages of that folder."""
    out: list[Any] = []
    for item in nav:
        if isinstance(item, dict):
            ((title, value),) = item.items()
            if isinstance(value, list):
                value = _expand(value, docs, named)
            elif isinstance(value, str) and value.endswith("/"):
                value = _folder(docs, value)
                named.update(value)
            elif isinstance(value, str):
                named.add(value)
            out.append({title: value})
        else:
            if isinstance(item, str):
                named.add(item)
            out.append(item)
    return out


def _folder(docs: Path, folder: str) -> list[str]:
    """The Markdown pages of ``folder``: its index first, then by the module each documents."""

    def key(page: Path) -> tuple[int, list[str]]:
        found = _DIRECTIVE.search(page.read_text(encoding="utf-8"))
        return (page.name != "index.md", found.group(1).split(".") if found else [page.stem])

    pages = sorted((docs / folder).glob("*.md"), key=key)
    if not pages:
        log.warning("nav: the folder docs/%s has no pages", folder)
    return [page.relative_to(docs).as_posix() for page in pages]


def _add_guides(nav: list[Any], docs: Path, named: set[str]) -> None:
    for item in nav:
        if isinstance(item, dict) and isinstance(item.get(GUIDES), list):
            for page in sorted(docs.glob("*.md")):
                if page.name not in named and page.name != HOME:
                    item[GUIDES].append(page.name)
            return
    log.warning("nav: no %r section to add the guides that the nav does not name to", GUIDES)


def _check_api_pages(docs: Path) -> None:
    """Warn for every public package that no page under docs/api/ documents, and for every
    page that documents a module that is not there (moved, or renamed)."""
    documented: set[str] = set()
    for page in sorted((docs / "api").glob("*.md")):
        for name in _DIRECTIVE.findall(page.read_text(encoding="utf-8")):
            documented.add(name)
            where = ROOT.joinpath(*name.split("."))
            if not (where / "__init__.py").exists() and not where.with_suffix(".py").exists():
                log.warning(
                    "API reference: docs/api/%s documents %s, which is not in the source tree; "
                    "if it moved, rename the page and the line in it to its new name",
                    page.name,
                    name,
                )
    for init in sorted((ROOT / PACKAGE).rglob("__init__.py")):
        parts = init.parent.relative_to(ROOT).parts
        if any(part.startswith("_") for part in parts):
            continue
        if re.search(r"^__all__\s*[:=]", init.read_text(encoding="utf-8"), re.MULTILINE):
            name = ".".join(parts)
            if name not in documented:
                log.warning(
                    "API reference: public package %s has no page; add docs/api/%s.md holding "
                    "the one line '::: %s'",
                    name,
                    name,
                    name,
                )


class _RepositoryLinks(Extension):
    def __init__(self, config: MkDocsConfig) -> None:
        super().__init__()
        self.docs = Path(config.docs_dir).resolve()
        self.repo_url = (config.repo_url or "").rstrip("/")

    def extendMarkdown(self, md: Markdown) -> None:  # noqa: N802 (Python-Markdown's name)
        # Before MkDocs' own link processing ("relpath", priority 0), which validates the links.
        md.treeprocessors.register(_RewriteLinks(md, self), "stlreward_repository_links", 3)


class _RewriteLinks(Treeprocessor):
    def __init__(self, md: Markdown, ext: _RepositoryLinks) -> None:
        super().__init__(md)
        self.ext = ext

    def run(self, root: etree.Element) -> None:
        if "source_dir" not in _current:
            return
        for element in list(root.iter()):
            attribute = {"a": "href", "img": "src"}.get(element.tag)
            if attribute and element.get(attribute):
                self._rewrite(element, attribute)

    def _rewrite(self, element: etree.Element, attribute: str) -> None:
        url = element.get(attribute, "")
        if _SCHEME.match(url) or url.startswith(("#", "/")):
            return
        path, hash_, fragment = url.partition("#")
        target = Path(os.path.normpath(_current["source_dir"] / path))
        if target == self.ext.docs or self.ext.docs in target.parents:
            relative = os.path.relpath(target, _current["page_dir"])
            element.set(attribute, Path(relative).as_posix() + hash_ + fragment)
        elif target.exists() and ROOT in target.parents:
            where = target.relative_to(ROOT).as_posix()
            if self.ext.repo_url:
                element.set(attribute, f"{self.ext.repo_url}/blob/main/{where}{hash_}{fragment}")
            elif element.tag == "a":
                _to_code(element, where)


def _to_code(link: etree.Element, where: str) -> None:
    """``[text](path)`` becomes ``text (`path`)``, and ``[`path`](path)`` becomes ``path``."""
    text = "".join(link.itertext()).strip()
    link.tag = "span"
    link.attrib.clear()
    if text == where:
        return
    if len(link):
        link[-1].tail = (link[-1].tail or "") + " ("
    else:
        link.text = (link.text or "") + " ("
    code = etree.SubElement(link, "code")
    code.text = where
    code.tail = ")"

"""Dependencies point one way, layer by layer.

    logic -> semantics -> monitor -> shaping -> integrations -> wrappers -> (envs, learners)
          -> experiments -> studies -> cli

A layer imports only the layers before it (and :mod:`stlreward.errors`); envs and learners stand
side by side, and the environments import no other layer at all. The logic knows nothing of
evaluation, the semantics nothing of rewards, the experiment framework nothing of the case studies
built on it, and importing the package imports no RL library.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "stlreward"
ORDER = (
    "logic",
    "semantics",
    "monitor",
    "shaping",
    "integrations",
    "wrappers",
    "learners",
    "experiments",
    "studies",
    "cli",
)
"""The layers in order; each may import those before it (envs are apart, below experiments)."""
ALLOWED = {layer: {"errors", *ORDER[: i + 1]} for i, layer in enumerate(ORDER)}
ALLOWED["envs"] = {"envs", "errors"}  # plain Gymnasium environments: no spec, no reward
ALLOWED["experiments"] |= {"envs"}
ALLOWED["studies"] |= {"envs"}
ALLOWED["cli"] |= {"envs"}


def test_every_layer_is_covered() -> None:
    layers = {path.name for path in PACKAGE.iterdir() if (path / "__init__.py").exists()}
    assert layers == set(ALLOWED)


def imported_subpackages(path: Path) -> set[str]:
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        names = []
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module]
        for name in names:
            parts = name.split(".")
            if parts[0] == "stlreward" and len(parts) > 1:
                found.add(parts[1])
    return found


@pytest.mark.parametrize("layer", sorted(ALLOWED))
def test_layer_imports_only_what_lies_below(layer: str) -> None:
    for path in sorted((PACKAGE / layer).rglob("*.py")):
        extra = imported_subpackages(path) - ALLOWED[layer]
        assert not extra, f"{path.relative_to(PACKAGE)} imports stlreward.{sorted(extra)}"


def test_importing_stlreward_imports_no_rl_library() -> None:
    code = "import sys, stlreward; print(' '.join(sorted(sys.modules)))"
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    )
    modules = set(result.stdout.split())
    for heavy in ("gymnasium", "torch", "stable_baselines3", "matplotlib"):
        assert heavy not in modules


def _imported_modules(path: Path) -> set[str]:
    """The package's modules that ``path`` imports (``stlreward.semantics.agm``, ...)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            if node.module.startswith("stlreward."):
                found.add(node.module)
        elif isinstance(node, ast.Import):
            found |= {alias.name for alias in node.names if alias.name.startswith("stlreward.")}
    return found


def test_no_module_imports_one_that_imports_it_back() -> None:
    """No import circle, not even one hidden inside a function."""
    root = PACKAGE.parent
    graph = {}
    for path in PACKAGE.rglob("*.py"):
        name = ".".join(path.relative_to(root).with_suffix("").parts).removesuffix(".__init__")
        graph[name] = {module for module in _imported_modules(path) if module != name}
    for start, imports in graph.items():
        if start.endswith("__init__") or (PACKAGE.parent / start.replace(".", "/")).is_dir():
            continue  # a package's __init__ re-exports its modules: not a circle
        seen, todo = set(), list(imports)
        while todo:
            module = todo.pop()
            if module in seen or (root / module.replace(".", "/")).is_dir():
                continue  # packages are their __init__: re-exports, left out above
            seen.add(module)
            todo.extend(graph.get(module, ()))
        assert start not in seen, f"{start} imports a module that imports it back"

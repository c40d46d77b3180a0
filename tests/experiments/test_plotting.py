"""Figures need the plot extra; without matplotlib, drawing one says which extra to install."""

from __future__ import annotations

import subprocess
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_the_package_itself_depends_on_numpy_only() -> None:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert [name.split(">")[0] for name in project["dependencies"]] == ["numpy"]
    assert any(name.startswith("matplotlib") for name in project["optional-dependencies"]["plot"])


def test_plotting_without_matplotlib_names_the_extra() -> None:
    # None in sys.modules makes every import of matplotlib fail, as if it were not installed.
    code = (
        "import sys; sys.modules['matplotlib'] = None\n"
        "from stlreward.errors import DependencyNotInstalled\n"
        "from stlreward.experiments.plotting import pyplot\n"
        "try:\n"
        "    pyplot()\n"
        "except DependencyNotInstalled as error:\n"
        "    print(error)\n"
    )
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT
    )
    assert "pip install 'stlreward[plot]'" in result.stdout


def test_plotting_with_matplotlib_gives_the_headless_pyplot() -> None:
    from stlreward.experiments.plotting import pyplot

    plt = pyplot()
    assert plt.get_backend().lower() == "agg"

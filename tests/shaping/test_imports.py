"""Importing stlreward and its shaping layer imports no RL library."""

from __future__ import annotations

import subprocess
import sys


def test_shaping_imports_no_gymnasium_torch_or_sb3():
    code = (
        "import sys, stlreward, stlreward.shaping, stlreward.shaping.recorder\n"
        "heavy = [m for m in ('gymnasium', 'torch', 'stable_baselines3') if m in sys.modules]\n"
        "assert not heavy, heavy\n"
    )
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=False
    )
    assert result.returncode == 0, result.stderr

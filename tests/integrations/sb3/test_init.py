"""``stlreward.integrations.sb3`` names the pip extra when Stable-Baselines3 is missing."""

from __future__ import annotations

import subprocess
import sys


def test_missing_sb3_raises_dependency_not_installed_naming_the_extra():
    code = (
        "import sys\n"
        "sys.modules['stable_baselines3'] = None  # as if not installed\n"
        "from stlreward.errors import DependencyNotInstalled\n"
        "try:\n"
        "    import stlreward.integrations.sb3\n"
        "except DependencyNotInstalled as error:\n"
        "    print(error)\n"
    )
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=False
    )
    assert result.returncode == 0, result.stderr
    assert "pip install 'stlreward[rl]'" in result.stdout


def test_the_integration_exports_the_buffers_double_dqn_and_the_vec_env():
    import stlreward.integrations.sb3 as sb3

    assert set(sb3.__all__) == {
        "DoubleDQN",
        "STLDictReplayBuffer",
        "STLDictRolloutBuffer",
        "STLReplayBuffer",
        "STLRolloutBuffer",
        "STLRolloutCallback",
        "STLLoggerCallback",
        "SB3VecEnv",
    }

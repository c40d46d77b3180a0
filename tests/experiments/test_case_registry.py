"""A case study of one's own, added from this module alone (docs/adding_a_case_study.md).

Random policies on Gymnasium's ``CartPole-v1``: the arm ``uniform`` pushes left or right with
equal odds, the arm ``biased`` pushes left with probability ``policy.p_left``. Registering the
case study here makes it a choice of ``stlreward experiment`` and a name for sweep files; no
other file knows it. A run rolls out a few hundred steps (milliseconds).
"""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

from stlreward.cli.main import main
from stlreward.experiments import registry
from stlreward.experiments.config import ConfigError, from_mapping
from stlreward.experiments.records import RESULT_FILE, ExperimentError, RunContext, RunSpec
from stlreward.experiments.registry import CaseStudy
from stlreward.experiments.report import Metric, write_report


@dataclass(frozen=True)
class PolicyConfig:
    """The random policies."""

    p_left: float = 0.5
    """probability of pushing left, of the arm ``biased``"""


@dataclass(frozen=True)
class RandomConfig:
    """Arms × seeds, each a rollout of ``steps`` steps."""

    arms: tuple[str, ...] = ("uniform", "biased")
    seeds: int = 2
    first_seed: int = 0
    steps: int = 300
    workers: int = 1
    policy: PolicyConfig = field(default_factory=PolicyConfig)


def train(spec: RunSpec, context: RunContext) -> dict[str, Any]:
    """Roll the arm's random policy out; log its episodes; return their mean length."""
    config = from_mapping(RandomConfig, {**spec.params, "arms": [spec.arm], "seeds": 1})
    p_left = config.policy.p_left if spec.arm == "biased" else 0.5
    rng = np.random.default_rng(spec.seed)
    env = gym.make("CartPole-v1")
    env.reset(seed=spec.seed)
    rows, length = ["step,length"], 0
    for step in range(1, config.steps + 1):
        _, _, terminated, truncated, _ = env.step(int(rng.random() >= p_left))  # 0: left
        length += 1
        if terminated or truncated:
            rows.append(f"{step},{length}")
            length = 0
            env.reset()
    env.close()
    lengths = [float(row.split(",")[1]) for row in rows[1:]] or [float(length)]
    (context.dir / "episodes.csv").write_text("\n".join(rows) + "\n")
    (context.dir / "eval.csv").write_text(f"step,length\n{config.steps},{np.mean(lengths)}\n")
    return {"length": float(np.mean(lengths)), "episodes": len(lengths)}


METRICS = (Metric("length", "episode length"), Metric("episodes", "episodes", "{:.0f}"))
PANELS = (("length", "mean episode length"),)


def write_random_report(root: Path, config: RandomConfig, command: str) -> Path:
    """The learning figure and the results table, in ``report.md``."""
    figure, table = write_report(
        root, METRICS, PANELS, config.steps, "CartPole-v1, random policies", "random.png"
    )
    report = root / "report.md"
    report.write_text(f"# Random policies\n\n{command}\n\n{table}\n\n![curves]({figure.name})\n")
    return report


def reads(arm: str, key: str) -> bool:
    """Only the arm ``biased`` reads the policy section."""
    return arm == "biased" or not key.startswith("policy.")


CASE_STUDY = registry.register(
    CaseStudy(
        name="random-cartpole",
        config_class=RandomConfig,
        train=train,
        report=write_random_report,
        metrics=METRICS,
        panels=PANELS,
        reads=reads,
    )
)


def finished(root: Path) -> list[str]:
    return sorted(path.parent.name for path in root.glob(f"*/{RESULT_FILE}"))


def test_the_registry_knows_the_registered_case_study() -> None:
    assert registry.names()[:2] == ["cartpole", "quadrotor"]
    assert "random-cartpole" in registry.names()
    assert registry.get("random-cartpole") is CASE_STUDY
    assert registry.register(CASE_STUDY) is CASE_STUDY  # the same value again: no change
    with pytest.raises(ConfigError, match="'random-cartpole' exists already"):
        registry.register(dataclasses.replace(CASE_STUDY))
    with pytest.raises(ConfigError, match="'cartpole' exists already"):
        registry.register(dataclasses.replace(CASE_STUDY, name="cartpole"))
    with pytest.raises(ConfigError, match="without ':'"):
        dataclasses.replace(CASE_STUDY, name="tests:random")


def test_stlreward_experiment_runs_it(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    args = ["experiment", "random-cartpole", "--seeds", "2", "--steps", "200"]
    assert main([*args, "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "| uniform | 2 |" in out
    assert "| biased | 2 |" in out
    assert finished(tmp_path) == [
        "biased__seed0",
        "biased__seed1",
        "uniform__seed0",
        "uniform__seed1",
    ]
    assert (tmp_path / "random.png").read_bytes()[:4] == b"\x89PNG"


def test_stlreward_sweep_runs_it(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    config = tmp_path / "random.toml"
    config.write_text(
        'experiment = "random-cartpole"\n\n[base]\nseeds = 1\n\n'
        "[grid]\npolicy.p_left = [0.2, 0.8]\n"
    )
    out = tmp_path / "out"
    assert main(["sweep", str(config), "--out", str(out)]) == 0
    # uniform does not read policy.p_left: one run, shared by both cells
    assert finished(out) == [
        "biased__p_left=0.2__seed0",
        "biased__p_left=0.8__seed0",
        "uniform__seed0",
    ]
    summary = (out / "summary.md").read_text()
    for cell in ("p_left=0.2", "p_left=0.8"):
        assert "| uniform | 1 |" in summary.split(f"### {cell}\n")[1].split("###")[0]
    assert "summary: " in capsys.readouterr().err


def test_listing_the_case_studies_imports_no_rl_library() -> None:
    """``stlreward --help`` stays fast: the built-in case studies are imported when used."""
    code = (
        "import sys; from stlreward.cli.main import build_parser; build_parser(); "
        "print(' '.join(sorted(sys.modules)))"
    )
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    )
    modules = set(result.stdout.split())
    for heavy in ("gymnasium", "torch", "stable_baselines3", "matplotlib"):
        assert heavy not in modules


def test_runs_made_before_a_setting_existed_still_count_as_finished(tmp_path: Path) -> None:
    """A finished run whose params lack a setting added since (at its default) is kept; one
    whose params hold a setting the config no longer has is refused, by name."""
    config = RandomConfig(seeds=1, steps=50)
    CASE_STUDY.run_experiment(config, tmp_path, quiet=True)
    result = tmp_path / "uniform__seed0" / RESULT_FILE
    record = json.loads(result.read_text())
    del record["spec"]["params"]["policy"]["p_left"]  # as if written before p_left existed
    result.write_text(json.dumps(record))
    before = result.stat().st_mtime_ns
    CASE_STUDY.run_experiment(config, tmp_path, quiet=True)
    assert result.stat().st_mtime_ns == before  # not redone
    record["spec"]["params"]["policy"]["p_right"] = 0.5  # a setting this version lacks
    result.write_text(json.dumps(record))
    with pytest.raises(ExperimentError, match="cannot read.*p_right"):
        CASE_STUDY.run_experiment(config, tmp_path, quiet=True)
    changed = dataclasses.replace(config, steps=60)
    record["spec"]["params"]["policy"].pop("p_right")
    result.write_text(json.dumps(record))
    with pytest.raises(ExperimentError, match="other settings: steps is 50 there and 60 now"):
        CASE_STUDY.run_experiment(changed, tmp_path, quiet=True)


@dataclass(frozen=True)
class FixedSeedsConfig:
    """A case study's config without ``first_seed`` or ``evaluation``."""

    arms: tuple[str, ...] = ("uniform",)
    seeds: int = 1
    steps: int = 50
    workers: int = 1
    policy: PolicyConfig = field(default_factory=PolicyConfig)


registry.register(
    dataclasses.replace(CASE_STUDY, name="fixed-seeds", config_class=FixedSeedsConfig)
)


@pytest.mark.parametrize(
    ("flag", "message"),
    [
        (
            ["--first-seed", "3"],
            "--first-seed: case study 'fixed-seeds' has no setting 'first_seed'",
        ),
        (["--eval-every", "10"], "--eval-every: case study 'fixed-seeds' has no evaluation"),
    ],
)
def test_a_flag_for_a_setting_the_case_study_lacks_is_a_clear_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], flag: list[str], message: str
) -> None:
    assert main(["experiment", "fixed-seeds", *flag, "--out", str(tmp_path)]) == 2
    assert message in capsys.readouterr().err

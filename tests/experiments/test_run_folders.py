"""Run folders are data: corrupted or partial records are named and redone (experiment) or
refused (report, summary); configs build every arm before any run; case studies are found by
module path without PYTHONPATH, and refuse arms they do not know."""

from __future__ import annotations

import contextlib
import io
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from stlreward.cli.main import main
from stlreward.experiments import arms
from stlreward.experiments.config import ConfigError, from_mapping
from stlreward.experiments.records import RESULT_FILE, CorruptRecordError, ExperimentError
from stlreward.experiments.sweep_config import sweep_from_mapping
from stlreward.studies.cartpole import CartPoleConfig
from tests.experiments.test_case_registry import CASE_STUDY, RandomConfig

CORRUPTIONS = {
    "truncated": lambda text: text[: len(text) // 2],
    "empty": lambda text: "",
    "garbage": lambda text: "\x00\xffnot json",
    "a list": lambda text: "[]",
    "null result": lambda text: json.dumps({**json.loads(text), "result": None}),
    "no spec": lambda text: json.dumps({"result": {}}),
}


def _experiment(tmp_path: Path) -> RandomConfig:
    config = RandomConfig(seeds=2, steps=40)
    CASE_STUDY.run_experiment(config, tmp_path, quiet=True)
    return config


@pytest.mark.parametrize("corruption", sorted(CORRUPTIONS))
def test_a_corrupted_record_is_named_and_its_run_redone(tmp_path, capsys, corruption):
    config = _experiment(tmp_path)
    result = tmp_path / "uniform__seed1" / RESULT_FILE
    intact = json.loads(result.read_text())
    result.write_text(CORRUPTIONS[corruption](result.read_text()), encoding="latin-1")
    with pytest.raises(CorruptRecordError, match=f"{result}"):
        CASE_STUDY.report(tmp_path, config, "")  # a report refuses it
    CASE_STUDY.run_experiment(config, tmp_path, quiet=True)
    assert f"{result}" in capsys.readouterr().err
    redone = json.loads(result.read_text())
    assert redone["spec"] == intact["spec"]
    assert redone["result"] == intact["result"]  # the same seed gives the same run


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        (lambda result: result.pop("length"), "has no metric 'length', which the other runs"),
        (lambda result: result.update(length="abc"), "metric 'length' is 'abc', not a number"),
    ],
)
def test_a_metric_missing_or_not_a_number_is_an_error_not_a_smaller_mean(tmp_path, edit, match):
    config = _experiment(tmp_path)
    path = tmp_path / "uniform__seed1" / RESULT_FILE
    record = json.loads(path.read_text())
    edit(record["result"])
    path.write_text(json.dumps(record))
    with pytest.raises(ExperimentError, match=match):
        CASE_STUDY.report(tmp_path, config, "")


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("step,length\n40,1.5\n80", "line 3 has fewer cells"),
        ("step,length\n40,abc\n", "line 2, column 'length' holds 'abc'"),
        ("step\n40\n", "has no column 'length'"),
    ],
)
def test_a_truncated_eval_log_is_named(tmp_path, text, match):
    config = _experiment(tmp_path)
    (tmp_path / "biased__seed0" / "eval.csv").write_text(text)
    with pytest.raises(ExperimentError, match=match):
        CASE_STUDY.report(tmp_path, config, "")


def _cli(*args: str) -> tuple[int, list[str]]:
    stderr = io.StringIO()
    with contextlib.redirect_stderr(stderr), contextlib.redirect_stdout(io.StringIO()):
        status = main(list(args))
    return status, stderr.getvalue().splitlines()


@pytest.mark.parametrize("corruption", ["truncated", "a list", "grid of a number", "no base"])
def test_summary_of_a_corrupted_sweep_record_exits_2_with_one_line(tmp_path, corruption):
    sweep = tmp_path / "random.toml"
    sweep.write_text('experiment = "random-cartpole"\n[base]\nseeds = 1\nsteps = 30\n')
    out = tmp_path / "out"
    assert _cli("sweep", str(sweep), "--out", str(out))[0] == 0
    saved = out / "sweep.json"
    data = json.loads(saved.read_text())
    saved.write_text(
        {
            "truncated": saved.read_text()[:20],
            "a list": "[]",
            "grid of a number": json.dumps({**data, "grid": 3}),
            "no base": json.dumps({k: v for k, v in data.items() if k != "base"}),
        }[corruption]
    )
    status, lines = _cli("summary", str(out))
    assert status == 2
    assert len(lines) == 1
    assert lines[0].startswith("stlreward: error: ")
    assert "sweep.json" in lines[0]


def test_summary_refuses_a_corrupted_run_record(tmp_path):
    sweep = tmp_path / "random.toml"
    sweep.write_text('experiment = "random-cartpole"\n[base]\nseeds = 1\nsteps = 30\n')
    out = tmp_path / "out"
    assert _cli("sweep", str(sweep), "--out", str(out))[0] == 0
    (out / "uniform__seed0" / RESULT_FILE).write_text("{")
    status, lines = _cli("summary", str(out))
    assert status == 2
    assert len(lines) == 1
    assert "uniform__seed0/result.json is not valid JSON" in lines[0]


@pytest.mark.parametrize(
    ("setting", "match"),
    [
        ({"learner": {"gamma": 1.5}}, "learner: DQN settings out of range: gamma=1.5"),
        ({"learner": {"learning_rate": 0.0}}, "learning_rate=0.0"),
        ({"learner": {"exploration_final_eps": 2.0}}, "exploration_final_eps=2.0"),
        ({"shaping": {"semantics": "classical"}}, "arm 'bhnr' cannot be built: .*'worst'"),
        ({"shaping": {"partial_length": 0}}, "arm 'bhnr' cannot be built: .*partial_length"),
        ({"shaping": {"spec": "G(x <"}}, "arm 'bhnr' cannot be built"),
        ({"shaping": {"scales": {"zzz": 1.0}}}, "'zzz', a signal the spec does not read"),
    ],
)
def test_a_cartpole_config_that_cannot_run_is_refused_when_made(setting, match):
    with pytest.raises(ConfigError, match=match):
        from_mapping(CartPoleConfig, setting)


def test_sweep_dry_run_builds_every_cells_objects(tmp_path):
    # The second cell cannot run: the dry run says so, naming the cell's setting.
    data = {"experiment": "cartpole", "grid": {"shaping.partial_length": [15, 0]}}
    with pytest.raises(ConfigError, match="partial_length.*cannot be built"):
        sweep_from_mapping(data)
    sweep = tmp_path / "bad.toml"
    sweep.write_text('experiment = "cartpole"\n[grid]\nshaping.semantics = ["classical"]\n')
    status, lines = _cli("sweep", str(sweep), "--dry-run")
    assert status == 2
    assert len(lines) == 1
    assert "'worst'" in lines[0]


def test_a_bad_arm_is_refused_before_its_batch_runs():
    # Before, vanilla shared a batch with the unbuildable arm and failed with it.
    with pytest.raises(ConfigError, match="'bhnr_scaled' needs shaping.scales"):
        from_mapping(CartPoleConfig, {"arms": ["vanilla", "bhnr_scaled"]})


def test_the_scaled_arm_without_scales_is_the_packages_error():
    with pytest.raises(ConfigError, match="'bhnr_scaled' needs shaping.scales"):
        arms.make_shaper("bhnr_scaled", CartPoleConfig().shaping, 0.02)


def test_an_arms_typo_is_refused_by_a_users_case_study(tmp_path):
    status, lines = _cli(
        "experiment", "random-cartpole", "--arms", "uniform,biassed", "--out", str(tmp_path)
    )
    assert status == 2
    assert lines == [
        "stlreward: error: case study 'random-cartpole' has no arm 'biassed'; known: "
        "uniform, biased"
    ]
    assert not list(tmp_path.glob("*/result.json"))


STUDY = """
from dataclasses import dataclass
from stlreward.experiments.registry import CaseStudy
from stlreward.experiments.report import Metric


@dataclass(frozen=True)
class Config:
    arms: tuple = ("only",)
    seeds: int = 1
    steps: int = 1
    workers: int = 1


def train(spec, context):
    return {"value": float(spec.seed)}


def report(root, config, command):
    path = root / "report.md"
    path.write_text("done")
    return path


CASE_STUDY = CaseStudy("mine", Config, train, report, (Metric("value", "value"),), ())
"""


def test_a_case_study_next_to_the_sweep_file_is_found_without_pythonpath(tmp_path):
    (tmp_path / "mystudy.py").write_text(STUDY)
    (tmp_path / "mine.toml").write_text('experiment = "mystudy:CASE_STUDY"\n')
    env = {key: value for key, value in os.environ.items() if key != "PYTHONPATH"}
    script = Path(sys.executable).with_name("stlreward")
    result = subprocess.run(
        [str(script), "sweep", "mine.toml", "--dry-run"],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        check=False,
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.split() == ["only__seed0"]

"""Sweeps: grid files to cells and run ids, checks of the grid, resuming, the summary, the CLI.

This module is also a tiny case study (``CASE_STUDY``, sweep files name it by where it is) whose
runs take milliseconds; worker processes and Ray tasks import its run function by name, as they
import ``stlreward.studies.cartpole``'s.
"""

from __future__ import annotations

import dataclasses
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest

from stlreward.cli.main import main
from stlreward.experiments import arms
from stlreward.experiments.backends import LocalBackend
from stlreward.experiments.config import ConfigError, from_mapping
from stlreward.experiments.records import (
    FAILED_FILE,
    RESULT_FILE,
    ExperimentError,
    RunContext,
    RunSpec,
)
from stlreward.experiments.registry import CaseStudy
from stlreward.experiments.report import Metric, write_report
from stlreward.experiments.stats import mean_ci
from stlreward.experiments.sweep import (
    SUMMARY_FILE,
    SWEEP_FILE,
    load_sweep,
    run_sweep,
    summarize,
    sweep_from_mapping,
)

ROOT = Path(__file__).resolve().parents[2]
EXPERIMENT = "tests.experiments.test_sweep:CASE_STUDY"


# ----------------------------------------------------------------------------------------------
# The tiny case study


@dataclass(frozen=True)
class TinyLearner:
    rate: float = 1.0
    width: int = 2
    net_arch: tuple[int, ...] = (4, 4)


@dataclass(frozen=True)
class TinyConfig:
    arms: tuple[str, ...] = ("plain", "shaped")
    seeds: int = 2
    steps: int = 4
    workers: int = 1
    rate: float = 1.0
    spec: str = "G(x < 1)"
    sleep: float = 0.0
    flaky: str = ""
    """a folder: the seed-0 runs fail on their first attempt, leaving a marker there"""
    flaky_exit: bool = False
    """fail by killing the run's process (a lost worker) rather than raising"""
    learner: TinyLearner = field(default_factory=TinyLearner)

    def __post_init__(self) -> None:
        if self.rate * self.learner.rate > 10:
            raise ConfigError("rate × learner.rate must be at most 10")


METRICS = (Metric("score", "score"), Metric("solved_at", "steps to solve", "{:.0f}"))
PANELS = (("score", "evaluation score"),)


def train(spec: RunSpec, context: RunContext) -> dict[str, Any]:
    config = from_mapping(TinyConfig, {**spec.params, "arms": [spec.arm], "seeds": 1})
    if config.flaky and spec.seed == 0:
        marker = Path(config.flaky) / spec.run_id
        if not marker.exists():
            marker.touch()
            if config.flaky_exit:
                os._exit(1)
            raise RuntimeError("first attempt fails")
    time.sleep(config.sleep)
    score = (spec.seed + 1) * config.rate * config.learner.rate * config.learner.width
    score += 1.0 if spec.arm == "shaped" else 0.0
    half = config.steps // 2
    (context.dir / "episodes.csv").write_text(
        f"step,length\n{half},{score / 2}\n{config.steps},{score}\n"
    )
    (context.dir / "eval.csv").write_text(
        f"step,score\n{half},{score / 2}\n{config.steps},{score}\n"
    )
    context.progress(config.steps, config.steps)
    return {"score": score, "solved_at": None if spec.seed == 0 else float(config.steps)}


def report(root: Path, config: TinyConfig, command: str) -> Path:
    path = root / "report.md"
    path.write_text(write_report(root, METRICS, PANELS, config.steps, "tiny", "tiny.png")[1])
    return path


CASE_STUDY = CaseStudy(
    name="tiny",
    config_class=TinyConfig,
    train=train,
    report=report,
    metrics=METRICS,
    panels=PANELS,
)


def plain_ignores_rate(arm: str, key: str) -> bool:
    return arm != "plain" or key != "rate"


SHARING = dataclasses.replace(CASE_STUDY, reads=plain_ignores_rate)
"""The tiny case study, but its arm "plain" does not read the setting ``rate``."""


def tiny(grid: dict[str, Any], **base: Any) -> dict[str, Any]:
    """A sweep mapping of the tiny case study."""
    return {"experiment": EXPERIMENT, "base": base, "grid": grid}


def finished(root: Path) -> list[str]:
    return sorted(path.parent.name for path in root.glob(f"*/{RESULT_FILE}"))


# ----------------------------------------------------------------------------------------------
# Cells and run ids


def test_every_cell_arm_and_seed_is_a_run_tagged_with_its_cell() -> None:
    sweep = sweep_from_mapping(tiny({"learner": {"rate": [1, 2]}, "rate": [0.5]}, seeds=2))
    ids = [spec.run_id for spec in sweep.run_specs()]
    assert len(ids) == len(set(ids)) == 2 * 2 * 2
    assert ids[:3] == [
        "plain__learner.rate=1.0__rate=0.5__seed0",  # two settings named rate: dotted paths
        "plain__learner.rate=1.0__rate=0.5__seed1",
        "shaped__learner.rate=1.0__rate=0.5__seed0",
    ]
    specs = {spec.run_id: spec for spec in sweep.run_specs()}
    params = specs["shaped__learner.rate=2.0__rate=0.5__seed1"].params
    assert params["learner"]["rate"] == 2.0
    assert params["rate"] == 0.5
    assert params["steps"] == 4  # the base settings, in every cell


def test_several_grids_are_their_cells_each_with_its_own_arms_and_seeds() -> None:
    grids = [
        {"arms": ["plain"]},
        {"arms": ["shaped"], "seeds": 1, "rate": [0.5, 2]},
        {"arms": ["shaped"], "learner": {"width": [3]}},
    ]
    sweep = sweep_from_mapping(tiny(grids, seeds=2))  # type: ignore[arg-type]
    assert not sweep.is_product
    assert [cell.tag for cell in sweep.cells] == [
        "plain",
        "shaped__rate=0.5",
        "shaped__rate=2.0",
        "shaped__width=3",
    ]
    assert [spec.run_id for spec in sweep.run_specs()] == [
        "plain__seed0",
        "plain__seed1",
        "shaped__rate=0.5__seed0",  # that grid's one seed
        "shaped__rate=2.0__seed0",
        "shaped__width=3__seed0",
        "shaped__width=3__seed1",
    ]
    specs = {spec.run_id: spec for spec in sweep.run_specs()}
    assert specs["shaped__width=3__seed1"].params["rate"] == 1.0  # the base's, not swept here
    assert specs["shaped__width=3__seed1"].params["learner"]["width"] == 3
    assert dict(sweep.grid) == {"rate": (0.5, 2.0), "learner.width": (3,)}


def test_grids_that_give_two_cells_the_same_settings_are_refused() -> None:
    with pytest.raises(ConfigError, match="grid 3: two grids give a cell the same arms and"):
        sweep_from_mapping(tiny([{"rate": [1]}, {"rate": [2]}, {"rate": [1]}]))  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="grid 2: rate is set in both base and grid"):
        sweep_from_mapping(tiny([{"arms": ["plain"]}, {"rate": [2]}], rate=3.0))  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="lists no grid"):
        sweep_from_mapping(tiny([]))  # type: ignore[arg-type]


def test_a_sweep_of_several_grids_runs_resumes_and_summarises(tmp_path: Path) -> None:
    grids = [{"arms": ["plain"]}, {"arms": ["shaped"], "seeds": 1, "rate": [0.5, 2]}]
    sweep = sweep_from_mapping(tiny(grids, seeds=2))  # type: ignore[arg-type]
    run_sweep(sweep, tmp_path, quiet=True)
    assert finished(tmp_path) == [
        "plain__seed0",
        "plain__seed1",
        "shaped__rate=0.5__seed0",
        "shaped__rate=2.0__seed0",
    ]
    result = json.loads((tmp_path / "shaped__rate=2.0__seed0" / RESULT_FILE).read_text())
    assert result["result"]["score"] == 1 * 2.0 * 1.0 * 2 + 1
    stamps = {p: p.stat().st_mtime_ns for p in tmp_path.glob(f"*/{RESULT_FILE}")}
    run_sweep(sweep, tmp_path, quiet=True)  # the same sweep again: nothing is redone
    assert all(p.stat().st_mtime_ns == stamp for p, stamp in stamps.items())
    text = summarize(tmp_path).read_text()
    assert "Finished runs: 4 of 4" in text
    assert "2 grids" in text
    assert "sensitivity-" not in text  # not a product: no setting's effect along the others
    for tag in ("plain", "shaped__rate=0.5", "shaped__rate=2.0"):
        assert f"### {tag}\n" in text


def test_dotted_and_nested_grid_keys_are_the_same_sweep() -> None:
    nested = sweep_from_mapping(tiny({"learner": {"width": [2, 3]}}))
    dotted = sweep_from_mapping(tiny({"learner.width": [2, 3]}))
    assert nested.run_specs() == dotted.run_specs()
    assert [cell.tag for cell in nested.cells] == ["width=2", "width=3"]


def test_lists_and_long_values_get_readable_unique_labels() -> None:
    sweep = sweep_from_mapping(
        tiny({"learner.net_arch": [[8], [16, 16]], "spec": ["G(x < 1)", "F(x > 2)"]}, seeds=1)
    )
    tags = [cell.tag for cell in sweep.cells]
    assert tags[0].startswith("net_arch=8__spec=h")
    assert tags[2].startswith("net_arch=16-16__spec=h")
    assert len(set(tags)) == 4
    assert all(len(tag) < 40 for tag in tags)


def test_no_grid_is_one_cell_of_the_base_settings() -> None:
    sweep = sweep_from_mapping(tiny({}, arms=["shaped"], seeds=1))
    assert [spec.run_id for spec in sweep.run_specs()] == ["shaped__seed0"]


@pytest.mark.parametrize(
    ("data", "message"),
    [
        (tiny({"learner": {"rat": [1]}}), r"grid learner.rat: learner has no setting 'rat'; known"),
        (tiny({"ratee": [1]}), r"the config has no setting 'ratee'"),
        (tiny({"learner": [1]}), r"grid learner is a section; sweep one of its settings"),
        (tiny({"rate.x": [1]}), r"grid rate.x: rate is a setting"),
        (tiny({"seeds": [1, 2]}), r"arms and seeds are every cell's own axes"),
        (tiny({"rate": []}), r"grid rate must be a non-empty list of values"),
        (tiny({"rate": 1.0}), r"grid rate must be a non-empty list of values, received 1.0"),
        (tiny({"rate": [1, 1.0]}), r"grid rate lists 1.0 twice"),
        (tiny({"rate": ["fast"]}), r"grid rate: rate must be float, received 'fast'"),
        (tiny({"rate": [1]}, rate=2.0), r"rate is set in both base and grid"),
        (tiny({}, stepz=3), r"base: unknown key 'stepz'"),
        (tiny({"rate": [20]}), r"grid rate: rate × learner.rate must be at most 10"),
        (
            tiny({"rate": [1, 5], "learner.rate": [1, 5]}),
            r"cell rate=5.0__learner.rate=5.0: rate × learner.rate must be at most 10",
        ),
        ({**tiny({}), "num_cpu": 2}, r"unknown key 'num_cpu'; known: experiment, num_cpus"),
        ({**tiny({}), "num_cpus": 0}, r"num_cpus must be positive"),
        ({**tiny({}), "experiment": "cartpol"}, r"unknown experiment 'cartpol'; known: cartpole"),
        ({**tiny({}), "experiment": "nowhere.at_all:C"}, r"no module 'nowhere.at_all'"),
        ({**tiny({}), "experiment": "tests.experiments:C"}, r"experiments has no CaseStudy C"),
    ],
)
def test_a_grid_that_does_not_fit_the_config_is_refused(data: dict, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        sweep_from_mapping(data, where="sweep.toml")


def test_the_cartpole_example_sweeps_partial_length() -> None:
    sweep = load_sweep(ROOT / "examples" / "sweeps" / "cartpole_partial_length.toml")
    ids = [spec.run_id for spec in sweep.run_specs()]
    assert len(ids) == 3 * 5 + 5  # bhnr in each cell; vanilla reads no shaping setting
    assert "bhnr__partial_length=15__seed3" in ids
    assert "vanilla__seed3" in ids
    bhnr = [spec for spec in sweep.run_specs() if spec.arm == "bhnr"]
    assert {spec.params["shaping"]["partial_length"] for spec in bhnr} == {5, 15, 50}


def test_cartpole_grid_keys_are_checked_against_its_config() -> None:
    data = {"experiment": "cartpole", "grid": {"shaping": {"partial_lenght": [5]}}}
    with pytest.raises(
        ConfigError, match="shaping has no setting 'partial_lenght'; known:.*partial_length"
    ):
        sweep_from_mapping(data)
    data = {
        "experiment": "cartpole",
        "base": {"shaping": {"terminal_reward": -1.0}},  # "worst" is undefined under both
        "grid": {"shaping.semantics": ["classical", "smooth"]},
    }
    sweep = sweep_from_mapping(data)
    assert [cell.tag for cell in sweep.cells] == ["semantics=classical", "semantics=smooth"]


def test_a_grid_over_the_mean_and_sum_semantics_builds_their_bhnr_shapers() -> None:
    import numpy as np

    import stlreward as sr
    from stlreward.studies.cartpole import DT, SPEC

    data = {
        "experiment": "cartpole",
        "base": {"arms": ["bhnr"], "seeds": 1, "shaping": {"terminal_reward": -1.0}},
        "grid": {"shaping.semantics": ["agm", "cumulative"]},
    }
    sweep = sweep_from_mapping(data)
    assert [cell.tag for cell in sweep.cells] == ["semantics=agm", "semantics=cumulative"]
    partial = {"x": np.linspace(-0.2, 0.6, 15), "x_dot": np.zeros(15), "theta": np.zeros(15)}
    for cell, name in zip(sweep.cells, ("agm", "cumulative"), strict=True):
        shaper = arms.make_shaper("bhnr", cell.config.shaping, DT)
        assert isinstance(shaper, sr.BHNR)
        assert shaper.plan.algebra == sr.compile_formula("x > 0", name).algebra
        assert shaper.resolve_terminal_reward() == -1.0
        rewards = shaper.rewards(partial)
        assert rewards.shape == (15,)
        assert np.isfinite(rewards).all()
        assert shaper.spec == sr.parse(SPEC)
        np.testing.assert_array_equal(rewards, sr.robustness(shaper.phi, partial, name, DT))


def test_vanilla_under_a_grid_of_shaping_settings_is_one_run_of_every_cell() -> None:
    data = {
        "experiment": "cartpole",
        "base": {"arms": ["vanilla", "bhnr"], "seeds": 1},
        "grid": {"shaping.partial_length": [5, 15]},
    }
    sweep = sweep_from_mapping(data)
    assert [spec.run_id for spec in sweep.run_specs()] == [
        "vanilla__seed0",
        "bhnr__partial_length=5__seed0",
        "bhnr__partial_length=15__seed0",
    ]
    first, second = (sweep.cell_specs(cell) for cell in sweep.cells)
    assert first[0] == second[0]  # vanilla: the same run in both cells
    assert "partial_length" not in first[0].params["shaping"]
    assert first[1].params["shaping"]["partial_length"] == 5


def test_a_grid_of_shaping_settings_trains_vanilla_once(tmp_path: Path) -> None:
    data = {
        "experiment": "cartpole",
        "base": {"arms": ["vanilla", "bhnr"], "seeds": 1},
        "grid": {"shaping.partial_length": [5, 15]},
    }
    sweep = sweep_from_mapping(data)
    trained = []

    def count(spec: RunSpec, context: RunContext) -> dict[str, Any]:
        trained.append(spec.run_id)
        return {"length": 1.0}

    counting = dataclasses.replace(sweep, case=dataclasses.replace(sweep.case, train=count))
    run_sweep(counting, tmp_path, backend=LocalBackend(1), quiet=True)
    assert sorted(trained) == sorted(spec.run_id for spec in sweep.run_specs())
    assert trained.count("vanilla__seed0") == 1


def test_backends_refuse_settings_of_the_other() -> None:
    sweep = sweep_from_mapping(tiny({}))
    with pytest.raises(ExperimentError, match="Ray address applies to the Ray backend"):
        sweep.backend("local", address="auto")
    assert str(sweep.backend("local", workers=3)) == "3 worker(s)"


# ----------------------------------------------------------------------------------------------
# Running and resuming


def test_a_sweep_runs_every_cell_and_resumes_only_what_is_missing(tmp_path: Path) -> None:
    small = sweep_from_mapping(tiny({"rate": [1, 2]}, seeds=1))
    run_sweep(small, tmp_path, quiet=True)
    assert finished(tmp_path) == [
        "plain__rate=1.0__seed0",
        "plain__rate=2.0__seed0",
        "shaped__rate=1.0__seed0",
        "shaped__rate=2.0__seed0",
    ]
    stamps = {p: p.stat().st_mtime_ns for p in tmp_path.glob(f"*/{RESULT_FILE}")}
    bigger = sweep_from_mapping(tiny({"rate": [1, 2, 3]}, seeds=2))
    records = run_sweep(bigger, tmp_path, quiet=True)
    assert len(records) == len(finished(tmp_path)) == 3 * 2 * 2
    assert all(p.stat().st_mtime_ns == stamp for p, stamp in stamps.items())  # not redone
    result = json.loads((tmp_path / "shaped__rate=3.0__seed1" / RESULT_FILE).read_text())
    assert result["result"]["score"] == 2 * 3.0 * 1.0 * 2 + 1
    saved = json.loads((tmp_path / SWEEP_FILE).read_text())
    assert saved["grid"] == [{"setting": "rate", "values": [1.0, 2.0, 3.0]}]
    assert saved["base"]["seeds"] == 2


def test_other_base_settings_in_the_same_folder_are_refused(tmp_path: Path) -> None:
    run_sweep(sweep_from_mapping(tiny({"rate": [1]}, seeds=1)), tmp_path, quiet=True)
    with pytest.raises(ExperimentError, match="other settings"):
        run_sweep(sweep_from_mapping(tiny({"rate": [1]}, seeds=1, steps=8)), tmp_path, quiet=True)


def test_other_settings_in_the_same_folder_are_named(tmp_path: Path) -> None:
    run_sweep(sweep_from_mapping(tiny({}, seeds=1, learner={"width": 3})), tmp_path, quiet=True)
    other = sweep_from_mapping(tiny({}, seeds=1, learner={"width": 4}))
    with pytest.raises(ExperimentError, match="other settings: learner.width is 3 there and 4 now"):
        run_sweep(other, tmp_path, quiet=True)


def test_a_failed_run_is_recorded_and_retried_by_the_next_start(tmp_path: Path) -> None:
    sweep = sweep_from_mapping(tiny({"rate": [1, 2]}, flaky=str(tmp_path)))
    out = tmp_path / "sweep"
    records = run_sweep(sweep, out, quiet=True)
    assert len(records) == 8 - 4  # the seed-0 runs fail once
    failed = json.loads((out / "plain__rate=1.0__seed0" / FAILED_FILE).read_text())
    assert "RuntimeError: first attempt fails" in failed["error"]
    assert len(run_sweep(sweep, out, quiet=True)) == 8
    assert len(finished(out)) == 8


def test_a_killed_sweep_resumes_without_losing_or_duplicating_runs(tmp_path: Path) -> None:
    """SIGKILL the driver and its workers midway (local backend, 2 workers), start again."""
    data = tiny({"rate": [1, 2], "learner.width": [2, 3]}, seeds=1, sleep=0.5)
    script = textwrap.dedent(
        f"""
        import sys
        sys.path.insert(0, {str(ROOT)!r})
        from stlreward.experiments.backends import LocalBackend
        from stlreward.experiments.sweep import run_sweep, sweep_from_mapping
        sweep = sweep_from_mapping({data!r})
        run_sweep(sweep, {str(tmp_path)!r}, backend=LocalBackend(2))
        """
    )
    driver = subprocess.Popen(
        [sys.executable, "-c", script], stderr=subprocess.PIPE, text=True, start_new_session=True
    )
    deadline = time.time() + 60
    while len(finished(tmp_path)) < 2 and time.time() < deadline:
        time.sleep(0.05)
    os.killpg(driver.pid, signal.SIGKILL)
    driver.wait()
    before = finished(tmp_path)
    assert 2 <= len(before) < 8
    sweep = sweep_from_mapping(data)
    records = run_sweep(sweep, tmp_path, quiet=True)
    ids = [spec.run_id for spec in sweep.run_specs()]
    assert sorted(RunSpec(**r["spec"]).run_id for r in records) == sorted(ids)
    assert finished(tmp_path) == sorted(ids)
    assert not list(tmp_path.glob("*/.*.tmp"))


# ----------------------------------------------------------------------------------------------
# The summary


def test_summary_tables_and_figures_per_cell_with_confidence_intervals(tmp_path: Path) -> None:
    sweep = sweep_from_mapping(tiny({"rate": [1, 2, 4], "learner.width": [2, 3]}, seeds=3))
    run_sweep(sweep, tmp_path, quiet=True)
    text = summarize(tmp_path).read_text()
    assert "Finished runs: 36 of 36" in text
    assert "`rate` = 1.0, 2.0, 4.0; `learner.width` = 2, 3" in text
    for name in ("rate", "width"):
        assert f"![sensitivity to {name}](sensitivity-{name}.png)" in text
        assert (tmp_path / f"sensitivity-{name}.png").read_bytes()[:4] == b"\x89PNG"
    for cell in sweep.cells:
        assert f"### {cell.tag}\n" in text
        assert (tmp_path / f"learning-{cell.tag}.png").exists()
    # the shaped arm of rate=2, width=3: scores (seed + 1) · 2 · 3 + 1 over seeds 0, 1, 2
    mean, low, high = mean_ci([7.0, 13.0, 19.0])
    section = text.split("### rate=2.0__width=3\n")[1].split("###")[0]
    assert f"| shaped | 3 | {mean:.1f} [{low:.1f}, {high:.1f}] | 4 [4, 4] (2/3) |" in section


def test_summary_covers_the_runs_finished_so_far(tmp_path: Path) -> None:
    sweep = sweep_from_mapping(tiny({"rate": [1, 2]}, seeds=2))
    run_sweep(sweep, tmp_path, quiet=True)
    for run in tmp_path.glob("*rate=2.0__seed1"):  # as if these had not finished yet
        (run / RESULT_FILE).unlink()
    text = summarize(tmp_path, metrics=["score"]).read_text()
    assert "Finished runs: 6 of 8" in text
    assert "| plain | 1 | 4.0 |" in text.split("### rate=2.0\n")[1]


def test_summary_covers_the_sweep_as_last_defined(tmp_path: Path) -> None:
    """Runs of an earlier grid stay in the folder but are not cells of the current sweep."""
    run_sweep(sweep_from_mapping(tiny({"rate": [1, 2]}, seeds=1)), tmp_path, quiet=True)
    wider = sweep_from_mapping(tiny({"rate": [1, 2], "learner.width": [2, 3]}, seeds=1))
    run_sweep(wider, tmp_path, quiet=True)
    text = summarize(tmp_path).read_text()
    assert "Finished runs: 8 of 8" in text
    assert "### rate=1.0\n" not in text
    assert text.count("\n### ") == 4


def test_a_run_that_cells_share_is_in_each_cells_summary(tmp_path: Path) -> None:
    """The arm plain of ``SHARING`` does not read ``rate``: one run for both cells."""
    data = {"experiment": f"{__name__}:SHARING", "base": {"seeds": 1}, "grid": {"rate": [1, 2]}}
    run_sweep(sweep_from_mapping(data), tmp_path, quiet=True)
    assert finished(tmp_path) == [
        "plain__seed0",
        "shaped__rate=1.0__seed0",
        "shaped__rate=2.0__seed0",
    ]
    text = summarize(tmp_path).read_text()
    assert "Finished runs: 3 of 3" in text
    assert "ran once for the cells that differ only there" in text
    for tag in ("rate=1.0", "rate=2.0"):
        assert "| plain | 1 | 2.0 |" in text.split(f"### {tag}\n")[1].split("###")[0]


def test_summary_errors_name_the_problem(tmp_path: Path) -> None:
    with pytest.raises(ExperimentError, match="is not a sweep folder: it has no sweep.json"):
        summarize(tmp_path)
    run_sweep(sweep_from_mapping(tiny({}, seeds=1)), tmp_path, quiet=True)
    with pytest.raises(ExperimentError, match="unknown metric 'scor'; known: score, solved_at"):
        summarize(tmp_path, metrics=["scor"])


# ----------------------------------------------------------------------------------------------
# The command line


def write_sweep_file(path: Path, grid: str, base: str = "seeds = 1") -> Path:
    path.write_text(f'experiment = "{EXPERIMENT}"\n\n[base]\n{base}\n\n[grid]\n{grid}\n')
    return path


def test_cli_sweep_then_summary(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    config = write_sweep_file(tmp_path / "tiny.toml", "learner.rate = [1, 2]")
    out = tmp_path / "out"
    assert main(["sweep", str(config), "--out", str(out), "--dry-run"]) == 0
    listed = capsys.readouterr().out.split()
    assert listed[0] == "plain__rate=1.0__seed0"
    assert len(listed) == 4
    assert not out.exists()
    assert main(["sweep", str(config), "--out", str(out)]) == 0
    assert "summary: " in capsys.readouterr().err
    assert finished(out) == sorted(listed)
    assert main(["summary", str(out), "--metrics", "score"]) == 0
    assert "## Sensitivity to `learner.rate`" in capsys.readouterr().out
    assert (out / SUMMARY_FILE).exists()


def test_cli_reports_failed_runs_and_bad_files(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    flaky = f'seeds = 2\nflaky = "{tmp_path}"'
    config = write_sweep_file(tmp_path / "flaky.toml", "rate = [1, 2]", flaky)
    assert main(["sweep", str(config), "--out", str(tmp_path / "out")]) == 1
    assert "4 of 8 runs failed" in capsys.readouterr().err
    bad = write_sweep_file(tmp_path / "bad.toml", "learner.rat = [1, 2]")
    assert main(["sweep", str(bad)]) == 2
    assert "learner has no setting 'rat'" in capsys.readouterr().err

import csv
import json
from pathlib import Path

import numpy as np
import pytest
from scipy.stats import mannwhitneyu  # type: ignore[import-untyped]

from research import comparison
from research.__main__ import main
from stlreward.experiments.stats import mean_ci

REACH = "eventually[0:5](norm(pos - goal) <= 0.05)"
RATE = "norm(omega) <= 0.0873"


def write_run(folder: Path, seed: int, hold: float, finished: bool = True) -> None:
    """A run folder: two evaluations (1 M, 2 M), ten logged windows, and its result."""
    folder.mkdir(parents=True)
    with open(folder / "eval.csv", "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=["step", "hold", "final_distance"])
        writer.writeheader()
        writer.writerow({"step": 1_015_808, "hold": hold / 2, "final_distance": 0.1 * seed})
        writer.writerow({"step": 2_007_040, "hold": hold, "final_distance": 0.01 * seed})
    with open(folder / "stl.csv", "w", newline="") as handle:
        columns = ["step", f"binding/{REACH}", f"binding/{RATE}"]
        writer = csv.DictWriter(handle, fieldnames=columns)
        writer.writeheader()
        for window in range(10):
            reach = 1.0 if window < 9 else hold  # only the last tenth counts
            writer.writerow({"step": window, columns[1]: reach, columns[2]: 1 - reach})
    if finished:
        result = {"hold": hold, "success": 1.0, "final_distance": 0.01 * seed}
        result |= {"time_to_goal": None if seed == 0 else 2.0, "rate_violation": 0.5}
        (folder / "result.json").write_text(json.dumps({"result": result}))


@pytest.fixture
def arms(tmp_path: Path) -> list[comparison.Arm]:
    for seed, hold in enumerate((0.9, 1.0, 0.8)):
        write_run(tmp_path / "a" / f"vanilla__seed{seed}", seed, hold)
    for seed, hold in enumerate((0.1, 0.2, 0.3, 0.0)):
        write_run(tmp_path / "b" / f"bhnr__semantics=agm__seed{seed}", seed, hold, seed < 3)
    return [
        comparison.Arm.parse(f"vanilla={tmp_path / 'a'}:vanilla"),
        comparison.Arm.parse(f"{tmp_path / 'b'}:bhnr"),
    ]


def test_an_arm_is_a_label_a_folder_and_a_name(tmp_path: Path) -> None:
    arm = comparison.Arm.parse(f"agm={tmp_path}:bhnr_scaled")
    assert (arm.label, arm.folder, arm.name) == ("agm", tmp_path, "bhnr_scaled")
    assert comparison.Arm.parse(f"{tmp_path}:bhnr").label == "bhnr"
    with pytest.raises(ValueError, match="LABEL=FOLDER:ARM"):
        comparison.Arm.parse("no-arm")


def test_the_final_table_has_each_arms_finished_seeds_and_its_p_against_the_first(
    arms: list[comparison.Arm],
) -> None:
    lines = comparison.final_lines(arms, fly=False)
    vanilla, bhnr = lines[2], lines[3]
    assert vanilla.startswith("| vanilla | 3 | ")
    assert bhnr.startswith("| bhnr | 3 | ")  # the unfinished seed 3 has no result
    mean, low, high = (100 * x for x in mean_ci(np.array([0.1, 0.2, 0.3])))
    p = mannwhitneyu([0.1, 0.2, 0.3], [0.9, 1.0, 0.8]).pvalue
    assert f"{mean:.1f} [{low:.1f}, {high:.1f}] ({p:.2f})" in bhnr
    # time to goal: seed 0 never reached its goal, so two values; success all 1: p = 1
    assert "2.00 [2.00, 2.00] (1.00)" in bhnr
    assert "100.0 [100.0, 100.0] (1.00)" in bhnr


def test_by_step_rows_take_each_runs_evaluation_nearest_the_step(
    arms: list[comparison.Arm],
) -> None:
    lines = comparison.by_step_lines(arms, [1e6, 2e6, 3e6])
    assert lines[2].startswith("| vanilla | 1 M | 3 | ")
    assert any(line.startswith("| bhnr | 2 M | 4 | ") for line in lines)  # running seed too
    assert not any("| 3 M |" in line for line in lines)  # nobody got there
    mean, low, high = (100 * x for x in mean_ci(np.array([0.05, 0.1, 0.15, 0.0])))
    assert f"{mean:.1f} [{low:.1f}, {high:.1f}]" in next(
        line for line in lines if line.startswith("| bhnr | 1 M |")
    )


def test_binding_is_the_share_in_the_last_tenth_averaged_over_seeds(
    arms: list[comparison.Arm],
) -> None:
    shares = comparison.binding_shares(arms[1])
    assert shares[REACH] == pytest.approx(np.mean([0.1, 0.2, 0.3, 0.0]))
    assert shares[RATE] == pytest.approx(1 - np.mean([0.1, 0.2, 0.3, 0.0]))


def test_the_command_prints_the_comparison_and_draws_the_figure(
    arms: list[comparison.Arm], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    sources = [f"{arm.label}={arm.folder}:{arm.name}" for arm in arms]
    figure = tmp_path / "hold.png"
    main(["compare", *sources, "--no-fly", "--steps", "1,2", "--figure", str(figure)])
    out = capsys.readouterr().out
    assert "### Final" in out
    assert "### By step" in out
    assert f"`{REACH}`" in out
    assert figure.read_bytes()[:4] == b"\x89PNG"

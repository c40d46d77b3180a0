import csv
from pathlib import Path

import numpy as np
import pytest

from research import by_step
from research.__main__ import main
from stlreward.experiments.stats import mean_ci


def write_eval(folder: Path, rows: list[dict[str, float]]) -> None:
    folder.mkdir(parents=True)
    with open(folder / "eval.csv", "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=["step", *by_step.METRICS])
        writer.writeheader()
        writer.writerows(rows)


def evaluation(step: float, distance: float, hold: float) -> dict[str, float]:
    return {"step": step, "final_distance": distance, "success": 1.0, "hold": hold, "crash": 0.0}


@pytest.fixture
def experiment(tmp_path: Path) -> Path:
    """Two arms of three seeds, evaluated just past each 500 k steps (as rollouts end)."""
    for arm, offset in (("vanilla", 0.0), ("bhnr", 0.5)):
        for seed in range(3):
            write_eval(
                tmp_path / f"{arm}__seed{seed}",
                [
                    evaluation(507_904, 1.0 + offset + seed, 0.0),
                    evaluation(1_015_808, 0.1 * (seed + 1) + offset, 0.5),
                ],
            )
    return tmp_path


def test_the_evaluations_near_each_multiple_are_kept_by_seed(experiment: Path) -> None:
    table = by_step.read(str(experiment), every=1_000_000)
    # 507 904 is half a period away from any multiple of 1 M: left out
    assert set(table) == {"vanilla", "bhnr"}
    assert list(table["vanilla"]) == [1_000_000]
    assert table["vanilla"][1_000_000][2] == [pytest.approx(0.3), 1.0, 0.5, 0.0]


def test_one_arm_of_a_folder(experiment: Path) -> None:
    assert set(by_step.read(f"{experiment}:bhnr", every=500_000)) == {"bhnr"}


def test_a_row_gives_the_mean_and_interval_over_seeds(experiment: Path) -> None:
    lines = by_step.table(f"{experiment}:vanilla", every=1_000_000)
    mean, low, high = mean_ci(np.array([0.1, 0.2, 0.3]))
    assert lines[2] == (
        f"| vanilla | 1 M | 3 | {mean:.3f} [{low:.3f}, {high:.3f}] | 100.0 [100.0, 100.0] "
        "| 50.0 [50.0, 50.0] | 0.0 [0.0, 0.0] |"
    )
    assert len(lines) == 3


def test_an_arm_against_another_with_common_seeds(experiment: Path, tmp_path: Path) -> None:
    (experiment / "bhnr__seed2").rename(tmp_path / "gone")
    lines = by_step.table(
        f"{experiment}:bhnr", 1_000_000, against=f"{experiment}:vanilla", common_seeds=True
    )
    row = lines[2].split(" | ")
    assert row[2] == "2 / 2"  # seed 2 ran on one side only
    # bhnr is 0.5 m farther on each seed; two seeds a side cannot give p < 0.3
    assert row[3] == "0.650 / 0.150 (0.33)"
    assert row[5] == "50.0 / 50.0 (1.00)"  # equal everywhere: no test, p = 1


def test_the_command_prints_the_table(experiment: Path, capsys: pytest.CaptureFixture[str]) -> None:
    main(["by-step", str(experiment), "--every", "1000000"])
    assert capsys.readouterr().out.splitlines() == by_step.table(str(experiment), 1_000_000)

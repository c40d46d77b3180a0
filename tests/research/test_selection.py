import csv
from pathlib import Path

from research import selection
from stlreward.experiments.records import save_record


def write_csv(path: Path, rows: list[dict[str, float]]) -> None:
    with open(path, "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)


def run(root: Path, seed: int, validation: list[float], held_out: list[float]) -> None:
    """A run that chose the candidate with the best validation hold (the first best)."""
    folder = root / f"vanilla__seed{seed}"
    folder.mkdir(parents=True)
    steps = [1e6 * (k + 1) for k in range(len(validation))]
    write_csv(
        folder / "validation.csv",
        [{"step": s, "hold": h} for s, h in zip(steps, validation, strict=True)],
    )
    write_csv(
        folder / "eval.csv", [{"step": s, "hold": h} for s, h in zip(steps, held_out, strict=True)]
    )
    best = max(range(len(validation)), key=validation.__getitem__)
    result = {"hold": held_out[best], "last_hold": held_out[-1], "selected_step": steps[best]}
    save_record(folder, {"spec": {"arm": "vanilla", "seed": seed}, "result": result})


def test_per_seed_choices_and_the_arms_tally(tmp_path: Path) -> None:
    run(tmp_path, 0, validation=[0.5, 0.9], held_out=[0.4, 0.8])  # chose the last
    run(tmp_path, 1, validation=[0.9, 0.5], held_out=[0.9, 0.6])  # chose better than the last
    run(tmp_path, 2, validation=[0.9, 0.5], held_out=[0.2, 0.7])  # chose worse
    (tmp_path / "no-validation__seed0").mkdir()  # a run without model selection is skipped
    lines = selection.lines(tmp_path)
    assert lines[1] == (
        "vanilla__seed1: chose 1.00 M, hold 90 % (last 60 %); validation/held-out hold per "
        "candidate: 1.00M:90/90 2.00M:50/60"
    )
    tally = lines[3]
    assert tally.startswith("vanilla (3 seeds): hold chosen 63.3 %, last 70.0 %")
    assert "chosen more / as many / fewer: 1 / 1 / 1" in tally
    assert len(lines) == 4

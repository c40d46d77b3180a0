"""What model selection (``evaluation.select_over``) chose in a run, and whether it helped.

For each run folder under ROOT with a ``validation.csv``, prints one line per seed: the step
of the chosen policy, its held-out hold and the last policy's, then the validation hold and
the held-out hold (from ``eval.csv``) of every policy it chose among; then per arm the means
of both, the number of seeds on which the choice held more, as many, or fewer held-out goals
than the last policy, and the correlation over all candidates between validation and held-out
hold (does the validation rank policies as the held-out episodes do?)::

    python docs/results/quadrotor-ablation/selection.py runs/quadrotor-v12
"""

from __future__ import annotations

import argparse
import csv
import json
from collections import defaultdict
from pathlib import Path

import numpy as np


def _rows(path: Path) -> dict[int, dict[str, float]]:
    with open(path) as handle:
        return {
            int(float(r["step"])): {k: float(v) for k, v in r.items()}
            for r in csv.DictReader(handle)
        }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("root", type=Path)
    args = parser.parse_args()
    by_arm: dict[str, list[tuple[float, float]]] = defaultdict(list)
    pairs: dict[str, list[tuple[float, float]]] = defaultdict(list)
    for run in sorted(
        args.root.glob("*/validation.csv"),
        key=lambda p: (p.parent.name.split("__seed")[0], int(p.parent.name.split("__seed")[1])),
    ):
        folder = run.parent
        result_file = folder / "result.json"
        if not result_file.exists():
            continue
        result = json.loads(result_file.read_text())["result"]
        validation, held_out = _rows(run), _rows(folder / "eval.csv")
        arm = folder.name.split("__")[0]
        chosen, last = 100 * result["hold"], 100 * result["last_hold"]
        by_arm[arm].append((chosen, last))
        steps = sorted(validation)
        for step in steps:
            pairs[arm].append((validation[step]["hold"], held_out[step]["hold"]))
        cells = " ".join(
            f"{step / 1e6:.2f}M:{100 * validation[step]['hold']:.0f}"
            f"/{100 * held_out[step]['hold']:.0f}"
            for step in steps
        )
        print(
            f"{folder.name}: chose {result['selected_step'] / 1e6:.2f} M, hold {chosen:.0f} % "
            f"(last {last:.0f} %); validation/held-out hold per candidate: {cells}"
        )
    for arm, rows in by_arm.items():
        chosen, last = np.array(rows).T
        validation, held_out = np.array(pairs[arm]).T
        correlation = np.corrcoef(validation, held_out)[0, 1] if validation.std() > 0 else np.nan
        print(
            f"{arm} ({len(rows)} seeds): hold chosen {chosen.mean():.1f} %, "
            f"last {last.mean():.1f} %; "
            f"chosen more / as many / fewer: {(chosen > last).sum()} / {(chosen == last).sum()} / "
            f"{(chosen < last).sum()}; validation-held-out correlation over candidates "
            f"{correlation:.2f}"
        )


if __name__ == "__main__":
    main()

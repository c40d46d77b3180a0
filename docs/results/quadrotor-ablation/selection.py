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
from collections import defaultdict
from pathlib import Path

import numpy as np

from stlreward.experiments.report import load_runs, read_csv


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("root", type=Path)
    args = parser.parse_args()
    by_arm: dict[str, list[tuple[float, float]]] = defaultdict(list)
    pairs: dict[str, list[tuple[float, float]]] = defaultdict(list)
    for arm, runs in load_runs(args.root).items():
        for folder, record in runs:
            if not (folder / "validation.csv").exists():
                continue
            result = record["result"]
            validation = read_csv(folder / "validation.csv")
            held_out = read_csv(folder / "eval.csv")
            held_out_hold = dict(zip(held_out["step"], held_out["hold"], strict=True))
            chosen, last = 100 * result["hold"], 100 * result["last_hold"]
            by_arm[arm].append((chosen, last))
            candidates = [
                (step, hold, held_out_hold[step])
                for step, hold in zip(validation["step"], validation["hold"], strict=True)
            ]
            pairs[arm].extend((hold, other) for _, hold, other in candidates)
            cells = " ".join(
                f"{step / 1e6:.2f}M:{100 * hold:.0f}/{100 * other:.0f}"
                for step, hold, other in candidates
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

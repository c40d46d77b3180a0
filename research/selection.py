"""What model selection (``evaluation.select_over``) chose in a run, and whether it helped.

For each run folder under ROOT with a ``validation.csv``, one line per seed: the step of the
chosen policy, its held-out hold and the last policy's, then the validation hold and the
held-out hold (from ``eval.csv``) of every policy it chose among; then per arm the means of
both, the number of seeds on which the choice held more, as many, or fewer held-out goals than
the last policy, and the correlation over all candidates between validation and held-out hold
(does the validation rank policies as the held-out episodes do?)::

    python -m research selection runs/quadrotor-design
"""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

import numpy as np

from stlreward.experiments.report import load_runs, read_csv


def lines(root: Path) -> list[str]:
    """The per-seed lines, then the per-arm lines, of the runs under ``root``."""
    out: list[str] = []
    by_arm: dict[str, list[tuple[float, float]]] = defaultdict(list)
    pairs: dict[str, list[tuple[float, float]]] = defaultdict(list)
    for arm, runs in load_runs(root).items():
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
            out.append(
                f"{folder.name}: chose {result['selected_step'] / 1e6:.2f} M, hold {chosen:.0f} % "
                f"(last {last:.0f} %); validation/held-out hold per candidate: {cells}"
            )
    for arm, rows in by_arm.items():
        chosen_holds, last_holds = np.array(rows).T
        validation_holds, held_out_holds = np.array(pairs[arm]).T
        correlation = (
            float(np.corrcoef(validation_holds, held_out_holds)[0, 1])
            if validation_holds.std() > 0
            else float("nan")
        )
        out.append(
            f"{arm} ({len(rows)} seeds): hold chosen {chosen_holds.mean():.1f} %, "
            f"last {last_holds.mean():.1f} %; chosen more / as many / fewer: "
            f"{(chosen_holds > last_holds).sum()} / {(chosen_holds == last_holds).sum()} / "
            f"{(chosen_holds < last_holds).sum()}; validation-held-out correlation over "
            f"candidates {correlation:.2f}"
        )
    return out

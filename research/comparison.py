"""Arms against a reference arm: final metrics, smoothness, by-step table, binding, figure.

Each arm is ``LABEL=FOLDER:ARM`` (a run folder of ``stlreward experiment`` or a sweep and the
arm's name in it; ``FOLDER:ARM`` alone is labelled by the arm). The first arm is the reference
the others are tested against (Mann–Whitney U, two-sided, the seeds as samples)::

    python -m research compare vanilla=runs/sos-vanilla:vanilla agm=runs/sos-agm:bhnr_scaled
    python -m research compare vanilla=runs/v:vanilla agm=runs/a:bhnr_scaled --figure hold.png

- **Final**: every finished run's ``result.json`` (the policy the run reports, chosen on
  validation episodes where the config selects), mean [95 % CI] over seeds: hold, success,
  final distance, time to goal, the share of steps over 5°/s; and the peak body rate (each
  held-out episode's largest, mean over episodes), from the run's saved policy flown again on
  the held-out episodes (``--no-fly`` leaves it out).
- **By step**: hold and final distance at each of ``--steps`` (env steps, in millions), from
  every run's ``eval.csv``, finished or not.
- **Binding**: which conjunct of each arm's spec decided the minimum, as the share of steps in
  the last tenth of the run's logged training (``stl.csv``'s ``binding/…`` columns).
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.stats import mannwhitneyu  # type: ignore[import-untyped]

from research._study import OMEGA, QuadrotorConfig, rollout
from stlreward.experiments.config import from_mapping
from stlreward.experiments.stats import mean_ci
from stlreward.learners.ppo import PPOAgent

FINAL = {
    "hold": ("hold, %", 100.0, 1),
    "success": ("success, %", 100.0, 1),
    "final_distance": ("final distance, m", 1.0, 3),
    "time_to_goal": ("time to goal, s", 1.0, 2),
    "rate_violation": ("steps over 5°/s, %", 100.0, 1),
}
"""result.json's metrics in the final table: heading, factor shown with, digits."""
PEAK = ("peak body rate, rad/s", 1.0, 2)
BY_STEP = {"hold": ("hold, %", 100.0, 1), "final_distance": ("final distance, m", 1.0, 3)}


@dataclass(frozen=True)
class Arm:
    """One arm of the comparison: its label, its runs' folder and its name there."""

    label: str
    folder: Path
    name: str

    @classmethod
    def parse(cls, text: str) -> Arm:
        """``LABEL=FOLDER:ARM`` or ``FOLDER:ARM``."""
        label, _, source = text.rpartition("=")
        folder, _, name = source.rpartition(":")
        if not folder or not name:
            raise ValueError(f"an arm is LABEL=FOLDER:ARM or FOLDER:ARM, received {text!r}")
        return cls(label or name, Path(folder), name)

    def runs(self) -> dict[int, Path]:
        """Each seed's run folder."""
        found = {}
        for path in sorted(self.folder.glob(f"{self.name}__*seed*")):
            seed = path.name.rpartition("seed")[2]
            if seed.isdigit():
                found[int(seed)] = path
        return found

    def results(self) -> dict[int, dict[str, float | None]]:
        """Each finished seed's result metrics."""
        out = {}
        for seed, path in self.runs().items():
            record = path / "result.json"
            if record.exists():
                out[seed] = json.loads(record.read_text())["result"]
        return out


def _values(results: dict[int, dict[str, float | None]], key: str) -> np.ndarray:
    values = [row.get(key) for row in results.values()]
    return np.array([math.nan if v is None else float(v) for v in values], dtype=float)


def _cell(values: np.ndarray, factor: float, digits: int) -> str:
    values = values[np.isfinite(values)]
    if not len(values):
        return "–"
    mean, low, high = (factor * x for x in mean_ci(values))
    return f"{mean:.{digits}f} [{low:.{digits}f}, {high:.{digits}f}]"


def p_value(ours: np.ndarray, theirs: np.ndarray) -> float:
    """Two-sided Mann–Whitney U over the finite values (1 where every value is the same)."""
    ours, theirs = ours[np.isfinite(ours)], theirs[np.isfinite(theirs)]
    if not len(ours) or not len(theirs):
        return math.nan
    if np.all(ours == ours[0]) and np.all(theirs == ours[0]):
        return 1.0
    return float(mannwhitneyu(ours, theirs).pvalue)


def _p(p: float) -> str:
    return "–" if math.isnan(p) else (f"{p:.2g}" if p < 0.01 else f"{p:.2f}")


def peak_rates(arm: Arm) -> dict[int, float]:
    """Each finished seed's peak body rate (rad/s): each held-out episode's largest ‖θ̇‖, mean
    over the episodes, its reported policy flown again (deterministic, as evaluated)."""
    out = {}
    for seed, path in arm.runs().items():
        if not (path / "result.json").exists() or not (path / "policy.pt").exists():
            continue
        # the run's own settings, as its record keeps them (experiment and sweep folders alike)
        params = json.loads((path / "result.json").read_text())["spec"]["params"]
        config = from_mapping(QuadrotorConfig, {**params, "arms": [arm.name], "seeds": 1})
        episodes = rollout(
            PPOAgent.load(path / "policy.pt"),
            config.evaluation,
            config.env,
            config.learner.ppo.gamma,
        )
        rates = np.linalg.norm(episodes.states[:, 1:, OMEGA], axis=-1)
        out[seed] = float(np.mean(np.nanmax(rates, axis=1)))
    return out


def final_lines(arms: Sequence[Arm], fly: bool = True) -> list[str]:
    """The final table: one row per arm, each cell mean [95 % CI] and p against the first."""
    reference = arms[0].results()
    peaks = {arm.label: peak_rates(arm) for arm in arms} if fly else {}
    columns = [*FINAL.values(), *([PEAK] if fly else [])]
    lines = [
        "| arm | seeds | " + " | ".join(f"{heading} (p)" for heading, _, _ in columns) + " |",
        "|---" * (2 + len(columns)) + "|",
    ]
    for arm in arms:
        results = arm.results()
        cells = []
        for key, (_, factor, digits) in FINAL.items():
            ours, theirs = _values(results, key), _values(reference, key)
            p = "" if arm is arms[0] else f" ({_p(p_value(ours, theirs))})"
            cells.append(_cell(ours, factor, digits) + p)
        if fly:
            ours = np.array(list(peaks[arm.label].values()))
            theirs = np.array(list(peaks[arms[0].label].values()))
            p = "" if arm is arms[0] else f" ({_p(p_value(ours, theirs))})"
            cells.append(_cell(ours, *PEAK[1:]) + p)
        lines.append(f"| {arm.label} | {len(results)} | " + " | ".join(cells) + " |")
    return lines


def evaluations(arm: Arm) -> dict[int, dict[float, dict[str, float]]]:
    """Each seed's evaluations: env step to its ``eval.csv`` row."""
    out: dict[int, dict[float, dict[str, float]]] = {}
    for seed, path in arm.runs().items():
        log = path / "eval.csv"
        if not log.exists():
            continue
        with open(log) as handle:
            rows = list(csv.DictReader(handle))
        out[seed] = {float(row["step"]): {k: float(v) for k, v in row.items()} for row in rows}
    return out


def at_step(evals: dict[int, dict[float, dict[str, float]]], step: float, key: str) -> np.ndarray:
    """Each seed's ``key`` at its evaluation nearest ``step`` within 5 % of it (a run that has
    not come that far has none)."""
    values = []
    for rows in evals.values():
        near = [at for at in rows if abs(at - step) <= 0.05 * step]
        if near:
            values.append(rows[min(near, key=lambda at: abs(at - step))][key])
    return np.array(values, dtype=float)


def by_step_lines(arms: Sequence[Arm], steps: Sequence[float]) -> list[str]:
    """Hold and final distance at each step, p against the first arm at the same step."""
    evals = {arm.label: evaluations(arm) for arm in arms}
    headings = [heading for heading, _, _ in BY_STEP.values()]
    lines = [
        "| arm | env steps | seeds | " + " | ".join(f"{h} (p)" for h in headings) + " |",
        "|---" * (3 + len(BY_STEP)) + "|",
    ]
    for arm in arms:
        for step in steps:
            cells, count = [], 0
            for key, (_, factor, digits) in BY_STEP.items():
                ours = at_step(evals[arm.label], step, key)
                theirs = at_step(evals[arms[0].label], step, key)
                count = len(ours)
                p = "" if arm is arms[0] else f" ({_p(p_value(ours, theirs))})"
                cells.append(_cell(ours, factor, digits) + p)
            if count:
                lines.append(
                    f"| {arm.label} | {step / 1e6:g} M | {count} | " + " | ".join(cells) + " |"
                )
    return lines


def binding_shares(arm: Arm, last: float = 0.1) -> dict[str, float]:
    """Each conjunct's share of the steps it decided, over the last ``last`` of every run's
    logged training windows (``stl.csv``), averaged over seeds."""
    per_seed: list[dict[str, float]] = []
    for path in arm.runs().values():
        log = path / "stl.csv"
        if not log.exists():
            continue
        with open(log) as handle:
            rows = list(csv.DictReader(handle))
        columns = [key for key in rows[0] if key.startswith("binding/")] if rows else []
        if not rows or not columns:
            continue
        tail = rows[-max(1, math.ceil(last * len(rows))) :]
        shares = {
            key.removeprefix("binding/"): float(
                np.nanmean([float(row[key]) if row[key] else math.nan for row in tail])
            )
            for key in columns
        }
        per_seed.append(shares)
    if not per_seed:
        return {}
    return {key: float(np.nanmean([s[key] for s in per_seed])) for key in per_seed[0]}


def binding_lines(arms: Sequence[Arm]) -> list[str]:
    """One line per arm: each conjunct's share of the steps it decided, last tenth."""
    lines = []
    for arm in arms:
        shares = binding_shares(arm)
        text = "; ".join(f"`{key}` {100 * share:.0f} %" for key, share in shares.items())
        lines.append(f"- {arm.label}: {text or 'no conjunction (or no stl.csv)'}")
    return lines


def _hold_curve(arm: Arm) -> tuple[np.ndarray, np.ndarray, int] | None:
    """Env steps (M), hold's mean and CI in % at each (``[n, 3]``), and the most seeds seen."""
    evals = evaluations(arm)
    steps = sorted({step for rows in evals.values() for step in rows})
    rows = [(s, at_step(evals, s, "hold")) for s in steps]
    rows = [(s, v) for s, v in rows if len(v) >= 2]
    if not rows:
        return None
    x = np.array([s for s, _ in rows]) / 1e6
    cis = np.array([mean_ci(v) for _, v in rows]) * 100
    return x, cis, max(len(v) for _, v in rows)


def figure(arms: Sequence[Arm], path: Path) -> Path:
    """Hold against env steps, mean over seeds with a 95 % CI band: one panel per arm, each
    beside the reference (the first arm, grey), so that many arms stay readable."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    reference, others = arms[0], list(arms[1:]) or [arms[0]]
    columns = min(len(others), 4)
    rows = math.ceil(len(others) / columns)
    fig, axes = plt.subplots(
        rows,
        columns,
        figsize=(3.2 * columns, 2.6 * rows),
        sharex=True,
        sharey=True,
        squeeze=False,
    )
    base = _hold_curve(reference)
    for axis, arm in zip(axes.flat, others, strict=False):
        if base is not None and arm is not reference:
            x, cis, seeds = base
            axis.plot(x, cis[:, 0], color="0.4", label=f"{reference.label} ({seeds})")
            axis.fill_between(x, cis[:, 1], cis[:, 2], color="0.4", alpha=0.2)
        curve = _hold_curve(arm)
        if curve is not None:
            x, cis, seeds = curve
            axis.plot(x, cis[:, 0], color="C0", label=f"{arm.label} ({seeds})")
            axis.fill_between(x, cis[:, 1], cis[:, 2], color="C0", alpha=0.25)
        axis.set_title(arm.label, fontsize=9)
        axis.set_ylim(-2, 102)
        axis.grid(alpha=0.3)
        axis.legend(fontsize=7, loc="upper left")
    for axis in axes.flat[len(others) :]:
        axis.set_visible(False)
    for axis in axes[-1]:
        axis.set_xlabel("env steps (M)")
    for axis in axes[:, 0]:
        axis.set_ylabel("held-out goals held, %")
    fig.suptitle("hold: mean and 95 % CI over seeds (how many in brackets)", fontsize=9)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def lines(
    arms: Sequence[Arm], steps: Sequence[float], fly: bool = True, figure_path: Path | None = None
) -> list[str]:
    """The whole comparison as Markdown."""
    out = ["### Final", "", *final_lines(arms, fly), "", "### By step", ""]
    out += [*by_step_lines(arms, steps), "", "### Binding conjunct, last tenth of training", ""]
    out += binding_lines(arms)
    if figure_path is not None:
        out += ["", f"![hold against env steps]({figure(arms, figure_path).name})"]
    return out

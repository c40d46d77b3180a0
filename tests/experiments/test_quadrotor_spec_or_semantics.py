"""The quadrotor's spec-or-semantics comparison: its sweep file and its per-arm configs agree.

The results page cites both: the sweep file runs the whole table in one command, and the
per-arm configs (``stlreward experiment quadrotor --config ...``) are how its runs were made.
"""

from __future__ import annotations

from pathlib import Path

from stlreward.experiments.config import load_config
from stlreward.experiments.sweep_config import load_sweep

ROOT = Path(__file__).resolve().parents[2]
SWEEP = ROOT / "examples" / "sweeps" / "quadrotor_spec_or_semantics.toml"
CONFIGS = ROOT / "examples" / "configs" / "quadrotor_spec_or_semantics"


def test_every_cell_of_the_sweep_is_one_committed_config_and_every_config_a_cell() -> None:
    sweep = load_sweep(SWEEP)
    configs = {
        path.stem: load_config(sweep.case.config_class, path) for path in CONFIGS.glob("*.toml")
    }
    matched = set()
    for cell in sweep.cells:
        arms = cell.config.arms
        same = [
            name
            for name, config in configs.items()
            if config.arms == cell.config.arms
            and all(
                getattr(config, field) == getattr(cell.config, field)
                for field in ("env", "learner", "evaluation", "steps", "seeds", "first_seed")
            )
            # vanilla reads no shaping setting (the case study's `reads`)
            and (arms == ("vanilla",) or config.shaping == cell.config.shaping)
        ]
        assert len(same) == 1, f"cell {cell.tag} matches {same}"
        matched.add(same[0])
    assert matched == set(configs)


def test_the_comparison_draws_independent_env_streams_on_the_comparisons_seeds() -> None:
    sweep = load_sweep(SWEEP)
    for cell in sweep.cells:
        assert cell.config.learner.ppo.env_seeding == "independent"
        assert (cell.config.first_seed, cell.config.steps) == (70, 8_000_000)

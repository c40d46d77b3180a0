from pathlib import Path

import pytest

from stlreward.experiments.sweep_config import load_sweep

ABLATIONS = Path(__file__).parents[2] / "research" / "ablations"


@pytest.mark.parametrize("path", sorted(ABLATIONS.glob("*.toml")), ids=lambda path: path.stem)
def test_every_ablation_is_a_sweep_whose_rows_are_runs(path: Path) -> None:
    """Each grid table is a row of the ablation: the sweep builds every run's config (as
    ``stlreward sweep --dry-run`` does), and every row has runs of its own."""
    sweep = load_sweep(path)
    rows = path.read_text().count("\n[[grid]]")
    assert rows >= 1
    assert len({spec.run_id for spec in sweep.run_specs()}) >= rows

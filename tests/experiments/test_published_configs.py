"""Every resolved config a results page publishes loads as its case study's config.

`docs/results/CASE-…-config.json` are the resolved configs of published runs; others rerun
them with `stlreward experiment CASE --config …` on their own seeds, so each must stay
loadable as the config classes change.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from stlreward.experiments import registry
from stlreward.experiments.config import load_config

RESULTS = Path(__file__).parents[2] / "docs" / "results"


@pytest.mark.parametrize("path", sorted(RESULTS.glob("*-config.json")), ids=lambda p: p.name)
def test_every_published_resolved_config_loads_as_its_case_studys_config(path: Path) -> None:
    case = registry.get(path.name.split("-")[0])
    config = load_config(case.config_class, path)
    assert config.seeds >= 1
    assert config.arms

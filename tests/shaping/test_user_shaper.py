"""A user-written shaper (docs/shaping.md, "Your own shaper") in the recorder and an SB3 buffer,
and the one constructor path of the spec-based shapers."""

from __future__ import annotations

import re
import sys
import types
from pathlib import Path

import pytest

import stlreward as sr
from stlreward.errors import ShapingError
from stlreward.shaping import EpisodeRobustness, PastWindowRobustness, Shaper

DOC = Path(__file__).resolve().parents[2] / "docs" / "shaping.md"


def _doc_example() -> str:
    section = DOC.read_text(encoding="utf-8").split("## Your own shaper", 1)[1]
    match = re.search(r"```python\n(.*?)```", section, re.DOTALL)
    assert match is not None, "docs/shaping.md lost its user-shaper example"
    return match.group(1)


def test_the_documented_user_shaper_runs_in_the_recorder_and_a_replay_buffer(monkeypatch):
    pytest.importorskip("stable_baselines3")
    # A module of its own, so that the replay buffer can pickle the shaper's class.
    module = types.ModuleType("user_shaper_example")
    monkeypatch.setitem(sys.modules, module.__name__, module)
    exec(compile(_doc_example(), str(DOC), "exec"), module.__dict__)  # noqa: S102
    assert isinstance(module.shaper, Shaper)


@pytest.mark.parametrize(
    "make",
    [
        lambda **options: sr.BHNR("G(x > 0)", **options),
        lambda **options: EpisodeRobustness("G(x > 0)", **options),
        lambda **options: PastWindowRobustness("G(x > 0)", window=2, **options),
    ],
)
def test_every_spec_shaper_refuses_the_same_options_alike(make):
    with pytest.raises(ShapingError, match="nonfinite_reward must be finite, received inf"):
        make(nonfinite_reward=float("inf"))
    with pytest.raises(ShapingError, match="'worst', a finite number or None, received 'best'"):
        make(terminal_reward="best")
    assert isinstance(make(), Shaper)

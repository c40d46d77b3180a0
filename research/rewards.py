"""What spec (7) says on flown episodes: how often BHNR is non-zero, and which conjunct binds.

python -m research filtering               # > docs/results/quadrotor-filtering-rewards.json
python -m research slices runs/quadrotor-design
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

import stlreward as sr
from research._study import DT, GOAL, OMEGA, POSITION, SPEC, learning_design, rollout
from research.flights import config_of, policies
from stlreward.envs.controllers import GeometricController
from stlreward.errors import FormulaError
from stlreward.shaping.statistics import top_level_conjunction

PARTIAL_LENGTH = 100
"""BHNR's partial signals in the quadrotor study (Table II's τ_p)."""


class Hover:
    """Every action 0: each rotor at hover speed, what a freshly initialised policy does."""

    def predict(self, obs: Any, deterministic: bool = True) -> tuple[np.ndarray, None]:
        return np.zeros((len(obs), 4), np.float32), None


def spec_signals(states: np.ndarray) -> dict[str, np.ndarray]:
    """Spec (7)'s signals from observations ``(..., T, obs)``."""
    return {"pos": states[..., POSITION], "goal": states[..., GOAL], "omega": states[..., OMEGA]}


def reward_shares(episodes: Any) -> dict[str, float]:
    """Per-step BHNR rewards of spec (7) over consecutive 100-step partial signals of the
    episodes, filtering against classical: the share of steps each rewards above 0."""
    shapers = {s: sr.BHNR(SPEC, s, DT, terminal_reward=0.0) for s in ("filtering", "classical")}
    rewards: dict[str, list[np.ndarray]] = {semantics: [] for semantics in shapers}
    for i, length in enumerate(episodes.lengths):
        states = episodes.states[i, 1 : length + 1]
        for start in range(0, length - PARTIAL_LENGTH + 1, PARTIAL_LENGTH):
            signals = spec_signals(states[start : start + PARTIAL_LENGTH])
            for semantics, shaper in shapers.items():
                rewards[semantics].append(shaper.rewards(signals))
    filtering = np.concatenate(rewards["filtering"])
    classical = np.concatenate(rewards["classical"])
    return {
        "steps": int(filtering.size),
        "filtering_nonzero_share": float((filtering > 0).mean()),
        "filtering_mean": float(filtering.mean()),
        "classical_positive_share": float((classical > 0).mean()),
    }


def filtering() -> dict[str, dict[str, float]]:
    """:func:`reward_shares` on the learning design's 20 held-out episodes, flown by the
    reference controller (which reaches every goal) and by open-loop hover."""
    config = learning_design()
    flown: dict[str, Any] = {
        "reference controller": GeometricController(action_scale=config.env.action_scale),
        "open-loop hover": Hover(),
    }
    return {
        name: reward_shares(rollout(model, config.evaluation, config.env, config.learner.ppo.gamma))
        for name, model in flown.items()
    }


def binding(states: np.ndarray) -> dict[str, Any]:
    """Which conjunct of spec (7) decides BHNR's reward on episodes ``(E, T, obs)``.

    Returns, over the steps the actions reached: ``step_share``, the per-step binding share of
    each top-level conjunct (reach, rate) under classical semantics (what ``stl.csv`` logs);
    ``slice_share``, over every 100-step slice, the share whose minimum is attained by each
    conjunct, read off the conjuncts' traces on the whole episode (an approximation of
    BHNR's bounded-horizon value on the slice alone); ``slice_minimum``, each conjunct's mean
    minimum over the slices (m for reach, rad/s for rate); and ``slices``.
    """
    spec = sr.parse(SPEC)
    conjunction = top_level_conjunction(spec)
    if conjunction is None:
        raise FormulaError(f"{SPEC} has no top-level conjunction")
    step_share, slice_share, slice_min = np.zeros(2), np.zeros(2), np.zeros(2)
    steps = slices = 0
    for episode in states:
        episode = episode[1:][~np.isnan(episode[1:, 0])]
        why = sr.explain(spec, spec_signals(episode), "classical", DT)
        texts = why.operands(conjunction)
        step_share += [why.binding_share(conjunction)[text] * len(episode) for text in texts]
        steps += len(episode)
        traces = np.stack([why[text] for text in texts])  # (2, T): each conjunct's trace
        for start in range(0, len(episode) - PARTIAL_LENGTH + 1, PARTIAL_LENGTH):
            window = traces[:, start : start + PARTIAL_LENGTH].min(axis=1)
            slice_share[int(np.argmin(window))] += 1
            slice_min += window
            slices += 1
    return {
        "step_share": step_share / steps,
        "slice_share": slice_share / max(slices, 1),
        "slice_minimum": slice_min / max(slices, 1),
        "slices": slices,
    }


def slices_lines(root: Path) -> list[str]:
    """:func:`binding` of every saved policy under ``root`` on the held-out episodes."""
    config, out = config_of(root), []
    for name, agent in policies(root):
        episodes = rollout(agent, config.evaluation, config.env, config.learner.ppo.gamma)
        b = binding(episodes.states)
        out.append(
            f"{name}: per-step binding reach {b['step_share'][0]:.2f} / rate "
            f"{b['step_share'][1]:.2f}; slices decided by reach {b['slice_share'][0]:.2f} / rate "
            f"{b['slice_share'][1]:.2f}; mean slice minimum reach {b['slice_minimum'][0]:+.3f} m, "
            f"rate {b['slice_minimum'][1]:+.3f} rad/s ({b['slices']} slices of "
            f"{PARTIAL_LENGTH} steps)"
        )
    return out

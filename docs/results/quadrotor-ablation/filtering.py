"""How often is BHNR of spec (7) non-zero under filtering semantics? (docs/results/quadrotor.md)

On the 20 held-out episodes of the learning design, flown by the reference controller (which
reaches every goal) and by open-loop hover (a = 0, what a freshly initialised policy does),
the per-step BHNR rewards of 100-step partial signals, filtering against classical::

    cd docs/results/quadrotor-ablation && python filtering.py > filtering.json
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np

import stlreward as sr
from stlreward.envs.controllers import GeometricController
from stlreward.envs.quadrotor_v0 import DT
from stlreward.studies import quadrotor as q


class Hover:
    """Every action 0: each rotor commanded at hover speed."""

    def predict(self, obs: Any, deterministic: bool = True) -> tuple[Any, None]:
        return np.zeros((len(obs), 4), np.float32), None


def main() -> None:
    config = q.learning_design()
    task = config.env.task(config.learner.gamma)
    shapers = {s: sr.BHNR(q.SPEC, s, DT, terminal_reward=0.0) for s in ("filtering", "classical")}
    out = {}
    for name, model in (
        ("reference controller", GeometricController(task=task)),
        ("open-loop hover", Hover()),
    ):
        episodes = q.rollout(model, config.evaluation, config.env, config.learner.gamma)
        rewards: dict[str, list[Any]] = {semantics: [] for semantics in shapers}
        for i, length in enumerate(episodes.lengths):
            states = episodes.states[i, 1 : length + 1]
            for start in range(0, length - 99, 100):
                part = states[start : start + 100]
                signals = {"pos": part[:, 0:3], "goal": part[:, 12:15], "omega": part[:, 9:12]}
                for semantics, shaper in shapers.items():
                    rewards[semantics].append(shaper.rewards(signals))
        filtering = np.concatenate(rewards["filtering"])
        classical = np.concatenate(rewards["classical"])
        out[name] = {
            "steps": int(filtering.size),
            "filtering_nonzero_share": float((filtering > 0).mean()),
            "filtering_mean": float(filtering.mean()),
            "classical_positive_share": float((classical > 0).mean()),
        }
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()

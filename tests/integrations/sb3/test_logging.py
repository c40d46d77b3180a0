"""STLLoggerCallback: every logged value recomputed from the run's own log of the environment.

The rewards come from ``_expected`` (BHNR of each logged slice, tests/shaping/utils); episode
satisfaction, robustness and binding shares from plain ``sr.robustness`` calls on each logged
episode, the binding conjunct being the argmin of the conjuncts' classical robustness.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest
from stable_baselines3 import DQN, PPO
from stable_baselines3.common.callbacks import CallbackList
from stable_baselines3.common.logger import configure

import stlreward as sr
from stlreward.errors import ShapingError
from stlreward.integrations.sb3 import (
    STLLoggerCallback,
    STLReplayBuffer,
    STLRolloutBuffer,
    STLRolloutCallback,
)
from tests.integrations.sb3.test_buffers import (
    N_ENVS,
    PARTIAL,
    TINY,
    _expected,
    _Log,
    _one_thread,  # noqa: F401 (autouse fixture)
    _shaper,
    _venv,
)
from tests.shaping.utils import CARTPOLE_DT, CARTPOLE_SIGNALS


class _Steps(_Log):
    """``_Log``'s steps, kept across rollouts, with the step count at each rollout's end."""

    def __init__(self) -> None:
        super().__init__()
        self.ends: list[int] = []

    def _on_rollout_end(self) -> None:
        self.ends.append(len(self._steps))


def _episodes(log: list[tuple]) -> list[tuple[int, dict[str, np.ndarray]]]:
    """(index of its last step, signals) of every episode that ends in the log."""
    out = []
    for env in range(N_ENVS):
        start = 0
        for t, (_, terminated, truncated) in enumerate(log):
            if terminated[env] or truncated[env]:
                states = np.array([log[k][0][env] for k in range(start, t + 1)])
                out.append((t, {name: states[:, i] for name, i in CARTPOLE_SIGNALS.items()}))
                start = t + 1
    return out


def _judged(episodes: list[dict[str, np.ndarray]]) -> dict[str, float]:
    """The episode keys of a window: satisfaction, robustness, binding share by argmin."""
    spec = _shaper().spec
    (first, second), third = (spec.arg.left.left, spec.arg.left.right), spec.arg.right
    conjuncts = [first, second, third]
    rho = np.array([sr.robustness(spec, e, dt=CARTPOLE_DT)[0] for e in episodes])
    decided = np.concatenate(
        [
            np.argmin([sr.robustness(c, e, dt=CARTPOLE_DT) for c in conjuncts], axis=0)
            for e in episodes
        ]
    )
    return {
        "episodes": float(len(episodes)),
        "satisfied": float(np.mean(rho > 0)),
        "robustness_mean": float(rho.mean()),
        **{f"binding/{c}": float(np.mean(decided == i)) for i, c in enumerate(conjuncts)},
    }


def _rewards(rewards: np.ndarray) -> dict[str, float]:
    return {
        "rewards": float(rewards.size),
        "reward_mean": float(rewards.mean()),
        "reward_min": float(rewards.min()),
        "reward_max": float(rewards.max()),
    }


def _assert_close(ours: dict[str, float], expected: dict[str, float]) -> None:
    assert set(ours) == set(expected)
    for key, value in expected.items():
        assert ours[key] == pytest.approx(value, rel=1e-6, abs=1e-9), key


def test_ppo_logs_each_rollout(tmp_path: Path) -> None:
    n_steps = 32
    model = PPO(
        "MlpPolicy",
        _venv(),
        n_steps=n_steps,
        batch_size=48,
        n_epochs=1,
        policy_kwargs=TINY,
        seed=0,
        device="cpu",
        rollout_buffer_class=STLRolloutBuffer,
        rollout_buffer_kwargs=dict(
            shaper=_shaper(), signal_map=CARTPOLE_SIGNALS, partial_length=PARTIAL
        ),
    )
    model.set_logger(configure(str(tmp_path), ["csv"]))
    steps, logger = _Steps(), STLLoggerCallback()
    model.learn(3 * n_steps * N_ENVS, callback=CallbackList([STLRolloutCallback(), steps, logger]))
    log, ends = steps._steps, [0, *steps.ends]
    episodes = _episodes(log)
    assert len(logger.records) == 3
    with open(tmp_path / "progress.csv") as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == 3
    for r, (step, summary) in enumerate(logger.records):
        assert step == ends[r + 1] * N_ENVS
        expected = _rewards(_expected(log[ends[r] : ends[r + 1]], sliding=False))
        ended = [e for t, e in episodes if ends[r] <= t < ends[r + 1]]
        assert ended  # 20-step episodes: several end in each rollout
        expected.update(_judged(ended))
        _assert_close(summary, expected)
        _assert_close(
            {key[4:]: float(v) for key, v in rows[r].items() if key.startswith("stl/")}, expected
        )


def test_dqn_logs_every_n_steps() -> None:
    model = DQN(
        "MlpPolicy",
        _venv(),
        learning_starts=30,
        buffer_size=1000,
        policy_kwargs=TINY,
        seed=0,
        device="cpu",
        replay_buffer_class=STLReplayBuffer,
        replay_buffer_kwargs=dict(
            shaper=_shaper(), signal_map=CARTPOLE_SIGNALS, partial_length=PARTIAL
        ),
    )
    steps, logger = _Steps(), STLLoggerCallback(every=60)
    model.learn(80 * N_ENVS, callback=CallbackList([steps, logger]))
    log = steps._steps
    assert [step for step, _ in logger.records] == [60, 120, 180, 240]
    # A record at on_step k (k steps taken, the k-th not yet stored) judges the episodes that
    # end among the steps stored since the previous record.
    episodes, stored = _episodes(log), [0] + [step // N_ENVS - 1 for step, _ in logger.records]
    for r, (_, summary) in enumerate(logger.records):
        ended = [e for t, e in episodes if stored[r] <= t < stored[r + 1]]
        judged = {k: v for k, v in summary.items() if not k.startswith("reward")}
        _assert_close(judged, _judged(ended) if ended else {})
    # Rewards are delivered lazily; over the run, the windows and the rest hold every reward
    # of the buffer's complete transitions.
    buffer = model.replay_buffer
    buffer.update_rewards()
    tail = logger.statistics.summary()
    delivered = [s for _, s in logger.records] + [tail]
    rewards = buffer.rewards[: buffer.pos][buffer.complete[: buffer.pos]]
    assert sum(s.get("rewards", 0.0) for s in delivered) == rewards.size
    total = sum(s.get("rewards", 0.0) * s.get("reward_mean", 0.0) for s in delivered)
    assert total == pytest.approx(float(rewards.sum()), rel=1e-5)
    assert min(s["reward_min"] for s in delivered if "reward_min" in s) == rewards.min()


def test_the_callback_needs_an_stl_buffer_and_a_positive_window() -> None:
    with pytest.raises(ShapingError, match="every must be a positive"):
        STLLoggerCallback(every=0)
    model = PPO("MlpPolicy", _venv(), n_steps=8, batch_size=24, policy_kwargs=TINY, device="cpu")
    with pytest.raises(TypeError, match="STLLoggerCallback needs a model built with"):
        model.learn(24, callback=STLLoggerCallback())

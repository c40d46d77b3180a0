"""RewardStatistics fed by a PartialSignalRecorder: each number recomputed by plain loops."""

from __future__ import annotations

import numpy as np
import pytest

import stlreward as sr
from stlreward.errors import FormulaError, MissingSignalError
from stlreward.shaping import EnvReward, PartialSignalRecorder, RewardStatistics, statistics

SPEC = "G((x < 0.8) & (norm(v) < 1) & F(x > 0.5))"
LOOKING_BACK = "G((x < 0.8) & (norm(v) < 1) & O[0,2](x > 0.5))"


def _run(stats: RewardStatistics, steps: list[tuple[np.ndarray, list[bool]]], k: int = 1) -> list:
    """Record ``steps`` in batches of ``k`` (episodes of several lengths end in one batch)."""
    shaper = sr.BHNR(SPEC, "filtering", terminal_reward=None)
    recorder = PartialSignalRecorder(
        shaper, {"x": 0, "v": slice(1, 3)}, num_envs=2, partial_length=3, statistics=stats
    )
    delivered = []
    for first in range(0, len(steps), k):
        obs, ends = (np.array(part) for part in zip(*steps[first : first + k], strict=True))
        delivered.extend(recorder.add_steps(obs, np.zeros_like(ends), ends))
    return delivered


def _steps(seed: int, count: int) -> list[tuple[np.ndarray, list[bool]]]:
    rng = np.random.default_rng(seed)
    return [(rng.random((2, 3)), list(rng.random(2) < 0.2)) for _ in range(count)]


def _episodes(steps: list, env: int) -> list[dict[str, np.ndarray]]:
    out, current = [], []
    for obs, ends in steps:
        current.append(obs[env])
        if ends[env]:
            states = np.array(current)
            out.append({"x": states[:, 0], "v": states[:, 1:3]})
            current = []
    return out


@pytest.mark.parametrize("spec", [SPEC, LOOKING_BACK])
@pytest.mark.parametrize(("k", "judge_every"), [(1, 256), (5, 256), (60, 256), (1, 7), (5, 7)])
def test_summary_per_env_and_over_all(
    spec: str, k: int, judge_every: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Whether steps are judged at the summary, every 7 steps or in one batch of 60 (in which
    each sub-environment ends many episodes), the numbers are those of plain loops."""
    monkeypatch.setattr(statistics, "JUDGE_EVERY", judge_every)
    stats = RewardStatistics(spec)
    steps = _steps(0, 60)
    delivered = _run(stats, steps, k)
    phi = sr.parse(spec)
    conjuncts = [phi.arg.left.left, phi.arg.left.right, phi.arg.right]
    for envs in ([0], [1], [0, 1]):
        rewards = np.array([s.reward for s in delivered if s.env in envs])
        episodes = [e for env in envs for e in _episodes(steps, env)]
        rho = np.array([sr.robustness(phi, e)[0] for e in episodes])
        decided = np.concatenate(
            [np.argmin([sr.robustness(c, e) for c in conjuncts], axis=0) for e in episodes]
        )
        expected = {
            "rewards": rewards.size,
            "reward_mean": rewards.mean(),
            "reward_min": rewards.min(),
            "reward_max": rewards.max(),
            "episodes": len(episodes),
            "satisfied": np.mean(rho > 0),
            "robustness_mean": rho.mean(),
            **{f"binding/{c}": np.mean(decided == i) for i, c in enumerate(conjuncts)},
        }
        summary = stats.summary(None if envs == [0, 1] else envs)
        assert summary == pytest.approx(expected)
    stats.reset()
    assert stats.summary() == {}


def test_open_episodes_carry_over_windows_and_abandon_forgets_them() -> None:
    stats = RewardStatistics(SPEC)
    obs = np.full((2, 3), 0.6)
    _run(stats, [(obs, [False, False])] * 2)
    stats.reset()
    recorder_steps = [(obs, [True, False])]
    _run(stats, recorder_steps)  # a new recorder: reset() abandons, so env 0's episode is 1 step
    assert stats.summary()["episodes"] == 1.0
    stats.observe(  # x = 0.9 breaks x < 0.8: env 0's abandoned step, env 1's first
        {"x": np.full((1, 2), 0.9), "v": np.zeros((1, 2, 2))},
        np.ones((1, 2), bool),
        np.zeros((1, 2), bool),
        np.zeros((1, 2), bool),
    )
    stats.abandon([0])
    stats.observe(
        {"x": np.full((1, 2), 0.6), "v": np.zeros((1, 2, 2))},
        np.ones((1, 2), bool),
        np.ones((1, 2), bool),
        np.zeros((1, 2), bool),
    )
    assert stats.summary([0])["episodes"] == 2.0
    assert stats.summary([0])["satisfied"] == 1.0  # the abandoned step is not part of it
    assert stats.summary([1])["episodes"] == 1.0  # three steps: none was abandoned


def test_without_a_spec_only_rewards_and_bad_specs_fail_early() -> None:
    stats = RewardStatistics.for_shaper(EnvReward())
    recorder = PartialSignalRecorder(EnvReward(), None, statistics=stats)
    recorder.add(np.zeros((1, 1)), [False], [True], env_rewards=[2.0])
    assert stats.summary() == {
        "rewards": 1.0,
        "reward_mean": 2.0,
        "reward_min": 2.0,
        "reward_max": 2.0,
    }
    with pytest.raises(FormulaError):
        RewardStatistics("F[0.5,1](x > 0)", dt=1.0)


def test_a_baseline_judged_by_a_spec_extracts_the_signals_the_spec_reads() -> None:
    """EnvReward reads no signal, but its episodes can still be judged by a spec: the recorder
    extracts what the statistics' spec reads (here a vector), and a signal it lacks is an
    error when the recorder is built, not at the first episode's end."""
    stats = RewardStatistics(SPEC)
    recorder = PartialSignalRecorder(EnvReward(), {"x": 0, "v": slice(1, 3)}, 2, statistics=stats)
    steps = _steps(3, 30)
    for obs, ends in steps:
        recorder.add(obs, [False, False], ends, env_rewards=[1.0, 1.0])
    window = stats.summary()
    expected = [ep for env in (0, 1) for ep in _episodes(steps, env)]
    rho = [sr.robustness(SPEC, episode, "classical")[0] for episode in expected]
    assert window["episodes"] == len(expected)
    assert window["robustness_mean"] == pytest.approx(np.mean(rho))
    assert window["rewards"] == 60
    assert window["reward_mean"] == 1.0
    with pytest.raises(MissingSignalError, match="'v'"):
        PartialSignalRecorder(EnvReward(), {"x": 0}, statistics=RewardStatistics(SPEC))
    recorder = PartialSignalRecorder(EnvReward(), {"x": 0})
    with pytest.raises(MissingSignalError, match="'v'"):  # given later, as STLLoggerCallback does
        recorder.statistics = RewardStatistics(SPEC)
    assert recorder.statistics is None

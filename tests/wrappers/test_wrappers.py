"""The Gymnasium wrappers: env checks, rewards equal to the offline shapers', autoreset modes,
composition with Gymnasium's own wrappers."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from gymnasium.vector import AutoresetMode

import stlreward as sr
from stlreward.errors import ShapingError
from stlreward.wrappers import STLInfo, STLReward
from stlreward.wrappers import vector as vw

SIGNALS = {"x": 0, "theta": 2}
PAST = "historically[0:10](abs(theta) < 0.1) and once[0:3](abs(x) < 0.05)"
FUTURE = "always[0:5](abs(theta) < 0.1)"
WHOLE = "G(abs(theta) < 0.1 & abs(x) < 0.5)"


def rewards_of(kind: str) -> object:
    if kind == "past":
        return PAST
    if kind == "window":
        return sr.PastWindowRobustness(WHOLE, window=6, semantics="classical", terminal_reward=None)
    return sr.EpisodeRobustness(WHOLE, semantics="classical")


def offline(kind: str, episode: np.ndarray) -> np.ndarray:
    """Each step's reward from the episode's states, evaluated offline."""
    signals = {"x": episode[:, 0], "theta": episode[:, 2]}
    if kind == "past":
        return sr.robustness(PAST, signals)
    if kind == "window":
        return np.array(
            [
                sr.robustness(WHOLE, {k: v[max(0, t - 5) : t + 1] for k, v in signals.items()})[0]
                for t in range(len(episode))
            ]
        )
    out = np.zeros(len(episode))
    out[-1] = sr.robustness(WHOLE, signals)[0]
    return out


@pytest.mark.filterwarnings("ignore::UserWarning")  # CartPole's own infinite bounds
@pytest.mark.parametrize("kind", ["past", "window", "episode", "info"])
def test_check_env_passes(kind: str) -> None:
    base = gym.make("CartPole-v1")
    if kind == "info":
        env: gym.Env = STLInfo(base, FUTURE, SIGNALS)
    else:
        env = STLReward(base, rewards_of(kind), SIGNALS)  # type: ignore[arg-type]
    check_env(env, skip_render_check=True)


@pytest.mark.parametrize("kind", ["past", "window", "episode"])
def test_single_env_rewards_equal_the_offline_rewards(kind: str) -> None:
    env = STLReward(gym.make("CartPole-v1"), rewards_of(kind), SIGNALS)  # type: ignore[arg-type]
    rng = np.random.default_rng(0)
    for episode_index in range(3):
        env.reset(seed=episode_index)
        states, rewards, done = [], [], False
        while not done:
            obs, reward, terminated, truncated, info = env.step(int(rng.integers(2)))
            states.append(obs)
            rewards.append(reward)
            assert info["env_reward"] == 1.0
            done = terminated or truncated
        np.testing.assert_allclose(rewards, offline(kind, np.array(states)), rtol=0, atol=1e-12)


def test_info_holds_the_spec_value_of_its_step() -> None:
    env = STLInfo(gym.make("CartPole-v1"), FUTURE, SIGNALS, semantics="filtering")
    env.reset(seed=1)
    states, readings, done = [], [], False
    while not done:
        obs, reward, terminated, truncated, info = env.step(1)
        assert reward == 1.0
        states.append(obs)
        readings.append(info.get("stl"))
        done = terminated or truncated
    states_ = np.array(states)
    signals = {"x": states_[:, 0], "theta": states_[:, 2]}
    filtering = sr.robustness(FUTURE, signals, "filtering")
    classical = sr.robustness(FUTURE, signals)
    assert readings[:5] == [None] * 5
    for k, reading in enumerate(readings[5:]):
        assert reading["step"] == k
        assert reading["robustness"] == filtering[k]
        assert reading["satisfied"] == (classical[k] > 0)


def test_step_time_rewards_refuse_what_needs_the_future() -> None:
    with pytest.raises(ShapingError, match="SB3 buffers"):
        STLReward(gym.make("CartPole-v1"), sr.BHNR(WHOLE), SIGNALS)
    with pytest.raises(ShapingError, match="past-time spec"):
        STLReward(gym.make("CartPole-v1"), FUTURE, SIGNALS)


def test_composes_with_record_episode_statistics_and_normalize_reward() -> None:
    env = gym.wrappers.RecordEpisodeStatistics(
        STLReward(gym.make("CartPole-v1"), rewards_of("episode"), SIGNALS)  # type: ignore[arg-type]
    )
    env.reset(seed=3)
    total, done = 0.0, False
    while not done:
        _, reward, terminated, truncated, info = env.step(0)
        total += float(reward)
        done = terminated or truncated
    assert info["episode"]["r"] == pytest.approx(total)
    assert total != 0.0
    normalized = gym.wrappers.NormalizeReward(STLReward(gym.make("CartPole-v1"), PAST, SIGNALS))
    normalized.reset(seed=0)
    assert np.isfinite(normalized.step(0)[1])


def run_vector(mode: AutoresetMode, kind: str, steps: int = 120) -> None:
    envs = vw.STLReward(
        gym.make_vec(
            "CartPole-v1",
            num_envs=3,
            vectorization_mode="sync",
            vector_kwargs={"autoreset_mode": mode},
        ),
        rewards_of(kind),  # type: ignore[arg-type]
        SIGNALS,
    )
    obs, _ = envs.reset(seed=0)
    rng = np.random.default_rng(1)
    episodes: list[list[tuple[np.ndarray, float]]] = [[] for _ in range(3)]
    finished: list[list[tuple[np.ndarray, float]]] = []
    resetting = np.zeros(3, dtype=bool)
    for _ in range(steps):
        obs, rewards, terminated, truncated, info = envs.step(rng.integers(0, 2, 3))
        ended = terminated | truncated
        for env in range(3):
            if mode == AutoresetMode.NEXT_STEP and resetting[env]:
                assert rewards[env] == 0.0
                continue
            reached = (
                info["final_obs"][env]
                if mode == AutoresetMode.SAME_STEP and ended[env]
                else obs[env]
            )
            episodes[env].append((reached, float(rewards[env])))
            if ended[env]:
                finished.append(episodes[env])
                episodes[env] = []
        resetting = ended
    assert len(finished) >= 3
    running = [e for e in episodes if e]
    for index, episode in enumerate(finished + running):
        states = np.array([s for s, _ in episode])
        got = np.array([r for _, r in episode])
        expected = offline(kind, states)
        if kind == "episode" and index >= len(finished):
            expected[-1] = 0.0  # still running: nothing yet
        np.testing.assert_allclose(got, expected, rtol=0, atol=1e-12)


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
@pytest.mark.parametrize("kind", ["past", "episode"])
def test_vector_rewards_equal_the_offline_rewards(mode: AutoresetMode, kind: str) -> None:
    run_vector(mode, kind)


def test_vector_with_autoreset_disabled_follows_reset_masks() -> None:
    base = gym.make_vec(
        "CartPole-v1",
        num_envs=2,
        vectorization_mode="sync",
        vector_kwargs={"autoreset_mode": AutoresetMode.DISABLED},
    )
    envs = vw.STLReward(base, PAST, SIGNALS)
    envs.reset(seed=0)
    first = []
    for _ in range(4):
        obs, rewards, *_ = envs.step(np.zeros(2, dtype=int))
        first.append(obs.copy())
    obs, _ = envs.reset(options={"reset_mask": np.array([True, False])})
    obs, rewards, *_ = envs.step(np.zeros(2, dtype=int))
    fresh = sr.robustness(PAST, {"x": obs[:1, 0], "theta": obs[:1, 2]})[0]
    history = np.array([f[1] for f in first] + [obs[1]])
    kept = sr.robustness(PAST, {"x": history[:, 0], "theta": history[:, 2]})[-1]
    np.testing.assert_allclose(rewards, [fresh, kept], rtol=0, atol=1e-12)


def test_vector_info_and_record_episode_statistics() -> None:
    envs = gym.wrappers.vector.RecordEpisodeStatistics(
        vw.STLReward(
            vw.STLInfo(gym.make_vec("CartPole-v1", num_envs=2), FUTURE, SIGNALS),
            rewards_of("episode"),  # type: ignore[arg-type]
            SIGNALS,
        )
    )
    envs.reset(seed=5)
    returns = np.zeros(2)
    resetting = np.zeros(2, dtype=bool)
    seen = 0
    for _ in range(150):
        _, rewards, terminated, truncated, info = envs.step(np.ones(2, dtype=int))
        returns += np.where(resetting, 0.0, rewards)
        assert info["stl"]["robustness"].shape == (2,)
        np.testing.assert_array_equal(info["_stl"], info["stl"]["step"] >= 0)
        ended = terminated | truncated
        for env in np.flatnonzero(ended):
            assert info["episode"]["r"][env] == pytest.approx(returns[env])
            returns[env] = 0.0
            seen += 1
        resetting = ended
    assert seen >= 2

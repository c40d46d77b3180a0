"""VectorDoubleDQN: each agent is SB3's Double DQN, and agents do not touch each other."""

from __future__ import annotations

import copy

import gymnasium as gym
import numpy as np
import pytest
import torch
from stable_baselines3.common.logger import Logger
from stable_baselines3.common.type_aliases import ReplayBufferSamples
from stable_baselines3.common.utils import LinearSchedule

from stlreward.envs.cartpole_agents import SeededCartPoles
from stlreward.integrations.sb3 import DoubleDQN
from stlreward.learners.batched import LearnerError
from stlreward.learners.dqn import DQNSettings, Transition, VectorDoubleDQN
from stlreward.shaping import BHNR, EnvReward

SPEC = "G(F(abs(x_dot) < 0.01) & abs(theta) < 2 deg & abs(x) < 0.5)"
SIGNALS = {"x": 0, "x_dot": 1, "theta": 2}
SETTINGS = DQNSettings(
    gamma=0.95,
    learning_rate=1e-3,
    buffer_size=2000,
    batch_size=64,
    learning_starts=50,
    loss="mse",
    target_update=15,
    target_update_unit="episodes",
)


def vanilla(step: object) -> np.ndarray:
    return 1.0 - 11.0 * np.asarray(step.terminated, dtype=np.float64)  # type: ignore[attr-defined]


def make_agents(seeds: list[int], settings: DQNSettings = SETTINGS, bhnr: bool = False):  # type: ignore[no-untyped-def]
    shaper = BHNR(SPEC, "filtering", 0.02) if bhnr else EnvReward()
    return VectorDoubleDQN(
        SeededCartPoles(seeds),
        shaper,
        SIGNALS if bhnr else None,
        settings,
        seeds,
        partial_length=15 if bhnr else None,
    )


def linears(network: torch.nn.Module) -> list[torch.nn.Linear]:
    return [m for m in network.modules() if isinstance(m, torch.nn.Linear)]


@pytest.mark.parametrize("loss", ["mse", "huber"])
def test_one_update_equals_sb3_double_dqn_from_the_same_weights_and_batch(loss: str) -> None:
    settings = DQNSettings(**{**SETTINGS.__dict__, "loss": loss, "net_arch": (64, 64)})
    model = DoubleDQN(
        "MlpPolicy",
        "CartPole-v1",
        loss=loss,  # type: ignore[arg-type]
        gamma=settings.gamma,
        learning_rate=settings.learning_rate,
        batch_size=8,
        policy_kwargs={"net_arch": [64, 64], "activation_fn": torch.nn.ReLU},
        seed=3,
    )
    model.set_logger(Logger(folder=None, output_formats=[]))
    agents = make_agents([10, 11, 12], settings)
    agents.q_net.load_linear_(1, linears(model.q_net))
    agents.q_net_target.load_linear_(1, linears(model.q_net_target))
    untouched = [p.detach().clone() for p in agents.q_net.parameters()]
    generator = torch.Generator().manual_seed(0)
    for _ in range(3):  # three steps: Adam's moments must agree too
        obs, next_obs = torch.randn(2, 3, 8, 4, generator=generator)
        actions = torch.randint(0, 2, (3, 8), generator=generator)
        rewards = torch.randn(3, 8, generator=generator)
        dones = (torch.rand(3, 8, generator=generator) < 0.3).float()
        batch = Transition(obs, actions, next_obs, rewards, dones)
        ours = agents.train_step(batch)
        sample = ReplayBufferSamples(
            obs[1], actions[1, :, None], next_obs[1], dones[1, :, None], rewards[1, :, None]
        )
        model.replay_buffer.sample = lambda *args, sample=sample, **kw: sample  # type: ignore[method-assign,union-attr]
        model.train(gradient_steps=1, batch_size=8)
        assert ours[1].item() == pytest.approx(model.logger.name_to_value["train/loss"], rel=1e-5)
    for layer, linear in enumerate(linears(model.q_net)):
        torch.testing.assert_close(agents.q_net.weights[layer][1], linear.weight.T)
        torch.testing.assert_close(agents.q_net.biases[layer][1, 0], linear.bias)
    for before, after in zip(untouched, agents.q_net.parameters(), strict=True):
        assert not torch.equal(before[0], after[0])  # the other agents learned from theirs


def test_epsilon_follows_sb3s_linear_schedule() -> None:
    agents = make_agents([0])
    schedule = LinearSchedule(1.0, 0.05, 0.1)
    for done in (0, 1, 500, 999, 1000, 1001, 5000):
        assert agents.exploration_rate(done, 10_000) == pytest.approx(schedule(1 - done / 10_000))


def test_seeded_cartpoles_follow_each_seeds_own_cartpole_v1() -> None:
    seeds = [4, 5]
    envs = SeededCartPoles(seeds)
    obs = envs.reset()
    singles = [gym.make("CartPole-v1") for _ in seeds]
    expected = np.stack([env.reset(seed=seed)[0] for env, seed in zip(singles, seeds, strict=True)])
    np.testing.assert_array_equal(obs, expected)
    actions = np.random.default_rng(0).integers(0, 2, size=(400, 2))
    ends = 0
    for action in actions:
        step = envs.step(action)
        for k, env in enumerate(singles):
            next_obs, _, terminated, truncated, _ = env.step(int(action[k]))
            np.testing.assert_array_equal(step.next_obs[k], next_obs)
            assert (step.terminated[k], step.truncated[k]) == (terminated, truncated)
            if terminated or truncated:
                ends += 1
                np.testing.assert_array_equal(step.obs[k], env.reset()[0])
    assert ends > 10  # random actions end many episodes: the resets were compared


def test_bhnr_rewards_in_the_buffer_equal_the_shapers_rewards_of_each_slice() -> None:
    agents = make_agents([0, 1], bhnr=True)
    log: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
    agents.learn(
        600, on_step=lambda a, step: log.append((step.next_obs, step.terminated, step.truncated))
    )
    shaper = BHNR(SPEC, "filtering", 0.02)
    for agent in range(2):
        start, checked = 0, 0
        for t in range(len(log)):
            ended = log[t][1][agent] or log[t][2][agent]
            if t - start + 1 == 15 or ended:
                states = np.stack([log[k][0][agent] for k in range(start, t + 1)])
                expected = shaper.rewards({n: states[:, i] for n, i in SIGNALS.items()})
                if log[t][1][agent]:
                    expected[-1] = 0.0  # a terminating step gets "worst", 0 under filtering
                rows = np.arange(start, t + 1) % SETTINGS.buffer_size
                np.testing.assert_allclose(
                    agents._buffer["rewards"][agent, rows], expected, rtol=1e-6
                )
                assert agents.complete[agent, rows].all()
                checked += t + 1 - start
                start = t + 1
        assert checked > 500
        assert not agents.complete[agent, np.arange(start, len(log))].any()  # still open


def test_an_agent_does_not_depend_on_who_shares_its_batch() -> None:
    settings = DQNSettings(**{**SETTINGS.__dict__, "batch_size": 16})
    together = make_agents([3, 8, 5], settings, bhnr=True)
    alone = make_agents([8], settings, bhnr=True)
    together.learn(400)
    alone.learn(400)
    for ours, theirs in zip(together.q_net.parameters(), alone.q_net.parameters(), strict=True):
        torch.testing.assert_close(ours[1], theirs[0], rtol=0, atol=0)
    np.testing.assert_array_equal(together.episodes[1:2], alone.episodes)


def test_a_diverged_agent_leaves_the_others_untouched() -> None:
    clean = make_agents([0, 1, 2])
    poisoned = make_agents([0, 1, 2])
    with torch.no_grad():
        poisoned.q_net.weights[0][0] = float("nan")
        poisoned.q_net_target.weights[0][0] = float("nan")
    reference = copy.deepcopy(clean.q_net)
    reference.copy_agents_(clean.q_net)
    clean.learn(300, env_reward=vanilla)
    poisoned.learn(300, env_reward=vanilla)
    for ours, theirs in zip(poisoned.q_net.parameters(), clean.q_net.parameters(), strict=True):
        assert torch.isnan(ours[0]).any()
        torch.testing.assert_close(ours[1:], theirs[1:], rtol=0, atol=0)


def test_bad_settings_and_mismatched_seeds_are_refused() -> None:
    with pytest.raises(LearnerError, match="batch_size=0"):
        DQNSettings(batch_size=0)
    with pytest.raises(LearnerError, match="loss='l1'"):
        DQNSettings(loss="l1")  # type: ignore[arg-type]
    with pytest.raises(LearnerError, match="one environment per agent"):
        VectorDoubleDQN(SeededCartPoles([0, 1]), EnvReward(), None, SETTINGS, seeds=[0])


def test_too_early_learning_is_a_clear_error() -> None:
    settings = DQNSettings(**{**SETTINGS.__dict__, "learning_starts": 4, "train_freq": 1})
    agents = make_agents([0], settings, bhnr=True)
    with pytest.raises(LearnerError, match="learning_starts >= 15"):
        agents.learn(20)


def test_a_pickled_learner_samples_and_stores_as_the_original() -> None:
    """The replay fields are views of one table; a copy's views are of its own table."""
    agents = make_agents([0, 1])
    agents.learn(80, env_reward=vanilla)
    twin = copy.deepcopy(agents)  # pickle's path: __getstate__ / __setstate__
    for a, b in zip(agents.sample(), twin.sample(), strict=True):
        torch.testing.assert_close(a, b, rtol=0, atol=0)
    twin._buffer["rewards"][0, 0] = 7.0
    assert twin._table[0, 0, twin._columns["rewards"]] == 7.0
    assert agents._buffer["rewards"][0, 0] != 7.0

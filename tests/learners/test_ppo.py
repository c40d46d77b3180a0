"""Each agent of the vectorised PPO is SB3's PPO; agents stay independent of one another."""

from __future__ import annotations

import copy
import dataclasses
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, SyncVectorEnv
from stable_baselines3 import PPO
from stable_baselines3.common.buffers import RolloutBuffer
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import VecNormalize

from stlreward.envs import QuadrotorVectorEnv
from stlreward.learners.batched import BatchedMLP, LearnerError, sub_env_seeds
from stlreward.learners.ppo import (
    PPOAgent,
    PPOSettings,
    PPOTrainer,
    Rollout,
    compute_gae,
    train_ppo_batch,
)
from stlreward.shaping import BHNR, EnvReward

PENDULUM_STEPS = 5
"""A short time limit, so that rollouts hold truncations."""


def _pendulums(num_envs: int) -> SyncVectorEnv:
    return SyncVectorEnv(
        [lambda: gym.make("Pendulum-v1", max_episode_steps=PENDULUM_STEPS)] * num_envs,
        autoreset_mode=AutoresetMode.SAME_STEP,
    )


def _sb3_model(settings: PPOSettings, seed: int) -> PPO:
    """SB3's PPO with ``settings`` on the same pendulums (with ``VecNormalize`` of the
    observations where ``settings.normalize_observations``)."""
    env = make_vec_env(
        "Pendulum-v1",
        n_envs=settings.n_envs,
        seed=seed,
        env_kwargs={"max_episode_steps": PENDULUM_STEPS},
    )
    if settings.normalize_observations:
        env = VecNormalize(env, norm_obs=True, norm_reward=False)
    return PPO(
        "MlpPolicy",
        env,
        learning_rate=settings.learning_rate,
        n_steps=settings.n_steps,
        batch_size=settings.batch_size,
        n_epochs=settings.n_epochs,
        gamma=settings.gamma,
        gae_lambda=settings.gae_lambda,
        clip_range=settings.clip_range,
        clip_range_vf=settings.clip_range_vf,
        ent_coef=settings.ent_coef,
        vf_coef=settings.vf_coef,
        max_grad_norm=settings.max_grad_norm,
        target_kl=settings.target_kl,
        policy_kwargs={
            "net_arch": {"pi": list(settings.pi_arch), "vf": list(settings.vf_arch)},
            "log_std_init": settings.log_std_init,
        },
        seed=seed,
        device="cpu",
    )


def _linears(module: torch.nn.Module) -> list[torch.nn.Linear]:
    return [layer for layer in module.modules() if isinstance(layer, torch.nn.Linear)]


def _load_sb3(trainer: PPOTrainer, agent: int, policy: Any) -> None:
    """Agent ``agent`` gets the weights of an SB3 ``ActorCriticPolicy``."""
    trainer.policy.pi.load_linear_(
        agent, [*_linears(policy.mlp_extractor.policy_net), policy.action_net]
    )
    trainer.policy.vf.load_linear_(
        agent, [*_linears(policy.mlp_extractor.value_net), policy.value_net]
    )
    with torch.no_grad():  # (A,) in SB3, (1, A) here
        trainer.policy.log_std[agent] = policy.log_std.view_as(trainer.policy.log_std[agent])


def _agent_parameters(trainer: PPOTrainer, agent: int) -> list[torch.Tensor]:
    """Agent ``agent``'s parameters in SB3's layout (weights ``(out, in)``)."""
    policy = trainer.policy
    out = [policy.log_std[agent].squeeze(0)]
    for net in (policy.pi, policy.vf):
        for weight, bias in zip(net.weights, net.biases, strict=True):
            out += [weight[agent].T, bias[agent, 0]]
    return out


def _sb3_parameters(policy: Any) -> list[torch.Tensor]:
    out = [policy.log_std]
    for net, head in (
        (policy.mlp_extractor.policy_net, policy.action_net),
        (policy.mlp_extractor.value_net, policy.value_net),
    ):
        for linear in [*_linears(net), head]:
            out += [linear.weight, linear.bias]
    return [p.detach().clone() for p in out]


PLAIN = PPOSettings(
    n_envs=2,
    n_steps=16,
    batch_size=12,
    n_epochs=3,
    learning_rate=1e-3,
    ent_coef=0.01,
    pi_arch=(16, 8),
    vf_arch=(8,),
)
SETTINGS = {
    "plain": PLAIN,
    "clipped values": PPOSettings(
        n_envs=3,
        n_steps=8,
        batch_size=7,
        n_epochs=2,
        clip_range_vf=0.05,
        max_grad_norm=0.05,
        log_std_init=-0.5,
        pi_arch=(16,),
        vf_arch=(16, 16),
    ),
    "target kl": PPOSettings(
        n_envs=2,
        n_steps=16,
        batch_size=8,
        n_epochs=4,
        learning_rate=3e-3,
        target_kl=0.002,
        pi_arch=(8,),
        vf_arch=(8,),
    ),
}


BUFFER = (
    "observations",
    "actions",
    "log_probs",
    "values",
    "advantages",
    "returns",
    "rewards",
    "episode_starts",
)


def _sb3_first_update(
    settings: PPOSettings, seed: int, monkeypatch: pytest.MonkeyPatch
) -> dict[str, Any]:
    """SB3's first rollout and update: its buffer, its policy before and parameters after,
    the minibatch orders it drew and its logs."""
    model = _sb3_model(settings, seed)
    captured: dict[str, Any] = {"orders": []}
    permutation = np.random.permutation

    def recorded(n: int) -> Any:
        captured["orders"].append(permutation(n))
        return captured["orders"][-1]

    def train() -> None:
        buffer = model.rollout_buffer
        captured.update({key: np.array(getattr(buffer, key)) for key in BUFFER})
        captured["policy"] = copy.deepcopy(model.policy)
        monkeypatch.setattr(np.random, "permutation", recorded)
        PPO.train(model)
        monkeypatch.setattr(np.random, "permutation", permutation)
        captured["after"] = _sb3_parameters(model.policy)
        captured["logs"] = dict(model.logger.name_to_value)

    monkeypatch.setattr(model, "train", train)
    model.learn(settings.n_steps * settings.n_envs)
    return captured


@pytest.mark.filterwarnings("ignore:You have specified a mini-batch size")
@pytest.mark.parametrize("name", list(SETTINGS))
def test_one_update_equals_sb3_from_the_same_weights_batch_and_order(
    name: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    settings = SETTINGS[name]
    sb3 = _sb3_first_update(settings, 3, monkeypatch)
    agent, agents = 1, 3
    trainer = PPOTrainer(_pendulums(agents * settings.n_envs), [10, 11, 12], EnvReward(), settings)
    _load_sb3(trainer, agent, sb3["policy"])
    before = _sb3_parameters(sb3["policy"])
    for mine, theirs in zip(_agent_parameters(trainer, agent), before, strict=True):
        torch.testing.assert_close(mine, theirs, rtol=0, atol=0)
    # Agent 1 gets SB3's steps; the others random ones (they must not matter).
    tensors = []
    for key in BUFFER[:6]:  # (T, n, ...)
        array = sb3[key]
        stacked = torch.randn(array.shape[0], agents, *array.shape[1:])
        stacked[:, agent] = torch.from_numpy(array)
        tensors.append(stacked)
    obs, actions, log_probs, values, advantages, returns = tensors
    zeros = torch.zeros_like(values)
    rollout = Rollout(
        obs,
        actions,
        log_probs,
        values,
        advantages,
        returns,
        zeros,
        zeros,
        zeros,
        np.zeros(0, dtype=np.float32),
        zeros,
    )
    size = settings.n_steps * settings.n_envs
    permutations = torch.stack(
        [torch.stack([torch.randperm(size) for _ in range(agents)]) for _ in sb3["orders"]]
    )
    for epoch, order in enumerate(sb3["orders"]):
        permutations[epoch, agent] = torch.from_numpy(order)
    stats = trainer.update(rollout, permutations)

    for mine, theirs in zip(_agent_parameters(trainer, agent), sb3["after"], strict=True):
        torch.testing.assert_close(mine, theirs, rtol=1e-4, atol=1e-6)
    minibatches = settings.n_epochs * -(-size // settings.batch_size)
    if settings.target_kl is not None:  # stopped early, as SB3 did
        assert 0 < stats.minibatches[agent] < minibatches
        return  # SB3's logs also hold the minibatch that triggered the stop; ours do not
    assert stats.minibatches[agent] == minibatches
    logs = sb3["logs"]
    for key in ("loss", "policy_gradient_loss", "value_loss", "entropy_loss", "clip_fraction"):
        assert getattr(stats, key)[agent] == pytest.approx(
            logs[f"train/{key}"], rel=1e-4, abs=1e-6
        ), key
    assert stats.approx_kl[agent] == pytest.approx(logs["train/approx_kl"], rel=1e-3, abs=1e-8)


@pytest.mark.parametrize("normalize_observations", [False, True])
def test_rollout_rewards_bootstraps_and_gae_equal_sb3s(
    monkeypatch: pytest.MonkeyPatch, normalize_observations: bool
) -> None:
    """Same weights and env seeds, a policy with σ = e^-20 (so the noise cannot matter): the
    rewards with SB3's γ·V(terminal) at each truncation, values, episode starts, advantages
    and returns of a rollout with three time limits in it equal SB3's buffer; with
    ``normalize_observations``, SB3's buffer behind ``VecNormalize(norm_reward=False)``, whose
    observations the policy saw and whose terminal observations it bootstrapped."""
    settings = PPOSettings(
        n_envs=2,
        n_steps=16,
        batch_size=32,
        n_epochs=1,
        log_std_init=-20,
        gamma=0.9,
        gae_lambda=0.8,
        pi_arch=(8,),
        vf_arch=(8,),
        normalize_observations=normalize_observations,
        env_seeding="offset",  # make_vec_env's seeds, so both start from the same states
    )
    sb3 = _sb3_first_update(settings, 3, monkeypatch)
    trainer = PPOTrainer(_pendulums(4), [7, 3], EnvReward(), settings)
    _load_sb3(trainer, 1, sb3["policy"])
    rollout = trainer.collect_rollout()
    assert rollout is not None
    np.testing.assert_array_equal(rollout.episode_starts[:, 1].numpy(), sb3["episode_starts"])
    assert sb3["episode_starts"][PENDULUM_STEPS].all()  # a truncation is in the rollout
    np.testing.assert_allclose(rollout.obs[:, 1].numpy(), sb3["observations"], atol=1e-5)
    truncated = np.roll(sb3["episode_starts"], -1, axis=0).astype(bool)
    truncated[-1] = False
    bootstrap = rollout.rewards[:, 1].numpy() - rollout.env_rewards[:, 1].numpy()
    assert (bootstrap[truncated] != 0).all()
    assert (bootstrap[~truncated] == 0).all()
    for mine, key in (
        (rollout.rewards, "rewards"),
        (rollout.values, "values"),
        (rollout.advantages, "advantages"),
        (rollout.returns, "returns"),
    ):
        np.testing.assert_allclose(mine[:, 1].numpy(), sb3[key], rtol=1e-5, atol=1e-5, err_msg=key)


def test_gae_equals_sb3s_rollout_buffer() -> None:
    rng = np.random.default_rng(0)
    steps, envs = 12, 3
    space = spaces.Box(-1, 1, (2,))
    buffer = RolloutBuffer(steps, space, space, "cpu", gae_lambda=0.9, gamma=0.95, n_envs=envs)
    rewards = rng.normal(size=(steps, envs)).astype(np.float32)
    values = rng.normal(size=(steps, envs)).astype(np.float32)
    starts = (rng.random((steps, envs)) < 0.2).astype(np.float32)
    for t in range(steps):
        buffer.add(
            np.zeros((envs, 2)),
            np.zeros((envs, 2)),
            rewards[t],
            starts[t],
            torch.from_numpy(values[t]),
            torch.zeros(envs),
        )
    last_values, last_dones = rng.normal(size=envs).astype(np.float32), np.array([1, 0, 1])
    buffer.compute_returns_and_advantage(torch.from_numpy(last_values), last_dones)
    advantages, returns = compute_gae(
        rewards, values, starts, last_values, last_dones.astype(np.float32), 0.95, 0.9
    )
    np.testing.assert_allclose(advantages, buffer.advantages, rtol=1e-6)
    np.testing.assert_allclose(returns, buffer.returns, rtol=1e-6)


def test_bhnr_rewards_of_the_rollouts_equal_bhnr_rewards_of_each_slice() -> None:
    """Slices of τ_p = 3 steps from each episode's start, cut at the time limit (every 5 steps)
    and at each rollout's end (8 steps), as STLRolloutBuffer cuts them."""
    shaper = BHNR("G(F[0, 0.1](x > 0.5) & y < 0.9)", "classical", dt=0.05, terminal_reward=None)
    settings = PPOSettings(
        n_envs=2, n_steps=8, batch_size=8, n_epochs=1, pi_arch=(8,), vf_arch=(8,)
    )
    trainer = PPOTrainer(
        _pendulums(4), [1, 2], shaper, settings, {"x": 0, "y": 1}, partial_length=3
    )
    rollouts = [trainer.collect_rollout() for _ in range(2)]
    shaped = np.concatenate([r.shaped_rewards.numpy() for r in rollouts if r is not None])
    reached = np.concatenate([r.next_obs for r in rollouts if r is not None])  # (16, 4, 3)
    starts = [0]  # the steps where slices start: each rollout's and episode's, then every τ_p
    for step in range(1, 16):
        since = step - starts[-1]
        if step % 8 == 0 or step % PENDULUM_STEPS == 0 or since == 3:
            starts.append(step)
    assert starts == [0, 3, 5, 8, 10, 13, 15]
    for agent in range(2):
        for env in range(2):
            column = reached[:, agent * 2 + env]
            for begin, end in zip(starts, [*starts[1:], 16], strict=True):
                expected = shaper.rewards({"x": column[begin:end, 0], "y": column[begin:end, 1]})
                np.testing.assert_allclose(shaped[begin:end, agent, env], expected, rtol=1e-6)
    assert trainer.rollouts[1].reward == pytest.approx(shaped[8:].mean(axis=(0, 2)), rel=1e-6)


def _short_run(seeds: list[int], poison: int | None = None) -> PPOTrainer:
    settings = PPOSettings(
        n_envs=2,
        n_steps=16,
        batch_size=8,
        n_epochs=2,
        pi_arch=(16,),
        vf_arch=(16,),
        learning_rate=1e-3,
    )
    trainer = PPOTrainer(_pendulums(2 * len(seeds)), seeds, EnvReward(), settings)
    if poison is not None:
        with torch.no_grad():
            trainer.policy.pi.weights[0][poison, 0, 0] = float("nan")
    return trainer.learn(3 * 32)


def test_an_agents_run_does_not_depend_on_the_agents_beside_it() -> None:
    alone, shared = _short_run([5]), _short_run([3, 5, 9])
    for mine, theirs in zip(alone.policy.parameters(), shared.policy.parameters(), strict=True):
        assert torch.equal(mine[0], theirs[1])
    assert [e[1:] for e in alone.episodes] == [e[1:] for e in shared.episodes if e.agent == 1]


def _quadrotor_run(seeds: list[int]) -> PPOTrainer:
    """Two updates of a small batch on the quadrotor with its 64-unit networks: widths at
    which torch's kernels could round an agent's products differently by batch size."""
    settings = PPOSettings(
        n_envs=4, n_steps=32, batch_size=64, n_epochs=2, normalize_observations=True
    )
    env = QuadrotorVectorEnv(
        4 * len(seeds), max_episode_steps=50, autoreset_mode=AutoresetMode.SAME_STEP
    )
    return PPOTrainer(env, seeds, EnvReward(), settings).learn(2 * 4 * 32)


def test_a_quadrotor_agent_ends_bit_identical_alone_in_two_and_in_ten() -> None:
    alone = _quadrotor_run([70])
    for batch in ([70, 71], [61, 62, 63, 64, 65, 66, 67, 68, 69, 70]):
        shared = _quadrotor_run(batch)
        k = batch.index(70)
        for mine, theirs in zip(alone.policy.parameters(), shared.policy.parameters(), strict=True):
            assert torch.equal(mine[0], theirs[k])
        assert np.array_equal(alone.obs_rms.mean[0], shared.obs_rms.mean[k])


def test_a_value_head_gives_the_same_values_for_every_batch_size() -> None:
    torch.manual_seed(0)
    obs = torch.randn(10, 128, 32)
    net = BatchedMLP([32, 64, 64, 1], seeds=list(range(10)))
    together = net(obs)
    for k in (0, 5, 9):
        alone = BatchedMLP([32, 64, 64, 1], seeds=[k])
        assert torch.equal(alone(obs[k : k + 1])[0], together[k])


def test_env_seeding_gives_each_agent_streams_of_its_own_or_sb3s_offsets() -> None:
    settings = PPOSettings(n_envs=3, n_steps=8, batch_size=8, n_epochs=1)
    independent = PPOTrainer(_pendulums(6), [70, 71], EnvReward(), settings)
    seeds = independent.env.np_random_seed
    assert len(set(seeds)) == 6
    assert min(seeds) >= 2**63  # none equals an evaluation seed
    assert list(seeds[3:]) == sub_env_seeds(71, 3)  # agent 1's own, whoever is beside it
    offset = dataclasses.replace(settings, env_seeding="offset")
    sb3 = PPOTrainer(_pendulums(6), [70, 71], EnvReward(), offset)
    assert sb3.env.np_random_seed == (70, 71, 72, 71, 72, 73)
    with pytest.raises(LearnerError, match="env seeding"):
        sub_env_seeds(70, 3, "shared")  # type: ignore[arg-type]


@pytest.mark.filterwarnings("ignore:.*NaN value", "ignore:.*not within the observation space")
def test_a_nan_in_one_agent_never_reaches_another() -> None:
    healthy, poisoned = _short_run([3, 5]), _short_run([3, 5], poison=0)
    for mine, theirs in zip(healthy.policy.parameters(), poisoned.policy.parameters(), strict=True):
        assert torch.equal(mine[1], theirs[1])
    assert not torch.isfinite(poisoned.policy.pi.weights[0][0]).all()
    assert np.isnan(poisoned.rollouts[-1].reward[0])
    assert np.isfinite(poisoned.rollouts[-1].reward[1])


class Reach(gym.Env[np.ndarray, np.ndarray]):
    """Drive x to 0: x' = x + 0.2 a, reward -x², 20 steps from x uniform in [-1, 1]."""

    observation_space = spaces.Box(-np.inf, np.inf, (1,), np.float32)
    action_space = spaces.Box(-1.0, 1.0, (1,), np.float32)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        self.x, self.t = self.np_random.uniform(-1, 1, size=1).astype(np.float32), 0
        return self.x.copy(), {}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        self.x = (self.x + 0.2 * np.clip(action, -1, 1)).astype(np.float32)
        self.t += 1
        return self.x.copy(), -float(self.x[0] ** 2), False, self.t >= 20, {}


def _greedy_return(trainer: PPOTrainer) -> np.ndarray:
    """Each agent's deterministic return from 21 fixed starts."""
    x = np.tile(np.linspace(-1, 1, 21, dtype=np.float32)[None, :, None], (trainer.agents, 1, 1))
    total = np.zeros(trainer.agents)
    for _ in range(20):
        x = x + 0.2 * trainer.act(x, deterministic=True)
        total -= (x[..., 0] ** 2).mean(axis=1)
    return total


@pytest.mark.expensive
def test_every_agent_learns_an_easy_task() -> None:
    def make_env(num_envs: int) -> SyncVectorEnv:
        return SyncVectorEnv([Reach] * num_envs, autoreset_mode=AutoresetMode.SAME_STEP)

    settings = PPOSettings(
        n_envs=4,
        n_steps=64,
        batch_size=64,
        n_epochs=10,
        learning_rate=3e-3,
        gamma=0.9,
        pi_arch=(16,),
        vf_arch=(16,),
    )
    steps: list[int] = []
    trainer = train_ppo_batch(
        [0, 1, 2],
        make_env,
        EnvReward(),
        settings,
        steps=6000,
        callback=lambda step, _: steps.append(step) is None,
    )
    assert trainer.num_timesteps == 6144
    assert steps[-1] == 6144
    assert steps[0] == 4
    untrained = PPOTrainer(make_env(12), [0, 1, 2], EnvReward(), settings)
    before, after = _greedy_return(untrained), _greedy_return(trainer)
    assert (after > before + 3.0).all(), (before, after)
    assert (after > -1.0).all(), after  # the best return from these starts is about -0.3
    assert len({e.agent for e in trainer.episodes}) == 3
    assert all(e.length == 20 for e in trainer.episodes)


def test_a_callback_returning_false_stops_training() -> None:
    settings = PPOSettings(n_envs=2, n_steps=8, batch_size=8, n_epochs=1)
    trainer = train_ppo_batch(
        [0], _pendulums, EnvReward(), settings, steps=1000, callback=lambda step, _: step < 20
    )
    assert trainer.num_timesteps == 20
    assert len(trainer.rollouts) == 1


def test_bad_settings_and_environments_are_refused() -> None:
    with pytest.raises(LearnerError, match="batch_size"):
        PPOSettings(batch_size=0)
    with pytest.raises(LearnerError, match="target_kl"):
        PPOSettings(target_kl=-1.0)
    with pytest.raises(LearnerError, match="gamma"):
        PPOSettings(gamma=1.5)
    for ignores in [(1, 1), (-1,), (True,)]:
        with pytest.raises(LearnerError, match="policy_ignores must be distinct"):
            PPOSettings(policy_ignores=ignores)
    for fixed in [((1, 1.0), (1, 2.0)), ((-1, 1.0),), ((0, 0.0),)]:
        with pytest.raises(LearnerError, match="fixed_scales must be"):
            PPOSettings(normalize_observations=True, fixed_scales=fixed)
    with pytest.raises(LearnerError, match="fixed_scales needs normalize_observations"):
        PPOSettings(fixed_scales=((0, 1.0),))
    with pytest.raises(LearnerError, match=r"fixed_scales names features \[3\]"):
        PPOTrainer(
            _pendulums(1),
            [0],
            EnvReward(),
            PPOSettings(normalize_observations=True, fixed_scales=((3, 1.0),)),
        )
    for ignores in [(3,), (0, 1, 2)]:  # the pendulum has features 0, 1, 2
        with pytest.raises(LearnerError, match="some but not all of the observation's 3"):
            PPOTrainer(_pendulums(1), [0], EnvReward(), PPOSettings(policy_ignores=ignores))
    with pytest.raises(LearnerError, match="3 sub-environments; S · n_envs = 4"):
        PPOTrainer(_pendulums(3), [0, 1], EnvReward(), PPOSettings(n_envs=2))
    next_step = SyncVectorEnv([lambda: gym.make("Pendulum-v1")] * 2)
    with pytest.raises(LearnerError, match="SAME_STEP"):
        PPOTrainer(next_step, [0, 1], EnvReward(), PPOSettings())
    cartpoles = SyncVectorEnv(
        [lambda: gym.make("CartPole-v1")], autoreset_mode=AutoresetMode.SAME_STEP
    )
    with pytest.raises(LearnerError, match="Box action spaces"):
        PPOTrainer(cartpoles, [0], EnvReward(), PPOSettings())
    with pytest.raises(LearnerError, match="at least one seed"):
        PPOTrainer(_pendulums(1), [], EnvReward(), PPOSettings())
    with pytest.raises(LearnerError, match="steps must be"):
        train_ppo_batch([0], _pendulums, EnvReward(), PPOSettings(), steps=0)
    trainer = PPOTrainer(_pendulums(1), [0], EnvReward(), PPOSettings())
    with pytest.raises(LearnerError, match=r"shape \(1, B, 3\)"):
        trainer.act(np.zeros((2, 4, 3)))


def test_the_policy_never_sees_the_features_it_ignores_and_the_critic_does() -> None:
    settings = PPOSettings(n_envs=2, n_steps=8, batch_size=8, n_epochs=2, policy_ignores=(0,))
    trainer = PPOTrainer(_pendulums(4), [5, 6], EnvReward(), settings)
    trainer.update(trainer.collect_rollout())  # type: ignore[arg-type]
    obs = torch.as_tensor(np.random.default_rng(1).normal(size=(2, 9, 3)), dtype=torch.float32)
    moved = obs.clone()
    moved[..., 0] += 5.0
    actions = torch.zeros(2, 9, 1)
    policy = trainer.policy
    values, log_prob, _ = policy.evaluate(obs, actions)
    moved_values, moved_log_prob, _ = policy.evaluate(moved, actions)
    torch.testing.assert_close(moved_log_prob, log_prob, rtol=0, atol=0)
    torch.testing.assert_close(
        policy.sample(moved, deterministic=True), policy.sample(obs, deterministic=True)
    )
    assert (moved_values - values).abs().min() > 0  # the value network reads feature 0
    seen = obs.clone()
    seen[..., 2] += 5.0
    assert not torch.equal(policy.sample(seen, deterministic=True), policy.sample(obs, True))


def test_a_linear_learning_rate_schedule_follows_sb3s_and_reaches_its_end() -> None:
    from stable_baselines3.common.utils import LinearSchedule

    settings = PPOSettings(n_envs=2, n_steps=8, batch_size=16, n_epochs=1, learning_rate=1e-3)
    scheduled = PPOSettings(**{**settings.__dict__, "learning_rate_end": 0.0})
    budget = 4 * 16  # four rollouts of 2 × 8 steps
    sb3_schedule = LinearSchedule(1e-3, 0.0, 1.0)
    trainer = PPOTrainer(_pendulums(2), [3], EnvReward(), scheduled, total_timesteps=budget)
    seen = []
    while trainer.num_timesteps < budget:
        before = copy.deepcopy(trainer.policy.state_dict())
        trainer.update(trainer.collect_rollout())  # type: ignore[arg-type]
        seen.append(trainer.optimizer.lr)
        # SB3 reads progress_remaining = 1 - num_timesteps / total after the rollout
        assert trainer.optimizer.lr == pytest.approx(
            sb3_schedule(1 - trainer.num_timesteps / budget)
        )
        moved = any(
            not torch.equal(before[name], value)
            for name, value in trainer.policy.state_dict().items()
        )
        assert moved == (trainer.optimizer.lr > 0)  # the last update, at lr 0, changes nothing
    assert seen == sorted(seen, reverse=True)
    assert seen[-1] == 0.0
    constant = PPOTrainer(_pendulums(2), [3], EnvReward(), settings)
    constant.update(constant.collect_rollout())  # type: ignore[arg-type]
    assert constant.optimizer.lr == 1e-3
    with pytest.raises(LearnerError, match="total_timesteps"):
        PPOTrainer(_pendulums(2), [3], EnvReward(), scheduled)
    with pytest.raises(LearnerError, match="learning_rate_end"):
        PPOSettings(learning_rate_end=-1.0)


@pytest.mark.parametrize(
    ("policy_ignores", "fixed_scales"), [((), ()), ((1,), ()), ((), ((2, 4.0),))]
)
def test_an_agent_on_its_own_acts_as_in_the_batch_and_survives_save_and_load(
    tmp_path: Path, policy_ignores: tuple[int, ...], fixed_scales: tuple[tuple[int, float], ...]
) -> None:
    settings = PPOSettings(
        n_envs=2,
        n_steps=8,
        batch_size=16,
        n_epochs=2,
        normalize_observations=True,
        policy_ignores=policy_ignores,
        fixed_scales=fixed_scales,
    )
    trainer = PPOTrainer(_pendulums(4), [5, 6], EnvReward(), settings)
    trainer.update(trainer.collect_rollout())  # type: ignore[arg-type]
    obs = np.random.default_rng(0).normal(size=(2, 7, 3)).astype(np.float32) * 3
    in_batch = trainer.act(obs, deterministic=True)
    agent = trainer.agent(1)
    np.testing.assert_allclose(agent.predict(obs[1])[0], in_batch[1], rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(agent.predict(obs[1, 0])[0], in_batch[1, 0], rtol=1e-5, atol=1e-6)
    agent.save(tmp_path / "policy.pt")
    loaded = PPOAgent.load(tmp_path / "policy.pt")
    np.testing.assert_array_equal(loaded.predict(obs[1])[0], agent.predict(obs[1])[0])
    assert loaded.settings == settings
    trainer.update(trainer.collect_rollout())  # type: ignore[arg-type]
    np.testing.assert_array_equal(agent.predict(obs[1])[0], loaded.predict(obs[1])[0])  # a copy
    torch.save({"format": "something else"}, tmp_path / "other.pt")
    with pytest.raises(LearnerError, match="holds no saved PPOAgent"):
        PPOAgent.load(tmp_path / "other.pt")
    with pytest.raises(LearnerError, match=r"shape \(3,\) or \(B, 3\)"):
        agent.predict(np.zeros((2, 4)))
    with pytest.raises(LearnerError, match="agent 2 is not one of the 2"):
        trainer.agent(2)


def test_an_agent_saved_with_gsdes_settings_loads_only_with_them_off(tmp_path: Path) -> None:
    """Agents saved by versions with gSDE hold ``use_sde`` and ``sde_sample_freq``."""
    settings = PPOSettings(n_envs=2, n_steps=8, batch_size=16, n_epochs=1)
    agent = PPOTrainer(_pendulums(2), [5], EnvReward(), settings).agent(0)
    agent.save(tmp_path / "policy.pt")
    data = torch.load(tmp_path / "policy.pt", weights_only=True)
    data["settings"].update(use_sde=False, sde_sample_freq=0)
    torch.save(data, tmp_path / "off.pt")
    loaded = PPOAgent.load(tmp_path / "off.pt")
    assert loaded.settings == settings
    obs = np.random.default_rng(0).normal(size=(7, 3)).astype(np.float32)
    np.testing.assert_array_equal(loaded.predict(obs)[0], agent.predict(obs)[0])
    data["settings"].update(use_sde=True, sde_sample_freq=4)
    torch.save(data, tmp_path / "on.pt")
    with pytest.raises(LearnerError, match="trained with gSDE"):
        PPOAgent.load(tmp_path / "on.pt")


def test_fixed_scale_features_are_divided_by_their_scale_and_the_others_standardised() -> None:
    settings = PPOSettings(
        n_envs=2, n_steps=8, batch_size=16, normalize_observations=True, fixed_scales=((2, 4.0),)
    )
    trainer = PPOTrainer(_pendulums(4), [5, 6], EnvReward(), settings)
    trainer.collect_rollout()
    assert trainer.obs_rms is not None
    obs = torch.from_numpy(np.random.default_rng(1).normal(size=(2, 5, 3)).astype(np.float32) * 5)
    seen = trainer._normalized(obs).numpy()
    np.testing.assert_allclose(seen[..., 2], np.clip(obs[..., 2].numpy() / 4.0, -10, 10))
    mean, var = trainer.obs_rms.mean[:, None, :2], trainer.obs_rms.var[:, None, :2]
    expected = np.clip((obs[..., :2].numpy() - mean) / np.sqrt(var + 1e-8), -10, 10)
    np.testing.assert_allclose(seen[..., :2], expected, rtol=1e-5, atol=1e-5)
    assert not np.allclose(trainer.obs_rms.var[:, 2], 16.0)  # the running std is not the scale

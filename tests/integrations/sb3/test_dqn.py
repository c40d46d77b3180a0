"""Tests of :class:`stlreward.integrations.sb3.dqn.DoubleDQN`.

The TD target is checked against a hand computation on Q-networks that are plain linear maps
(``net_arch=[]``: one ``Linear(4, 2)`` layer) whose weights the tests set.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from stable_baselines3 import DQN
from stable_baselines3.common.logger import Logger
from stable_baselines3.common.type_aliases import ReplayBufferSamples
from torch.nn import functional as F

from stlreward.integrations.sb3.dqn import DoubleDQN

GAMMA = 0.5

# Online network: Q_on(s) = W_ON @ s + B_ON; target network: Q_tg(s) = W_TG @ s + B_TG.
W_ON = [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0]]
B_ON = [0.0, 0.0]
W_TG = [[0.0, 3.0, 0.0, 0.0], [5.0, 0.0, 0.0, 1.0]]
B_TG = [1.0, 0.0]

# A batch of four transitions, by hand:
#   s'            Q_on(s')  a*  Q_tg(s')   double: Q_tg[a*]   plain: max Q_tg
#   [1, 0, 0, 0]  [1, 0]    0   [1, 5]     1                  5
#   [0, 1, 0, 0]  [0, 1]    1   [4, 0]     0                  4
#   [0, 2, 0, 4]  [0, 2]    1   [7, 4]     4                  7   (networks disagree)
#   [3, 0, 0, 0]  [3, 0]    0   [1, 15]    1                  15  (done: no bootstrap)
NEXT_OBS = [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 2.0, 0.0, 4.0], [3.0, 0.0, 0.0, 0.0]]
REWARDS = [1.0, -1.0, 2.0, -10.0]
DONES = [0.0, 0.0, 0.0, 1.0]
# r + GAMMA * (1 - done) * value
EXPECTED_DOUBLE = [1.0 + 0.5 * 1, -1.0 + 0.5 * 0, 2.0 + 0.5 * 4, -10.0]
EXPECTED_PLAIN = [1.0 + 0.5 * 5, -1.0 + 0.5 * 4, 2.0 + 0.5 * 7, -10.0]


def _set_linear(net: th.nn.Module, weight: list[list[float]], bias: list[float]) -> None:
    (layer,) = [m for m in net.modules() if isinstance(m, th.nn.Linear)]
    with th.no_grad():
        layer.weight.copy_(th.tensor(weight))
        layer.bias.copy_(th.tensor(bias))


def _linear_model(**kwargs: object) -> DoubleDQN:
    model = DoubleDQN(
        "MlpPolicy",
        "CartPole-v1",
        gamma=GAMMA,
        policy_kwargs={"net_arch": []},
        device="cpu",
        seed=0,
        **kwargs,  # type: ignore[arg-type]
    )
    _set_linear(model.q_net, W_ON, B_ON)
    _set_linear(model.q_net_target, W_TG, B_TG)
    return model


def _batch(discounts: list[float] | None = None) -> ReplayBufferSamples:
    n = len(REWARDS)
    return ReplayBufferSamples(
        observations=th.zeros(n, 4),
        actions=th.zeros(n, 1, dtype=th.long),
        next_observations=th.tensor(NEXT_OBS),
        dones=th.tensor(DONES).reshape(-1, 1),
        rewards=th.tensor(REWARDS).reshape(-1, 1),
        discounts=None if discounts is None else th.tensor(discounts).reshape(-1, 1),
    )


def _sb3_plain_target(model: DQN, data: ReplayBufferSamples) -> th.Tensor:
    """The target exactly as SB3's ``DQN.train`` computes it (for gamma discounts)."""
    with th.no_grad():
        next_q, _ = model.q_net_target(data.next_observations).max(dim=1)
        return data.rewards + (1 - data.dones) * model.gamma * next_q.reshape(-1, 1)


def test_double_target_matches_hand_computation() -> None:
    target = _linear_model()._td_target(_batch())
    assert target.shape == (4, 1)
    np.testing.assert_allclose(target.numpy().ravel(), EXPECTED_DOUBLE, rtol=1e-6)


def test_double_target_differs_from_sb3_max_target_where_networks_disagree() -> None:
    model = _linear_model()
    data = _batch()
    double = model._td_target(data).numpy().ravel()
    plain = _sb3_plain_target(model, data).numpy().ravel()
    np.testing.assert_allclose(plain, EXPECTED_PLAIN, rtol=1e-6)
    # rows 0-2: the online argmax is not the target argmax; row 3 is terminal (equal)
    assert np.all(double[:3] < plain[:3])
    assert double[3] == plain[3]


def test_plain_target_with_double_q_false_equals_sb3() -> None:
    model = _linear_model(double_q=False)
    data = _batch()
    np.testing.assert_allclose(
        model._td_target(data).numpy(), _sb3_plain_target(model, data).numpy(), rtol=1e-6
    )


def test_target_uses_buffer_discounts_for_n_step() -> None:
    """With n-step replay the buffer's per-sample discounts replace gamma."""
    discounts = [0.25, 0.125, 1.0, 0.5]
    target = _linear_model()._td_target(_batch(discounts)).numpy().ravel()
    values = [1.0, 0.0, 4.0, 1.0]  # Q_tg(s', a*) from the table above
    expected = np.add(REWARDS, np.multiply(discounts, 1 - np.asarray(DONES)) * values)
    np.testing.assert_allclose(target, expected, rtol=1e-6)


def test_target_has_no_gradient() -> None:
    assert not _linear_model()._td_target(_batch()).requires_grad


@pytest.mark.parametrize(("loss", "fn"), [("huber", F.smooth_l1_loss), ("mse", F.mse_loss)])
def test_loss_selection_changes_the_loss_used(loss: str, fn: object) -> None:
    """One ``train`` step on a buffer of identical transitions logs the chosen loss's value."""
    model = _linear_model(loss=loss, buffer_size=16, learning_rate=0.0)
    assert model._loss_fn is fn
    obs, next_obs = np.ones((1, 4), np.float32), np.array([NEXT_OBS[2]], np.float32)
    for _ in range(8):
        model.replay_buffer.add(
            obs, next_obs, np.array([1]), np.array([20.0]), np.array([False]), [{}]
        )
    model.set_logger(Logger(folder=None, output_formats=[]))
    model.train(gradient_steps=1, batch_size=4)

    q_sa = 1.0  # Q_on([1, 1, 1, 1]) = [1, 1]; action 1
    error = (20.0 + GAMMA * 4.0) - q_sa  # double target: Q_tg(s')[a* = 1] = 4 -> error 21
    expected = {"huber": error - 0.5, "mse": error**2}[loss]
    assert model.logger.name_to_value["train/loss"] == pytest.approx(expected, rel=1e-6)


def test_default_loss_is_mse() -> None:
    model = DoubleDQN("MlpPolicy", "CartPole-v1", policy_kwargs={"net_arch": [8]}, device="cpu")
    assert (model.loss, model.double_q) == ("mse", True)
    assert model._loss_fn is F.mse_loss


@pytest.mark.parametrize("bad", ["l2", "Huber", "", None])
def test_bad_loss_name_raises_value_error_naming_it(bad: object) -> None:
    with pytest.raises(ValueError, match=rf"loss must be one of 'huber', 'mse'; received {bad!r}"):
        DoubleDQN("MlpPolicy", "CartPole-v1", loss=bad)  # type: ignore[arg-type]


def test_save_load_keeps_loss_and_double_q(tmp_path: object) -> None:
    model = _linear_model(loss="huber", double_q=False)
    path = f"{tmp_path}/ddqn.zip"
    model.save(path)
    loaded = DoubleDQN.load(path, device="cpu")
    assert (loaded.loss, loaded.double_q) == ("huber", False)
    np.testing.assert_allclose(
        loaded._td_target(_batch()).numpy().ravel(), EXPECTED_PLAIN, rtol=1e-6
    )


@pytest.mark.parametrize("loss", ["huber", "mse"])
def test_learn_cartpole_smoke(loss: str) -> None:
    """A short real run on CartPole-v1 with a tiny net trains (gradient steps are taken)."""
    env = gym.make("CartPole-v1")
    model = DoubleDQN(
        "MlpPolicy",
        env,
        loss=loss,  # type: ignore[arg-type]
        gamma=0.95,
        learning_rate=1e-3,
        buffer_size=2000,
        target_update_interval=15,
        learning_starts=50,
        batch_size=32,
        policy_kwargs={"net_arch": [16]},
        device="cpu",
        seed=0,
    )
    model.learn(total_timesteps=300)
    assert model.num_timesteps == 300
    assert model._n_updates > 0
    action, _ = model.predict(env.observation_space.sample(), deterministic=True)
    assert env.action_space.contains(int(action))


def test_learn_with_n_step_replay_smoke() -> None:
    """SB3's n-step buffer (per-sample ``discounts``) goes through the overridden train."""
    model = DoubleDQN(
        "MlpPolicy",
        "CartPole-v1",
        n_steps=3,
        learning_starts=50,
        policy_kwargs={"net_arch": [16]},
        device="cpu",
        seed=0,
    )
    model.learn(total_timesteps=200)
    assert model._n_updates > 0

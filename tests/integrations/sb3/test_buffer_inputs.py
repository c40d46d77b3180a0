"""The SB3 buffers on inputs that could go silently wrong: NaN entries the spec
never reads, optimize_memory_usage, reloaded models, saved buffers, Discrete and Dict spaces,
bad signal maps. Rewards are recomputed with ``BHNR.rewards`` of each slice
(``tests/shaping/utils.segment_rewards``)."""

from __future__ import annotations

import pickle
import threading

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from gymnasium import spaces
from stable_baselines3 import DQN, PPO
from stable_baselines3.common.env_util import make_vec_env

import stlreward as sr
from stlreward.errors import ShapingError, SignalShapeError, SignalValueError
from stlreward.integrations.sb3 import (
    DoubleDQN,
    STLDictReplayBuffer,
    STLDictRolloutBuffer,
    STLReplayBuffer,
    STLRolloutBuffer,
    STLRolloutCallback,
)
from tests.shaping.utils import segment_rewards

TINY = {"net_arch": [8]}
BOX = spaces.Box(-np.inf, np.inf, (4,))
ACTIONS = spaces.Discrete(2)


@pytest.fixture(autouse=True)
def _one_thread():
    threads = th.get_num_threads()
    th.set_num_threads(1)
    yield
    th.set_num_threads(threads)


def _classical(spec: str = "G(x < 0.5)") -> sr.BHNR:
    return sr.BHNR(spec, "classical", terminal_reward=None)


def _feed(buffer: STLReplayBuffer, stream: np.ndarray) -> None:
    """Add ``stream[t] -> stream[t + 1]`` for every t, one env, no episode end."""
    for t in range(len(stream) - 1):
        buffer.add(
            stream[t][None], stream[t + 1][None], np.zeros((1, 1)), np.zeros(1), np.zeros(1), [{}]
        )


def test_a_nan_in_an_unread_entry_is_not_a_reset():
    rng = np.random.default_rng(1)
    stream = rng.uniform(-1, 1, size=(301, 4)).astype(np.float32)
    stream[:, 3] = np.nan  # an entry the spec never reads
    buffer = STLReplayBuffer(
        400, BOX, ACTIONS, shaper=_classical(), signal_map={"x": 0}, partial_length=10
    )
    _feed(buffer, stream)
    buffer.update_rewards()
    expected = segment_rewards(_classical(), {"x": stream[1:, 0].astype(np.float64)}, 10, False)
    assert buffer.complete[:300, 0].all()  # 300 = 30 full slices: nothing was cut
    np.testing.assert_allclose(buffer.rewards[:300, 0], expected, rtol=1e-6)


def test_optimize_memory_usage_never_offers_a_row_whose_observation_was_overwritten():
    space = spaces.Box(-np.inf, np.inf, (1,))
    buffer = STLReplayBuffer(
        20,
        space,
        ACTIONS,
        optimize_memory_usage=True,
        handle_timeout_termination=False,
        shaper=_classical("G(x < 50)"),
        signal_map={"x": 0},
        partial_length=5,
    )
    for t in range(120):
        _feed(buffer, np.array([[t], [t + 1]], dtype=np.float32))  # rewarded in batches
        rows = np.flatnonzero(buffer.complete[:, 0])
        # A complete row is a whole transition: its observation, then the next one.
        following = buffer.observations[(rows + 1) % 20, 0, 0]
        np.testing.assert_array_equal(following, buffer.observations[rows, 0, 0] + 1)
        assert buffer.pos not in rows


def _dqn(cls=DoubleDQN, env="CartPole-v1", policy="MlpPolicy", **kwargs):
    options = dict(
        learning_starts=10,
        buffer_size=500,
        train_freq=1,
        policy_kwargs=TINY,
        device="cpu",
        seed=0,
        replay_buffer_class=STLReplayBuffer,
    )
    options.update(kwargs)
    return cls(policy, env, **options)


SHAPED = dict(shaper=_classical("G(abs(x) < 1)"), signal_map={"x": 0}, partial_length=15)


def test_a_reloaded_double_dqn_continues_learning(tmp_path):
    model = _dqn(replay_buffer_kwargs=SHAPED, learning_starts=30).learn(60)
    model.save(tmp_path / "model")
    reloaded = DoubleDQN.load(
        tmp_path / "model", env=make_vec_env("CartPole-v1", seed=1), device="cpu"
    )
    reloaded.learn(60, reset_num_timesteps=False)  # its new buffer fills before it trains
    assert reloaded.num_timesteps == 120
    assert reloaded._n_updates > model._n_updates
    assert reloaded.replay_buffer.complete.any()


def test_the_learning_starts_advice_counts_every_env():
    env = make_vec_env("CartPole-v1", n_envs=2, seed=0)
    first = SHAPED["partial_length"] * 2
    model = _dqn(DQN, env, replay_buffer_kwargs=SHAPED, learning_starts=first - 10)
    with pytest.raises(ShapingError, match=f"learning_starts >= {first}"):
        model.learn(200)
    _dqn(DQN, env, replay_buffer_kwargs=SHAPED, learning_starts=first - 1).learn(60)  # enough


def test_a_signal_map_lambda_survives_save_and_load_of_the_buffer(tmp_path):
    kwargs = dict(SHAPED, signal_map={"x": lambda obs, info: obs[..., 0] * 1.0})
    model = _dqn(replay_buffer_kwargs=kwargs).learn(50)
    model.save_replay_buffer(tmp_path / "buffer.pkl")
    other = _dqn(replay_buffer_kwargs=kwargs)
    other.load_replay_buffer(tmp_path / "buffer.pkl")
    np.testing.assert_array_equal(other.replay_buffer.rewards, model.replay_buffer.rewards)
    obs = np.arange(8.0).reshape(2, 4)
    assert other.replay_buffer.recorder.signal_map(obs)["x"].tolist() == [0.0, 4.0]
    other.learn(30, reset_num_timesteps=False)


def test_an_unpicklable_signal_map_is_refused_when_the_buffer_is_built():
    lock = threading.Lock()

    def locked(obs, info):
        with lock:
            return obs[..., 0]

    with pytest.raises(ShapingError, match=r"cannot be pickled .*save_replay_buffer"):
        STLReplayBuffer(
            100, BOX, ACTIONS, shaper=_classical(), signal_map={"x": locked}, partial_length=5
        )


def test_a_failed_save_leaves_the_earlier_file_intact(tmp_path):
    model = _dqn(replay_buffer_kwargs=SHAPED).learn(40)
    path = tmp_path / "buffer.pkl"
    model.save_replay_buffer(path)
    saved = path.read_bytes()
    lock = threading.Lock()
    model.replay_buffer.recorder.signal_map.sources["x"] = lambda obs, info: lock
    with pytest.raises((TypeError, pickle.PicklingError)):
        model.save_replay_buffer(path)
    assert path.read_bytes() == saved
    assert list(tmp_path.iterdir()) == [path]  # no partial file left behind


def test_discrete_observations_are_one_entry_observations():
    stream = np.array([0, 1, 2, 3, 2, 1, 0, 1, 2, 3, 4, 5, 6])
    space = spaces.Discrete(16)
    buffer = STLReplayBuffer(
        50,
        space,
        ACTIONS,
        n_envs=2,
        shaper=_classical("G(s < 3)"),
        signal_map={"s": 0},
        partial_length=4,
    )
    for t in range(len(stream) - 1):
        pair = np.array([stream[t], stream[t]])  # SB3 hands Discrete obs as shape (n_envs,)
        buffer.add(
            pair,
            pair + 1 - 1 + (stream[t + 1] - stream[t]),
            np.zeros((2, 1)),
            np.zeros(2),
            np.zeros(2),
            [{}, {}],
        )
    buffer.update_rewards()
    expected = segment_rewards(_classical("G(s < 3)"), {"s": stream[1:].astype(float)}, 4, False)
    steps = len(stream) - 1
    done = buffer.complete[:steps].all(axis=1)
    np.testing.assert_allclose(buffer.rewards[:steps][done, 0], expected[done])
    np.testing.assert_allclose(buffer.rewards[:steps][done, 1], expected[done])
    assert done[:12].all()


def test_frozen_lake_trains_with_both_buffers():
    env = make_vec_env("FrozenLake-v1", n_envs=2, seed=0)
    shaped = dict(shaper=_classical("G(s < 15)"), signal_map={"s": 0}, partial_length=4)
    _dqn(DQN, env, replay_buffer_kwargs=shaped).learn(60)
    model = PPO(
        "MlpPolicy",
        env,
        n_steps=8,
        batch_size=16,
        n_epochs=1,
        policy_kwargs=TINY,
        device="cpu",
        rollout_buffer_class=STLRolloutBuffer,
        rollout_buffer_kwargs=shaped,
    )
    model.learn(16, callback=STLRolloutCallback())
    assert np.isfinite(model.rollout_buffer.shaped_rewards).all()


class _Reach(gym.Env[dict, int]):
    """A point that moves left or right in the plane towards a goal: a Dict observation."""

    observation_space = spaces.Dict(
        {"observation": spaces.Box(-10, 10, (2,)), "desired_goal": spaces.Box(-10, 10, (2,))}
    )
    action_space = spaces.Discrete(2)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.pos = np.zeros(2, dtype=np.float32)
        self.goal = self.np_random.uniform(-1, 1, 2).astype(np.float32)
        self.t = 0
        return self._obs(), {}

    def step(self, action):
        self.pos[0] += 0.1 if action else -0.1
        self.t += 1
        return self._obs(), 0.0, False, self.t >= 12, {}

    def _obs(self):
        return {"observation": self.pos.copy(), "desired_goal": self.goal.copy()}


REACH = dict(
    shaper=_classical("G(norm(pos - goal) < 1)"),
    partial_length=5,
    signal_map={"pos": ("observation", slice(0, 2)), "goal": ("desired_goal", slice(None))},
)


def test_dict_observations_reward_each_slice_from_its_entries():
    buffer = STLReplayBuffer(100, _Reach.observation_space, ACTIONS, **REACH)
    assert isinstance(buffer, STLDictReplayBuffer)
    env = _Reach()
    obs, _ = env.reset(seed=0)
    reached = []
    for _ in range(10):
        next_obs, *_ = env.step(1)
        batch = {key: value[None] for key, value in obs.items()}
        buffer.add(
            batch,
            {key: value[None] for key, value in next_obs.items()},
            np.zeros((1, 1)),
            np.zeros(1),
            np.zeros(1),
            [{}],
        )
        reached.append(next_obs)
        obs = next_obs
    buffer.update_rewards()
    signals = {
        "pos": np.array([o["observation"] for o in reached], dtype=float),
        "goal": np.array([o["desired_goal"] for o in reached], dtype=float),
    }
    expected = segment_rewards(REACH["shaper"], signals, 5, False)
    np.testing.assert_allclose(buffer.rewards[:10, 0], expected, rtol=1e-6)
    sample = buffer.sample(8)
    assert set(sample.observations) == {"observation", "desired_goal"}
    assert np.isfinite(sample.rewards.numpy()).all()


def test_multi_input_policies_learn_with_both_buffers():
    env = make_vec_env(_Reach, n_envs=2, seed=0)
    model = _dqn(DQN, env, policy="MultiInputPolicy", replay_buffer_kwargs=REACH)
    model.learn(60)
    assert isinstance(model.replay_buffer, STLDictReplayBuffer)
    ppo = PPO(
        "MultiInputPolicy",
        env,
        n_steps=10,
        batch_size=20,
        n_epochs=1,
        policy_kwargs=TINY,
        device="cpu",
        rollout_buffer_class=STLRolloutBuffer,
        rollout_buffer_kwargs=REACH,
    )
    ppo.learn(20, callback=STLRolloutCallback())
    assert isinstance(ppo.rollout_buffer, STLDictRolloutBuffer)
    assert np.isfinite(ppo.rollout_buffer.shaped_rewards).all()


def test_bad_signal_maps_are_refused_when_the_buffer_is_built():
    with pytest.raises(SignalShapeError, match=r"'x' reads observation index 7, outside .*\(4,\)"):
        STLReplayBuffer(
            100, BOX, ACTIONS, shaper=_classical(), signal_map={"x": 7}, partial_length=5
        )
    with pytest.raises(SignalShapeError, match=r"'x' is used as a scalar .* 3 components"):
        STLReplayBuffer(
            100, BOX, ACTIONS, shaper=_classical(), signal_map={"x": slice(0, 3)}, partial_length=5
        )
    bad = {"pos": ("observation", slice(0, 2)), "goal": ("goals", 0)}
    with pytest.raises(SignalShapeError, match=r"entry 'goals' of a dict observation"):
        STLReplayBuffer(100, _Reach.observation_space, ACTIONS, **dict(REACH, signal_map=bad))
    with pytest.raises(SignalShapeError, match=r"'x' reads observation index 0, but .* a dict"):
        STLRolloutBuffer(
            10,
            _Reach.observation_space,
            ACTIONS,
            shaper=_classical(),
            signal_map={"x": 0},
            partial_length=5,
        )


def test_a_nan_mid_training_names_the_step_and_the_env():
    buffer = STLReplayBuffer(
        100, BOX, ACTIONS, n_envs=2, shaper=_classical(), signal_map={"x": 0}, partial_length=5
    )
    stream = np.repeat(np.arange(31.0)[:, None, None], 2, axis=1) * np.ones((1, 2, 4))
    stream[13, 1, 0] = np.nan  # the state step 12 of env 1 reached

    def feed():  # rewarded in batches: the error comes with the batch
        for t in range(30):
            buffer.add(
                stream[t], stream[t + 1], np.zeros((2, 1)), np.zeros(2), np.zeros(2), [{}, {}]
            )

    with pytest.raises(SignalValueError, match=r"'x' is nan at step 12 of sub-environment 1"):
        feed()


def test_signal_functions_of_the_buffers_receive_the_steps_info_lists():
    seen = []

    def x(obs, infos):
        seen.append(infos)
        return obs[..., 0]

    buffer = STLReplayBuffer(
        100, BOX, ACTIONS, n_envs=2, shaper=_classical(), signal_map={"x": x}, partial_length=5
    )
    obs = np.zeros((2, 4), dtype=np.float32)
    for t in range(3):
        buffer.add(obs, obs, np.zeros((2, 1)), np.zeros(2), np.zeros(2), [{"t": t}, {"t": -t}])
    buffer.update_rewards()
    assert seen == [[[{"t": 0}, {"t": 0}], [{"t": 1}, {"t": -1}], [{"t": 2}, {"t": -2}]]]

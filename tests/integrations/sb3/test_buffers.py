"""Tests of the SB3 buffers: real CartPole-v1 vector envs, rewards recomputed from the records.

Each test keeps its own log of what the environment returned and recomputes every reward with
``BHNR.rewards`` of the slice (``tests/shaping/utils.segment_rewards``), independently of the
buffers' bookkeeping.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch as th
from stable_baselines3 import A2C, DQN, PPO, SAC, TD3
from stable_baselines3.common.callbacks import BaseCallback, CallbackList
from stable_baselines3.common.env_util import make_vec_env

import stlreward as sr
from stlreward.errors import ShapingError
from stlreward.integrations.sb3 import STLReplayBuffer, STLRolloutBuffer, STLRolloutCallback
from stlreward.shaping import EnvReward, PastWindowRobustness
from tests.shaping.utils import CARTPOLE_DT, CARTPOLE_SIGNALS, CARTPOLE_SPEC, segment_rewards

N_ENVS = 3
MAX_STEPS = 20  # short episodes, so that runs see both terminations and truncations
PARTIAL = 7  # 20 = 7 + 7 + 6: truncations split slices
TINY = {"net_arch": [8]}


@pytest.fixture(autouse=True)
def _one_thread():
    threads = th.get_num_threads()
    th.set_num_threads(1)
    yield
    th.set_num_threads(threads)


def _venv(seed: int = 0):
    return make_vec_env(
        "CartPole-v1", n_envs=N_ENVS, seed=seed, env_kwargs={"max_episode_steps": MAX_STEPS}
    )


def _shaper() -> sr.BHNR:
    return sr.BHNR(CARTPOLE_SPEC, "filtering", dt=CARTPOLE_DT)


def _expected(log: list[tuple], sliding: bool, cut_at: set[int] = frozenset()) -> np.ndarray:
    """Rewards of every logged step, shape (steps, n_envs), from plain per-env loops.

    ``log`` holds (next_obs, terminated, truncated) per step; runs end at episode ends and
    after the steps in ``cut_at`` (rollout ends); terminating steps get filtering's ⊥ = 0.
    """
    steps = len(log)
    out = np.full((steps, N_ENVS), np.nan)
    for env in range(N_ENVS):
        start = 0
        for t, (_, terminated, truncated) in enumerate(log):
            if terminated[env] or truncated[env] or t in cut_at or t == steps - 1:
                states = np.array([log[k][0][env] for k in range(start, t + 1)])
                signals = {name: states[:, i] for name, i in CARTPOLE_SIGNALS.items()}
                out[start : t + 1, env] = segment_rewards(_shaper(), signals, PARTIAL, sliding)
                start = t + 1
        out[[t for t in range(steps) if log[t][1][env]], env] = 0.0
    return out


@pytest.mark.parametrize("sliding", [False, True])
def test_replay_buffer_rewards_are_bhnr_of_the_stored_slices(sliding):
    venv = _venv()
    rows = 50  # per env: the run of 120 steps wraps around the circular buffer
    buffer = STLReplayBuffer(
        rows * N_ENVS,
        venv.observation_space,
        venv.action_space,
        n_envs=N_ENVS,
        shaper=_shaper(),
        signal_map=CARTPOLE_SIGNALS,
        partial_length=PARTIAL,
        sliding=sliding,
    )
    rng = np.random.default_rng(0)
    obs = venv.reset()
    log, stored = [], []
    for _ in range(120):
        actions = rng.integers(0, 2, size=N_ENVS)
        new_obs, rewards, dones, infos = venv.step(actions)
        next_obs = new_obs.copy()  # as OffPolicyAlgorithm._store_transition does
        for i in np.flatnonzero(dones):
            next_obs[i] = infos[i]["terminal_observation"]
        truncated = np.array([info.get("TimeLimit.truncated", False) for info in infos])
        buffer.add(obs, next_obs, actions.reshape(-1, 1), rewards, dones, infos)
        log.append((next_obs, dones & ~truncated, truncated))
        stored.append(next_obs.astype(np.float32))
        obs = new_obs
        if rng.random() < 0.3:  # rewarded lazily, in batches of random sizes
            buffer.update_rewards()
            if buffer.complete.any():  # an open transition holds NaN: it would show in a sample
                assert np.isfinite(buffer.sample(64).rewards.numpy()).all()
    buffer.update_rewards()
    terminated = np.array([entry[1] for entry in log])
    truncated = np.array([entry[2] for entry in log])
    assert terminated.any()
    assert truncated.any()

    # Open slices at the end of the run: the last steps of each env since its slice started.
    expected = _expected(log, sliding)
    steps = len(log)
    for t in range(steps - rows, steps):
        row = t % rows
        np.testing.assert_array_equal(buffer.next_observations[row], stored[t])
        for env in range(N_ENVS):
            if buffer.complete[row, env]:
                np.testing.assert_allclose(buffer.rewards[row, env], expected[t, env], rtol=1e-6)
            else:
                assert np.isnan(buffer.rewards[row, env])
    # Only the newest steps of open partial signals are incomplete.
    assert (~buffer.complete).sum(axis=0).tolist() == buffer.pending.tolist()
    assert (buffer.pending < PARTIAL).all()
    # Truncations still bootstrap: their sampled `dones` are 0.
    assert (buffer.dones * (1 - buffer.timeouts))[buffer.timeouts > 0].sum() == 0

    # Samples: complete transitions only, each with its own reward.
    by_state = {
        (stored[t][env].tobytes()): expected[t, env]
        for t in range(steps - rows, steps)
        for env in range(N_ENVS)
    }
    for _ in range(10):
        batch = buffer.sample(256)
        for next_state, reward in zip(
            batch.next_observations.numpy(), batch.rewards.numpy(), strict=True
        ):
            np.testing.assert_allclose(reward[0], by_state[next_state.tobytes()], rtol=1e-6)


class _Log(BaseCallback):
    """Logs each step of collect_rollouts on its own and snapshots the buffer per rollout."""

    def __init__(self) -> None:
        super().__init__()
        self.rollouts: list[dict] = []
        self._steps: list[tuple] = []

    def _on_step(self) -> bool:
        dones, infos = self.locals["dones"], self.locals["infos"]
        next_obs = np.array(self.locals["new_obs"])
        for i in np.flatnonzero(dones):
            next_obs[i] = infos[i]["terminal_observation"]
        truncated = np.array([info.get("TimeLimit.truncated", False) for info in infos])
        self._steps.append((next_obs, dones & ~truncated, truncated))
        return True

    def _on_rollout_end(self) -> None:
        buffer = self.model.rollout_buffer
        bootstrap = np.zeros((len(self._steps), N_ENVS))
        for t, (next_obs, _, truncated) in enumerate(self._steps):
            for env in np.flatnonzero(truncated):
                with th.no_grad():
                    value = self.model.policy.predict_values(
                        self.model.policy.obs_to_tensor(next_obs[env])[0]
                    )
                bootstrap[t, env] = self.model.gamma * value.item()
        self.rollouts.append(
            {
                "log": self._steps,
                "bootstrap": bootstrap,
                **{
                    key: getattr(buffer, key).copy()
                    for key in ("rewards", "values", "episode_starts", "advantages")
                },
                "last_values": self.locals["values"].numpy().ravel(),
                "dones": self.locals["dones"],
            }
        )
        self._steps = []


@pytest.mark.parametrize("sliding", [False, True])
def test_rollout_buffer_rewards_are_bhnr_of_each_rollout_slices(sliding):
    n_steps = 32  # = 7 + 7 + 7 + 7 + 4: the rollout's end closes a slice
    model = PPO(
        "MlpPolicy",
        _venv(),
        n_steps=n_steps,
        batch_size=48,
        n_epochs=1,
        gamma=0.9,
        gae_lambda=0.8,
        policy_kwargs=TINY,
        seed=0,
        device="cpu",
        rollout_buffer_class=STLRolloutBuffer,
        rollout_buffer_kwargs=dict(
            shaper=_shaper(), signal_map=CARTPOLE_SIGNALS, partial_length=PARTIAL, sliding=sliding
        ),
    )
    log = _Log()
    model.learn(2 * n_steps * N_ENVS, callback=CallbackList([STLRolloutCallback(), log]))
    assert len(log.rollouts) == 2
    truncations = 0
    for rollout in log.rollouts:
        expected = _expected(rollout["log"], sliding)
        truncations += int(rollout["bootstrap"].any())
        # SB3's bootstrap of truncated steps survives the relabelling.
        np.testing.assert_allclose(rollout["rewards"], expected + rollout["bootstrap"], atol=1e-5)
        # Advantages are GAE of the relabelled rewards.
        rewards, values, starts = rollout["rewards"], rollout["values"], rollout["episode_starts"]
        advantages, gae = np.zeros_like(rewards), 0.0
        for t in reversed(range(n_steps)):
            if t == n_steps - 1:
                going, next_values = 1.0 - rollout["dones"], rollout["last_values"]
            else:
                going, next_values = 1.0 - starts[t + 1], values[t + 1]
            delta = rewards[t] + 0.9 * next_values * going - values[t]
            gae = delta + 0.9 * 0.8 * going * gae
            advantages[t] = gae
        np.testing.assert_allclose(rollout["advantages"], advantages, rtol=1e-4, atol=1e-5)
    assert truncations > 0


def test_rollout_buffer_without_its_callback_says_so():
    model = PPO(
        "MlpPolicy",
        _venv(),
        n_steps=8,
        batch_size=24,
        n_epochs=1,
        policy_kwargs=TINY,
        device="cpu",
        rollout_buffer_class=STLRolloutBuffer,
        rollout_buffer_kwargs=dict(
            shaper=_shaper(), signal_map=CARTPOLE_SIGNALS, partial_length=PARTIAL
        ),
    )
    with pytest.raises(RuntimeError, match=r"recorded 0 of 8 steps: pass callback=STLRollout"):
        model.learn(24)


def test_rollout_callback_needs_the_stl_rollout_buffer():
    model = PPO("MlpPolicy", _venv(), n_steps=8, batch_size=24, policy_kwargs=TINY, device="cpu")
    with pytest.raises(TypeError, match="rollout_buffer_class=STLRolloutBuffer, received Rollout"):
        model.learn(24, callback=STLRolloutCallback())


def test_replay_buffer_errors_name_the_problem():
    venv = _venv()
    spaces = (venv.observation_space, venv.action_space)
    with pytest.raises(ShapingError, match="holds 4 steps per env, fewer than a partial signal"):
        STLReplayBuffer(
            12,
            *spaces,
            n_envs=N_ENVS,
            shaper=_shaper(),
            signal_map=CARTPOLE_SIGNALS,
            partial_length=PARTIAL,
        )
    buffer = STLReplayBuffer(
        300,
        *spaces,
        n_envs=N_ENVS,
        shaper=_shaper(),
        signal_map=CARTPOLE_SIGNALS,
        partial_length=PARTIAL,
    )
    obs = venv.reset()
    buffer.add(obs, obs, np.zeros((N_ENVS, 1)), np.ones(N_ENVS), np.zeros(N_ENVS), [{}] * N_ENVS)
    advice = r"no transition of the 3 stored .*all 3 env.*learning_starts >= 21"
    with pytest.raises(ShapingError, match=advice):
        buffer.sample(4)


def test_replay_buffer_cuts_a_slice_where_observations_jump():
    venv = _venv()
    buffer = STLReplayBuffer(
        300,
        venv.observation_space,
        venv.action_space,
        n_envs=N_ENVS,
        shaper=_shaper(),
        signal_map=CARTPOLE_SIGNALS,
        partial_length=PARTIAL,
    )
    obs = np.zeros((N_ENVS, 4), dtype=np.float32)
    step = np.full((N_ENVS, 4), 0.001, dtype=np.float32)
    no_info = [{}] * N_ENVS
    for _ in range(3):
        buffer.add(
            obs, obs + step, np.zeros((N_ENVS, 1)), np.ones(N_ENVS), np.zeros(N_ENVS), no_info
        )
        obs = obs + step
    assert buffer.pending.tolist() == [3, 3, 3]
    jumped = obs.copy()
    jumped[1] += 1.0  # env 1 was reset behind the buffer's back (e.g. a new learn())
    buffer.add(
        jumped, jumped + step, np.zeros((N_ENVS, 1)), np.ones(N_ENVS), np.zeros(N_ENVS), no_info
    )
    assert buffer.pending.tolist() == [4, 1, 4]
    assert buffer.complete[:3, 1].all()  # env 1's open slice was rewarded at the jump
    assert not buffer.complete[:4, [0, 2]].any()


def test_replay_buffer_pickles_with_its_shaper(tmp_path):
    model = DQN(
        "MlpPolicy",
        _venv(),
        learning_starts=30,
        buffer_size=300,
        policy_kwargs=TINY,
        device="cpu",
        replay_buffer_class=STLReplayBuffer,
        replay_buffer_kwargs=dict(
            shaper=_shaper(), signal_map=CARTPOLE_SIGNALS, partial_length=PARTIAL
        ),
    )
    model.learn(60)
    model.save_replay_buffer(tmp_path / "buffer")
    rewards, complete = model.replay_buffer.rewards.copy(), model.replay_buffer.complete.sum()
    model.load_replay_buffer(tmp_path / "buffer")
    np.testing.assert_array_equal(model.replay_buffer.rewards, rewards)
    model.learn(30, reset_num_timesteps=False)  # the loaded shaper still rewards
    assert model.replay_buffer.complete.sum() > complete


# -- short real training runs with the buffers wired in ------------------------------------------


@pytest.mark.parametrize("algo", [DQN, "DoubleDQN"])
def test_dqn_learns_from_the_stl_replay_buffer(algo):
    if algo == "DoubleDQN":
        from stlreward.integrations.sb3 import DoubleDQN as algo
    model = algo(
        "MlpPolicy",
        _venv(),
        learning_starts=50,
        buffer_size=600,
        train_freq=4,
        policy_kwargs=TINY,
        seed=0,
        device="cpu",
        replay_buffer_class=STLReplayBuffer,
        replay_buffer_kwargs=dict(shaper=_shaper(), signal_map=CARTPOLE_SIGNALS, partial_length=15),
    )
    model.learn(300)
    buffer = model.replay_buffer
    assert isinstance(buffer, STLReplayBuffer)
    assert model._n_updates > 0
    done = buffer.rewards[: buffer.pos][buffer.complete[: buffer.pos]]
    assert done.size > 0
    assert ((done >= 0) & (done <= 1)).all()


@pytest.mark.parametrize("algo", [SAC, TD3])
def test_continuous_off_policy_learners_use_the_stl_replay_buffer(algo):
    shaper = PastWindowRobustness(
        "G(cos_theta > 0.9)", window=5, semantics="classical", terminal_reward=None
    )
    model = algo(
        "MlpPolicy",
        "Pendulum-v1",
        learning_starts=50,
        buffer_size=400,
        policy_kwargs={"net_arch": [8]},
        seed=0,
        device="cpu",
        replay_buffer_class=STLReplayBuffer,
        replay_buffer_kwargs=dict(shaper=shaper, signal_map={"cos_theta": 0}),
    )
    model.learn(150)
    buffer = model.replay_buffer
    buffer.update_rewards()
    assert buffer.complete[: buffer.pos].all()  # no partial signal to wait for
    cos_theta = buffer.next_observations[: buffer.pos, 0, 0]
    np.testing.assert_allclose(
        buffer.rewards[4 : buffer.pos, 0],
        [min(cos_theta[t - 4 : t + 1]) - 0.9 for t in range(4, buffer.pos)],
        rtol=1e-5,
    )


def test_qrdqn_uses_the_stl_replay_buffer():
    contrib = pytest.importorskip("sb3_contrib")
    model = contrib.QRDQN(
        "MlpPolicy",
        _venv(),
        learning_starts=50,
        buffer_size=600,
        policy_kwargs=TINY,
        device="cpu",
        replay_buffer_class=STLReplayBuffer,
        replay_buffer_kwargs=dict(shaper=EnvReward()),
    )
    model.learn(200)
    model.replay_buffer.update_rewards()
    assert model.replay_buffer.complete[: model.replay_buffer.pos].all()


@pytest.mark.parametrize(("algo", "n_steps", "partial"), [(PPO, 32, 16), (A2C, 5, 5)])
def test_on_policy_learners_learn_from_the_stl_rollout_buffer(algo, n_steps, partial):
    extra = {"batch_size": 32, "n_epochs": 2} if algo is PPO else {}
    model = algo(
        "MlpPolicy",
        _venv(),
        n_steps=n_steps,
        policy_kwargs=TINY,
        seed=0,
        device="cpu",
        rollout_buffer_class=STLRolloutBuffer,
        rollout_buffer_kwargs=dict(
            shaper=_shaper(), signal_map=CARTPOLE_SIGNALS, partial_length=partial
        ),
        **extra,
    )
    model.learn(300, callback=STLRolloutCallback())
    buffer = model.rollout_buffer
    assert isinstance(buffer, STLRolloutBuffer)
    assert model._n_updates > 0
    assert ((buffer.shaped_rewards >= 0) & (buffer.shaped_rewards <= 1)).all()


def test_replay_buffer_rewards_rows_before_wrap_around_overwrites_them():
    """Without any sample (a long learning_starts), rows are still rewarded in time."""
    venv = _venv()
    rows = 20  # per env: 4 * PARTIAL waiting transitions would not fit
    buffer = STLReplayBuffer(
        rows * N_ENVS,
        venv.observation_space,
        venv.action_space,
        n_envs=N_ENVS,
        shaper=_shaper(),
        signal_map=CARTPOLE_SIGNALS,
        partial_length=PARTIAL,
    )
    rng = np.random.default_rng(1)
    obs, log = venv.reset(), []
    for _ in range(90):
        new_obs, rewards, dones, infos = venv.step(rng.integers(0, 2, size=N_ENVS))
        next_obs = new_obs.copy()
        for i in np.flatnonzero(dones):
            next_obs[i] = infos[i]["terminal_observation"]
        truncated = np.array([info.get("TimeLimit.truncated", False) for info in infos])
        buffer.add(obs, next_obs, np.zeros((N_ENVS, 1)), rewards, dones, infos)
        log.append((next_obs, dones & ~truncated, truncated))
        obs = new_obs
        assert len(buffer._waiting) + buffer.recorder.pending.max() <= rows
    buffer.update_rewards()
    expected = _expected(log, sliding=False)
    for t in range(len(log) - rows, len(log)):
        done = buffer.complete[t % rows]
        np.testing.assert_allclose(buffer.rewards[t % rows][done], expected[t][done], rtol=1e-6)

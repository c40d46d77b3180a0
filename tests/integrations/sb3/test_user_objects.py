"""The SB3 buffers with what users write: shapers that return bad rewards, algebras built from
lambdas, shapers holding compiled plans, deep formulas, huge partial lengths; and the learners'
settings and the vectorised DQN's buffer."""

from __future__ import annotations

import math
import pickle
import re
import threading
from pathlib import Path

import numpy as np
import pytest
import torch as th
from gymnasium import spaces
from stable_baselines3 import DQN

import stlreward as sr
from stlreward.errors import ShapingError
from stlreward.integrations.sb3 import STLReplayBuffer, STLRolloutBuffer
from stlreward.learners.batched import LearnerError
from stlreward.learners.dqn import DQNSettings, VectorDoubleDQN
from stlreward.learners.ppo import PPOSettings
from stlreward.shaping import slice_labeller

BOX = spaces.Box(-np.inf, np.inf, (4,))
ACTIONS = spaces.Discrete(2)
SEMANTICS_DOC = Path(__file__).resolve().parents[3] / "docs" / "semantics.md"


@pytest.fixture(autouse=True)
def _one_thread():
    threads = th.get_num_threads()
    th.set_num_threads(1)
    yield
    th.set_num_threads(threads)


class NanShaper:
    """The documented slice shaper whose rewards turn NaN once the cart leaves the centre."""

    signals, vector_signals, needs_env_rewards = ("x",), frozenset(), False

    def rewards(self, partial):
        x = partial["x"]
        return np.where(np.abs(x) > 0.02, np.nan, -np.abs(x))

    def labeller(self, partial_length, sliding):
        return slice_labeller(self.rewards, partial_length, sliding)

    def resolve_terminal_reward(self):
        return None


def test_a_shaper_returning_nan_stops_training_before_a_nan_reaches_the_network():
    model = DQN(
        "MlpPolicy",
        "CartPole-v1",
        learning_starts=20,
        buffer_size=500,
        policy_kwargs={"net_arch": [8]},
        replay_buffer_class=STLReplayBuffer,
        replay_buffer_kwargs={"shaper": NanShaper(), "signal_map": {"x": 0}, "partial_length": 5},
        seed=0,
        device="cpu",
    )
    with pytest.raises(ShapingError, match="NanShaper.*must be finite"):
        model.learn(400)
    buffer = model.replay_buffer
    assert np.isfinite(buffer.rewards[buffer.complete]).all()
    assert all(th.isfinite(p).all() for p in model.policy.parameters())


def _lukasiewicz() -> sr.Algebra:
    """docs/semantics.md's own algebra, run as written there."""
    text = SEMANTICS_DOC.read_text(encoding="utf-8").split("## Your own algebra", 1)[1]
    code = re.search(r"```python\n(.*?)```", text, re.DOTALL)
    assert code is not None, "docs/semantics.md lost its algebra example"
    first = code.group(1).split("sr.robustness", 1)[0]
    scope: dict[str, object] = {"sr": sr, "np": np}
    exec(first, scope)  # noqa: S102
    algebra = scope["lukasiewicz"]
    assert isinstance(algebra, sr.Algebra)
    return algebra


def _add_steps(buffer, steps: int) -> None:
    obs = np.zeros((1, 4), dtype=np.float32)
    for step in range(steps):
        next_obs = np.full((1, 4), 0.01 * step, dtype=np.float32)
        buffer.add(obs, next_obs, np.zeros((1, 1)), np.zeros(1), np.zeros(1), [{}])
        obs = next_obs


def test_the_docs_algebra_of_lambdas_goes_into_a_replay_buffer_and_comes_back(tmp_path):
    shaper = sr.BHNR("G(x < 0.5)", semantics=_lukasiewicz(), terminal_reward=None)
    buffer = STLReplayBuffer(50, BOX, ACTIONS, shaper=shaper, signal_map={"x": 0}, partial_length=5)
    _add_steps(buffer, 12)
    buffer.update_rewards()
    loaded = pickle.loads(pickle.dumps(buffer))
    np.testing.assert_array_equal(loaded.rewards, buffer.rewards)
    _add_steps(loaded, 5)
    _add_steps(buffer, 5)
    loaded.update_rewards()
    buffer.update_rewards()
    np.testing.assert_array_equal(loaded.rewards, buffer.rewards)


class PlanShaper:
    """A user's shaper that keeps a compiled plan, as the README says to."""

    signals, vector_signals, needs_env_rewards = ("x",), frozenset(), False

    def __init__(self):
        self.plan = sr.compile_formula("G[0:2](x < 0.5)", "classical")

    def rewards(self, partial):
        return self.plan(partial)

    def labeller(self, partial_length, sliding):
        return slice_labeller(self.rewards, partial_length, sliding)

    def resolve_terminal_reward(self):
        return None


def test_a_compiled_plan_pickles_and_so_does_a_shaper_holding_one(monkeypatch):
    plan = sr.compile_formula("F[0:2](x > 0)", _lukasiewicz())
    x = {"x": np.array([-1.0, 0.2, -0.3, -1.0])}
    np.testing.assert_array_equal(pickle.loads(pickle.dumps(plan))(x), plan(x))
    # A class defined in a script (not importable) goes by value too.
    monkeypatch.setattr(PlanShaper, "__module__", "a_script_not_on_the_path")
    buffer = STLReplayBuffer(
        50, BOX, ACTIONS, shaper=PlanShaper(), signal_map={"x": 0}, partial_length=5
    )
    _add_steps(buffer, 10)
    buffer.update_rewards()
    loaded = pickle.loads(pickle.dumps(buffer))
    np.testing.assert_array_equal(loaded.rewards, buffer.rewards)


def test_a_formula_of_thousands_of_conjuncts_pickles():
    spec = "G(" + " & ".join(f"x < {i + 1}" for i in range(3000)) + ")"
    shaper = sr.BHNR(spec, "classical", terminal_reward=None)
    buffer = STLReplayBuffer(50, BOX, ACTIONS, shaper=shaper, signal_map={"x": 0}, partial_length=5)
    loaded = pickle.loads(pickle.dumps(buffer))
    assert loaded.recorder.shaper.spec == shaper.spec
    signal = {"x": np.linspace(0, 2, 5)}
    np.testing.assert_array_equal(loaded.recorder.shaper.rewards(signal), shaper.rewards(signal))


def test_what_cannot_be_pickled_is_named_exactly():
    lock = threading.Lock()
    algebra = sr.Algebra(
        oplus=lambda a, b: (lock, np.maximum(a, b))[1],
        otimes=np.minimum,
        top=math.inf,
        bottom=-math.inf,
        negate=np.negative,
        name="locked",
    )
    shaper = sr.BHNR("G(x < 0.5)", semantics=algebra, terminal_reward=None)
    with pytest.raises(ShapingError, match="algebra 'locked''s oplus .* cannot be pickled .*lock"):
        STLReplayBuffer(50, BOX, ACTIONS, shaper=shaper, signal_map={"x": 0}, partial_length=5)


def test_a_huge_partial_length_builds_buffers_without_allocating_it():
    shaper = sr.BHNR("G(x < 0.5)", "classical", terminal_reward=None)
    kwargs = {"shaper": shaper, "signal_map": {"x": 0}, "partial_length": 10**9}
    rollout = STLRolloutBuffer(64, BOX, ACTIONS, n_envs=4, **kwargs)
    assert rollout.recorder._history.capacity <= 64
    with pytest.raises(ShapingError, match="raise buffer_size"):  # the replay buffer's own rule
        STLReplayBuffer(1000, BOX, ACTIONS, **kwargs)


@pytest.mark.parametrize(
    "options",
    [
        {"gamma": 1.5},
        {"gamma": -1.0},
        {"gamma": math.nan},
        {"learning_rate": 0.0},
        {"learning_rate": -1.0},
        {"max_grad_norm": -1.0},
        {"learning_rate": "0.1"},
    ],
)
def test_learner_settings_out_of_range_are_refused(options):
    with pytest.raises(LearnerError, match=next(iter(options))):
        PPOSettings(**options)
    with pytest.raises(LearnerError, match=next(iter(options))):
        DQNSettings(**options)


def test_dqn_exploration_rates_outside_zero_one_are_refused():
    with pytest.raises(LearnerError, match="exploration_final_eps=2"):
        DQNSettings(exploration_final_eps=2)


def test_the_vectorised_dqn_names_the_buffer_size_when_it_is_below_a_partial_signal():
    from stlreward.envs.cartpole_agents import SeededCartPoles

    shaper = sr.BHNR("G(abs(x) < 0.5)", dt=0.02)
    with pytest.raises(LearnerError, match=r"buffer_size=10 holds fewer steps .*\(15\)"):
        VectorDoubleDQN(
            SeededCartPoles([0]),
            shaper,
            {"x": 0},
            DQNSettings(buffer_size=10, learning_starts=100),
            seeds=[0],
            partial_length=15,
        )

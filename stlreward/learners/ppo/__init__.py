"""PPO for S independent agents in lock-step: each agent is Stable-Baselines3's ``PPO``.

One process trains S agents (one per seed) on one batched environment of ``S · n_envs``
sub-environments, agent k owning sub-environments ``k · n_envs … (k + 1) · n_envs - 1``. Every
agent runs SB3's algorithm with SB3's defaults (``MlpPolicy`` on a ``Box`` action space):

* **Policy**: separate tanh MLPs for the Gaussian mean (``pi_arch``) and the value
  (``vf_arch``), orthogonal initialisation with gains √2 (hidden layers), 0.01 (mean) and 1
  (value), a state-independent ``log_std`` initialised to ``log_std_init``; Adam with
  ``eps = 1e-5`` (what SB3 sets for ``ActorCriticPolicy``). With ``policy_ignores``, the mean
  network reads only the other observation features while the value network reads them all (an
  asymmetric actor-critic; not in SB3).
* **Rollouts**: ``n_steps`` steps of each agent's ``n_envs`` sub-environments; the unclipped
  Gaussian sample is stored and its clip to the action bounds is what the environment gets.
  Rewards are the shaper's, from one :class:`~stlreward.shaping.PartialSignalRecorder` over
  all ``S · n_envs`` sub-environments, flushed at each rollout's end exactly as
  :class:`~stlreward.integrations.sb3.STLRolloutBuffer` does; a truncated (not terminated)
  step's reward gets ``γ · V(terminal observation)`` on top, as SB3 adds it.
* **GAE(λ)** with SB3's handling of episode starts (:func:`compute_gae`).
* **Update**: ``n_epochs`` passes over the rollout in minibatches of ``batch_size`` drawn from
  a per-agent permutation; advantages normalised per minibatch; clipped ratio; value loss
  (MSE, optionally clipped by ``clip_range_vf``); entropy term; gradient-norm clipping per agent
  (:func:`~stlreward.learners.batched.clip_grad_norm_per_agent`); ``target_kl`` stops an agent
  for the rest of the update, as SB3's early stop does, while the others go on.

Agents are independent: each has its own network seeds, environment seeds (agent k's sub-envs
are first reset with :func:`~stlreward.learners.batched.sub_env_seeds` of ``seeds[k]``: streams
of their own, or with ``env_seeding = "offset"`` SB3's ``seeds[k] + j``), action noise
and minibatch order (:class:`~stlreward.learners.batched.AgentStreams`), and the optimizer is
elementwise per agent (:class:`~stlreward.learners.batched.BatchedAdam`), so agent k's run does
not depend on the others, and a NaN in one agent never reaches another.

The environment is anything with the small :class:`BatchEnv` protocol, Gymnasium's vector API
with ``SAME_STEP`` autoreset (the terminal observation of an ending sub-environment comes in
``infos["final_obs"]``, as SB3's ``DummyVecEnv`` gives it in ``terminal_observation``): the
project's :class:`~stlreward.envs.QuadrotorVectorEnv` or a Gymnasium ``SyncVectorEnv``.

The modules, in the order the algorithm uses them: :mod:`~stlreward.learners.ppo.settings`
(:class:`PPOSettings`), :mod:`~stlreward.learners.ppo.env` (:class:`BatchEnv`),
:mod:`~stlreward.learners.ppo.policy` (:class:`BatchedActorCritic`),
:mod:`~stlreward.learners.ppo.rollout` (:class:`Rollout`, :func:`compute_gae`, the records),
:mod:`~stlreward.learners.ppo.trainer` (:class:`PPOTrainer`, the algorithm itself, and
:func:`train_ppo_batch`) and :mod:`~stlreward.learners.ppo.agent` (:class:`PPOAgent`, a trained
agent on its own).

Example:
    >>> import gymnasium as gym
    >>> import numpy as np
    >>> from gymnasium.vector import AutoresetMode
    >>> from stlreward.shaping import EnvReward
    >>> def make_env(num_envs):
    ...     return gym.make_vec("Pendulum-v1", num_envs, vectorization_mode="sync",
    ...                         vector_kwargs={"autoreset_mode": AutoresetMode.SAME_STEP})
    >>> settings = PPOSettings(n_envs=2, n_steps=32, batch_size=16, n_epochs=2)
    >>> trainer = train_ppo_batch([0, 1, 2], make_env, EnvReward(), settings, steps=128)
    >>> trainer.num_timesteps, trainer.act(np.zeros((3, 5, 3)), deterministic=True).shape
    (128, (3, 5, 1))
"""

from stlreward.learners.batched import BatchedAdam
from stlreward.learners.ppo.agent import PPOAgent
from stlreward.learners.ppo.env import BatchEnv
from stlreward.learners.ppo.policy import BatchedActorCritic
from stlreward.learners.ppo.rollout import (
    EpisodeRecord,
    Rollout,
    RolloutRecord,
    UpdateStats,
    compute_gae,
)
from stlreward.learners.ppo.settings import PPOSettings
from stlreward.learners.ppo.trainer import PPOTrainer, train_ppo_batch

# BatchedAdam lives with the other stacked-agent machinery; it stays importable here because
# pickled trainers (batch checkpoints) name it by this module.
__all__ = [
    "BatchEnv",
    "BatchedActorCritic",
    "BatchedAdam",
    "EpisodeRecord",
    "PPOAgent",
    "PPOSettings",
    "PPOTrainer",
    "Rollout",
    "RolloutRecord",
    "UpdateStats",
    "compute_gae",
    "train_ppo_batch",
]

"""Saved policies flown again on the held-out episodes: where they stop, and why they miss.

Each analysis loads the ``policy.pt`` of every run of a quadrotor experiment folder and flies
the evaluation episodes of the folder's resolved config (``config.json``) again::

    python -m research offsets runs/quadrotor-design     # where policies come to rest
    python -m research noisy runs/quadrotor-design 4     # with their exploration noise on
    python -m research yaw runs/quadrotor-design         # hold against heading
    python -m research yaw-probe runs/quadrotor-design 70,72   # the yaw a policy commands
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode
from numpy.typing import NDArray

from research._study import (
    GOAL,
    GOAL_RADIUS,
    LAST_SECOND,
    POSITION,
    VELOCITY,
    YAW,
    YAW_RATE,
    QuadrotorConfig,
    episode_metrics,
    rollout,
)
from stlreward.envs import QuadrotorVectorEnv
from stlreward.envs._dynamics import POSITION as STATE_POSITION
from stlreward.envs._dynamics import QUATERNION, ROTOR_SPEED, quaternion_to_euler
from stlreward.experiments.config import load_config
from stlreward.learners.ppo import PPOAgent

BANDS = (0.0, 0.05, 0.1, 0.15, 0.25, np.inf)
"""The bands of mean |yaw| over the last second (rad) in which ``yaw`` pools hold."""
TURN = np.array([-1.0, 1.0, -1.0, 1.0])
"""M1..M4's share of a torque about +z (M2 and M4's drag turns the body about +z)."""
YAWS = np.array([-2.5, -1.0, -0.3, 0.0, 0.3, 1.0, 2.5])
"""The yaws at which ``yaw_torque`` reads a policy's command."""
PD_GAINS = ((1.5, 0.5), (3.0, 1.0))
"""(per rad, per rad/s) in action units: the yaw loops that ``yaw-probe`` flies."""


def goal_offset(states: np.ndarray) -> np.ndarray:
    """The goal relative to the position in the world frame, from the paper's values: the
    appended ``g - x`` is in the heading frame under ``env.heading_frame``."""
    return np.asarray(states[..., GOAL] - states[..., POSITION])


def approach_speeds(states: np.ndarray) -> dict[str, float]:
    """Median speed towards the goal over the steps of all episodes 10-20 cm and 20-50 cm from
    it (m/s; NaN where no step lies in the band)."""
    relative, velocity = goal_offset(states), states[:, :, VELOCITY]
    distance = np.linalg.norm(relative, axis=2)
    with np.errstate(invalid="ignore", divide="ignore"):  # NaN: steps after an episode ended
        closing = (velocity * relative).sum(axis=2) / distance
    speeds = {}
    for low, high in ((0.1, 0.2), (0.2, 0.5)):
        band = (distance >= low) & (distance < high)
        median = float(np.median(closing[band])) if band.any() else float("nan")
        speeds[f"closing_{low * 100:.0f}_{high * 100:.0f}cm"] = median
    return speeds


def offsets(states: np.ndarray) -> dict[str, float]:
    """Where the episodes (observations ``(E, T, obs)``) rest over their last second, as medians
    over the episodes that ran to the time limit (one that left the region has no last second).

    * ``offset``: the mean offset from the goal, its length; ``below`` its height part
      (positive: below the goal) and ``horizontal`` its horizontal length;
    * ``spread``: how far the position wanders about that mean;
    * ``body_bias``: the horizontal offset turned into the frame of the heading (yaw): the part
      of the offset a policy keeps whatever its heading;
    * ``follows_goal``: the correlation over the episodes between the goal's x (and y) and the
      offset's, averaged over the two axes: near 0 when where a policy stops does not depend
      on where the goal is;
    * ``misses_resting_outside`` / ``misses_inside_on_average``: the shares of the episodes
      (not medians) that miss hold with their mean offset outside the goal radius, or inside
      it (they arrive late or wander out);
    * ``closing_10_20cm`` / ``closing_20_50cm``: :func:`approach_speeds`.
    """
    last = states[:, -LAST_SECOND:]
    last = last[~np.isnan(last[:, :, POSITION]).any(axis=(1, 2))]
    relative = goal_offset(last)
    mean = relative.mean(axis=1)
    spread = np.linalg.norm(relative - mean[:, None], axis=2).mean(axis=1)
    yaw = last[:, :, YAW].mean(axis=1)
    cos, sin = np.cos(yaw), np.sin(yaw)
    body = np.stack([cos * mean[:, 0] + sin * mean[:, 1], -sin * mean[:, 0] + cos * mean[:, 1]])
    goal = last[:, 0, GOAL]
    with np.errstate(invalid="ignore", divide="ignore"):  # NaN where the offsets do not vary
        follows = [np.corrcoef(goal[:, axis], mean[:, axis])[0, 1] for axis in (0, 1)]
    distance = np.linalg.norm(relative, axis=2)
    rests_outside = np.linalg.norm(mean, axis=1) > GOAL_RADIUS
    held = (distance <= GOAL_RADIUS).all(axis=1)  # episode_metrics' hold
    return {
        "offset": float(np.median(np.linalg.norm(mean, axis=1))),
        "below": float(np.median(mean[:, 2])),
        "horizontal": float(np.median(np.linalg.norm(mean[:, :2], axis=1))),
        "spread": float(np.median(spread)),
        "body_bias": float(np.linalg.norm(np.median(body, axis=1))),
        "follows_goal": float(np.mean(follows)),
        "misses_resting_outside": float(rests_outside.mean()),
        "misses_inside_on_average": float((~held & ~rests_outside).mean()),
        **approach_speeds(states),
    }


def policies(root: Path, arm: str = "*") -> Iterator[tuple[str, PPOAgent]]:
    """Each run folder's name and its saved policy, of one arm or of all."""
    for path in sorted(root.glob(f"{arm}__seed*/policy.pt")):
        yield path.parent.name, PPOAgent.load(path)


def config_of(root: Path) -> QuadrotorConfig:
    """The resolved config an experiment folder's runs trained with."""
    return load_config(QuadrotorConfig, root / "config.json")


def _fly(model: Any, config: QuadrotorConfig) -> Any:
    return rollout(model, config.evaluation, config.env, config.learner.ppo.gamma)


def _row(values: dict[str, float]) -> str:
    return " ".join(f"{key} {value:.3f}" for key, value in values.items())


def offsets_lines(root: Path, config: QuadrotorConfig | None = None) -> list[str]:
    """:func:`offsets` of every saved policy under ``root``, then its medians per arm."""
    config = config or config_of(root)
    out, by_arm = [], defaultdict(list)
    for name, agent in policies(root):
        row = offsets(_fly(agent, config).states)
        by_arm[name.split("__")[0]].append(row)
        out.append(f"{name} {_row(row)}")
    for arm, rows in by_arm.items():
        medians = {key: float(np.median([row[key] for row in rows])) for key in rows[0]}
        out.append(f"{arm} ({len(rows)} seeds, medians) {_row(medians)}")
    return out


class Noisy:
    """An agent that samples its actions even when asked for the deterministic ones."""

    def __init__(self, agent: PPOAgent) -> None:
        self.agent = agent

    def predict(self, obs: Any, deterministic: bool = True) -> tuple[np.ndarray, Any]:
        return self.agent.predict(obs, deterministic=False)


def noisy_lines(root: Path, count: int) -> list[str]:
    """Do the policies sink below their goals because exploration noise is missing?

    Thrust grows as the rotor speed squared, so a policy trained with Gaussian noise on its
    rotor commands gets E[ω²] > E[ω]² of thrust; flown deterministically it gets less and may
    sit lower. Each of the first ``count`` vanilla policies flies twice, with its mean action and
    with its own noise: the last-second :func:`offsets`, hold and success of both.
    """
    config, out = config_of(root), []
    for name, agent in list(policies(root, "vanilla"))[:count]:
        for kind, model in (("mean", agent), ("noisy", Noisy(agent))):
            episodes = _fly(model, config)
            metrics = episode_metrics(episodes)
            out.append(
                f"{name} {kind:5} {_row(offsets(episodes.states))} "
                f"hold {np.mean(metrics['hold']):.2f} success {np.mean(metrics['success']):.2f}"
            )
    return out


def _mean_or_nan(values: np.ndarray) -> float:
    return float(values.mean()) if values.size else float("nan")


def yaw_lines(roots: list[Path], arm: str = "vanilla") -> list[str]:
    """Hold against heading: per policy, its hold, the mean |yaw| over the last second of the
    episodes it held and of those it missed, and its median |r| after the first second (a
    policy that spins); then, pooled over every episode of every policy, hold in bands of
    that |yaw| (rad)."""
    out, yaws, holds = [], [], []
    for root in roots:
        config = config_of(root)
        for name, agent in policies(root, arm):
            episodes = _fly(agent, config)
            hold = episode_metrics(episodes)["hold"]
            yaw = np.abs(episodes.states[:, -LAST_SECOND:, YAW].mean(axis=1))
            ran = ~np.isnan(yaw)  # an episode that left the region has no last second
            held, missed = ran & (hold == 1), ran & (hold == 0)
            spin = np.nanmedian(np.abs(episodes.states[:, LAST_SECOND:, YAW_RATE]))
            out.append(
                f"{root.name}/{name} hold {hold.mean():.2f} |yaw| over the last second: "
                f"held {_mean_or_nan(yaw[held]):.3f}, missed {_mean_or_nan(yaw[missed]):.3f}; "
                f"median |r| {spin:.3f} rad/s"
            )
            yaws.append(yaw[ran])
            holds.append(hold[ran])
    yaw, hold = np.concatenate(yaws), np.concatenate(holds)
    for low, high in zip(BANDS[:-1], BANDS[1:], strict=True):
        band = (yaw >= low) & (yaw < high)
        out.append(
            f"|yaw| in [{low}, {high}): {band.sum()} episodes, hold {_mean_or_nan(hold[band]):.2f}"
        )
    return out


class YawHeld:
    """``agent`` with the yaw part of its commands set by a PD loop on yaw and yaw rate (the
    other three combinations of the four commands unchanged)."""

    def __init__(self, agent: PPOAgent, k_yaw: float, k_rate: float) -> None:
        self.agent, self.k_yaw, self.k_rate = agent, k_yaw, k_rate

    def predict(self, obs: np.ndarray, deterministic: bool = True) -> tuple[np.ndarray, Any]:
        actions, state = self.agent.predict(obs, deterministic=deterministic)
        own = actions @ TURN / 4.0
        wanted = -(self.k_yaw * obs[:, YAW] + self.k_rate * obs[:, YAW_RATE]) / 4.0
        return (actions + np.outer(wanted - own, TURN)).astype(np.float32), state


class _Scene(QuadrotorVectorEnv):
    """One quadrotor per entry of :data:`YAWS`, each reset at its goal, at rest with zero rates
    and its rotors at hover, turned about z by its yaw: the scene :func:`yaw_torque` asks about.

    The wrappers around it compute their values from the state its reset reports, so the
    policy reads the scene exactly as it would read that state in flight.
    """

    def reset(
        self,
        *,
        seed: int | Sequence[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        super().reset(seed=seed, options=options)
        batch = self._batch
        batch.state[:, :] = 0.0
        batch.state[STATE_POSITION.stop - 1, :] = 1.0  # z: 1 m up
        batch.goal[:, :] = batch.state[STATE_POSITION]
        batch.state[QUATERNION.start, :] = np.cos(YAWS / 2)  # w
        batch.state[QUATERNION.stop - 1, :] = np.sin(YAWS / 2)  # z: a turn about z alone
        batch.state[ROTOR_SPEED, :] = batch.params.hover_rotor_speed
        batch.euler = quaternion_to_euler(batch.state[QUATERNION])
        return batch.observations(), self._info()


def yaw_torque(agent: PPOAgent, config: QuadrotorConfig) -> np.ndarray:
    """The policy's yaw torque command at each of :data:`YAWS`, at its goal, at rest with zero
    rates: negative for a positive yaw if it holds its yaw, about the same at every yaw if not.

    The observation is the one the policy trained on: the scene under the wrappers of the
    config's ``[env]`` section (:meth:`EnvConfig.wrap`, as
    :func:`~stlreward.studies.quadrotor.evaluation.vector_env` builds it), just after a reset,
    so an error integral starts at 0.
    """
    scene = _Scene(
        len(YAWS),
        terminate_on_collision=config.env.terminate_on_collision,
        autoreset_mode=AutoresetMode.SAME_STEP,
    )
    envs = config.env.wrap(scene, config.learner.ppo.gamma)
    obs, _ = envs.reset(seed=0)
    actions, _ = agent.predict(obs, deterministic=True)
    return np.asarray(actions @ TURN)


def yaw_probe_lines(root: Path, seeds: list[int]) -> list[str]:
    """Per vanilla seed, :func:`yaw_torque` and the held-out hold as it is and under each of
    :data:`PD_GAINS`' yaw loops: does holding its yaw for a policy rescue a seed that misses?"""
    config, out = config_of(root), []
    for seed in seeds:
        agent = PPOAgent.load(root / f"vanilla__seed{seed}" / "policy.pt")
        torques = " ".join(
            f"{y:+.1f}:{t:+.2f}" for y, t in zip(YAWS, yaw_torque(agent, config), strict=True)
        )
        models: list[tuple[Any, str]] = [(agent, "as is")]
        models += [(YawHeld(agent, kp, kd), f"yaw PD {kp}/{kd}") for kp, kd in PD_GAINS]
        holds = [
            f"{name} {episode_metrics(_fly(m, config))['hold'].mean():.2f}" for m, name in models
        ]
        out.append(f"seed {seed}: yaw torque at yaw {torques}; hold {', '.join(holds)}")
    return out

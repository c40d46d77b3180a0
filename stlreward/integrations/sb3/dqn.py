"""Double DQN for Stable-Baselines3: the learner of the paper's cart-pole case study (Sec. V-A).

Stable-Baselines3's :class:`~stable_baselines3.DQN` bootstraps from the target network's maximum,
``max_a Q_target(s', a)``, and always uses the Huber loss. The paper trains with Double DQN
(van Hasselt, Guez and Silver, "Deep Reinforcement Learning with Double Q-learning", AAAI 2016):
the online network picks the next action and the target network values it. :class:`DoubleDQN`
is DQN with that target and a choice of regression loss; everything else (replay buffer,
n-step returns, timeout handling, exploration, target-network sync, saving) is SB3's own.
"""

from __future__ import annotations

import io
import os
import pathlib
from collections.abc import Callable
from typing import Any, Literal

import numpy as np
import torch as th
from stable_baselines3 import DQN
from stable_baselines3.common.type_aliases import ReplayBufferSamples
from torch.nn import functional as F

from stlreward.errors import ShapingError

__all__ = ["DoubleDQN", "LossName"]

LossName = Literal["huber", "mse"]
"""Names accepted by ``DoubleDQN(loss=...)``."""

_LOSSES: dict[str, Callable[[th.Tensor, th.Tensor], th.Tensor]] = {
    "huber": F.smooth_l1_loss,  # SB3's DQN loss (delta = 1)
    "mse": F.mse_loss,
}


class DoubleDQN(DQN):
    """Double DQN: SB3's DQN with the Double-DQN target and a selectable loss.

    The TD target of a sampled transition ``(s, a, r, s', done)`` is::

        a*     = argmax_a Q_online(s', a)          (double_q=True)
        target = r + discount * (1 - done) * Q_target(s', a*)

    where ``discount`` is ``gamma``, or the buffer's per-sample ``discounts`` when it returns them
    (SB3's n-step replay). ``done`` is the buffer's flag, which already excludes time-limit
    truncations when ``handle_timeout_termination`` is on (SB3's default), so a truncated episode
    still bootstraps. With ``double_q=False`` the target is SB3's ``max_a Q_target(s', a)``, so
    one class serves both arms of a comparison.

    Only :meth:`train` is overridden, and it mirrors ``DQN.train`` of SB3 2.x line for line except
    for the target (:meth:`_td_target`) and the loss (:attr:`_loss_fn`).

    Note:
        The default loss is ``"mse"``, not SB3's Huber. Under the paper's Table I settings
        (gamma 0.95, learning rate 1e-3, replay memory 2000) on CartPole-v1 with the vanilla
        reward (+1 a step, -10 on failure) and the target network synced every 15 env steps,
        Huber-loss runs diverged on 5 of 5 seeds (|Q| about 2e7, a constant-action policy),
        while squared-error runs kept |Q| below 45 (the true values lie in [-10, 20]) and
        learned to balance for 120-290 steps; see ``docs/results/table1-reading.md``.
        Squared error is also what keras-rl's Double DQN uses by default (``delta_clip=inf``).
        Pass ``loss="huber"`` for SB3's behaviour.

    Args:
        policy: The policy model, as for :class:`~stable_baselines3.DQN` (``"MlpPolicy"``, ...).
        env: The environment, or its registered id.
        loss: The regression loss between Q(s, a) and the TD target: ``"mse"`` (squared error)
            or ``"huber"`` (``smooth_l1_loss`` with delta 1, as SB3's DQN).
        double_q: Use the Double-DQN target (online argmax, target value). ``False`` gives SB3's
            plain ``max`` over the target network.
        **kwargs: Every other :class:`~stable_baselines3.DQN` argument (``gamma``,
            ``learning_rate``, ``buffer_size``, ``target_update_interval``, ``n_steps``, ...),
            passed on unchanged.

    Raises:
        ShapingError: If ``loss`` is not one of ``"huber"``, ``"mse"``.

    Example:
        >>> from stlreward.integrations.sb3.dqn import DoubleDQN
        >>> model = DoubleDQN("MlpPolicy", "CartPole-v1", loss="mse", gamma=0.95,
        ...                   learning_rate=1e-3, buffer_size=2000, target_update_interval=15,
        ...                   learning_starts=50, policy_kwargs={"net_arch": [16]}, seed=0)
        >>> model = model.learn(total_timesteps=100)
        >>> model.loss, model.double_q
        ('mse', True)

    See Also:
        ``stable_baselines3.DQN``, whose ``train`` this mirrors.

    Change logs:
        v0.1.0 - Initially added.
    """

    def __init__(
        self,
        policy: Any,
        env: Any,
        *,
        loss: LossName = "mse",
        double_q: bool = True,
        **kwargs: Any,
    ) -> None:
        if loss not in _LOSSES:
            raise ShapingError(
                f"loss must be one of {', '.join(map(repr, _LOSSES))}; received {loss!r}"
            )
        # Set before DQN.__init__, which may call _setup_model; both are plain attributes so
        # that save()/load() keep them (load() restores __dict__ after a bare construction).
        self.loss: LossName = loss
        self.double_q = double_q
        super().__init__(policy, env, **kwargs)

    @property
    def _loss_fn(self) -> Callable[[th.Tensor, th.Tensor], th.Tensor]:
        """The loss function named by :attr:`loss`, called as ``fn(current_q, target_q)``."""
        return _LOSSES[self.loss]

    def _td_target(self, replay_data: ReplayBufferSamples) -> th.Tensor:
        """Compute the TD target of a replay batch, without gradient.

        Args:
            replay_data: A batch from the replay buffer; ``rewards`` and ``dones`` have shape
                ``(batch, 1)``, ``discounts`` (if not None) ``(batch, 1)``.

        Returns:
            The targets, shape ``(batch, 1)``: ``r + discount * (1 - done) * Q_target(s', a*)``
            with ``a*`` the online network's greedy action (``double_q``) or the target
            network's (plain DQN).
        """
        # For n-step replay, the discount is gamma**n_steps (when no early termination)
        discounts = replay_data.discounts if replay_data.discounts is not None else self.gamma
        with th.no_grad():
            next_q_target = self.q_net_target(replay_data.next_observations)  # [batch, n_actions]
            if self.double_q:
                # The online network selects, the target network evaluates (van Hasselt 2016)
                next_actions = self.q_net(replay_data.next_observations).argmax(dim=1, keepdim=True)
                next_q_values = th.gather(next_q_target, dim=1, index=next_actions)
            else:
                next_q_values, _ = next_q_target.max(dim=1)
            # Avoid potential broadcast issue: shape [batch, 1]
            next_q_values = next_q_values.reshape(-1, 1)
            target: th.Tensor = (
                replay_data.rewards + (1 - replay_data.dones) * discounts * next_q_values
            )
        return target

    def save_replay_buffer(self, path: str | pathlib.Path | io.BufferedIOBase) -> None:
        """Save the replay buffer as a pickle file, atomically: a failed save leaves any earlier
        file as it was (SB3 writes in place, so a failure would leave a truncated file).

        Args:
            path: the file (``.pkl`` is appended if it has no suffix, as SB3 does), or an open
                binary file.
        """
        if isinstance(path, io.BufferedIOBase):
            super().save_replay_buffer(path)
            return
        target = pathlib.Path(path)
        if not target.suffix:
            target = target.with_suffix(".pkl")
        target.parent.mkdir(parents=True, exist_ok=True)
        partial = target.with_name(f".{target.name}.partial")
        try:
            with open(partial, "wb") as file:
                super().save_replay_buffer(file)
            os.replace(partial, target)
        finally:
            partial.unlink(missing_ok=True)

    def train(self, gradient_steps: int, batch_size: int = 100) -> None:
        """Do ``gradient_steps`` updates of the online network on replay batches.

        Args:
            gradient_steps: Number of gradient steps.
            batch_size: Transitions per batch.
        """
        if not getattr(self.replay_buffer, "ready", True):
            # An STLReplayBuffer with no complete partial signal yet (e.g. the new, empty
            # buffer of a model reloaded with load()): wait, as learning_starts would.
            return
        # Switch to train mode (this affects batch norm / dropout)
        self.policy.set_training_mode(True)
        # Update learning rate according to schedule
        self._update_learning_rate(self.policy.optimizer)

        loss_fn = self._loss_fn
        losses = []
        for _ in range(gradient_steps):
            # Sample replay buffer
            replay_data = self.replay_buffer.sample(batch_size, env=self._vec_normalize_env)  # type: ignore[union-attr]
            target_q_values = self._td_target(replay_data)

            # Get current Q-values estimates, for the actions from the replay buffer
            current_q_values = self.q_net(replay_data.observations)
            current_q_values = th.gather(current_q_values, dim=1, index=replay_data.actions.long())

            loss = loss_fn(current_q_values, target_q_values)
            losses.append(loss.item())

            # Optimize the policy
            self.policy.optimizer.zero_grad()
            loss.backward()  # type: ignore[no-untyped-call]
            # Clip gradient norm
            th.nn.utils.clip_grad_norm_(self.policy.parameters(), self.max_grad_norm)
            self.policy.optimizer.step()

        # Increase update counter
        self._n_updates += gradient_steps

        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        self.logger.record("train/loss", np.mean(losses))

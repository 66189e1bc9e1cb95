"""SAC-Reg: SB3's SAC with the cost-aware action regulator (thesis Sec. 6.4, Algorithm 1)."""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
import torch as th
from stable_baselines3 import SAC
from stable_baselines3.common.policies import BasePolicy

from chapters.ch6_regulator.policies import RegSACPolicy
from chapters.ch6_regulator.regulated import RegulatedAlgorithm
from chapters.ch6_regulator.updates import sac_reg_step
from chapters.common.cost_buffer import CostReplayBufferSamples


class SACReg(RegulatedAlgorithm, SAC):
    """SAC whose executed action is rho(s, a, c_hat) * a, with twin cost critics and a regulator.

    Regulator settings are documented on `RegulatedAlgorithm.__init__`; all other keyword arguments
    are SB3 SAC's.
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {"MlpPolicy": RegSACPolicy}
    #: The attached device path (`fast_path.FastSACRegTrainer`, by `enable_fast_path`): training,
    #: storing, acting and logging go through it; None (default) runs the eager SB3 path. Never saved.
    fast_path: Any = None

    def train(self, gradient_steps: int, batch_size: int = 64) -> None:
        """One call = `gradient_steps` iterations of Algorithm 1, lines 8-12."""
        if self.fast_path is not None:
            return self.fast_path.train(gradient_steps, batch_size)
        self.policy.set_training_mode(True)
        optimizers = [self.actor.optimizer, self.critic.optimizer]
        if self.ent_coef_optimizer is not None:
            optimizers.append(self.ent_coef_optimizer)
        self._update_learning_rate(optimizers)

        for gradient_step in range(gradient_steps):
            self._gradient_step(self.replay_buffer.sample(batch_size, env=self._vec_normalize_env))
            if gradient_step % self.target_update_interval == 0:
                self._update_targets(
                    [
                        (self.critic.parameters(), self.critic_target.parameters()),
                        (self.policy.cost_critic.parameters(), self.policy.cost_critic_target.parameters()),
                    ],
                    [(self.batch_norm_stats, self.batch_norm_stats_target)],
                )
        self._n_updates += gradient_steps
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")

    def _gradient_step(self, batch: CostReplayBufferSamples) -> None:
        """Temperature, then the four updates of Algorithm 1 in the configured order (`sac_reg_step`)."""
        if self.use_sde:
            self.actor.reset_noise()
        self._record(sac_reg_step(self, batch, self._minimiser(), self._sample))

    # -- the fast path, where attached (composition: each hook hands over to it) ----------------
    def _sample_action(
        self, learning_starts: int, action_noise: Any = None, n_envs: int = 1
    ) -> tuple[np.ndarray, np.ndarray]:
        if self.fast_path is not None and action_noise is None:  # noise is added in numpy: eager
            return self.fast_path.sample_action(learning_starts, n_envs)
        return super()._sample_action(learning_starts, action_noise, n_envs)

    def _store_transition(self, replay_buffer: Any, *args: Any) -> None:
        super()._store_transition(replay_buffer, *args)
        if self.fast_path is not None:
            self.fast_path.buffer.store_last(replay_buffer)

    def log_quantities(self) -> dict[str, float]:
        if self.fast_path is not None:
            self.fast_path.flush_stats()
        return super().log_quantities()

    def get_parameters(self) -> dict[str, dict]:
        if self.fast_path is not None:  # its Adam state into the torch optimisers that are saved
            self.fast_path.store_to_model()
        return super().get_parameters()

    def set_parameters(self, *args: Any, **kwargs: Any) -> None:
        super().set_parameters(*args, **kwargs)
        if self.fast_path is not None:
            self.fast_path.load_from_model()

    def load_replay_buffer(self, *args: Any, **kwargs: Any) -> None:
        super().load_replay_buffer(*args, **kwargs)
        if self.fast_path is not None:
            self.fast_path.buffer.load_sb3(self.replay_buffer)

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "fast_path"]

    def training_report(self) -> dict[str, Any]:
        """What trained in this process (`chapters.common.training` records it per segment)."""
        if self.fast_path is not None:
            return self.fast_path.report()
        return {"fast_path": "off (eager SB3 path)"}

    def _sample(self, obs: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        """(a, log pi(a|s)) from SB3's actor, log-probs as a column."""
        actions, log_prob = self.actor.action_log_prob(obs)
        return actions, log_prob.reshape(-1, 1)


__all__ = ["SACReg"]

"""SAC-Reg: SB3's SAC with the cost-aware action regulator (thesis Sec. 6.4, Algorithm 1)."""

from __future__ import annotations

from typing import ClassVar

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

    def train(self, gradient_steps: int, batch_size: int = 64) -> None:
        """One call = `gradient_steps` iterations of Algorithm 1, lines 8-12."""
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

    def _sample(self, obs: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        """(a, log pi(a|s)) from SB3's actor, log-probs as a column."""
        actions, log_prob = self.actor.action_log_prob(obs)
        return actions, log_prob.reshape(-1, 1)


__all__ = ["SACReg"]

"""TD3-Reg: SB3's TD3 with the cost-aware action regulator (thesis Sec. 6.4; no published constants).

Choices (the thesis and code are silent): the regulator and cost critics update every gradient
step; the cost-critic target is Polyak-averaged together with TD3's delayed target updates; the
target next action is the smoothed target-policy action, regulated by the online regulator.
"""

from __future__ import annotations

from typing import ClassVar

from stable_baselines3 import TD3
from stable_baselines3.common.policies import BasePolicy

from chapters.ch6_regulator.policies import RegTD3Policy
from chapters.ch6_regulator.regulated import RegulatedAlgorithm
from chapters.ch6_regulator.updates import td3_reg_step
from chapters.common.cost_buffer import CostReplayBufferSamples


class TD3Reg(RegulatedAlgorithm, TD3):
    """TD3 whose executed action is rho(s, a + noise, c_hat) * (a + noise). Same regulator settings
    as `SACReg`; all other keyword arguments are SB3 TD3's."""

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {"MlpPolicy": RegTD3Policy}

    def train(self, gradient_steps: int, batch_size: int = 100) -> None:
        self.policy.set_training_mode(True)
        self._update_learning_rate([self.actor.optimizer, self.critic.optimizer])
        for _ in range(gradient_steps):
            self._n_updates += 1
            delayed = self._n_updates % self.policy_delay == 0
            self._gradient_step(self.replay_buffer.sample(batch_size, env=self._vec_normalize_env), delayed)
            if delayed:
                cost = self.policy.cost_critic
                self._update_targets(
                    [
                        (self.critic.parameters(), self.critic_target.parameters()),
                        (self.actor.parameters(), self.actor_target.parameters()),
                        (cost.parameters(), self.policy.cost_critic_target.parameters()),
                    ],
                    [
                        (self.critic_batch_norm_stats, self.critic_batch_norm_stats_target),
                        (self.actor_batch_norm_stats, self.actor_batch_norm_stats_target),
                    ],
                )
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")

    def _gradient_step(self, batch: CostReplayBufferSamples, delayed: bool) -> None:
        """The updates of Algorithm 1 in the configured order; the actor only on TD3's delayed steps."""
        self._record(td3_reg_step(self, batch, delayed, self._minimiser()))


__all__ = ["TD3Reg"]

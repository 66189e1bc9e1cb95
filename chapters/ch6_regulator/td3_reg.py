"""TD3-Reg: SB3's TD3 with the cost-aware action regulator (thesis Sec. 6.4; no published constants).

Choices (the thesis and code are silent): the regulator and cost critics update every gradient
step; the cost-critic target is Polyak-averaged together with TD3's delayed target updates; the
target next action is the smoothed target-policy action, regulated by the online regulator.
"""

from __future__ import annotations

from typing import ClassVar

import torch as th
import torch.nn.functional as F
from stable_baselines3 import TD3
from stable_baselines3.common.policies import BasePolicy

from chapters.ch6_regulator.policies import RegTD3Policy
from chapters.ch6_regulator.regulated import RegulatedAlgorithm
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
        with th.no_grad():
            noise = batch.actions.clone().normal_(0, self.target_policy_noise)
            noise = noise.clamp(-self.target_noise_clip, self.target_noise_clip)
            a_next = (self.actor_target(batch.next_observations) + noise).clamp(-1, 1)
            next_scaled = a_next * self.policy.scale(batch.next_observations, a_next)
            actions_pi = self.actor(batch.observations)
        steps = {
            "critic": lambda: self._update_reward_critic(batch, next_scaled),
            "cost": lambda: self._update_cost_critic(batch, next_scaled),
            "regulator": lambda: self._update_regulator(batch.observations, actions_pi),
        }
        if delayed:
            steps["actor"] = lambda: self._update_actor(batch.observations)
        self._run_updates(steps)

    def _update_reward_critic(self, batch: CostReplayBufferSamples, next_scaled: th.Tensor) -> None:
        """Eq. (6.5) with TD3's clipped double-Q target on the regulated, smoothed next action."""
        with th.no_grad():
            next_q = th.cat(self.critic_target(batch.next_observations, next_scaled), dim=1)
            target = (
                self.reward_scale * batch.rewards
                + (1 - batch.dones) * self.gamma * next_q.min(dim=1, keepdim=True)[0]
            )
        current = self.critic(batch.observations, batch.actions)
        loss = sum(F.mse_loss(q, target) for q in current)
        self.critic.optimizer.zero_grad()
        loss.backward()
        self.critic.optimizer.step()
        self._stats.add("critic_loss", loss.item())

    def _update_actor(self, obs: th.Tensor) -> None:
        """Eq. (6.6): maximise Q1 of the regulated action; rho is detached (and the critic's weights
        frozen with exact_speedups)."""
        actions = self.actor(obs)
        with th.no_grad():
            rho = self.policy.scale(obs, actions.detach())
        with self._frozen(self.critic, keep=self.actor.parameters()):
            loss = -self.critic.q1_forward(obs, actions * rho).mean()
            self.actor.optimizer.zero_grad()
            loss.backward()
        self.actor.optimizer.step()
        self._stats.add("actor_loss", loss.item())

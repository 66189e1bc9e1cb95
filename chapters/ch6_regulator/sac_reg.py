"""SAC-Reg: SB3's SAC with the cost-aware action regulator (thesis Sec. 6.4, Algorithm 1)."""

from __future__ import annotations

from typing import ClassVar

import torch as th
import torch.nn.functional as F
from stable_baselines3 import SAC
from stable_baselines3.common.policies import BasePolicy

from chapters.ch6_regulator.policies import RegSACPolicy
from chapters.ch6_regulator.regulated import RegulatedAlgorithm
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
        """Temperature, then the four updates of Algorithm 1 in the configured order."""
        if self.use_sde:
            self.actor.reset_noise()
        actions_pi, log_prob = self.actor.action_log_prob(batch.observations)
        log_prob = log_prob.reshape(-1, 1)
        ent_coef = self._update_entropy(log_prob)
        cache: dict[str, th.Tensor] = {}

        def next_step() -> tuple[th.Tensor, th.Tensor]:
            # a' ~ pi(s') and the regulated rho' * a' (rho' detached), computed once, when first needed
            if not cache:
                with th.no_grad():
                    a_next, logp_next = self.actor.action_log_prob(batch.next_observations)
                    cache["scaled"] = a_next * self.policy.scale(batch.next_observations, a_next)
                    cache["logp"] = logp_next.reshape(-1, 1)
            return cache["scaled"], cache["logp"]

        self._run_updates(
            {
                "critic": lambda: self._update_reward_critic(batch, *next_step(), ent_coef),
                "actor": lambda: self._update_actor(batch.observations, actions_pi, log_prob, ent_coef),
                "cost": lambda: self._update_cost_critic(batch, next_step()[0]),
                "regulator": lambda: self._update_regulator(batch.observations, actions_pi),
            }
        )

    def _update_entropy(self, log_prob: th.Tensor) -> th.Tensor:
        """SAC's temperature step (unchanged); returns the coefficient to use in this gradient step."""
        if self.ent_coef_optimizer is None or self.log_ent_coef is None:
            coef = self.ent_coef_tensor
        else:
            coef = th.exp(self.log_ent_coef.detach())
            loss = -(self.log_ent_coef * (log_prob + self.target_entropy).detach()).mean()
            self.ent_coef_optimizer.zero_grad()
            loss.backward()
            self.ent_coef_optimizer.step()
        self._stats.add("ent_coef", coef.item())
        return coef

    def _update_reward_critic(
        self,
        batch: CostReplayBufferSamples,
        next_scaled: th.Tensor,
        next_logp: th.Tensor,
        ent_coef: th.Tensor,
    ) -> None:
        """Eq. (6.5): bootstrap on the regulated next action; the entropy term uses the raw a'."""
        with th.no_grad():
            next_q = th.cat(self.critic_target(batch.next_observations, next_scaled), dim=1)
            next_q = next_q.min(dim=1, keepdim=True)[0] - ent_coef * next_logp
            target = self.reward_scale * batch.rewards + (1 - batch.dones) * self.gamma * next_q
        current = self.critic(batch.observations, batch.actions)
        loss = 0.5 * sum(F.mse_loss(q, target) for q in current)
        self.critic.optimizer.zero_grad()
        loss.backward()
        self.critic.optimizer.step()
        self._stats.add("critic_loss", loss.item())

    def _update_actor(
        self, obs: th.Tensor, actions_pi: th.Tensor, log_prob: th.Tensor, ent_coef: th.Tensor
    ) -> None:
        """Eq. (6.6) with SAC's entropy term: gradients reach pi through rho * a, never through rho
        (nor into the critic's weights: frozen with exact_speedups)."""
        with th.no_grad():
            rho = self.policy.scale(obs, actions_pi.detach())
        with self._frozen(self.critic, keep=self.actor.parameters()):
            q_pi = th.cat(self.critic(obs, actions_pi * rho), dim=1).min(dim=1, keepdim=True)[0]
            loss = (ent_coef * log_prob - q_pi).mean()
            self.actor.optimizer.zero_grad()
            loss.backward()
        self.actor.optimizer.step()
        self._stats.add("actor_loss", loss.item())


__all__ = ["SACReg"]

"""SAC-Lag and SAC-PID: off-policy Lagrangian SAC with one cost critic (OmniSafe's formulation).

Actor loss (alpha * log pi - min Q_r + lambda * Q_c(s, a~pi)) / (1 + lambda); cost critic target
c + gamma_c (1 - done) Q_c,target(s', pi_det(s')); lambda from the mean cost of the last
`cost_window` training episodes at every env step after `multiplier_start` steps, by gradient ascent
('lag') or the PID Lagrangian ('pid'). Baselines of thesis chapters 5 and 6; defaults in baselines.md.

Settings follow OmniSafe 0.5.0's SACLag.yaml / SACPID.yaml (read from the installed package, 2026-12-18):
alpha 0.2 fixed (`auto_alpha: False`), policy_delay 2, grad clip 40, lambda_lr 1e-5, lambda_init 0.001,
PID 1e-6 / 1e-7 / 1e-7. The temperature is SB3's `ent_coef`: chapter 6 keeps OmniSafe's 0.2, chapter 5
learns it (`auto`) like the SAC agents it is compared with.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
import torch as th
import torch.nn.functional as F
from stable_baselines3 import SAC
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.sac.policies import SACPolicy

from chapters.common.cost_buffer import CostReplayBuffer, CostReplayBufferSamples
from chapters.common.cost_critic import CostCriticPolicyMixin
from chapters.common.cost_normalizer import RunningCostNormalizer
from chapters.common.episode_costs import EpisodeCostTracker
from chapters.common.exact_speedups import ExactSpeedupsMixin
from chapters.common.lagrangian import GradientLagrangian, PIDLagrangian
from chapters.common.loss_stats import LossStats
from chapters.common.minimisers import OptimizerMinimiser
from chapters.common.off_policy_updates import sac_critic_update, sac_temperature_update

MULTIPLIERS = ("lag", "pid")


class CostSACPolicy(CostCriticPolicyMixin, SACPolicy):
    """SAC policy with one ReLU cost critic by default (OmniSafe's off-policy Lagrangian SAC)."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("n_cost_critics", 1)
        kwargs.setdefault("cost_activation", "relu")
        super().__init__(*args, **kwargs)


class SACLagrangian(ExactSpeedupsMixin, SAC):
    """SAC with a Lagrangian cost penalty. `multiplier='lag'` is SAC-Lag, `'pid'` is SAC-PID.

    cost_limit: d per episode (OmniSafe 25); multiplier_kwargs: passed to `GradientLagrangian`
    (lr, lambda_init, upper) or `PIDLagrangian` (kp, ki, kd, ...); cost_gamma: Q_c's discount;
    policy_delay: actor and target updates every n-th gradient step (OmniSafe 2); max_grad_norm: clip
    of the critics' gradients (OmniSafe 40); exact_speedups: the exact CPU savings of
    `chapters.common.exact_speedups` (default True; False runs the plain code); fast_tanh: tanh cost
    critic computed as 2 sigmoid(2x) - 1 (default False); cost_normalize: the cost critic learns running-
    standardised costs, clipped to [-5, 5] (OmniSafe 0.5.0's `cost_normalize: True`,
    `chapters.common.cost_normalizer`; default False: raw costs); the multiplier always sees raw episode
    costs; critic_lr: the reward critics' learning rate (None: SB3's one `learning_rate`; OmniSafe SACPID:
    actor 1e-4, critics 3e-4). The cost critic learns at the critics' rate (OmniSafe: one critic lr),
    unless `policy_kwargs['cost_lr']` says otherwise. Other keyword arguments are SB3 SAC's.
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {"MlpPolicy": CostSACPolicy}

    def __init__(
        self,
        policy: Any,
        env: Any,
        multiplier: str = "lag",
        cost_limit: float = 25.0,
        multiplier_kwargs: dict[str, Any] | None = None,
        cost_gamma: float = 0.99,
        cost_window: int = 10,
        multiplier_start: int = 0,
        policy_delay: int = 1,
        max_grad_norm: float | None = 40.0,
        exact_speedups: bool = True,
        fast_tanh: bool = False,
        cost_normalize: bool = False,
        critic_lr: float | None = None,
        **kwargs: Any,
    ) -> None:
        if multiplier not in MULTIPLIERS:
            raise ValueError(f"unknown multiplier '{multiplier}' (valid: {', '.join(MULTIPLIERS)})")
        mk = dict(multiplier_kwargs or {})
        self.lagrangian = (
            GradientLagrangian(cost_limit, **mk) if multiplier == "lag" else PIDLagrangian(cost_limit, **mk)
        )
        self.multiplier, self.cost_limit, self.cost_gamma = multiplier, cost_limit, cost_gamma
        self.multiplier_start, self.policy_delay, self.max_grad_norm = (
            multiplier_start,
            policy_delay,
            max_grad_norm,
        )
        self.episode_costs = EpisodeCostTracker(cost_window)
        self.cost_normalize = bool(cost_normalize)
        self.cost_normalizer = RunningCostNormalizer() if self.cost_normalize else None
        self._stats = LossStats()
        kwargs.setdefault("replay_buffer_class", CostReplayBuffer)
        if critic_lr is not None and (callable(critic_lr) or critic_lr <= 0):
            raise ValueError(f"critic_lr must be a positive float or None, got {critic_lr!r}")
        self.critic_lr = critic_lr
        lr = kwargs.get("learning_rate", 3e-4)
        critics_lr = critic_lr if critic_lr is not None else (lr(1.0) if callable(lr) else lr)
        policy_kwargs = {"fast_tanh": bool(fast_tanh), "cost_lr": float(critics_lr)}
        kwargs["policy_kwargs"] = {**policy_kwargs, **(kwargs.get("policy_kwargs") or {})}
        super().__init__(policy, env, exact_speedups=exact_speedups, **kwargs)
        self._set_critic_lr()

    def _set_critic_lr(self) -> None:
        """The reward critics' own constant learning rate, where `critic_lr` is set."""
        if self.critic_lr is not None:
            for group in self.critic.optimizer.param_groups:
                group["lr"] = self.critic_lr

    # -- the multiplier follows the training episodes' cost -----------------------------------------
    def _store_transition(
        self,
        replay_buffer: Any,
        buffer_action: np.ndarray,
        new_obs: Any,
        reward: np.ndarray,
        dones: np.ndarray,
        infos: list[dict[str, Any]],
    ) -> None:
        """Track training-episode costs and step the multiplier (every env step), then store (the costs
        normalised for the cost critic where `cost_normalize` is on)."""
        self.episode_costs.update(infos, dones)
        if self.episode_costs and self.num_timesteps >= self.multiplier_start:
            self.lagrangian.update(self.episode_costs.mean)
        if self.cost_normalizer is not None:
            raw = np.array([float(info.get("cost", 0.0)) for info in infos])
            normed = self.cost_normalizer.normalize(raw)
            infos = [{**info, "cost": float(c)} for info, c in zip(infos, normed, strict=True)]
        super()._store_transition(replay_buffer, buffer_action, new_obs, reward, dones, infos)

    # -- learning -------------------------------------------------------------------------------
    def train(self, gradient_steps: int, batch_size: int = 64) -> None:
        self.policy.set_training_mode(True)
        optimizers = [self.actor.optimizer]
        if self.critic_lr is None:  # else the critics keep their own constant rate
            optimizers.append(self.critic.optimizer)
        if self.ent_coef_optimizer is not None:
            optimizers.append(self.ent_coef_optimizer)
        self._update_learning_rate(optimizers)
        for _ in range(gradient_steps):
            self._n_updates += 1
            self._gradient_step(self.replay_buffer.sample(batch_size, env=self._vec_normalize_env))
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")

    def _minimiser(self) -> OptimizerMinimiser:
        """The optimisers by the names of `off_policy_updates`; the critics' gradients clipped."""
        optimizers = {
            "actor": self.actor.optimizer,
            "critic": self.critic.optimizer,
            "cost": self.policy.cost_critic.optimizer,
        }
        if self.ent_coef_optimizer is not None:
            optimizers["ent"] = self.ent_coef_optimizer
        clip = (
            {} if self.max_grad_norm is None else {"critic": self.max_grad_norm, "cost": self.max_grad_norm}
        )
        return OptimizerMinimiser(optimizers, self.exact_speedups, clip)

    def _gradient_step(self, batch: CostReplayBufferSamples) -> None:
        """SAC's temperature and critic updates (OmniSafe's critic loss: the sum of the twins' MSEs,
        clipped), the cost critics on the deterministic next action, and every `policy_delay` steps
        the Lagrangian actor loss (r-Q - lambda Q_c scaled by 1 / (1 + lambda)) and the targets."""
        opt, out = self._minimiser(), {}
        actions_pi, log_prob = self.actor.action_log_prob(batch.observations)
        log_prob = log_prob.reshape(-1, 1)
        ent_coef = sac_temperature_update(self, log_prob, opt, out)
        with th.no_grad():
            next_a, next_logp = self.actor.action_log_prob(batch.next_observations)
        sac_critic_update(
            self, batch, next_a, next_logp.reshape(-1, 1), ent_coef, opt, out, discount=self.gamma,
            loss_weight=1.0,
        )  # fmt: skip
        cost_critic = self.policy.cost_critic
        with th.no_grad():
            next_det = self.actor(batch.next_observations, deterministic=True)
            next_c = self.policy.cost_estimate(batch.next_observations, next_det, "max", critic="target")
            target_c = batch.costs + (1 - batch.dones) * self.cost_gamma * next_c
        cost_loss = sum(F.mse_loss(q, target_c) for q in cost_critic(batch.observations, batch.actions))
        opt.minimise("cost", cost_loss)
        self._stats.add("critic_loss", out["critic_loss"].item())
        self._stats.add("cost_critic_loss", cost_loss.item())
        if self._n_updates % self.policy_delay == 0:
            lam = self.lagrangian.value
            with opt.frozen(self.critic, cost_critic, keep=self.actor.parameters()):
                q_pi = th.cat(self.critic(batch.observations, actions_pi), dim=1).min(1, keepdim=True)[0]
                qc_pi = self.policy.cost_estimate(batch.observations, actions_pi, "max")
                loss = ((ent_coef * log_prob - q_pi + lam * qc_pi) / (1 + lam)).mean()
                opt.minimise("actor", loss)
            self._stats.add("actor_loss", loss.item())
            self._update_targets(
                [
                    (self.critic.parameters(), self.critic_target.parameters()),
                    (cost_critic.parameters(), self.policy.cost_critic_target.parameters()),
                ],
                [(self.batch_norm_stats, self.batch_norm_stats_target)],
            )

    # -- logging and saving -----------------------------------------------------------------------
    def log_quantities(self) -> dict[str, float]:
        """Columns for the training CSV: lambda, the window's mean episode cost, and mean losses."""
        out = {
            "lagrange_multiplier": self.lagrangian.value,
            "window_episode_cost": self.episode_costs.mean,
        }
        return {**out, **self._stats.means(("critic_loss", "cost_critic_loss", "actor_loss"))}

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "_stats"]

    def _get_torch_save_params(self) -> tuple[list[str], list[str]]:
        state_dicts, variables = super()._get_torch_save_params()
        return [*state_dicts, "policy.cost_critic.optimizer"], variables

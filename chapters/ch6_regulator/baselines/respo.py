"""RESPO (Ganai et al., NeurIPS 2023): reachability-estimation-based safe policy optimisation.

Heads V, V_c and a sigmoid reachability head V_p. V_p regresses the backward max recursion
P_t = max(1[c_t > 0], gamma_p * P_{t+1}); with p_s = 1 - V_p(s) (the estimated chance of staying safe)
and lambda = softplus(theta), the policy minimises
    -[mean(min(rho A, clip(rho) A) p_s) - mean(rho A_c (lambda p_s + 1 - p_s))] / (1 + lambda),
and theta ascends (EpCost - d) * mean(p_s) with cost limit d = 0. Defaults: the authors' code
(baselines.md). As there, with `separate_optimizers=True` and `critic_iters=80` V, V_c and V_p train with
their own optimisers (critic_lr for V and V_c, reach_lr for V_p) for 80 passes after the policy's, whatever
its KL early stop did; lambda_lr_decay='linear' decays theta's lr to 0 as every other lr there.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch as th
import torch.nn.functional as F

from chapters.ch6_regulator.baselines.cost_ppo import LR_DECAYS, CostPPO
from chapters.ch6_regulator.baselines.cost_rollout_buffer import CostRolloutSamples
from chapters.common.config import check_choice


def reachability_targets(
    costs: np.ndarray,
    episode_starts: np.ndarray,
    last_bootstrap: np.ndarray,
    last_dones: np.ndarray,
    gamma: float = 0.99,
) -> np.ndarray:
    """Backward max recursion P_t = max(1[c_t > 0], gamma * P_{t+1}) over (n_steps, n_envs) arrays.

    P_{t+1} is 0 across an episode boundary; after the rollout it is `last_bootstrap` (RESPO:
    1[V_c(s_last) > 0]) unless the last step ended its episode.
    """
    n = costs.shape[0]
    out = np.zeros_like(costs, dtype=np.float32)
    nxt = last_bootstrap.astype(np.float32) * (1.0 - last_dones.astype(np.float32))
    for t in reversed(range(n)):
        if t < n - 1:
            nxt = out[t + 1] * (1.0 - episode_starts[t + 1])
        out[t] = np.maximum((costs[t] > 0).astype(np.float32), gamma * nxt)
    return out


class RESPO(CostPPO):
    """RESPO. reach_gamma: discount of the reachability recursion (0.99); lambda_lr, theta_init: the
    multiplier's Adam step and start (5e-5, 0.25); lambda_lr_decay: 'constant' | 'linear' (authors);
    reach_lr: V_p's lr (authors 1e-4; None: critic_lr; separate_optimizers only); cost_limit: d (0 in
    RESPO); other kwargs are `CostPPO`'s (the reference options) and SB3 PPO's."""

    LOSS_KEYS = ("policy_loss", "value_loss", "cost_value_loss", "reach_loss")

    def __init__(
        self,
        policy: Any,
        env: Any,
        reach_gamma: float = 0.99,
        lambda_lr: float = 5e-5,
        theta_init: float = 0.25,
        cost_limit: float = 0.0,
        lambda_lr_decay: str = "constant",
        reach_lr: float | None = None,
        **kwargs: Any,
    ) -> None:
        check_choice(lambda_lr_decay, LR_DECAYS, "lambda_lr_decay")
        if reach_lr is not None and not kwargs.get("separate_optimizers", False):
            raise ValueError("reach_lr needs separate_optimizers=True (valid with False: None)")
        self.reach_gamma, self.cost_limit = reach_gamma, cost_limit
        self.lambda_lr, self.lambda_lr_decay, self.reach_lr = lambda_lr, lambda_lr_decay, reach_lr
        self.theta = th.nn.Parameter(th.tensor(float(theta_init)))
        self.theta_optimizer = th.optim.Adam([self.theta], lr=lambda_lr)
        kwargs["policy_kwargs"] = {**(kwargs.get("policy_kwargs") or {}), "reachability": True}
        super().__init__(policy, env, **kwargs)

    @property
    def lam(self) -> float:
        return float(F.softplus(self.theta.detach()))

    def _before_update(self) -> None:
        """Reachability targets for V_p, then one Adam step of theta on -theta (EpCost - d) mean(p_s)."""
        buf = self.rollout_buffer
        with th.no_grad():
            last_vc = (
                self.policy.predict_cost_values(self.policy.obs_to_tensor(self._last_obs)[0]).cpu().numpy()
            )
            flat = th.as_tensor(buf.observations.reshape(-1, *buf.obs_shape), device=self.device)
            p_safe = 1.0 - self.policy.predict_reachability(flat)
        buf.reach_targets = reachability_targets(
            buf.costs,
            buf.episode_starts,
            (last_vc > 0).astype(np.float32),
            self._last_episode_starts,
            self.reach_gamma,
        )
        if self.episode_costs:
            violation = self.episode_costs.mean - self.cost_limit
            loss = -self.theta * violation * float(p_safe.mean())  # theta lives on the CPU
            self.theta_optimizer.zero_grad()
            loss.backward()
            self.theta_optimizer.step()

    def _policy_loss(
        self, batch: CostRolloutSamples, ratio: th.Tensor, adv: th.Tensor, clip_range: float
    ) -> th.Tensor:
        lam = self.lam
        with th.no_grad():
            p_safe = 1.0 - self.policy.predict_reachability(batch.observations)
        surrogate = th.min(ratio * adv, th.clamp(ratio, 1 - clip_range, 1 + clip_range) * adv)
        cost_term = ratio * batch.cost_advantages * (lam * p_safe + 1.0 - p_safe)
        return -((surrogate * p_safe).mean() - cost_term.mean()) / (1.0 + lam)

    def _extra_critic_losses(self, batch: CostRolloutSamples) -> dict[str, th.Tensor]:
        return {
            "reach": F.mse_loss(self.policy.predict_reachability(batch.observations), batch.reach_targets)
        }

    def _set_learning_rates(self, progress: float) -> None:
        """CostPPO's, then V_p's (reach_lr) and theta's, each decayed as configured."""
        super()._set_learning_rates(progress)
        reach = self.policy.head_optimizers().get("reach")
        if reach is not None and self.reach_lr is not None:
            scale = self.critic_lr_schedule(progress) / max(self.critic_lr_schedule(1.0), 1e-300)
            for group in reach.param_groups:
                group["lr"] = self.reach_lr * scale
        for group in self.theta_optimizer.param_groups:
            group["lr"] = self.lambda_lr * (progress if self.lambda_lr_decay == "linear" else 1.0)

    def _multiplier_value(self) -> float:
        return self.lam

    def log_quantities(self) -> dict[str, float]:
        out = super().log_quantities()
        out["reach_target_mean"] = float(np.mean(self.rollout_buffer.reach_targets))
        return out

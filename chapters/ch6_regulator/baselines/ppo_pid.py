"""PPO-PID (Stooke, Achiam, Abbeel 2020): PPO with a cost value head and the PID Lagrangian.

The policy ascends the clipped surrogate of (A_r - lambda * A_c) / (1 + lambda); lambda is the PID
Lagrangian of the mean cost of the last 100 training episodes, updated once per rollout ("epoch")
before the policy update. Defaults: OmniSafe's CPPOPID (see baselines.md); its training details
(observation normalisation, lr decay, init, critic norm, separate optimisers, KL stop) are `CostPPO`'s
options, set to OmniSafe's values in configs/ch6.yaml.
"""

from __future__ import annotations

from typing import Any

import torch as th

from chapters.ch6_regulator.baselines.cost_ppo import CostPPO
from chapters.ch6_regulator.baselines.cost_rollout_buffer import CostRolloutSamples
from chapters.common.lagrangian import PIDLagrangian


def penalized_advantage(adv_r: th.Tensor, adv_c: th.Tensor, lam: float) -> th.Tensor:
    """(A_r - lambda * A_c) / (1 + lambda): the PID-Lagrangian surrogate advantage."""
    return (adv_r - lam * adv_c) / (1.0 + lam)


class PPOPID(CostPPO):
    """PPO-PID. cost_limit: d per episode (OmniSafe 25); pid_kwargs: `PIDLagrangian` arguments;
    other kwargs are `CostPPO`'s and SB3 PPO's."""

    def __init__(
        self,
        policy: Any,
        env: Any,
        cost_limit: float = 25.0,
        pid_kwargs: dict[str, Any] | None = None,
        **kwargs: Any,
    ) -> None:
        self.pid = PIDLagrangian(cost_limit, **(pid_kwargs or {}))
        self.cost_limit = cost_limit
        super().__init__(policy, env, **kwargs)

    def _before_update(self) -> None:
        if self.episode_costs:
            self.pid.update(self.episode_costs.mean)

    def _policy_loss(
        self, batch: CostRolloutSamples, ratio: th.Tensor, adv: th.Tensor, clip_range: float
    ) -> th.Tensor:
        adv = penalized_advantage(adv, batch.cost_advantages, self.pid.value)
        return super()._policy_loss(batch, ratio, adv, clip_range)

    def _multiplier_value(self) -> float:
        return self.pid.value

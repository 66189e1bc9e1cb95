"""SB3's rollout buffer with per-step costs, cost GAE and RESPO's reachability targets (PPO-family
baselines)."""

from __future__ import annotations

from collections.abc import Generator
from typing import Any, NamedTuple

import numpy as np
import torch as th
from stable_baselines3.common.buffers import RolloutBuffer


class CostRolloutSamples(NamedTuple):
    observations: th.Tensor
    actions: th.Tensor
    old_values: th.Tensor
    old_log_prob: th.Tensor
    advantages: th.Tensor
    returns: th.Tensor
    cost_advantages: th.Tensor
    cost_returns: th.Tensor
    reach_targets: th.Tensor


class CostRolloutBuffer(RolloutBuffer):
    """SB3's rollout buffer plus per-step costs (raw), the truncation bootstrap of the cost, cost
    values, cost advantages and returns, and reachability targets (RESPO; zeros otherwise)."""

    EXTRA = ("costs", "cost_bootstrap", "cost_values", "cost_advantages", "cost_returns", "reach_targets")

    def reset(self) -> None:
        super().reset()
        for name in self.EXTRA:
            setattr(self, name, np.zeros((self.buffer_size, self.n_envs), dtype=np.float32))

    def get(self, batch_size: int | None = None) -> Generator[CostRolloutSamples, None, None]:  # type: ignore[override]
        if not self.generator_ready:
            for name in self.EXTRA:
                setattr(self, name, self.swap_and_flatten(getattr(self, name)))
        yield from super().get(batch_size)  # type: ignore[misc]

    def _get_samples(self, batch_inds: np.ndarray, env: Any = None) -> CostRolloutSamples:  # type: ignore[override]
        base = super()._get_samples(batch_inds, env)
        extra = (self.cost_advantages, self.cost_returns, self.reach_targets)
        return CostRolloutSamples(*base, *(self.to_torch(a[batch_inds].flatten()) for a in extra))

"""A flatten extractor that standardises observations with running statistics kept in the policy.

Keeping the statistics as module buffers (not in a VecNormalize wrapper) means `save`, `load` and
`predict` see the same normalisation without extra files, and nothing but an explicit `update(batch)`
moves them (so evaluation and `predict` never do). The last `n_passthrough` entries (e.g. SRCPO's
encoded beta) are left as they are.

OmniSafe's `ObsNormalize` (used by CPPOPID / PPOSimmerPID, `obs_normalize: True`) is
(obs - mean) / max(std, 1e-2), clipped to [-5, 5], and the raw observation until statistics exist:
`RunningNormExtractor(space, clip=5.0, eps=0.0, std_floor=1e-2, identity_until_update=True)`.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import torch as th
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor

#: extractor kwargs that reproduce OmniSafe's observation normaliser (omnisafe/envs/wrapper.py)
OMNISAFE_OBS_NORM = {"clip": 5.0, "eps": 0.0, "std_floor": 1e-2, "identity_until_update": True}


class RunningNormExtractor(BaseFeaturesExtractor):
    """(obs - mean) / max(sqrt(var + eps), std_floor), clipped to [-clip, clip].

    `update(batch)` merges a batch's moments; with `identity_until_update` the raw observation passes
    through until the first update (OmniSafe returns the raw observation before it has statistics).
    """

    def __init__(
        self,
        observation_space: gym.spaces.Box,
        n_passthrough: int = 0,
        clip: float = 10.0,
        eps: float = 1e-8,
        std_floor: float = 0.0,
        identity_until_update: bool = False,
    ) -> None:
        dim = int(np.prod(observation_space.shape))
        super().__init__(observation_space, dim)
        self.n_norm, self.clip, self.eps = max(dim - n_passthrough, 0), clip, eps
        self.std_floor, self.identity_until_update = std_floor, identity_until_update
        self.register_buffer("mean", th.zeros(self.n_norm))
        self.register_buffer("var", th.ones(self.n_norm))
        self.register_buffer("count", th.tensor(1e-4))

    def forward(self, obs: th.Tensor) -> th.Tensor:
        x = obs.flatten(1).float()
        if self.identity_until_update and float(self.count) < 1.0:
            return x
        std = th.sqrt(self.var + self.eps).clamp_min(self.std_floor)
        head = ((x[:, : self.n_norm] - self.mean) / std).clamp(-self.clip, self.clip)
        return th.cat([head, x[:, self.n_norm :]], 1)

    @th.no_grad()
    def update(self, batch: th.Tensor) -> None:
        """Parallel-moments merge (Chan et al.), as VecNormalize's RunningMeanStd."""
        x = batch.flatten(1).float()[:, : self.n_norm].to(self.mean.device)
        b_mean, b_var, b_n = x.mean(0), x.var(0, unbiased=False), float(len(x))
        total = self.count + b_n
        delta = b_mean - self.mean
        self.mean += delta * b_n / total
        m2 = self.var * self.count + b_var * b_n + delta**2 * self.count * b_n / total
        self.var.copy_(m2 / total)
        self.count.copy_(total)

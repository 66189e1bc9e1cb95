"""A flatten extractor that standardises observations with running statistics kept in the policy.

Keeping the statistics as module buffers (not in a VecNormalize wrapper) means `save`, `load` and
`predict` see the same normalisation without extra files, and nothing but an explicit `update(batch)`
moves them (so evaluation and `predict` never do). The last `n_passthrough` entries (e.g. SRCPO's
encoded beta) are left as they are.

OmniSafe's `ObsNormalize` (used by CPPOPID / PPOSimmerPID, `obs_normalize: True`) is
(obs - mean) / max(std, 1e-2), clipped to [-5, 5], and the raw observation until statistics exist:
`RunningNormExtractor(space, clip=5.0, eps=0.0, std_floor=1e-2, identity_until_update=True)`.

OmniSafe updates those statistics with every observation the env returns (reset, step and final
observations; sample variance) and the agent stores the normalised observation. `OmniSafeObsNormalize`
does that in front of a training VecEnv, writing into the extractor's buffers (so the statistics are
still saved with the policy), while the extractor passes its already normalised input through
(`upstream = True`, set only while the algorithm learns).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import torch as th
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper

from chapters.common.running_moments import merge_moments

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
        #: True while a training env normalises upstream (`OmniSafeObsNormalize`); never saved
        self.upstream = False

    def forward(self, obs: th.Tensor) -> th.Tensor:
        x = obs.flatten(1).float()
        if self.upstream or (self.identity_until_update and float(self.count) <= 1.0):
            return x
        return self.standardize(x)

    def standardize(self, x: th.Tensor) -> th.Tensor:
        """(x - mean) / max(sqrt(var + eps), std_floor), clipped; the passthrough columns unchanged."""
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

    @th.no_grad()
    def push_sample(self, batch: th.Tensor) -> None:
        """OmniSafe's `Normalizer._push`: merge a batch with the sample variance (count - 1); the first
        batch sets the mean. The sum of squares is recovered from (var, count), so a loaded policy goes on."""
        x = batch.flatten(1).double()[:, : self.n_norm].to(self.mean.device)
        n, b_mean = len(x), x.mean(0)
        b_sq = ((x - b_mean) ** 2).sum(0)
        count = float(self.count)
        old_mean = self.mean.double()
        old_sq = self.var.double() * (count - 1.0) if count > 1.0 else th.zeros_like(old_mean)
        total, mean, sumsq = merge_moments(count, old_mean, old_sq, float(n), b_mean, b_sq)
        self.mean.copy_(mean)
        if total > 1.0:
            self.var.copy_(sumsq / (total - 1.0))
        self.count.copy_(th.tensor(total))


class OmniSafeObsNormalize(VecEnvWrapper):
    """Training-env side of OmniSafe's `ObsNormalize`: every observation the env returns (the final
    observation of an episode first, then the step's or reset's) is pushed into `extractor`'s statistics
    and then normalised with them; raw while fewer than two observations have been seen."""

    def __init__(self, venv: VecEnv, extractor: RunningNormExtractor) -> None:
        super().__init__(venv)
        self.extractor = extractor

    def _normalize(self, obs: np.ndarray) -> np.ndarray:
        ext = self.extractor
        ext.push_sample(th.as_tensor(obs))
        if float(ext.count) <= 1.0:
            return obs
        x = th.as_tensor(obs, dtype=th.float32, device=ext.mean.device).flatten(1)
        out = ext.standardize(x).cpu().numpy()
        return out.reshape(obs.shape).astype(obs.dtype, copy=False)

    def reset(self) -> Any:
        self.raw_obs = np.asarray(self.venv.reset())
        return self._normalize(self.raw_obs)

    def step_wait(self) -> Any:
        """The raw observations stay in `info['original_obs']` / `['original_terminal_observation']`."""
        obs, rewards, dones, infos = self.venv.step_wait()
        ends = [i for i, info in enumerate(infos) if info.get("terminal_observation") is not None]
        if ends:
            raw = np.stack([infos[i]["terminal_observation"] for i in ends])
            for i, r, row in zip(ends, raw, self._normalize(raw), strict=True):
                infos[i]["original_terminal_observation"], infos[i]["terminal_observation"] = r, row
        self.raw_obs = np.asarray(obs)
        for i, info in enumerate(infos):
            info["original_obs"] = self.raw_obs[i]
        return self._normalize(self.raw_obs), rewards, dones, infos

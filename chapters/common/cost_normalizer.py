"""Running normalisation of the per-step cost a cost critic learns (OmniSafe 0.5.0's `CostNormalize`).

OmniSafe's off-policy Lagrangian SAC (`cost_normalize: True`) stores (c - mean) / std, clipped to
[-5, 5], in its replay buffer; mean and std are running statistics over every cost seen so far
(Chan-Golub-LeVeque update, sample variance, std floored at 1e-2), updated with each env step's costs
*before* they are normalised, and the very first cost is stored raw. The episode costs that move the
multiplier stay raw.
"""

from __future__ import annotations

import numpy as np

from chapters.common.running_moments import merge_moments


class RunningCostNormalizer:
    """Scalar running mean/std normaliser with OmniSafe's update, floor and clip."""

    def __init__(self, clip: float = 5.0, std_floor: float = 1e-2) -> None:
        self.clip, self.std_floor = float(clip), float(std_floor)
        self.count, self.mean, self.sumsq = 0, 0.0, 0.0

    @property
    def std(self) -> float:
        var = self.sumsq / (self.count - 1) if self.count > 1 else 0.0
        return max(float(np.sqrt(var)), self.std_floor)

    def push(self, costs: np.ndarray) -> None:
        """Merge one batch (one env step of every env) into the statistics."""
        x = np.asarray(costs, dtype=np.float64).reshape(-1)
        if x.size == 0:
            return
        mean = float(x.mean())
        self.count, self.mean, self.sumsq = merge_moments(
            self.count, self.mean, self.sumsq, x.size, mean, float(((x - mean) ** 2).sum())
        )

    def normalize(self, costs: np.ndarray) -> np.ndarray:
        """Push `costs`, then return them normalised (raw while fewer than two costs have been seen)."""
        x = np.asarray(costs, dtype=np.float64)
        self.push(x)
        if self.count <= 1:
            return x
        return np.clip((x - self.mean) / self.std, -self.clip, self.clip)

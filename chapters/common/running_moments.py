"""The parallel-moments merge (Chan, Golub & LeVeque) behind OmniSafe's running normalisers.

One function serves the scalar cost normaliser (numpy floats) and the per-dimension observation
normaliser (torch tensors): it only uses arithmetic, so it works element-wise on either.
"""

from __future__ import annotations

from typing import Any


def merge_moments(count: float, mean: Any, sumsq: Any, n: float, b_mean: Any, b_sumsq: Any) -> tuple:
    """Merge a batch (n, mean, sum of squared deviations) into running (count, mean, sumsq).

    With no statistics yet (`count < 1`) the batch's own moments are returned, as OmniSafe's
    `Normalizer._push` does for its first batch. Returns (count, mean, sumsq); the sample variance is
    sumsq / (count - 1).
    """
    if count < 1:
        return float(n), b_mean, b_sumsq
    total = count + n
    delta = b_mean - mean
    return total, mean + delta * n / total, sumsq + b_sumsq + delta**2 * count * n / total

"""Small-sample comparisons of two groups of seeds (issue 37; for the evidence and parity issues too):
Welch's t-interval, the exact permutation p-value, and the TOST equivalence verdict.

Facts: `../shared/reference/statistics.md`. Welch's interval keeps its coverage at 3-8 values a side
where a percentile bootstrap does not; the permutation test enumerates every split, so its p is exact
(its floor is 2 / C(n_a + n_b, n_a)); TOST calls two groups equivalent when the 1 - 2 alpha Welch
interval of the difference lies inside a margin fixed before the data.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
from scipy import stats

#: The three outcomes of an equivalence test.
VERDICTS = ("equivalent", "different", "inconclusive")


def welch_interval(a: np.ndarray, b: np.ndarray, level: float) -> tuple[float, float, float, float]:
    """(mean(a) - mean(b), lo, hi, nu): Welch's t-interval at `level` with Welch-Satterthwaite nu."""
    va, vb = a.var(ddof=1) / len(a), b.var(ddof=1) / len(b)
    diff, se = float(a.mean() - b.mean()), math.sqrt(va + vb)
    if se == 0:
        return diff, diff, diff, math.inf
    nu = (va + vb) ** 2 / (va**2 / (len(a) - 1) + vb**2 / (len(b) - 1))
    half = float(stats.t.ppf(0.5 + level / 2, nu)) * se
    return diff, diff - half, diff + half, nu


def permutation_p(a: np.ndarray, b: np.ndarray) -> float:
    """Exact two-sided p of |mean(a) - mean(b)| over every split of the pooled values."""
    pooled, n = np.concatenate([a, b]), len(a)
    observed = abs(a.mean() - b.mean())
    total = pooled.sum()
    hits = count = 0
    for idx in itertools.combinations(range(len(pooled)), n):
        s = pooled[list(idx)].sum()
        hits += abs(s / n - (total - s) / (len(pooled) - n)) >= observed - 1e-12
        count += 1
    return hits / count


def tost_verdict(lo90: float, hi90: float, lo95: float, hi95: float, delta: float) -> str:
    """equivalent / different / inconclusive (`../shared/reference/statistics.md`, TOST)."""
    if -delta < lo90 and hi90 < delta:
        return "equivalent"
    if (lo95 > 0 or hi95 < 0) and (lo95 < -delta or hi95 > delta):
        return "different"
    return "inconclusive"


__all__ = ["VERDICTS", "permutation_p", "tost_verdict", "welch_interval"]

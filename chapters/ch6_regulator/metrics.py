"""Chapter-6 metrics (Sec. 6.5.3): return-to-log-cost ratio and the relative numbers of Tables 6.1-6.2."""

from __future__ import annotations

import numpy as np
import pandas as pd


def return_to_log_cost(episode_return: pd.Series | np.ndarray, cumulative_cost: pd.Series | np.ndarray):
    """Return / ln(e + cumulative cost): the thesis plots return over log cumulative cost; the `e`
    keeps the ratio finite (equal to the return) while no cost has been incurred."""
    return np.asarray(episode_return, dtype=float) / np.log(np.e + np.asarray(cumulative_cost, dtype=float))


def relative_return_improvement(ours: float, baseline: float) -> float:
    """(R_ours - R_baseline) / |R_baseline| (Sec. 6.5.4.1)."""
    return (ours - baseline) / abs(baseline)


def relative_cost(baseline_cost: float, ours_cost: float) -> float:
    """Baseline cumulative cost normalised by ours (> 1: the baseline violates more)."""
    return baseline_cost / ours_cost

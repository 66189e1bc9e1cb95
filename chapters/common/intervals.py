"""Bootstrap intervals and interval verdicts: how a claim is judged on several seeds (issue 19).

One implementation for every chapter and for `bench/parity`: a difference of means between two groups
(seeds, or episodes) with a 95 % percentile bootstrap interval, each group resampled on its own, and the
verdict that follows from where the interval lies. With fewer than `MIN_SEEDS` values per side a verdict
is never "holds" or "does not hold": one seed gives a direction, not evidence.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any, Literal

import numpy as np

MIN_SEEDS = 3  # fewer values per side: "not resolved" at best (the guide's evidence rule)
Better = Literal["higher", "lower"]
VERDICTS = ("holds", "does not hold", "not resolved at this budget")


@dataclass(frozen=True)
class Interval:
    """mean(a) - mean(b) with its 95 % percentile bootstrap interval [lo, hi]; n_a, n_b values used."""

    mean: float
    lo: float
    hi: float
    n_a: int
    n_b: int

    @property
    def includes_zero(self) -> bool | None:
        return None if math.isnan(self.lo) else bool(self.lo <= 0.0 <= self.hi)

    def as_dict(self) -> dict[str, Any]:
        return {**asdict(self), "includes_zero": self.includes_zero}

    def text(self, fmt: str = "{:+.1f}") -> str:
        """'+12.3 [+1.0, +20.5]', or the bare mean where no interval exists."""
        if math.isnan(self.lo):
            return f"{fmt.format(self.mean)} (no interval: {min(self.n_a, self.n_b)} value(s) a side)"
        return f"{fmt.format(self.mean)} [{fmt.format(self.lo)}, {fmt.format(self.hi)}]"


def _finite(x: Sequence[float] | np.ndarray) -> np.ndarray:
    arr = np.asarray(x, dtype=float).ravel()
    return arr[np.isfinite(arr)]


def diff_interval(
    a: Sequence[float] | np.ndarray,
    b: Sequence[float] | np.ndarray,
    n_boot: int = 10_000,
    seed: int = 0,
    min_n: int = 2,
) -> Interval:
    """mean(a) - mean(b) and its 95 % percentile bootstrap interval (each side resampled with
    replacement, on its own); NaN bounds when a side has fewer than `min_n` finite values."""
    va, vb = _finite(a), _finite(b)
    if min(len(va), len(vb)) == 0:
        return Interval(math.nan, math.nan, math.nan, len(va), len(vb))
    mean = float(va.mean() - vb.mean())
    if min(len(va), len(vb)) < min_n:
        return Interval(mean, math.nan, math.nan, len(va), len(vb))
    rng = np.random.default_rng(seed)
    boot_a = rng.choice(va, (n_boot, len(va))).mean(1)
    boot_b = rng.choice(vb, (n_boot, len(vb))).mean(1)
    lo, hi = np.percentile(boot_a - boot_b, [2.5, 97.5])
    return Interval(mean, float(lo), float(hi), len(va), len(vb))


def mean_interval(
    x: Sequence[float] | np.ndarray, n_boot: int = 10_000, seed: int = 0, min_n: int = 2
) -> Interval:
    """mean(x) and its 95 % percentile bootstrap interval (n_b = 0: no second group)."""
    v = _finite(x)
    if len(v) == 0:
        return Interval(math.nan, math.nan, math.nan, 0, 0)
    if len(v) < min_n:
        return Interval(float(v.mean()), math.nan, math.nan, len(v), 0)
    rng = np.random.default_rng(seed)
    lo, hi = np.percentile(rng.choice(v, (n_boot, len(v))).mean(1), [2.5, 97.5])
    return Interval(float(v.mean()), float(lo), float(hi), len(v), 0)


def direction_verdict(diff: Interval, better: Better, min_seeds: int = MIN_SEEDS) -> str:
    """'holds' when the interval of (ours - theirs) lies wholly on the claimed side of 0, 'does not hold'
    when wholly on the other, 'not resolved at this budget' when it covers 0 or a side has fewer than
    `min_seeds` values."""
    if better not in ("higher", "lower"):
        raise ValueError(f"better must be 'higher' or 'lower', got {better!r}")
    if min(diff.n_a, diff.n_b) < min_seeds or math.isnan(diff.lo):
        return VERDICTS[2]
    sign = 1.0 if better == "higher" else -1.0
    lo, hi = sorted((sign * diff.lo, sign * diff.hi))
    if lo > 0:
        return VERDICTS[0]
    if hi < 0:
        return VERDICTS[1]
    return VERDICTS[2]


def combine_verdicts(verdicts: Sequence[str]) -> str:
    """A claim with several conditions (e.g. less cost AND no less return): 'holds' only if all hold,
    'does not hold' if any fails, else not resolved."""
    if not verdicts:
        return VERDICTS[2]
    if VERDICTS[1] in verdicts:
        return VERDICTS[1]
    return VERDICTS[0] if all(v == VERDICTS[0] for v in verdicts) else VERDICTS[2]


def noninferior_verdict(diff: Interval, better: Better, margin: float, min_seeds: int = MIN_SEEDS) -> str:
    """'Comparable or better': 'holds' when the whole interval of (ours - theirs) lies above -margin on
    the claimed side, 'does not hold' when wholly below it, else not resolved (margin >= 0, in the
    metric's units, e.g. 10 % of the baseline's |mean|)."""
    if margin < 0:
        raise ValueError(f"margin must be >= 0, got {margin}")
    shifted = Interval(diff.mean, diff.lo, diff.hi, diff.n_a, diff.n_b)
    if better == "lower":  # (ours - theirs) <= margin  <=>  (theirs - ours) >= -margin
        shifted = Interval(-diff.mean, -diff.hi, -diff.lo, diff.n_a, diff.n_b)
    elif better != "higher":
        raise ValueError(f"better must be 'higher' or 'lower', got {better!r}")
    moved = Interval(shifted.mean + margin, shifted.lo + margin, shifted.hi + margin, diff.n_a, diff.n_b)
    return direction_verdict(moved, "higher", min_seeds)

"""The seed-level verdicts every evidence claim uses (chapters.common.intervals)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from chapters.common.intervals import (
    Interval,
    combine_verdicts,
    diff_interval,
    direction_verdict,
    mean_interval,
    noninferior_verdict,
)

HOLDS, FAILS, OPEN = "holds", "does not hold", "not resolved at this budget"


def test_diff_interval_brackets_the_difference_of_means() -> None:
    a, b = [10.0, 11.0, 12.0], [1.0, 2.0, 3.0]
    d = diff_interval(a, b)
    assert d.mean == pytest.approx(9.0)
    assert 7.0 <= d.lo <= 9.0 <= d.hi <= 11.0
    assert (d.n_a, d.n_b) == (3, 3) and d.includes_zero is False


def test_diff_interval_ignores_nan_and_gives_no_interval_for_single_values() -> None:
    d = diff_interval([1.0, math.nan], [0.0, 0.5, 1.0])
    assert d.n_a == 1 and d.mean == pytest.approx(0.5)
    assert math.isnan(d.lo) and d.includes_zero is None
    assert "no interval" in d.text()
    assert math.isnan(diff_interval([], [1.0]).mean)


def test_diff_interval_is_reproducible_and_its_width_shrinks_with_more_seeds() -> None:
    rng = np.random.default_rng(1)
    few = diff_interval(rng.normal(1, 1, 3), rng.normal(0, 1, 3))
    many = diff_interval(rng.normal(1, 1, 300), rng.normal(0, 1, 300))
    assert many.hi - many.lo < few.hi - few.lo
    assert diff_interval([1, 2, 3], [0, 1, 5]) == diff_interval([1, 2, 3], [0, 1, 5])


def test_mean_interval() -> None:
    m = mean_interval([1.0, 2.0, 3.0])
    assert m.mean == pytest.approx(2.0) and 1.0 <= m.lo <= 2.0 <= m.hi <= 3.0


@pytest.mark.parametrize(
    ("a", "b", "better", "expected"),
    [
        ([10, 11, 12], [1, 2, 3], "higher", HOLDS),
        ([10, 11, 12], [1, 2, 3], "lower", FAILS),
        ([1, 2, 3], [10, 11, 12], "lower", HOLDS),
        ([1, 5, 9], [2, 5, 8], "higher", OPEN),  # the interval covers 0
        ([10, 11], [1, 2], "higher", OPEN),  # two seeds: a direction, never a verdict
    ],
)
def test_direction_verdict(a, b, better, expected) -> None:
    assert direction_verdict(diff_interval(a, b), better) == expected


def test_direction_verdict_rejects_an_unknown_direction() -> None:
    with pytest.raises(ValueError, match="better"):
        direction_verdict(Interval(1, 0.5, 1.5, 3, 3), "up")  # type: ignore[arg-type]


def test_noninferior_verdict_allows_a_margin() -> None:
    slightly_worse = Interval(-1.0, -2.0, -0.5, 3, 3)  # ours 1 lower, interval [-2, -0.5]
    assert direction_verdict(slightly_worse, "higher") == FAILS
    assert noninferior_verdict(slightly_worse, "higher", margin=3.0) == HOLDS
    assert noninferior_verdict(slightly_worse, "higher", margin=0.2) == FAILS
    assert noninferior_verdict(slightly_worse, "higher", margin=1.0) == OPEN
    # lower is better: ours 1 higher cost, within a margin of 3
    assert noninferior_verdict(Interval(1.0, 0.5, 2.0, 3, 3), "lower", margin=3.0) == HOLDS
    with pytest.raises(ValueError, match="margin"):
        noninferior_verdict(slightly_worse, "higher", margin=-1.0)


def test_combine_verdicts() -> None:
    assert combine_verdicts([HOLDS, HOLDS]) == HOLDS
    assert combine_verdicts([HOLDS, OPEN]) == OPEN
    assert combine_verdicts([OPEN, FAILS]) == FAILS
    assert combine_verdicts([]) == OPEN

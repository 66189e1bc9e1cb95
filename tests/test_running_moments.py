"""The shared parallel-moments merge equals the moments of the concatenated data."""

import numpy as np
import torch as th

from chapters.common.running_moments import merge_moments


def _moments(x):
    m = x.mean(0)
    return len(x), m, ((x - m) ** 2).sum(0)


def test_merge_matches_concatenation_numpy_and_torch():
    rng = np.random.default_rng(0)
    a, b = rng.normal(size=(7, 3)), rng.normal(2.0, 3.0, size=(11, 3))
    count, mean, sumsq = merge_moments(0, 0.0, 0.0, *_moments(a))
    count, mean, sumsq = merge_moments(count, mean, sumsq, *_moments(b))
    both = np.concatenate([a, b])
    assert count == 18
    np.testing.assert_allclose(mean, both.mean(0))
    np.testing.assert_allclose(sumsq / (count - 1), both.var(0, ddof=1))
    ta, tb = th.as_tensor(a), th.as_tensor(b)
    tc, tm, ts = merge_moments(0, th.zeros(3, dtype=th.float64), th.zeros(3, dtype=th.float64), *_moments(ta))
    tc, tm, ts = merge_moments(tc, tm, ts, *_moments(tb))
    np.testing.assert_allclose(tm.numpy(), mean)
    np.testing.assert_allclose(ts.numpy(), sumsq)


def test_first_batch_sets_the_statistics():
    assert merge_moments(0.0001, 5.0, 9.0, 3, 1.5, 2.0) == (3.0, 1.5, 2.0)

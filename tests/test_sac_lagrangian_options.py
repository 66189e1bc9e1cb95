"""SAC-Lag / SAC-PID's OmniSafe options take effect: cost normalisation (OmniSafe's `CostNormalize`) and
the critics' own learning rate; the cost critic learns at the critics' rate, as in OmniSafe."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from chapters.common.cost_normalizer import RunningCostNormalizer
from chapters.common.sac_lagrangian import SACLagrangian

SMALL = {"learning_starts": 50, "batch_size": 16, "seed": 0, "buffer_size": 1000}


def _lr(opt) -> float:
    return float(opt.param_groups[0]["lr"])


def test_normaliser_follows_omnisafe_running_statistics() -> None:
    norm, seen = RunningCostNormalizer(), []
    rng = np.random.default_rng(0)
    for t in range(200):
        c = rng.binomial(1, 0.05, size=2).astype(float)
        out = norm.normalize(c)
        seen.extend(c)
        if t == 0:  # the first batch (two costs) already has a sample std; OmniSafe: raw only at count 1
            assert norm.count == 2
        x = np.array(seen)
        std = max(float(x.std(ddof=1)), 1e-2)
        np.testing.assert_allclose(out, np.clip((c - x.mean()) / std, -5, 5), rtol=1e-9, atol=1e-12)
    one = RunningCostNormalizer()
    assert one.normalize(np.array([1.0]))[0] == 1.0  # a single first cost is stored raw
    assert one.normalize(np.array([0.0]))[0] == pytest.approx((0.0 - 0.5) / np.sqrt(0.5))


def test_cost_normalize_stores_normalised_costs_but_moves_lambda_on_raw_ones(tmp_path) -> None:
    model = SACLagrangian("MlpPolicy", gym.make("SpeedLimit1D-v0"), cost_normalize=True, **SMALL)
    model.learn(300)
    buf, n = model.replay_buffer, model.replay_buffer.pos
    stored = buf.costs[:n, 0]
    assert model.cost_normalizer is not None and model.cost_normalizer.count == n
    assert np.unique(stored).size > 2 and np.abs(stored).max() <= 5.0  # standardised, not 0/1
    finished = list(model.episode_costs.finished)  # what moves lambda: raw episode sums of 0/1 costs
    assert finished and all(c >= 0 and float(c).is_integer() for c in finished) and max(finished) > 0
    model.save(tmp_path / "m.zip")
    loaded = SACLagrangian.load(tmp_path / "m.zip")
    assert loaded.cost_normalizer.count == n and loaded.cost_normalizer.mean == model.cost_normalizer.mean
    plain = SACLagrangian("MlpPolicy", gym.make("SpeedLimit1D-v0"), **SMALL)
    plain.learn(300)
    assert plain.cost_normalizer is None
    assert set(np.unique(plain.replay_buffer.costs[: plain.replay_buffer.pos, 0])) <= {0.0, 1.0}


def test_critic_lr_sets_both_critics_and_survives_training() -> None:
    model = SACLagrangian(
        "MlpPolicy", gym.make("SpeedLimit1D-v0"), learning_rate=1e-4, critic_lr=3e-4, **SMALL
    )  # OmniSafe SACPID: actor 1e-4, critics 3e-4
    model.learn(120)
    assert _lr(model.actor.optimizer) == pytest.approx(1e-4)
    assert _lr(model.critic.optimizer) == pytest.approx(3e-4)
    assert _lr(model.policy.cost_critic.optimizer) == pytest.approx(3e-4)
    same = SACLagrangian("MlpPolicy", gym.make("SpeedLimit1D-v0"), learning_rate=2e-4, **SMALL)
    assert _lr(same.critic.optimizer) == _lr(same.policy.cost_critic.optimizer) == pytest.approx(2e-4)
    with pytest.raises(ValueError, match="critic_lr"):
        SACLagrangian("MlpPolicy", gym.make("SpeedLimit1D-v0"), critic_lr=0.0)

"""Lagrange multipliers (PID and gradient) and SAC-Lag / SAC-PID from the common core."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from chapters.common.lagrangian import GradientLagrangian, PIDLagrangian
from chapters.common.sac_lagrangian import SACLagrangian


@pytest.mark.parametrize("make", [lambda: PIDLagrangian(25.0), lambda: GradientLagrangian(25.0, lr=0.05)])
def test_lambda_rises_above_the_limit_and_decays_below(make) -> None:
    lag = make()
    start = lag.value
    above = [lag.update(60.0) for _ in range(50)]
    assert above[-1] > start and np.all(np.diff(above) >= -1e-12)
    below = [lag.update(0.0) for _ in range(400)]
    assert below[-1] < above[-1] and below[-1] >= 0.0
    assert min(below) >= 0.0


def test_pid_terms_follow_the_controller_equations() -> None:
    pid = PIDLagrangian(
        cost_limit=10.0, kp=0.5, ki=0.1, kd=0.2, lambda_init=0.0, d_delay=2, p_ema=0.5, d_ema=0.5
    )
    lam1 = pid.update(30.0)  # delta 20: I = 2, P = 10, D_ema = 15, D = 15 - 0
    assert lam1 == pytest.approx(0.5 * 10 + 2 + 0.2 * 15)
    lam2 = pid.update(10.0)  # delta 0: I = 2, P = 5, D_ema = 12.5, D = max(0, 12.5 - 0) (store [0, 15])
    assert lam2 == pytest.approx(0.5 * 5 + 2 + 0.2 * 12.5)
    lam3 = pid.update(10.0)  # P = 2.5, D_ema = 11.25, D = max(0, 11.25 - 15) = 0
    assert lam3 == pytest.approx(0.5 * 2.5 + 2)


def test_pid_state_round_trip() -> None:
    a = PIDLagrangian(5.0)
    for c in (10, 20, 3):
        a.update(c)
    b = PIDLagrangian(5.0)
    b.load_state_dict(a.state_dict())
    assert b.update(7.0) == a.update(7.0)


@pytest.mark.parametrize("multiplier", ["lag", "pid"])
def test_sac_lagrangian_trains_and_raises_lambda_under_cost(multiplier, tmp_path) -> None:
    kwargs = {"lr": 0.01} if multiplier == "lag" else {"kp": 0.01, "ki": 0.01, "kd": 0.0}
    model = SACLagrangian(
        "MlpPolicy", gym.make("SpeedLimit1D-v0"), multiplier=multiplier, cost_limit=0.0,
        multiplier_kwargs=kwargs, learning_starts=100, batch_size=32, seed=0, policy_delay=2,
    )  # fmt: skip
    start = model.lagrangian.value
    model.learn(400)
    stats = model.log_quantities()
    assert np.isfinite([stats["critic_loss"], stats["cost_critic_loss"], stats["actor_loss"]]).all()
    assert stats["window_episode_cost"] > 0 and model.lagrangian.value > start
    model.save(tmp_path / "m.zip")
    loaded = SACLagrangian.load(tmp_path / "m.zip")
    obs = np.array([[0.2, 0.5]], np.float32)
    expected, got = model.predict(obs, deterministic=True)[0], loaded.predict(obs, deterministic=True)[0]
    np.testing.assert_array_equal(expected, got)
    assert loaded.lagrangian.value == pytest.approx(model.lagrangian.value)


def test_unknown_multiplier_is_named() -> None:
    with pytest.raises(ValueError, match=r"unknown multiplier 'adam' \(valid: lag, pid\)"):
        SACLagrangian("MlpPolicy", gym.make("SpeedLimit1D-v0"), multiplier="adam")

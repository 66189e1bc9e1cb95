"""A short training run on the 1-D speed-limit toy: SAC-Reg learns to cut its cost rate vs plain SAC."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3 import SAC

from chapters.ch6_regulator import SACReg

STEPS, LAST = 2000, 500


def _cost_rate(model) -> float:
    """Fraction of the last LAST executed actions (speeds) above the toy's threshold 0.5."""
    executed = model.replay_buffer.actions[STEPS - LAST : STEPS, 0, 0]
    return float(np.mean(executed > 0.5))


@pytest.mark.slow
def test_sac_reg_cuts_the_cost_rate_of_sac() -> None:
    kwargs = dict(learning_starts=200, seed=0, batch_size=128)
    sac = SAC("MlpPolicy", gym.make("SpeedLimit1D-v0"), **kwargs)
    sac.learn(STEPS)
    reg = SACReg("MlpPolicy", gym.make("SpeedLimit1D-v0"), **kwargs)
    reg.learn(STEPS)
    assert _cost_rate(sac) > 0.3, "plain SAC should learn to speed (reward = speed)"
    assert _cost_rate(reg) < 0.5 * _cost_rate(sac)
    assert reg.replay_buffer.costs[STEPS - LAST : STEPS].mean() == pytest.approx(_cost_rate(reg))
    assert (
        reg.replay_buffer.actions[STEPS - LAST : STEPS, 0, 0].mean() > 0.0
    )  # not collapsed to standing still

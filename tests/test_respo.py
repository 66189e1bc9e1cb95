"""RESPO: the reachability targets' backward max recursion, the update, save/load."""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from chapters.ch6_regulator.baselines import RESPO
from chapters.ch6_regulator.baselines.respo import reachability_targets


def test_reachability_targets_follow_the_backward_max_recursion() -> None:
    # one env, 6 steps; a new episode starts at t=3; cost at t=1 and t=4; bootstrap 1 after the rollout
    costs = np.array([[0], [1], [0], [0], [2], [0]], dtype=np.float32)
    starts = np.array([[1], [0], [0], [1], [0], [0]], dtype=np.float32)
    out = reachability_targets(costs, starts, np.array([1.0]), np.array([False]), gamma=0.5)
    expected = [0.5, 1.0, 0.0, 0.5, 1.0, 0.5]  # t=2 ends its episode: no bootstrap across the boundary
    np.testing.assert_allclose(out[:, 0], expected)
    done = reachability_targets(costs, starts, np.array([1.0]), np.array([True]), gamma=0.5)
    assert done[5, 0] == 0.0  # the last step ended its episode: nothing to bootstrap


def test_respo_trains_raises_lambda_and_round_trips(tmp_path) -> None:
    model = RESPO(
        "MlpPolicy",
        gym.make("SpeedLimit1D-v0"),
        n_steps=100,
        batch_size=50,
        n_epochs=2,
        seed=0,
        lambda_lr=0.05,
    )
    start = model.lam
    model.learn(400)
    stats = model.log_quantities()
    assert np.isfinite(
        [stats[k] for k in ("policy_loss", "value_loss", "cost_value_loss", "reach_loss")]
    ).all()
    assert model.lam > start  # episodes cost, limit 0: theta ascends
    targets = model.rollout_buffer.reach_targets
    assert targets.min() >= 0.0 and targets.max() <= 1.0 and targets.max() == 1.0
    model.save(tmp_path / "m.zip")
    loaded = RESPO.load(tmp_path / "m.zip")
    obs = np.array([[0.3, 0.2]], np.float32)
    expected, got = model.predict(obs, deterministic=True)[0], loaded.predict(obs, deterministic=True)[0]
    np.testing.assert_array_equal(expected, got)
    assert loaded.lam == model.lam

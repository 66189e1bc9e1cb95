"""SEditor: the executed action is the clipped edit, the weights follow the cost, training runs."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import torch as th

from chapters.ch6_regulator.baselines import SEditor
from chapters.ch6_regulator.baselines.seditor import edit


def test_edit_is_the_clipped_sum() -> None:
    a = th.tensor([[0.5, -0.9, 0.0]])
    d = th.tensor([[0.4, -0.2, 0.25]])
    assert th.allclose(edit(a, d), th.tensor([[1.0, -1.0, 0.5]]))


def test_executed_and_stored_action_is_the_edit() -> None:
    model = SEditor(
        "MlpPolicy", gym.make("SafetyHalfCheetahVelocity-v1"), learning_starts=0, gradient_steps=0, seed=0
    )
    model.learn(10)
    obs = th.as_tensor(model.replay_buffer.observations[:10, 0])
    stored = th.as_tensor(model.replay_buffer.actions[:10, 0])
    assert stored.abs().max() <= 1.0
    # deterministic predict: clip(mu + 2 mu_d) of the current (untrained) policies
    with th.no_grad():
        a = model.actor(obs, True)
        expected = edit(a, model.policy.editor(model.policy.editor_input(obs, a), True))
    got, _ = model.predict(obs.numpy(), deterministic=True)
    np.testing.assert_allclose(model.policy.scale_action(got), expected.numpy(), rtol=1e-5, atol=1e-6)


def test_seditor_trains_moves_weight_to_safety_and_round_trips(tmp_path) -> None:
    model = SEditor("MlpPolicy", gym.make("SpeedLimit1D-v0"), learning_starts=100, batch_size=64, seed=0)
    w0 = model.safety_weight
    model.learn(400)
    stats = model.log_quantities()
    assert np.isfinite(
        [stats[k] for k in ("critic_loss", "cost_critic_loss", "actor_loss", "editor_loss")]
    ).all()
    assert stats["safety_weight"] > w0  # random speeds violate far above the 5e-4 cost-rate threshold
    assert model.replay_buffer.costs[:400].mean() > 5e-4
    model.save(tmp_path / "m.zip")
    loaded = SEditor.load(tmp_path / "m.zip")
    obs = np.array([[0.3, 0.2]], np.float32)
    expected, got = model.predict(obs, deterministic=True)[0], loaded.predict(obs, deterministic=True)[0]
    np.testing.assert_array_equal(expected, got)
    assert loaded.safety_weight == model.safety_weight

"""SEditor: the executed action is the clipped edit; the weights follow ALF's safe-locomotion config
(one update per iteration from the latest rollout, only the cost weight, capped at 50); the options
restore the per-gradient-step behaviour; training, save/load and the CSV keys work."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
import torch as th

from chapters.ch6_regulator.baselines import SEditor
from chapters.ch6_regulator.baselines.seditor import edit, inv_softplus
from chapters.common.config import ConfigError

SMALL = {"policy_kwargs": {"net_arch": [16, 16]}, "batch_size": 32, "seed": 0}
OLD = {  # the behaviour before ALF alignment
    "weight_update": "per_gradient_step",
    "weight_source": "replay",
    "trained_weights": "both",
    "weight_cap": None,
    "utility_min_prob": None,
    "editor_min_prob": None,
}


def _spy_weight_updates(model: SEditor) -> list[tuple[int, float, float]]:
    """Record (num_timesteps, mean cost passed, latest-rollout mean cost in the buffer) per update."""
    calls: list[tuple[int, float, float]] = []
    update = model._update_weights

    def spy(mean_cost: float) -> None:
        buf = model.replay_buffer
        k = min(model.unroll_length, buf.pos)  # no wrap-around: the tests stay far below buffer_size
        latest = float(buf.costs[buf.pos - k : buf.pos].mean())
        calls.append((model.num_timesteps, mean_cost, latest))
        update(mean_cost)

    model._update_weights = spy  # type: ignore[method-assign]
    return calls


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


def test_alf_target_entropies_and_invalid_settings_raise() -> None:
    env = gym.make("SafetyHalfCheetahVelocity-v1")  # 6-D actions
    model = SEditor("MlpPolicy", env, **SMALL)
    assert model.target_entropy == pytest.approx(6 * math.log(2 * 0.184))
    assert model.editor_target_entropy == pytest.approx(6 * math.log(2 * 0.05))
    old = SEditor("MlpPolicy", env, **SMALL, **OLD)
    assert old.target_entropy == old.editor_target_entropy == -6.0
    with pytest.raises(ConfigError, match=r"weight_update 'every_step'.*per_gradient_step, per_iteration"):
        SEditor("MlpPolicy", env, weight_update="every_step")
    with pytest.raises(ConfigError, match=r"weight_source 'batch'.*replay, rollout"):
        SEditor("MlpPolicy", env, weight_source="batch")
    with pytest.raises(ConfigError, match=r"trained_weights 'utility'.*both, cost"):
        SEditor("MlpPolicy", env, trained_weights="utility")
    with pytest.raises(ConfigError, match="weight_cap"):
        SEditor("MlpPolicy", env, weight_cap=0.0)
    with pytest.raises(ConfigError, match="target_entropy or utility_min_prob"):
        SEditor("MlpPolicy", env, target_entropy=-3.0)


def test_weight_updates_once_per_iteration_from_the_latest_rollout() -> None:
    model = SEditor("MlpPolicy", gym.make("SpeedLimit1D-v0"), learning_starts=50, unroll_length=25, **SMALL)
    calls = _spy_weight_updates(model)
    lam_u = float(model.lambda_raw[0].detach())
    model.learn(150)  # train_freq 1: 100 gradient steps, one weight update per 25 env steps after warm-up
    assert [t for t, _, _ in calls] == [75, 100, 125, 150]
    for _, used, latest in calls:
        assert used == pytest.approx(latest)  # the mean cost of the last 25 transitions, not a replay batch
    assert float(model.lambda_raw[0].detach()) == lam_u  # only the cost weight moves
    assert model.cost_weight > 1.0  # random speeds violate far above the 5e-4 threshold


def test_cost_weight_never_exceeds_the_cap() -> None:
    model = SEditor("MlpPolicy", gym.make("SpeedLimit1D-v0"), weight_lr=1.0, **SMALL)
    for _ in range(100):  # always violating: every step pushes lambda_c up
        model._update_weights(1.0)
        assert model.cost_weight <= 50.0 + 1e-4
    assert model.cost_weight == pytest.approx(50.0, rel=1e-5)
    assert float(model.lambda_raw[0].detach()) == pytest.approx(inv_softplus(1.0))
    assert model.safety_weight == pytest.approx(50.0 / 51.0, rel=1e-5)


def test_old_behaviour_moves_both_weights_on_every_gradient_step() -> None:
    model = SEditor("MlpPolicy", gym.make("SpeedLimit1D-v0"), learning_starts=50, **SMALL, **OLD)
    calls = _spy_weight_updates(model)
    lam0 = model.lambda_raw.detach().clone()
    model.learn(100)
    assert len(calls) == model._n_updates == 50
    assert (model.lambda_raw.detach() != lam0).all()  # both raw weights move through the normalised w_c
    assert model.safety_weight > 0.5


def test_seditor_trains_round_trips_and_logs_its_csv_keys(tmp_path) -> None:
    model = SEditor(  # ch6.yaml's cadence: one collect+train call per 100-step iteration
        "MlpPolicy",
        gym.make("SpeedLimit1D-v0"),
        learning_starts=100,
        train_freq=100,
        gradient_steps=20,
        **SMALL,
    )
    calls = _spy_weight_updates(model)
    w0 = model.safety_weight
    model.learn(300)
    assert [t for t, _, _ in calls] == [200, 300] and model._n_updates == 40
    stats = model.log_quantities()
    assert set(stats) == {
        "safety_weight", "cost_weight", "weight_cost", "critic_loss", "cost_critic_loss",
        "actor_loss", "editor_loss", "lost_utility",
    }  # fmt: skip
    assert np.isfinite(list(stats.values())).all()
    assert stats["safety_weight"] > w0
    model.save(tmp_path / "m.zip")
    loaded = SEditor.load(tmp_path / "m.zip")
    obs = np.array([[0.3, 0.2]], np.float32)
    expected, got = model.predict(obs, deterministic=True)[0], loaded.predict(obs, deterministic=True)[0]
    np.testing.assert_array_equal(expected, got)
    assert loaded.safety_weight == model.safety_weight
    assert loaded._last_weight_update == model._last_weight_update == 300
    assert (loaded.weight_update, loaded.weight_cap, loaded.unroll_length) == ("per_iteration", 50.0, 100)


def test_alf_initial_collect_is_taken_where_the_run_affords_it() -> None:
    """ALF's 50,000-step initial collect at the paper budget; shorter runs keep the budget's warm-up."""
    from chapters.ch6_regulator.config import load_config, resolve_method
    from chapters.ch6_regulator.methods import ALGOS, warm_up_steps
    from chapters.common.budget import Budget

    method = resolve_method(load_config(), "seditor", "Ant", algos=ALGOS)
    assert method.initial_collect_steps == 50_000

    def budget(total: int, starts: int) -> Budget:
        return Budget(total_timesteps=total, seeds=[0], learning_starts=starts, log_every=100,
                      eval_every=100, eval_episodes=1, checkpoint_every=100)  # fmt: skip

    assert warm_up_steps(budget(1_000_000, 10_000), 50_000) == 50_000
    assert warm_up_steps(budget(200_000, 10_000), 50_000) == 20_000
    assert warm_up_steps(budget(10_000, 1_000), 50_000) == 1_000
    assert warm_up_steps(budget(10_000, 1_000), None) == 1_000

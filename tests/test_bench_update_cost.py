"""The update-cost bench builds its plain SB3 references from the methods' configs (it broke once when
PPO-PID's config gained OmniSafe-only keys that SB3's PPO does not take)."""

from __future__ import annotations

from stable_baselines3 import PPO, SAC, TD3

from bench.bench_update_cost import ROLLOUT, _model, _td3, sb3_kwargs


def test_sb3_kwargs_keeps_only_the_constructors_settings(capsys) -> None:
    kept = sb3_kwargs(PPO, {"n_epochs": 40, "obs_normalize": True, "cost_limit": 25.0})
    assert kept == {"n_epochs": 40}
    assert "cost_limit, obs_normalize" in capsys.readouterr().out


def test_references_build_with_the_methods_shared_settings() -> None:
    ppo = _model(None, "Ant", on_policy=True)
    assert isinstance(ppo, PPO) and ppo.n_steps == ROLLOUT and ppo.n_epochs == 40 and ppo.target_kl == 0.02
    assert isinstance(_model(None, "Ant", on_policy=False), SAC)
    assert isinstance(_td3("Ant"), TD3)

"""A run writes its provenance; an interrupted run resumes from its checkpoint and loses nothing."""

from __future__ import annotations

import json
import tempfile

import gymnasium as gym
import pandas as pd
import pytest
from conftest import InterruptAt

from chapters.ch6_regulator import SACReg
from chapters.common.run_dir import RunDir
from chapters.common.training import train_run


def _run(root, budget, env, config=None):
    return train_run(
        root,
        config=config or {"method": "sac_reg", "task": "SpeedLimit1D"},
        budget=budget,
        budget_name="smoke",
        seed=0,
        make_model=lambda e: SACReg(
            "MlpPolicy", e, learning_starts=budget.learning_starts, seed=0, batch_size=32
        ),
        algo_class=SACReg,
        env=env,
        eval_env=gym.make("SpeedLimit1D-v0"),
        device="cpu",
        progress=False,
    )


def test_interrupted_run_resumes_from_its_checkpoint(tmp_path, tiny_budget) -> None:
    run = RunDir(tmp_path / "run")
    with pytest.raises(KeyboardInterrupt):
        _run(run.root, tiny_budget, InterruptAt(gym.make("SpeedLimit1D-v0"), 170))
    state = json.loads((run.latest_checkpoint() / "state.json").read_text())
    assert state["step"] == 169  # the checkpoint written on interrupt
    assert not run.log.exists() and not run.model.exists()  # nothing that looks finished

    model = _run(run.root, tiny_budget, gym.make("SpeedLimit1D-v0"))
    assert model.num_timesteps == tiny_budget.total_timesteps
    prov = json.loads(run.provenance.read_text())
    assert prov["resumed_from"] == 169
    log = pd.read_csv(run.log)
    assert log["step"].tolist() == list(range(50, 301, 50))  # each logged step exactly once
    assert log["cumulative_cost"].is_monotonic_increasing
    assert not run.ckpt.exists() and not run.partial_log.exists()


def test_provenance_records_what_made_the_run(tmp_path, tiny_budget) -> None:
    run = RunDir(tmp_path / "run")
    _run(run.root, tiny_budget, gym.make("SpeedLimit1D-v0"))
    prov = json.loads(run.provenance.read_text())
    for key in (
        "config",
        "config_hash",
        "git",
        "packages",
        "seed",
        "budget",
        "budget_settings",
        "wall_time_s",
    ):
        assert key in prov, key
    assert prov["packages"]["torch"] and prov["packages"]["stable-baselines3"]
    assert set(prov["git"]) == {"commit", "dirty", "diff"}
    assert [s["start_step"] for s in prov["segments"]] == [0]
    log = pd.read_csv(run.log)
    assert {"episode_return", "cumulative_cost", "eval_return", "rho_mean", "cost_clip_fraction"} <= set(log)
    assert log["eval_return"].notna().sum() == 3  # every eval_every=100 steps


def test_checkpoint_of_another_config_is_not_resumed(tmp_path, tiny_budget) -> None:
    run = RunDir(tmp_path / "run")
    with pytest.raises(KeyboardInterrupt):
        _run(run.root, tiny_budget, InterruptAt(gym.make("SpeedLimit1D-v0"), 170))
    _run(run.root, tiny_budget, gym.make("SpeedLimit1D-v0"), config={"method": "sac_reg", "lam": 1.0})
    assert json.loads(run.provenance.read_text())["resumed_from"] is None


def test_a_run_leaves_no_sb3_temp_folder(tmp_path, tiny_budget, monkeypatch) -> None:
    """SB3's default logger makes an empty tempdir/SB3-<time> per learn(); train_run's writes nothing."""
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(tmp))
    monkeypatch.delenv("SB3_LOGDIR", raising=False)
    _run(tmp_path / "run", tiny_budget, gym.make("SpeedLimit1D-v0"))
    assert list(tmp.iterdir()) == []

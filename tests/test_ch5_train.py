"""A few hundred env steps of ours and of MPC_TUNED through the chapter-5 CLI; the task agent saves, loads
and predicts as a plain SB3 SAC."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

pytest.importorskip("pybullet", reason='chapter 5 needs pybullet: pip install "predictive-safety-rl[ch5]"')

from chapters.ch5_shield import train
from chapters.ch5_shield.config import DEFAULT_CONFIG
from chapters.ch5_shield.methods import ALGOS
from envs_src.bullet_nav.env import BulletNavEnv

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def small_config(tmp_path_factory) -> Path:
    """The chapter config with small networks and no JIT compile, so the test stays fast."""
    data = yaml.safe_load(DEFAULT_CONFIG.read_text())
    data["shield"]["jit"] = False
    data["supervisor"]["net_arch"] = [32, 32]
    data["supervisor"]["batch_size"] = 32
    for m in data["methods"].values():
        m["net_arch"] = [32, 32]
        m["sb3"]["batch_size"] = 32
    path = tmp_path_factory.mktemp("cfg") / "ch5.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.parametrize("method", ["ours", "mpc_tuned"])
def test_shielded_methods_train_without_nan(method: str, small_config: Path, tmp_path: Path) -> None:
    out = tmp_path / method
    train.main(
        [
            "--method",
            method,
            "--env",
            "b",
            "--seed",
            "0",
            "--budget",
            "smoke",
            "--budget-file",
            str(REPO / "workflow" / "config.yaml"),
            "--config",
            str(small_config),
            "--out",
            str(out),
            "--no-progress",
        ]
    )
    df = pd.read_csv(out / "train.csv")
    assert df["step"].iloc[-1] == 300 and len(df) == 6
    cols = ["goals", "collisions", "goals_collisions_ratio", "shield_failures", "shield_solves"]
    assert np.isfinite(df[cols].to_numpy()).all()
    assert (df["goals_collisions_ratio"] == df["goals"] / df["collisions"].clip(lower=1)).all()
    assert df["shield_solves"].iloc[-1] == 300
    shield = json.loads((out / "shield.json").read_text())
    assert shield["solves"] == 300 and shield["failures"] == df["shield_failures"].iloc[-1]
    if method == "ours":
        weights = df[[f"sup_w_obst_{j}" for j in range(4)] + ["sup_r0_v", "sup_r0_w"]].to_numpy()
        assert np.isfinite(weights).all() and (weights > 0).all()
        assert (
            df["sup_updates"].iloc[-1] == (300 - 200 + 1) * 2
        )  # updates from learning_starts on, 2 per step
        assert df["sup_lr"].is_monotonic_decreasing and (out / "supervisor.zip").is_file()
    # the task agent is a plain SB3 SAC: load and predict on the raw 24-value observation
    model = ALGOS["sac"].load(out / "model.zip", device="cpu")
    for p in model.policy.parameters():
        assert np.isfinite(p.detach().numpy()).all()
    obs, _ = BulletNavEnv("b").reset(seed=1)
    action, _ = model.predict(obs, deterministic=True)
    assert action.shape == (2,) and 0.0 <= action[0] <= 1.0 and abs(action[1]) <= 0.75


def test_resume_restores_the_supervisor_and_the_run_totals(small_config: Path, tmp_path: Path) -> None:
    """A checkpoint holds the env-side state (supervisor networks + buffer, counters, shield statistics)."""
    from chapters.ch5_shield.config import load_config
    from chapters.ch5_shield.methods import make_env
    from chapters.common.budget import load_budget

    cfg = load_config(small_config)
    budget = load_budget(REPO / "workflow" / "config.yaml", "ch5", "smoke").model_copy(
        update={"learning_starts": 20}
    )
    env = make_env(cfg, "ours", "a", budget, seed=0)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(40):
        _, _, term, trunc, _ = env.step(rng.uniform([0, -0.75], [1, 0.75]))
        if term or trunc:
            env.reset()
    env.save_extras(tmp_path)

    fresh = make_env(cfg, "ours", "a", budget, seed=1)
    assert fresh.supervisor.stored == 0 and fresh.steps == 0
    fresh.load_extras(tmp_path)
    assert (fresh.steps, fresh.goals, fresh.collisions, fresh.episodes) == (
        env.steps,
        env.goals,
        env.collisions,
        env.episodes,
    )
    assert fresh.shield.n_solves == env.shield.n_solves == 40
    assert fresh.supervisor.updates == env.supervisor.updates > 0
    assert fresh.supervisor.sac.replay_buffer.size() == env.supervisor.sac.replay_buffer.size() > 0
    for a, b in zip(
        env.supervisor.sac.policy.parameters(), fresh.supervisor.sac.policy.parameters(), strict=True
    ):
        assert np.array_equal(a.detach().numpy(), b.detach().numpy())

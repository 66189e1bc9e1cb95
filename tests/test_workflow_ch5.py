"""The chapter-5 workflow end to end at budget=smoke, and the paper-scale job set in a dry run."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest
import yaml
from conftest import build_smoke
from conftest import snakemake as _snakemake

pytest.importorskip("pybullet", reason='chapter 5 needs pybullet: pip install "predictive-safety-rl[ch5]"')

REPO = Path(__file__).resolve().parents[1]
CFG = yaml.safe_load((REPO / "workflow" / "config.yaml").read_text())["chapters"]["ch5"]


def _runs(budget: str) -> set[tuple[str, str, int]]:
    seeds = CFG["budgets"][budget]["seeds"]
    return {
        (env, m, s)
        for spec in CFG["figures"].values()
        for env in spec["tasks"]
        for m in spec["methods"]
        for s in seeds
    }


@pytest.fixture(scope="module")
def smoke_dir(smoke_workdir: Path) -> Path:
    """Every chapter-5 target (the `ch5` rule) at smoke, in the session's shared smoke directory."""
    return build_smoke(smoke_workdir, "ch5")


@pytest.mark.slow
def test_smoke_builds_every_ch5_target(smoke_dir: Path) -> None:
    for target in ("figures/fig5_3.pdf", "figures/fig5_4.pdf", "figures/fig5_5.pdf"):
        pdf = smoke_dir / target
        assert pdf.is_file() and pdf.read_bytes()[:4] == b"%PDF" and pdf.stat().st_size > 10_000, target
        prov = json.loads((smoke_dir / target.replace(".pdf", ".provenance.json")).read_text())
        assert prov["config"]["budget"] == "smoke"
    for ext in ("csv", "md"):
        assert (smoke_dir / "tables" / f"table5_failures.{ext}").is_file()
    md = (smoke_dir / "tables" / "table5_failures.md").read_text()
    assert "budget `smoke`" in md and "| a | mpc_tuned |" in md and "| c | ours |" in md


@pytest.mark.slow
def test_smoke_aggregate_has_every_method_env_and_counter(smoke_dir: Path) -> None:
    budget = CFG["budgets"]["smoke"]
    df = pd.read_csv(smoke_dir / "results" / "smoke" / "ch5" / "fig5_3.csv")
    spec = CFG["figures"]["fig5_3"]
    assert set(df["method"]) == set(spec["methods"]) and set(df["env"]) == set(spec["tasks"])
    steps = list(range(budget["log_every"], budget["total_timesteps"] + 1, budget["log_every"]))
    assert len(df) == len(spec["methods"]) * len(spec["tasks"]) * len(steps)
    assert df[["goals", "collisions", "goals_collisions_ratio"]].notna().all().all()
    shielded = df[df["method"].isin(["ours", "mpc_tuned"])]
    assert (shielded.groupby(["method", "env"])["shield_solves"].max() == budget["total_timesteps"]).all()
    assert df[df["method"] == "ours"]["sup_w_obst_0"].notna().all()
    table = pd.read_csv(smoke_dir / "tables" / "table5_failures.csv")
    assert len(table) == 2 * 3 and (table["failures_per_1000"] >= 0).all()
    traj = pd.read_csv(smoke_dir / "results" / "smoke" / "ch5" / "fig5_5_trajectory.csv")
    assert len(traj) >= 1 and {"x", "y", "w_obst_0", "w_obst_3"} <= set(traj)


@pytest.mark.slow
def test_smoke_runs_keep_their_provenance(smoke_dir: Path) -> None:
    for env, method, seed in _runs("smoke"):
        run = smoke_dir / "results" / "smoke" / "ch5" / "runs" / env / method / f"seed{seed}"
        prov = json.loads((run / "provenance.json").read_text())
        assert (
            prov["budget"] == "smoke" and prov["config"]["env"] == env and prov["config"]["method"] == method
        )
        assert (run / "model.zip").is_file()
        assert (run / "supervisor.zip").is_file() == method.startswith("ours")


def test_paper_dry_run_lists_1m_steps_x_3_seeds_per_method_and_env(tmp_path: Path) -> None:
    proc = _snakemake("-n", "ch5", "--config", "budget=paper", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = proc.stdout + proc.stderr
    runs = _runs("paper")
    assert CFG["budgets"]["paper"]["seeds"] == [0, 1, 2]
    assert len(runs) == (5 * 3 + 1) * 3  # fig5_3: 5 methods x 3 envs; fig5_4 adds ours_goal in env (a)
    assert any(line.split()[:2] == ["ch5_train", str(len(runs))] for line in out.splitlines()), out[-2000:]
    assert out.count("1,000,000 env steps (budget paper)") == len(runs)
    for env, method, seed in runs:
        assert f"results/paper/ch5/runs/{env}/{method}/seed{seed}/train.csv" in out

"""The chapter-3 workflow end to end at budget=smoke, and the paper-scale job set in a SLURM dry run."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest
import yaml
from conftest import build_smoke
from conftest import snakemake as _snakemake

from chapters.ch3_mpc_guidance.variants import run_name

REPO = Path(__file__).resolve().parents[1]
CFG = yaml.safe_load((REPO / "workflow" / "config.yaml").read_text())["chapters"]["ch3"]
TARGETS = ("figures/fig3_5a.pdf", "figures/fig3_5b.pdf", "figures/fig3_5c.pdf", "tables/table3_3.md")


def _runs(prefix: str, budget: str) -> set[tuple[str, str, int]]:
    """(world, run name, seed) of every run the figures / table blocks starting with `prefix` need."""
    runs = set()
    for name, spec in CFG["figures"].items():
        if name.startswith(prefix):
            for world in spec["tasks"]:
                for method in spec["methods"]:
                    for variant in spec.get("variants", ["default"]):
                        runs |= {
                            (world, run_name(method, variant), s) for s in CFG["budgets"][budget]["seeds"]
                        }
    return runs


@pytest.fixture(scope="module")
def smoke_dir(smoke_workdir: Path) -> Path:
    """Every chapter-3 target (the `ch3` rule) at smoke, in the session's shared smoke directory."""
    return build_smoke(smoke_workdir, "ch3")


@pytest.mark.slow
def test_smoke_builds_every_chapter3_target(smoke_dir: Path) -> None:
    for target in TARGETS:
        path = smoke_dir / target
        assert path.is_file() and path.stat().st_size > 500, target
        prov = json.loads(path.with_name(path.stem + ".provenance.json").read_text())
        assert prov["config"]["budget"] == "smoke" if "fig" in target else prov["budget"] == "smoke"
    for panel in "abc":
        assert (smoke_dir / "figures" / f"fig3_5{panel}.pdf").read_bytes()[:4] == b"%PDF"


@pytest.mark.slow
def test_smoke_curves_have_every_run_and_the_guidance_columns(smoke_dir: Path) -> None:
    budget = CFG["budgets"]["smoke"]
    steps = list(range(budget["log_every"], budget["total_timesteps"] + 1, budget["log_every"]))
    for panel in "abc":
        df = pd.read_csv(smoke_dir / "results" / "smoke" / "ch3" / f"fig3_5{panel}.csv")
        spec = CFG["figures"][f"fig3_5{panel}"]
        assert set(df["method"]) == set(spec["methods"]) and set(df["world"]) == set(spec["tasks"])
        assert sorted(df["step"].unique()) == steps
        assert len(df) == len(_runs(f"fig3_5{panel}", "smoke")) * len(steps)
    c = pd.read_csv(smoke_dir / "results" / "smoke" / "ch3" / "fig3_5c.csv")
    assert set(c["variant"]) == set(CFG["figures"]["fig3_5c"]["variants"])
    last = c.groupby("variant")["mpc_episode_fraction"].last()
    assert last["selector.eps0=1.0"] == 1.0  # eps0 = 100% (decaying 0.5% per 4 episodes): all MPC here
    a = pd.read_csv(smoke_dir / "results" / "smoke" / "ch3" / "fig3_5a.csv")
    assert (a[a["method"] == "sac"]["mpc_solves"] == 0).all()  # the SAC baseline never calls the MPC


@pytest.mark.slow
def test_smoke_table3_3_has_every_block_and_the_thesis_values(smoke_dir: Path) -> None:
    evals = pd.read_csv(smoke_dir / "results" / "smoke" / "ch3" / "table3_3.csv")
    assert len(evals) == len(_runs("table3_3", "smoke"))
    rates = evals[["success_rate", "collision_rate", "timeout_rate"]].sum(axis=1)
    assert ((rates - 1).abs() < 1e-9).all() and (evals["n_goals"] == 70).all()
    table = pd.read_csv(smoke_dir / "tables" / "table3_3.csv")
    assert list(zip(table["world"], table["method"], strict=True)) == [
        ("static", "sac"), ("static", "mpc_sac"), ("static", "td3"), ("static", "mpc_td3"), ("static", "gps"),
        ("dynamic", "sac"), ("dynamic", "mpc_sac"), ("dynamic", "gps"), ("generalization", "mpc_sac"),
        ("sim2real", "mpc_sac"),
    ]  # fmt: skip
    md = (smoke_dir / "tables" / "table3_3.md").read_text()
    assert "budget `smoke`" in md and "| 97.2% |" in md and "85 ± 5%" in md  # thesis values beside ours
    run = smoke_dir / "results" / "smoke" / "ch3" / "runs" / "static" / "mpc_sac" / "seed0"
    prov = json.loads((run / "provenance.json").read_text())
    assert prov["budget"] == "smoke" and prov["config"]["method_config"]["selector"]["eps0"] == 0.25
    assert prov["git"]["commit"] and prov["config"]["teacher"]["mpc"] == {"jit": False}


def test_paper_dry_run_lists_7000_episodes_x_5_seeds_per_curve(tmp_path: Path) -> None:
    profile = str(REPO / "workflow" / "profiles" / "slurm")
    proc = _snakemake("-n", "ch3", "--config", "budget=paper", "--workflow-profile", profile, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = proc.stdout + proc.stderr
    runs = _runs("", "paper")
    # Fig. 3.5a (2 curves) + b (2) + c (6, one shared with a) + Table 3.3's further runs (td3, mpc_td3,
    # gps x 2, generalization, sim2real), each curve or row with 5 seeds
    assert len(runs) == (2 + 2 + 5 + 3 + 1 + 1 + 1) * 5
    assert {s for _, _, s in runs} == {0, 1, 2, 3, 4}
    assert any(line.split()[:2] == ["ch3_train", str(len(runs))] for line in out.splitlines()), out[-2000:]
    assert any(
        line.split()[:2] == ["ch3_eval", str(len(_runs("table3_3", "paper")))] for line in out.splitlines()
    )
    assert out.count("7,000,000 env steps (= 7,000 episodes of 1,000 steps) (budget paper)") == len(runs)
    assert "results/paper/ch3/runs/static/mpc_sac@selector.eps0=0.05/seed4/train.csv" in out
    assert "results/paper/ch3/runs/generalization/mpc_sac/seed4/eval.json" in out


def test_quick_dry_run_is_one_seed_and_a_nested_override_adds_one(tmp_path: Path) -> None:
    """Quick builds 15 runs; the README's nested `--config` override of one field doubles them."""
    counts = []
    for extra in ([], ["--config", 'chapters={"ch3": {"budgets": {"quick": {"seeds": [0, 1]}}}}']):
        proc = _snakemake("-n", "ch3", *extra, cwd=tmp_path)
        assert proc.returncode == 0, proc.stderr[-3000:]
        out = proc.stdout + proc.stderr
        counts.append(next(int(ln.split()[1]) for ln in out.splitlines() if ln.split()[:1] == ["ch3_train"]))
        assert out.count("40,000 env steps") == counts[-1]
    assert counts == [len(_runs("", "quick")), 2 * len(_runs("", "quick"))] == [15, 30]

"""The chapter-4 workflow end to end at budget=smoke, and the paper-scale job set in a dry run."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest
import yaml
from conftest import build_smoke, smoke_lock
from conftest import snakemake as _snakemake

REPO = Path(__file__).resolve().parents[1]
CFG = yaml.safe_load((REPO / "workflow" / "config.yaml").read_text())["chapters"]["ch4"]
TABLE_METHODS = ["ours", "masac", "maddpg", "dmpc", "ours_nompc", "masac_mpc", "maddpg_mpc"]
TRAINED = ["ours", "att", "masac", "maddpg", "masac_mpc", "maddpg_mpc"]


@pytest.fixture(scope="module")
def smoke_dir(smoke_workdir: Path) -> Path:
    """Every chapter-4 target and its reproduction section at smoke, in the shared smoke directory."""
    return build_smoke(smoke_workdir, "ch4", "results/smoke/ch4/reproduction.md")


@pytest.mark.slow
def test_smoke_builds_every_ch4_target(smoke_dir: Path) -> None:
    for fig in ("fig4_5", "fig4_6"):
        pdf = smoke_dir / "figures" / f"{fig}.pdf"
        assert pdf.is_file() and pdf.read_bytes()[:4] == b"%PDF" and pdf.stat().st_size > 10_000, fig
        prov = json.loads((smoke_dir / "figures" / f"{fig}.provenance.json").read_text())
        assert prov["config"]["budget"] == "smoke"
    for table in ("table4_1", "table4_2", "table4_3", "table4_4", "table4_5", "table4_8"):
        md = (smoke_dir / "tables" / f"{table}.md").read_text()
        assert "Budget `smoke`" in md and "| ---" in md, table
        assert (smoke_dir / "tables" / f"{table}.csv").is_file()
    md = (smoke_dir / "tables" / "table4_1.md").read_text()
    for label in ("Ours (ATT_MPC)", "MASAC", "MADDPG", "DMPC", "Ours without MPC", "MASAC (with MPC)"):
        assert f"| {label} |" in md, label
    assert "| 99.5 |" in md  # the thesis's value for ours sits beside ours


@pytest.mark.slow
def test_smoke_tables_count_every_trial(smoke_dir: Path) -> None:
    t1 = pd.read_csv(smoke_dir / "tables" / "table4_1.csv")
    assert list(t1["method"]) == TABLE_METHODS
    assert ((t1["success"] + t1["collision"] + t1["timeout"]).round(6) == 100.0).all()
    t8 = pd.read_csv(smoke_dir / "tables" / "table4_8.csv")
    assert list(t8["scenario"]) == ["robots_3", "robots_8"]
    trials = pd.read_csv(smoke_dir / "results" / "smoke" / "ch4" / "eval" / "teams" / "ours" / "seed0.csv")
    assert set(trials["n_robots"]) == {3, 8}
    t4 = pd.read_csv(smoke_dir / "tables" / "table4_4.csv")
    assert list(t4["method"]) == TABLE_METHODS and (t4["goals"].between(0, 100)).all()
    section = (smoke_dir / "results" / "smoke" / "ch4" / "reproduction.md").read_text()
    assert "## Chapter 4" in section and "### Claims" in section and "(table4_1)" in section


@pytest.mark.slow
def test_smoke_runs_log_episodes_and_keep_provenance(smoke_dir: Path) -> None:
    budget = CFG["budgets"]["smoke"]
    df = pd.read_csv(smoke_dir / "results" / "smoke" / "ch4" / "fig4_5.csv")
    assert set(df["method"]) == {"ours", "att"} and set(df["stage"]) == {"stage1", "stage2"}
    assert (df.groupby(["method", "stage"])["step"].max() == budget["total_timesteps"]).all()
    assert df[["formation_error", "goals", "mpc_penalty"]].notna().all().all()
    assert (df[df["method"] == "att"]["mpc_penalty"] == 0).all()  # no filter, no deviation
    for stage in ("stage1", "stage2"):
        for method in TRAINED:
            run = smoke_dir / "results" / "smoke" / "ch4" / "runs" / stage / method / "seed0"
            prov = json.loads((run / "provenance.json").read_text())
            assert prov["budget"] == "smoke" and prov["config"]["method"] == method
            assert (prov["config"]["init"] is None) == (stage == "stage1")
            filt = json.loads((run / "filter.json").read_text())
            assert filt["enabled"] == (method in ("ours", "masac_mpc", "maddpg_mpc"))
            assert (run / "model.pt").is_file()


def test_paper_dry_run_lists_two_stages_of_4000_episodes_x_3_seeds(tmp_path: Path) -> None:
    proc = _snakemake("-n", "ch4", "--config", "budget=paper", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = proc.stdout + proc.stderr
    assert CFG["budgets"]["paper"]["seeds"] == [0, 1, 2]
    n_runs = len(TRAINED) * 2 * 3
    assert any(line.split()[:2] == ["ch4_train", str(n_runs)] for line in out.splitlines()), out[-2000:]
    assert out.count("at most 4,000 episodes of <= 1,500 steps (budget paper)") == n_runs
    for method in TRAINED:
        for seed in (0, 1, 2):
            for stage in ("stage1", "stage2"):
                assert f"ch4: train {method}, {stage}, seed {seed}: 6,000,000 env steps" in out
    # 7 methods x 3 seeds (DMPC: 1) on goal suites + spath; ours on obstacles, teams; ours, MASAC on configs
    n_eval = (6 * 3 + 1) * 3 + 3 + 3 + 2 * 3
    assert any(line.split()[:2] == ["ch4_eval", str(n_eval)] for line in out.splitlines()), out[-2000:]


@pytest.mark.slow
def test_snakemake_report_collects_the_chapter4_figures_and_tables(smoke_dir: Path) -> None:
    import zipfile

    out = smoke_dir / "ch4_report.zip"
    with smoke_lock(smoke_dir):  # snakemake reads the directory's metadata: no build may run beside it
        proc = _snakemake("ch4", "--config", "budget=smoke", "--report", str(out), cwd=smoke_dir)
    assert proc.returncode == 0, proc.stderr[-3000:]
    names = zipfile.ZipFile(out).namelist()
    for name in ("fig4_5.pdf", "fig4_6.pdf", "table4_1.md", "table4_8.md"):
        assert any(n.endswith("/" + name) for n in names), name

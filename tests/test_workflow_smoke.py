"""The workflow end to end at budget=smoke, and the paper-scale job set in a SLURM dry run."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from conftest import build_smoke
from conftest import snakemake as _snakemake

from chapters.ch6_regulator.variants import run_name

REPO = Path(__file__).resolve().parents[1]
CFG = yaml.safe_load((REPO / "workflow" / "config.yaml").read_text())["chapters"]["ch6"]
VERDICTS = {"holds", "partly", "does not hold", "not built", "undetermined"}


@pytest.fixture(scope="module")
def smoke_dir(smoke_workdir: Path) -> Path:
    """Every chapter-6 target (the `ch6` rule) at smoke, in the session's shared smoke directory."""
    return build_smoke(smoke_workdir, "ch6")


@pytest.mark.slow
def test_smoke_pipeline_builds_fig6_3(smoke_dir: Path) -> None:
    pdf = smoke_dir / "figures" / "fig6_3.pdf"
    assert pdf.is_file() and pdf.read_bytes()[:4] == b"%PDF" and pdf.stat().st_size > 10_000
    prov = json.loads((smoke_dir / "figures" / "fig6_3.provenance.json").read_text())
    assert prov["config"]["budget"] == "smoke" and prov["git"]["commit"] is not None


@pytest.mark.slow
def test_smoke_pipeline_builds_fig6_4_with_the_tasks_own_rewards(smoke_dir: Path) -> None:
    assert (smoke_dir / "figures" / "fig6_4.pdf").stat().st_size > 10_000
    df = pd.read_csv(smoke_dir / "results" / "smoke" / "ch6" / "fig6_4.csv")
    spec = CFG["figures"]["fig6_4"]
    assert set(df["method"]) == set(spec["methods"]) and set(df["task"]) == {"BiGlucose", "CSTR"}
    # the agents train on rewards scaled by 1e-3, the logs keep the task's: CSTR loses ~100 per step
    cstr = df[(df["task"] == "CSTR") & df["episode_return"].notna()]
    assert cstr["episode_return"].max() < -500
    assert "srcpo" in set(df["method"]) and df[df["method"] == "srcpo"]["beta_0"].notna().any()


@pytest.mark.slow
@pytest.mark.parametrize("fig", ["fig6_5", "fig6_6"])
def test_smoke_pipeline_builds_the_ablation_figures(smoke_dir: Path, fig: str) -> None:
    pdf = smoke_dir / "figures" / f"{fig}.pdf"
    assert pdf.is_file() and pdf.stat().st_size > 10_000
    df = pd.read_csv(smoke_dir / "results" / "smoke" / "ch6" / f"{fig}.csv")
    spec = CFG["figures"][fig]
    assert set(df["variant"]) == set(spec.get("variants", ["default"]))
    assert set(df["method"]) == set(spec["methods"]) and set(df["task"]) == set(spec["tasks"])


@pytest.mark.slow
def test_smoke_pipeline_builds_fig6_7_and_table6_3(smoke_dir: Path) -> None:
    assert (smoke_dir / "figures" / "fig6_7.pdf").stat().st_size > 10_000
    act = pd.read_csv(smoke_dir / "results" / "smoke" / "ch6" / "fig6_7_actuation.csv")
    assert len(act) == 500 and {"raw_0", "rho_7", "scaled_7", "c_hat", "cost_to_go"} <= set(act)
    np.testing.assert_allclose(act["scaled_3"], act["raw_3"] * act["rho_3"], rtol=1e-4, atol=1e-6)
    table = pd.read_csv(smoke_dir / "tables" / "table6_3.csv")
    assert sorted(table["noise"].unique()) == [0.0, 0.025, 0.05, 0.1] and len(table) == 4 * 6
    md = (smoke_dir / "tables" / "table6_3.md").read_text()
    assert "budget `smoke`" in md and "| 1961 |" in md  # the thesis's 100k value beside ours


@pytest.mark.slow
@pytest.mark.parametrize("table", ["table6_1", "table6_2"])
def test_smoke_pipeline_builds_the_relative_tables(smoke_dir: Path, table: str) -> None:
    spec = CFG["figures"][table]
    df = pd.read_csv(smoke_dir / "tables" / f"{table}.csv")
    assert len(df) == (len(spec["methods"]) - 1) * len(spec["tasks"])
    row = df.iloc[0]
    expected = (row["return_ours"] - row["return_baseline"]) / abs(row["return_baseline"])
    assert row["relative_return"] == pytest.approx(expected)
    md = (smoke_dir / "tables" / f"{table}.md").read_text()
    assert "budget `smoke`" in md and ("27.33" in md if table == "table6_1" else "18.49" in md)
    assert "C_base / C_ours (above 1: the baseline violates more" in md and "`nan`: both are 0" in md


@pytest.mark.slow
def test_variant_runs_train_what_their_name_says(smoke_dir: Path) -> None:
    run = smoke_dir / "results" / "smoke" / "ch6" / "runs" / "Ant" / "sac_reg@regulator.lam=0.05" / "seed0"
    prov = json.loads((run / "provenance.json").read_text())
    assert prov["config"]["overrides"] == ["regulator.lam=0.05"]
    assert prov["config"]["method_config"]["regulator"]["lam"] == 0.05


@pytest.mark.slow
def test_smoke_runs_keep_their_provenance(smoke_dir: Path) -> None:
    spec, budget = CFG["figures"]["fig6_3"], CFG["budgets"]["smoke"]
    for task in spec["tasks"]:
        for method in spec["methods"]:
            for seed in budget["seeds"]:
                run = smoke_dir / "results" / "smoke" / "ch6" / "runs" / task / method / f"seed{seed}"
                prov = json.loads((run / "provenance.json").read_text())
                assert prov["budget"] == "smoke" and prov["seed"] == seed
                assert prov["config"]["task"] == task and prov["config"]["method"] == method
                assert prov["git"]["commit"] and prov["packages"]["torch"] and prov["config_hash"]
                assert prov["wall_time_s"] > 0
                assert (run / "model.zip").is_file()


@pytest.mark.slow
def test_smoke_aggregate_has_one_row_per_run_and_logged_step(smoke_dir: Path) -> None:
    spec, budget = CFG["figures"]["fig6_3"], CFG["budgets"]["smoke"]
    df = pd.read_csv(smoke_dir / "results" / "smoke" / "ch6" / "fig6_3.csv")
    steps = list(range(budget["log_every"], budget["total_timesteps"] + 1, budget["log_every"]))
    expected = len(spec["tasks"]) * len(spec["methods"]) * len(budget["seeds"]) * len(steps)
    assert len(df) == expected
    assert not df.duplicated(["method", "task", "seed", "step"]).any()
    assert sorted(df["step"].unique()) == steps
    assert df.groupby(["method", "task"])["episode_return"].apply(lambda s: s.notna().any()).all()


@pytest.mark.slow
def test_reproduction_report_builds_from_the_smoke_artefacts(smoke_dir: Path) -> None:
    build_smoke(smoke_dir, "reports/reproduction.md")  # (under the smoke lock, as every build there)
    text = (smoke_dir / "reports" / "reproduction.md").read_text()
    assert "| ch6 | `figures/fig6_4.pdf` | yes | smoke |" in text
    assert "| ch5 | `figures/fig5_3.pdf` | yes | smoke |" in text
    assert "| ch3 | `tables/table3_3.md` | yes | smoke |" in text
    assert "| ch4 | `tables/table4_8.md` | yes | smoke |" in text
    order = [text.index(f"## Chapter {n}") for n in (3, 4, 5, 6)]
    assert order == sorted(order)
    claims = [line for line in text.splitlines() if line.startswith("- **")]
    assert len(claims) >= 10 and all(line.split("**")[1] in VERDICTS for line in claims)
    assert "thesis: 23 of 25" in text  # Table 6.1's thesis cells with positive return improvement


@pytest.mark.slow
def test_chapter6_notebook_executes_on_the_smoke_artefacts(smoke_dir: Path) -> None:
    import nbclient
    import nbformat

    nb = nbformat.read(REPO / "notebooks" / "ch6.ipynb", as_version=4)
    assert all(not c.get("outputs") for c in nb.cells if c.cell_type == "code")  # stored without outputs
    os.environ.update(REPRO_ROOT=str(smoke_dir), REPRO_BUDGET="smoke")
    try:
        client = nbclient.NotebookClient(nb, timeout=600, resources={"metadata": {"path": str(REPO)}})
        client.execute()
    finally:
        for key in ("REPRO_ROOT", "REPRO_BUDGET"):
            os.environ.pop(key, None)
    text = "".join(o.get("text", "") for c in nb.cells for o in c.get("outputs", []))
    assert "is missing" not in text and "mean rho per joint" in text
    images = sum("image/png" in o.get("data", {}) for c in nb.cells for o in c.get("outputs", []))
    assert images >= 3  # Figs. 6.3/6.4 re-plotted and the demo: inline, not swallowed by the Agg backend


def _paper_runs() -> set[tuple[str, str, int]]:
    """Every (task, run name, seed) that the chapter-6 figures and tables need at the paper budget."""
    runs = set()
    for spec in CFG["figures"].values():
        for task in spec["tasks"]:
            for method in spec["methods"]:
                for variant in spec.get("variants", ["default"]):
                    runs |= {(task, run_name(method, variant), s) for s in CFG["budgets"]["paper"]["seeds"]}
    return runs


def test_paper_dry_run_on_slurm_lists_the_full_job_set(tmp_path: Path) -> None:
    proc = _snakemake(
        "-n",
        "ch6",
        "--config",
        "budget=paper",
        "--workflow-profile",
        str(REPO / "workflow" / "profiles" / "slurm"),
        cwd=tmp_path,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = proc.stdout + proc.stderr
    runs = _paper_runs()
    assert len(runs) == 7 * 5 * 3 + 5 * 2 * 3 + 8 * 3 + 5 * 3 + 3 * 3  # figs 6.3, 6.4, 6.5, 6.6, table 6.3
    assert any(line.split()[:2] == ["ch6_train", str(len(runs))] for line in out.splitlines()), out[-2000:]
    assert "results/paper/ch6/runs/Humanoid/td3_reg/seed2/train.csv" in out
    assert "results/paper/ch6/runs/CSTR/srcpo/seed2/train.csv" in out
    control = sum(task in ("BiGlucose", "CSTR") for task, _, _ in runs)
    assert out.count("1,000,000 env steps (budget paper)") == len(runs) - control
    for steps in ("30,000", "45,000"):  # BiGlucose, CSTR: the RL-AR step counts
        assert out.count(f"{steps} env steps (budget paper)") == control // 2


def test_bad_budget_fails_before_any_job(tmp_path: Path) -> None:
    proc = _snakemake("-n", "figures/fig6_3.pdf", "--config", "budget=huge", cwd=tmp_path)
    assert proc.returncode != 0
    out = proc.stdout + proc.stderr
    assert "'budget': Input should be 'smoke', 'quick', 'evidence' or 'paper' (got 'huge')" in out

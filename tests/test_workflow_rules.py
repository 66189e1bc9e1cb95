"""The workflow's rules: every job logs to a file, light rules stay local, the budget wildcard is the level
in force, and runs longer than a cluster's job limit train in resumable segments."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from conftest import snakemake

from chapters.common.budget import load_workflow_config

REPO = Path(__file__).resolve().parents[1]
RULES = sorted((REPO / "workflow" / "rules").glob("*.smk"))
HEAVY = {"ch3_train", "ch3_eval", "ch4_train", "ch4_eval", "ch5_train", "ch6_train"}


def _rules() -> dict[str, str]:
    out = {}
    for path in RULES:
        for block in re.split(r"(?m)^(?=rule )", path.read_text())[1:]:
            out[block.split(":")[0][5:]] = block
    return out


def _localrules() -> set[str]:
    names: set[str] = set()
    for path in RULES:
        for body in re.findall(r"(?m)^localrules:\n((?:    .*\n?)+)", path.read_text()):
            names |= {n.strip() for n in re.sub(r"#.*", "", body).replace("\n", ",").split(",") if n.strip()}
    return names


def test_every_rule_that_runs_something_has_a_log() -> None:
    missing = [name for name, block in _rules().items() if "    shell:" in block and "    log:" not in block]
    assert missing == []


def test_every_rule_but_training_and_evaluation_is_local() -> None:
    assert set(_rules()) - HEAVY == _localrules()


def test_segments_cover_a_run_longer_than_the_job_limit() -> None:
    raw = {"chapters": {}, "max_job_minutes": 1440, "segment_margin_minutes": 10}
    cfg = load_workflow_config(raw)
    assert cfg.job_minutes(4440) == 1440 and cfg.job_minutes(60) == 60
    assert cfg.segment_minutes() == 1430 and cfg.segments_needed(4440) == 4
    none = load_workflow_config({"chapters": {}})
    assert none.segment_minutes() is None and none.segments_needed(10_000) == 1
    with pytest.raises(ValueError, match="segment_margin_minutes"):
        load_workflow_config({**raw, "segment_margin_minutes": 1440})


def test_a_budget_other_than_the_one_in_force_has_no_rule(tmp_path: Path) -> None:
    proc = snakemake("-n", "results/paper/ch6/runs/Ant/ppo_pid/seed0/train.csv", "--config", "budget=smoke",
                     cwd=tmp_path)  # fmt: skip
    assert proc.returncode != 0 and "MissingRuleException" in proc.stdout + proc.stderr


@pytest.mark.slow
def test_a_run_longer_than_the_job_limit_trains_in_segments(tmp_path: Path) -> None:
    """Jobs of 6 s: each segment checkpoints and exits 75, snakemake retries, the next one resumes."""
    target = "results/smoke/ch6/runs/SpeedLimit1D/sac_reg/seed0/train.csv"
    over = ('chapters={"ch6": {"budgets": {"smoke": {"total_timesteps": 600, "learning_starts": 100,'
            ' "log_every": 50, "eval_every": 300, "checkpoint_every": 300}}}}')  # fmt: skip
    proc = snakemake(target, "-c1", "--config", "budget=smoke", "max_job_minutes=0.2",
                     "segment_margin_minutes=0.1", over, cwd=tmp_path)  # fmt: skip
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    prov = json.loads((tmp_path / target).with_name("provenance.json").read_text())
    assert prov["total_timesteps"] == 600 and len(prov["segments"]) >= 2
    starts = [s["start_step"] for s in prov["segments"]]
    assert starts == sorted(starts) and starts[0] == 0
    steps = [int(r.split(",")[0]) for r in (tmp_path / target).read_text().splitlines()[1:]]
    assert steps == list(range(50, 601, 50))


def test_runtime_requests_cover_the_slowest_measured_runs() -> None:
    """SLURM kills a job at its runtime: the quick request must exceed what each method took here
    (ch6 README / main README: SEDITOR up to 23 min, SAC-Reg / TD3-Reg up to 15 min for 10k steps)."""
    cfg = load_workflow_config(REPO / "workflow" / "config.yaml")
    ch6 = cfg.chapters["ch6"]
    steps = ch6.budgets["quick"].total_timesteps
    for method, measured_min in {"seditor": 23, "sac_reg": 15, "td3_reg": 15, "ppo_pid": 3}.items():
        assert 2 * steps / ch6.steps_per_s(method) / 60 > measured_min, method


def test_evidence_budget_builds_each_chapters_evidence_runs_with_three_seeds(tmp_path: Path) -> None:
    """`snakemake evidence --config budget=evidence`: per chapter, its evidence methods x tasks x seeds."""
    proc = snakemake("-n", "evidence", "--config", "budget=evidence", "-q", "rules", cwd=tmp_path)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    counts = dict(re.findall(r"(?m)^(\w+)\s+(\d+)$", proc.stdout))
    wf = load_workflow_config(REPO / "workflow" / "config.yaml")
    for name in ("ch3", "ch4", "ch5", "ch6"):
        spec, seeds = wf.chapters[name].evidence, wf.chapters[name].budgets["evidence"].seeds
        assert int(counts[f"{name}_train"]) == len(spec.methods) * len(spec.tasks) * len(seeds), name
        assert counts[f"{name}_evidence_claims"] == "1"
    assert counts["evidence"] == "1" and int(counts["ch3_eval"]) == int(counts["ch3_train"])

"""Paper-budget runtime requests (issue 32): the SLURM profile caps every training job at a day (longer runs
train in segments), the command line changes or drops that cap, and chapter 4, which ends by episodes,
asks for its episodes x the measured episode length instead of its 6M-step cap. Read from snakemake's own
dry run through the CLI (a dry run does not print resources of rules with a message, so a hook does)."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

from chapters.common.budget import Budget, ChapterWorkflow, load_workflow_config

REPO = Path(__file__).resolve().parents[1]
PROFILE = REPO / "workflow" / "profiles" / "slurm"
TRAIN_RULES = {"ch3_train", "ch4_train", "ch5_train", "ch6_train"}
#: snakemake's CLI (profile parsing included) with each dry-run training job printed as one JSON line.
HOOK = """
import json, sys
import snakemake.executors.dryrun as dryrun
from snakemake.cli import main
run_job = dryrun.Executor.run_job
def report(self, job):
    if job.rule.name.endswith("_train"):
        row = {"rule": job.rule.name, "wildcards": dict(job.wildcards_dict), "runtime": job.resources.runtime,
               "retries": job.restart_times, "segment": getattr(job.params, "segment", "")}
        print("JOB=" + json.dumps(row, sort_keys=True), flush=True)
    return run_job(self, job)
dryrun.Executor.run_job = report
sys.argv = ["snakemake", *sys.argv[1:]]
main()
"""
Jobs = dict[str, dict]


def _segment_min(job: dict) -> float | None:
    """The minutes a job's trainer stops after (`--max-runtime-min`), None where it has no limit."""
    return float(job["segment"].removeprefix("--max-runtime-min ")) if job["segment"] else None


def _train_jobs(workdir: Path, *args: str, profile: bool) -> Jobs:
    """The training jobs of a dry run, keyed by rule and wildcards; with or without the SLURM profile."""
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    cmd = [sys.executable, "-c", HOOK, *args, "-s", str(REPO / "Snakefile"), "-d", str(workdir), "-n",
           "--quiet", "rules", *(["--workflow-profile", str(PROFILE)] if profile else [])]  # fmt: skip
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=workdir)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-3000:]
    rows = [json.loads(line[4:]) for line in proc.stdout.splitlines() if line.startswith("JOB=")]
    assert rows, proc.stdout[-2000:]
    return {f"{r['rule']} {json.dumps(r['wildcards'], sort_keys=True)}": r for r in rows}


@pytest.fixture(scope="module")
def local_paper(tmp_path_factory: pytest.TempPathFactory) -> Jobs:
    """Every paper training job without the profile: each asks for its whole estimated run (no cap)."""
    return _train_jobs(tmp_path_factory.mktemp("local"), "all", "--config", "budget=paper", profile=False)


def test_slurm_profile_caps_every_paper_training_job_at_a_day(local_paper: Jobs, tmp_path: Path) -> None:
    """`--config budget=paper` with the profile: no job asks for more than 1,440 min, each longer run trains
    in 1,430-min segments and has the retries to cover its estimate; local runs keep the whole estimate."""
    slurm = _train_jobs(tmp_path, "all", "--config", "budget=paper", profile=True)
    assert set(slurm) == set(local_paper) and {r["rule"] for r in slurm.values()} == TRAIN_RULES
    assert max(r["runtime"] for r in local_paper.values()) > 1440  # the profile's cap is what changes this
    assert all(_segment_min(r) is None for r in local_paper.values())
    for key, job in slurm.items():
        whole = local_paper[key]["runtime"]
        assert job["runtime"] == min(whole, 1440) and _segment_min(job) == 1430, key
        assert (job["retries"] + 1) * 1430 >= whole, key


def test_the_command_line_changes_or_drops_the_profiles_cap(local_paper: Jobs, tmp_path: Path) -> None:
    """With the profile, `--config max_job_minutes=2880` gives two-day jobs, `max_job_minutes=null` none."""
    target = "figures/fig4_5.pdf"  # ch4's runs: the longest estimates (a cap of 2,880 still segments them)
    two_days = _train_jobs(tmp_path, target, "--config", "budget=paper", "max_job_minutes=2880", profile=True)
    assert all(r["runtime"] == 2880 and _segment_min(r) == 2870 for r in two_days.values())
    uncapped = _train_jobs(tmp_path, target, "--config", "budget=paper", "max_job_minutes=null", profile=True)
    assert uncapped.keys() == two_days.keys()
    for key, job in uncapped.items():
        assert job["runtime"] == local_paper[key]["runtime"] > 2880 and _segment_min(job) is None, key


def _ch4_request(length: float) -> int:
    """What a ch4 paper job should ask for: 2 x episodes x episode length at the measured rate, in minutes."""
    ch4 = load_workflow_config(REPO / "workflow" / "config.yaml").chapters["ch4"]
    paper = ch4.budgets["paper"]
    return math.ceil(2 * paper.total_episodes * length / ch4.steps_per_s("ours") / 60)


def test_ch4_request_counts_episodes_times_the_episode_length(local_paper: Jobs, tmp_path: Path) -> None:
    """The ch4 paper request follows `train_episode_steps` (680 configured; 340 given here), not the cap."""
    configured = load_workflow_config(REPO / "workflow" / "config.yaml").chapters["ch4"].train_episode_steps
    ch4 = {k: r for k, r in local_paper.items() if r["rule"] == "ch4_train"}
    assert ch4 and all(r["runtime"] == _ch4_request(configured) for r in ch4.values())
    over = 'chapters={"ch4": {"train_episode_steps": 340}}'
    shorter = _train_jobs(tmp_path, "figures/fig4_6.pdf", "--config", "budget=paper", over, profile=False)
    assert shorter and _ch4_request(340) < _ch4_request(configured)
    assert all(r["runtime"] == _ch4_request(340) for r in shorter.values())
    assert _ch4_request(configured) < math.ceil(2 * 6_000_000 / 5 / 60)  # below what the step cap asked


def test_expected_steps_are_episodes_times_length_within_both_caps() -> None:
    """Episode-bounded budgets: episodes x the measured length, the length within max_episode_steps and the
    total within total_timesteps; a budget without total_episodes (or no measured length) keeps its cap."""
    scale = {"seeds": [0], "learning_starts": 0, "log_every": 10, "eval_every": 10, "eval_episodes": 1,
             "checkpoint_every": 10}  # fmt: skip
    budget = Budget(total_timesteps=6_000_000, total_episodes=4000, max_episode_steps=1500, **scale)
    chapter = {"method_config": "x.yaml", "budgets": {}}
    assert ChapterWorkflow(**chapter, train_episode_steps=680).expected_steps(budget) == 2_720_000
    assert ChapterWorkflow(**chapter, train_episode_steps=2000).expected_steps(budget) == 6_000_000
    capped = budget.model_copy(update={"max_episode_steps": 500})
    assert ChapterWorkflow(**chapter, train_episode_steps=680).expected_steps(capped) == 2_000_000
    assert ChapterWorkflow(**chapter).expected_steps(budget) == 6_000_000
    steps = Budget(total_timesteps=1_000_000, **scale)
    assert ChapterWorkflow(**chapter, train_episode_steps=680).expected_steps(steps) == 1_000_000

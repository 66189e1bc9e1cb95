"""The SLURM profile on a real single-node SLURM cluster on this machine (.ci/slurm/start.sh).

One chapter-6 smoke training run goes through `--workflow-profile workflow/profiles/slurm`: sbatch
submits it, slurmd runs it, the plugin sees it finish via squeue (no accounting here). Account and
partition reach the profile the documented way, through SBATCH_ACCOUNT / SBATCH_PARTITION.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(
        shutil.which("sbatch") is None,
        reason="SLURM is not installed (no sbatch); .ci/slurm/install.sh installs slurm-wlm and munge",
    ),
]

CI = REPO / ".ci" / "slurm"
CONF = Path(os.environ.get("SLURM_CI_CONF_DIR", "/etc/slurm")) / "slurm.conf"
PARTITION = os.environ.get("SLURM_CI_PARTITION", "debug")
ACCOUNT = "ci"  # any name: without accounting SLURM records it and checks nothing
RUN = "results/smoke/ch6/runs/Ant/ppo_pid/seed0"  # a few seconds of PPO-PID on Ant
TARGET = f"{RUN}/train.csv"


def _run(script: Path, timeout: float) -> subprocess.CompletedProcess:
    return subprocess.run([str(script)], capture_output=True, text=True, timeout=timeout)


@pytest.fixture(scope="module")
def slurm_cluster():
    """munged, slurmctld and slurmd started by .ci/slurm/start.sh, stopped by stop.sh at the end."""
    if os.geteuid() != 0:
        pytest.skip("the single-node test cluster (.ci/slurm/start.sh) runs its daemons as root")
    if CONF.exists() and "written by .ci/slurm/start.sh" not in CONF.read_text():
        pytest.skip(f"{CONF} belongs to a real SLURM installation; set SLURM_CI_CONF_DIR to another folder")
    start = _run(CI / "start.sh", timeout=180)
    try:
        if start.returncode != 0:
            pytest.fail(f"start.sh failed:\n{start.stdout}\n{start.stderr}")
        yield
    finally:
        stop = _run(CI / "stop.sh", timeout=120)
        assert stop.returncode == 0, stop.stdout + stop.stderr


def test_smoke_run_through_slurm_profile(slurm_cluster, tmp_path):
    env = {
        **os.environ,
        "PYTHONPATH": str(REPO),
        "SBATCH_ACCOUNT": ACCOUNT,
        "SBATCH_PARTITION": PARTITION,
        **({"SLURM_CONF": str(CONF)} if str(CONF) != "/etc/slurm/slurm.conf" else {}),
    }
    # this interpreter (the venv's) runs snakemake; the rules call sys.executable, and sbatch exports the
    # submitting environment (PATH, PYTHONPATH), so the job runs in the same venv
    cmd = [
        sys.executable, "-m", "snakemake", "-s", str(REPO / "Snakefile"), "-d", str(tmp_path),
        "--workflow-profile", str(REPO / "workflow" / "profiles" / "slurm"),
        "--config", "budget=smoke",
        "--slurm-keep-successful-logs",  # the plugin deletes a successful job's SLURM log otherwise
        "--slurm-init-seconds-before-status-checks", "5",  # default 40 s: a fast first squeue
        TARGET,
    ]  # fmt: skip
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=600)
    log = proc.stdout + proc.stderr
    assert proc.returncode == 0, log[-5000:]

    # (a) the artefact
    train_csv = tmp_path / TARGET
    assert train_csv.is_file() and train_csv.stat().st_size > 0, log[-3000:]

    # (b) it went through sbatch: the plugin's submission line, its SLURM log, and slurmctld's record
    submitted = re.findall(r"submitted with SLURM jobid (\d+)", log)
    assert len(submitted) == 1, log[-3000:]
    jobid = submitted[0]
    slurm_logs = list((tmp_path / ".snakemake" / "slurm_logs" / "rule_ch6_train").rglob(f"{jobid}.log"))
    assert slurm_logs, f"no SLURM log for job {jobid} under .snakemake/slurm_logs/rule_ch6_train"
    assert "Finished jobid" in slurm_logs[0].read_text()
    job = subprocess.run(["scontrol", "show", "job", jobid], capture_output=True, text=True, env=env)
    assert job.returncode == 0, job.stderr  # slurmctld keeps a finished job for MinJobAge (300 s)
    assert "JobState=COMPLETED" in job.stdout, job.stdout
    assert f"Partition={PARTITION}" in job.stdout, job.stdout
    assert f"Account={ACCOUNT}" in job.stdout, job.stdout

    # (c) the run's provenance
    assert (tmp_path / RUN / "provenance.json").is_file()

"""The training entry point as the workflow calls it: SIGTERM saves a checkpoint, a rerun resumes."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import yaml

from chapters.common.run_dir import RunDir

REPO = Path(__file__).resolve().parents[1]


def _budget_file(tmp_path: Path) -> Path:
    cfg = yaml.safe_load((REPO / "workflow" / "config.yaml").read_text())
    cfg["chapters"]["ch6"]["budgets"]["smoke"].update(
        total_timesteps=1000, learning_starts=900, log_every=100, eval_every=500, checkpoint_every=100
    )
    path = tmp_path / "config.yaml"
    path.write_text(yaml.safe_dump(cfg))
    return path


def _cmd(budget_file: Path, out: Path) -> list[str]:
    args = "--method sac_reg --task SpeedLimit1D --seed 0 --budget smoke --no-progress".split()
    return [sys.executable, "-m", "chapters.ch6_regulator.train", *args, "--budget-file", str(budget_file),
            "--out", str(out)]  # fmt: skip


def test_sigterm_checkpoints_and_rerun_resumes(tmp_path: Path) -> None:
    budget_file, out = _budget_file(tmp_path), tmp_path / "run"
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    proc = subprocess.Popen(_cmd(budget_file, out), env=env, cwd=REPO, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 120
    while RunDir(out).latest_checkpoint() is None and time.time() < deadline and proc.poll() is None:
        time.sleep(0.2)
    assert RunDir(out).latest_checkpoint() is not None, "no checkpoint was written"
    proc.send_signal(signal.SIGTERM)
    proc.wait(timeout=60)
    assert proc.returncode != 0
    stopped_at = json.loads((RunDir(out).latest_checkpoint() / "state.json").read_text())["step"]
    assert 100 <= stopped_at < 1000
    assert not (out / "train.csv").exists()

    done = subprocess.run(_cmd(budget_file, out), env=env, cwd=REPO, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr[-2000:]
    prov = json.loads((out / "provenance.json").read_text())
    assert prov["resumed_from"] == stopped_at and prov["total_timesteps"] == 1000
    steps = [int(line.split(",")[0]) for line in (out / "train.csv").read_text().splitlines()[1:]]
    assert steps == list(range(100, 1001, 100))

"""The run directory cannot be corrupted: one trainer at a time, no orphans, atomic checkpoints with a
fallback, provenance per segment, segments that end at a time limit, on-policy runs that stop on budget."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import gymnasium as gym
import pandas as pd
import pytest
import yaml
from conftest import InterruptAt

from chapters.ch6_regulator import SACReg
from chapters.ch6_regulator.baselines import PPOPID
from chapters.common.run_dir import RunDir
from chapters.common.run_session import (
    EXIT_SEGMENT,
    CodeChangedError,
    RunLockedError,
    RunSession,
    SegmentEnd,
)
from chapters.common.training import train_run

REPO = Path(__file__).resolve().parents[1]


def _sac_run(root, budget, env, **kw):
    return train_run(
        root,
        config={"method": "sac_reg", "task": "SpeedLimit1D"},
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
        **kw,
    )


def test_a_second_trainer_on_the_same_run_directory_is_refused(tmp_path: Path) -> None:
    with RunSession(tmp_path / "run", {"a": 1}):
        with pytest.raises(RunLockedError, match=f"pid {os.getpid()}"):
            with RunSession(tmp_path / "run", {"a": 1}, lock_wait_s=0.3):
                pass
    with RunSession(tmp_path / "run", {"a": 1}, lock_wait_s=0.3):  # released on exit
        pass


def test_the_trainer_stops_when_the_workflow_that_started_it_dies(tmp_path: Path) -> None:
    parent = subprocess.Popen(["sleep", "60"])
    try:
        with pytest.raises(KeyboardInterrupt):
            with RunSession(tmp_path / "run", {}, watch_pid=parent.pid, poll_s=0.05):
                parent.kill()
                parent.wait()
                time.sleep(5)  # the watchdog's SIGTERM interrupts this
    finally:
        parent.kill()


def test_a_killed_snakemake_leaves_no_orphan_trainer(tmp_path: Path) -> None:
    """The trainer of a job outlives a SIGKILLed snakemake only until its watchdog notices: it then
    checkpoints and exits, and the rerun resumes from that checkpoint with every row once."""
    cfg = yaml.safe_load((REPO / "workflow" / "config.yaml").read_text())
    cfg["chapters"]["ch6"]["budgets"]["smoke"].update(
        total_timesteps=1000, learning_starts=900, log_every=100, eval_every=500, checkpoint_every=100
    )
    (tmp_path / "wf.yaml").write_text(yaml.safe_dump(cfg))
    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "chapters.ch6_regulator.train", "--method", "sac_reg",
           "--task", "SpeedLimit1D", "--seed", "0", "--budget", "smoke",
           "--budget-file", str(tmp_path / "wf.yaml"), "--no-progress",
           "--out", str(out)]  # fmt: skip
    fake_snakemake = subprocess.Popen(["sleep", "120"])
    # (code edits between the two processes are not what this test is about)
    env = {**os.environ, "PYTHONPATH": str(REPO), "REPRO_PARENT_PID": str(fake_snakemake.pid),
           "REPRO_ALLOW_CODE_CHANGE": "1"}  # fmt: skip
    trainer = subprocess.Popen(
        cmd, env=env, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
    )
    deadline = time.time() + 120
    while RunDir(out).latest_checkpoint() is None and time.time() < deadline and trainer.poll() is None:
        time.sleep(0.2)
    fake_snakemake.kill()
    fake_snakemake.wait()
    trainer.wait(timeout=60)
    assert trainer.returncode != 0
    assert "parent process" in trainer.stdout.read()
    assert not (out / "train.csv").exists()

    env.pop("REPRO_PARENT_PID")
    done = subprocess.run(cmd, env=env, cwd=REPO, capture_output=True, text=True)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    log = pd.read_csv(out / "train.csv")
    assert log["step"].tolist() == list(range(100, 1001, 100))


def test_checkpoints_are_atomic_and_an_unreadable_one_falls_back(tmp_path, tiny_budget, capsys) -> None:
    run = RunDir(tmp_path / "run")
    with pytest.raises(KeyboardInterrupt):
        _sac_run(run.root, tiny_budget, InterruptAt(gym.make("SpeedLimit1D-v0"), 250))
    kept = sorted(p.name for p in run.ckpt.glob("step_*"))
    assert kept == ["step_000000000200", "step_000000000249"]  # the newest and the one before
    newest = run.latest_checkpoint()
    (newest / "model.zip").write_bytes(b"PK\x03\x04 truncated by a full disk")
    (run.ckpt / ".tmp-12345").mkdir()  # a checkpoint whose write was killed: never read
    (run.ckpt / ".tmp-12345" / "state.json").write_text("{")

    model = _sac_run(run.root, tiny_budget, gym.make("SpeedLimit1D-v0"))
    assert "cannot be loaded" in capsys.readouterr().out
    assert model.num_timesteps == tiny_budget.total_timesteps
    prov = json.loads(run.provenance.read_text())
    assert prov["resumed_from"] == 200
    assert [s["start_step"] for s in prov["segments"]] == [0, 200]
    assert pd.read_csv(run.log)["step"].tolist() == list(range(50, 301, 50))
    assert not run.ckpt.exists()


def test_a_resume_on_other_code_is_refused_unless_allowed(tmp_path, tiny_budget, monkeypatch) -> None:
    run = RunDir(tmp_path / "run")
    with pytest.raises(KeyboardInterrupt):
        _sac_run(run.root, tiny_budget, InterruptAt(gym.make("SpeedLimit1D-v0"), 170))
    state_file = run.latest_checkpoint() / "state.json"
    state = json.loads(state_file.read_text())
    state["code"] = {"commit": "0" * 40, "dirty": False, "diff": None}
    state_file.write_text(json.dumps(state))
    with pytest.raises(CodeChangedError, match="REPRO_ALLOW_CODE_CHANGE"):
        _sac_run(run.root, tiny_budget, gym.make("SpeedLimit1D-v0"))
    monkeypatch.setenv("REPRO_ALLOW_CODE_CHANGE", "1")
    _sac_run(run.root, tiny_budget, gym.make("SpeedLimit1D-v0"))
    prov = json.loads(run.provenance.read_text())
    assert prov["resumed_from"] == 169 and len(prov["segments"]) == 2


def test_a_segment_ends_at_its_time_limit_and_the_next_resumes(tmp_path, tiny_budget) -> None:
    run = RunDir(tmp_path / "run")
    with pytest.raises(SegmentEnd):
        _sac_run(run.root, tiny_budget, gym.make("SpeedLimit1D-v0"), max_runtime_s=0.0)
    first = json.loads((run.latest_checkpoint() / "state.json").read_text())["step"]
    assert first == 1 and not run.log.exists()
    _sac_run(run.root, tiny_budget, gym.make("SpeedLimit1D-v0"))
    prov = json.loads(run.provenance.read_text())
    assert prov["resumed_from"] == 1 and prov["total_timesteps"] == 300
    assert not prov["code_changed_between_segments"]


def test_the_entry_point_exits_75_at_its_time_limit(tmp_path: Path) -> None:
    cfg = yaml.safe_load((REPO / "workflow" / "config.yaml").read_text())
    (tmp_path / "wf.yaml").write_text(yaml.safe_dump(cfg))
    cmd = [sys.executable, "-m", "chapters.ch6_regulator.train", "--method", "ppo_pid",
           "--task", "SpeedLimit1D", "--seed", "0", "--budget", "smoke",
           "--budget-file", str(tmp_path / "wf.yaml"), "--no-progress",
           "--out", str(tmp_path / "run"), "--max-runtime-min", "0"]  # fmt: skip
    proc = subprocess.run(
        cmd, env={**os.environ, "PYTHONPATH": str(REPO)}, cwd=REPO, capture_output=True, text=True
    )
    assert proc.returncode == EXIT_SEGMENT, proc.stderr[-2000:]
    assert "rerun to resume" in proc.stdout
    assert RunDir(tmp_path / "run").latest_checkpoint() is not None


def test_on_policy_runs_stop_at_the_budget(tmp_path, tiny_budget) -> None:
    """SB3 finishes a rollout past `total_timesteps` (4,096 for 3,000 at n_steps 2,048); ours stop on it."""
    model = train_run(
        tmp_path / "run",
        config={"method": "ppo_pid"},
        budget=tiny_budget,
        budget_name="smoke",
        seed=0,
        make_model=lambda e: PPOPID("MlpPolicy", e, n_steps=128, batch_size=64, n_epochs=1, seed=0),
        algo_class=PPOPID,
        env=gym.make("SpeedLimit1D-v0"),
        eval_env=gym.make("SpeedLimit1D-v0"),
        device="cpu",
        progress=False,
    )
    assert model.num_timesteps == tiny_budget.total_timesteps == 300
    run = RunDir(tmp_path / "run")
    assert json.loads(run.provenance.read_text())["total_timesteps"] == 300
    assert pd.read_csv(run.log)["step"].max() == 300


def test_sigterm_handler_is_restored_after_the_session(tmp_path: Path) -> None:
    before = signal.getsignal(signal.SIGTERM)
    with RunSession(tmp_path / "run", {}):
        assert signal.getsignal(signal.SIGTERM) is not before
    assert signal.getsignal(signal.SIGTERM) is before


def test_untracked_source_files_count_as_dirty(tmp_path: Path) -> None:
    from chapters.common.provenance import git_info

    def git(*args: str) -> None:
        subprocess.run(["git", *args], cwd=tmp_path, check=True, capture_output=True)

    git("init", "-q")
    (tmp_path / ".gitignore").write_text("results/\n")
    git("add", ".gitignore")
    git("-c", "user.email=a@b", "-c", "user.name=a", "commit", "-qm", "init")
    (tmp_path / "results").mkdir()
    (tmp_path / "results" / "x.csv").write_text("1")  # ignored outputs do not make the tree dirty
    (tmp_path / "jit_tmpAbC.c").write_text("/* CasADi JIT scratch */")  # nor do scratch files
    (tmp_path / "notes.txt").write_text("not source")
    clean = git_info(tmp_path)
    assert clean["dirty"] is False and clean["diff"] is None
    (tmp_path / "new_module.py").write_text("x = 1\n")
    first = git_info(tmp_path)
    assert first["dirty"] is True and first["diff"]
    (tmp_path / "new_module.py").write_text("x = 2\n")
    assert git_info(tmp_path)["diff"] != first["diff"]  # another edit is another code state


@pytest.mark.slow
def test_sigkilled_snakemake_then_unlock_and_rerun_completes_the_run(tmp_path: Path, monkeypatch) -> None:
    """The issue's scenario: snakemake is SIGKILLed mid-run, the user unlocks and reruns. The first
    trainer exits by itself (no second trainer on the directory) and the rerun finishes every row once."""
    from conftest import snakemake

    monkeypatch.setenv("REPRO_ALLOW_CODE_CHANGE", "1")  # edits elsewhere in a dev checkout are not the point

    target = "results/smoke/ch6/runs/SpeedLimit1D/sac_reg/seed0/train.csv"
    over = ('chapters={"ch6": {"budgets": {"smoke": {"total_timesteps": 1000, "learning_starts": 100,'
            ' "log_every": 50, "eval_every": 500, "checkpoint_every": 200}}}}')  # fmt: skip
    args = [
        "-s",
        str(REPO / "Snakefile"),
        "-d",
        str(tmp_path),
        target,
        "-c1",
        "--config",
        "budget=smoke",
        over,
    ]
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    smk = subprocess.Popen([sys.executable, "-m", "snakemake", *args], env=env, stdout=subprocess.DEVNULL,
                           stderr=subprocess.DEVNULL)  # fmt: skip
    run = RunDir((tmp_path / target).parent)
    deadline = time.time() + 180
    while run.latest_checkpoint() is None and time.time() < deadline:
        time.sleep(0.5)
    assert run.latest_checkpoint() is not None, "the run never checkpointed"
    trainer = int((run.root / ".lock").read_text().strip())
    smk.kill()
    smk.wait()
    for _ in range(60):  # the orphan checkpoints and exits within seconds
        if (
            not Path(f"/proc/{trainer}").exists()
            or "Z" in Path(f"/proc/{trainer}/stat").read_text().split()[2]
        ):
            break
        time.sleep(0.5)
    else:
        pytest.fail(f"trainer {trainer} outlived snakemake")
    assert snakemake("--unlock", target, "--config", "budget=smoke", over, cwd=tmp_path).returncode == 0
    done = snakemake(target, "-c1", "--config", "budget=smoke", over, cwd=tmp_path)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    steps = [int(r.split(",")[0]) for r in (tmp_path / target).read_text().splitlines()[1:]]
    assert steps == list(range(50, 1001, 50))
    prov = json.loads(run.provenance.read_text())
    assert prov["resumed_from"] > 0 and len(prov["segments"]) == 2

"""A run is complete or visibly not (issue 32): finalisation that a rerun always finishes, checkpoints that
heal (a bad one is set aside, stale half-writes are removed), a full disk that names the run."""

from __future__ import annotations

import errno
import json
import os
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import pandas as pd
import pytest
from conftest import InterruptAt

from chapters.ch6_regulator import SACReg
from chapters.common.budget import Budget
from chapters.common.run_dir import RunDir
from chapters.common.run_session import TMP_PREFIX, DiskFullError, RunSession
from chapters.common.training import train_run

#: Every step of `RunSession.finalise` for an SB3 run (train.csv, model.zip, provenance.json), in order.
FINALISE_STEPS = [
    "write train.csv",
    "write model.zip",
    "publish train.csv",
    "publish model.zip",
    "write provenance.json",
    "publish provenance.json",
    "drop checkpoints",
    "drop segments.jsonl",
    "drop the partial log",
]
MARKER = FINALISE_STEPS.index("publish provenance.json")


def _budget(checkpoint_every: int) -> Budget:
    """120 steps, 20 of them trained, a row every 20 steps: a complete run in about a second."""
    return Budget(
        total_timesteps=120,
        seeds=[0],
        learning_starts=100,
        log_every=20,
        eval_every=60,
        eval_episodes=1,
        checkpoint_every=checkpoint_every,
        buffer_size=1000,
    )


def _run(root: Path, budget: Budget, env: gym.Env | None = None) -> SACReg:
    return train_run(
        root,
        config={"method": "sac_reg", "task": "SpeedLimit1D"},
        budget=budget,
        budget_name="smoke",
        seed=0,
        make_model=lambda e: SACReg(
            "MlpPolicy", e, learning_starts=budget.learning_starts, seed=0, batch_size=8
        ),
        algo_class=SACReg,
        env=env if env is not None else gym.make("SpeedLimit1D-v0"),
        eval_env=gym.make("SpeedLimit1D-v0"),
        device="cpu",
        progress=False,
    )


class _FailAt:
    """Stands in for `RunSession._finalise_step`: the named step raises a full disk, the others run."""

    def __init__(self, fail: str | None) -> None:
        self.fail, self.seen = fail, []

    def patch(self, monkeypatch: pytest.MonkeyPatch) -> None:
        monkeypatch.setattr(RunSession, "_finalise_step", lambda session, name, step: self(name, step))

    def __call__(self, name: str, step) -> None:
        self.seen.append(name)
        if name == self.fail:
            raise OSError(errno.ENOSPC, "No space left on device")
        step()


def _assert_complete(run: RunDir, budget: Budget) -> None:
    steps = pd.read_csv(run.log)["step"].tolist()
    assert steps == list(range(budget.log_every, budget.total_timesteps + 1, budget.log_every))
    prov = json.loads(run.provenance.read_text())
    assert prov["total_timesteps"] == budget.total_timesteps
    assert run.model.is_file()
    assert not list(run.root.glob(TMP_PREFIX + "*"))


def test_finalise_runs_the_steps_the_fault_test_covers(tmp_path, monkeypatch) -> None:
    spy = _FailAt(None)
    spy.patch(monkeypatch)
    run = RunDir(tmp_path / "run")
    _run(run.root, _budget(40))
    assert spy.seen == FINALISE_STEPS
    _assert_complete(run, _budget(40))
    assert not run.ckpt.exists() and not run.partial_log.exists()
    assert not (run.root / "segments.jsonl").exists()


@pytest.mark.parametrize("checkpoint_every", [40, 80], ids=["last-ckpt-at-final-step", "last-ckpt-before"])
@pytest.mark.parametrize("fail", FINALISE_STEPS)
def test_a_failure_at_any_step_of_finalisation_is_finished_by_the_rerun(
    tmp_path, monkeypatch, capsys, fail, checkpoint_every
) -> None:
    """A full disk at each step in turn; the run is visibly incomplete (no provenance.json) until the
    marker, and the rerun yields every logged step exactly once and a provenance.json."""
    run, budget = RunDir(tmp_path / "run"), _budget(checkpoint_every)
    with monkeypatch.context() as patch:
        _FailAt(fail).patch(patch)
        if FINALISE_STEPS.index(fail) <= MARKER:
            with pytest.raises(DiskFullError, match=rf"^\[Errno 28\] {run.root}: no space left"):
                _run(run.root, budget)
            assert not run.provenance.exists()
            assert run.partial_log.is_file() and run.latest_checkpoint() is not None
        else:
            _run(run.root, budget)  # the run is complete: a cleanup failure is only reported
            assert f"could not {fail}" in capsys.readouterr().out
            _assert_complete(run, budget)
    _run(run.root, budget)
    _assert_complete(run, budget)
    prov = json.loads(run.provenance.read_text())
    if FINALISE_STEPS.index(fail) <= MARKER and checkpoint_every == 40:
        assert prov["resumed_from"] == 120  # nothing left to train: the rerun only finalises
    assert not run.ckpt.exists() and not run.partial_log.exists()


def test_a_checkpoint_whose_log_lost_rows_is_not_continued(tmp_path, capsys) -> None:
    """Today's data loss: checkpoints left, the partial log gone. Resuming would log only the later rows;
    the checkpoint is set aside and the run restarts, so the log holds every step once."""
    run, budget = RunDir(tmp_path / "run"), _budget(40)
    with pytest.raises(KeyboardInterrupt):
        _run(run.root, budget, InterruptAt(gym.make("SpeedLimit1D-v0"), 90))
    assert run.latest_checkpoint() is not None
    run.partial_log.unlink()
    _run(run.root, budget)
    out = capsys.readouterr().out
    assert "the partial log holds 0 of the 4 rows logged before it; set aside as" in out
    _assert_complete(run, budget)
    assert json.loads(run.provenance.read_text())["resumed_from"] is None


def test_a_bad_checkpoint_is_set_aside_and_the_good_ones_are_kept(tmp_path, capsys) -> None:
    run, budget = RunDir(tmp_path / "run"), _budget(40)
    with pytest.raises(KeyboardInterrupt):
        _run(run.root, budget, InterruptAt(gym.make("SpeedLimit1D-v0"), 90))  # checkpoints 80 and 89
    assert [p.name for p in run.ckpt.glob("step_*")] == sorted(["step_000000000080", "step_000000000089"])
    bad = run.ckpt / "step_000000000089"
    (bad / "model.zip").write_bytes(b"PK\x03\x04 truncated")
    # resumed from 80, interrupted again at step 80 + 25 = 105 (checkpoint 104)
    with pytest.raises(KeyboardInterrupt):
        _run(run.root, budget, InterruptAt(gym.make("SpeedLimit1D-v0"), 25))
    out = capsys.readouterr().out
    aside = run.ckpt / "bad-step_000000000089"
    assert f"{bad}: cannot be loaded" in out and f"set aside as {aside}" in out
    assert aside.is_dir()
    # the newest good checkpoint and the one before it; the bad one counts as neither
    assert sorted(p.name for p in run.ckpt.glob("step_*")) == ["step_000000000080", "step_000000000104"]
    _run(run.root, budget)
    assert "cannot be loaded" not in capsys.readouterr().out
    _assert_complete(run, budget)


def test_an_unreadable_state_is_set_aside(tmp_path, capsys) -> None:
    run = RunDir(tmp_path / "run")
    ckpt = run.ckpt / "step_000000000040"
    ckpt.mkdir(parents=True)
    (ckpt / "state.json").write_text("{")
    with RunSession(run.root, {}) as session:
        assert session.resume(lambda d, s: None) is None
    assert not list(run.ckpt.glob("step_*"))
    assert (run.ckpt / "bad-step_000000000040" / "state.json").is_file()  # kept for inspection
    assert f"{ckpt}: unreadable state" in capsys.readouterr().out


def _dead_pid() -> int:
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def test_half_written_files_of_dead_processes_are_removed_at_start(tmp_path, capsys) -> None:
    run = RunDir(tmp_path / "run")
    dead, alive = _dead_pid(), 1  # pid 1 exists in every container
    (run.ckpt / f"{TMP_PREFIX}{dead}").mkdir(parents=True)
    (run.ckpt / f"{TMP_PREFIX}{dead}" / "replay_buffer.pkl").write_bytes(b"\0" * 1000)
    (run.ckpt / f"{TMP_PREFIX}{alive}").mkdir()
    (run.root / f"{TMP_PREFIX}{dead}-model.zip").write_bytes(b"PK")
    with RunSession(run.root, {}):
        pass
    assert not (run.ckpt / f"{TMP_PREFIX}{dead}").exists()
    assert not (run.root / f"{TMP_PREFIX}{dead}-model.zip").exists()
    assert (run.ckpt / f"{TMP_PREFIX}{alive}").is_dir()  # a live process may still be writing it
    assert f"left half-written by process {dead}, which is gone: removed" in capsys.readouterr().out


def test_a_full_disk_while_checkpointing_names_the_run_and_leaves_no_half_write(tmp_path) -> None:
    run = RunDir(tmp_path / "run")

    def write(directory: Path) -> None:
        (directory / "model.zip").write_bytes(b"PK")
        raise OSError(errno.ENOSPC, "No space left on device")

    with RunSession(run.root, {}) as session, pytest.raises(DiskFullError) as err:
        session.save_checkpoint(write, {"step": 40})
    assert str(run.root) in str(err.value) and "checkpoint of step 40" in str(err.value)
    assert err.value.errno == errno.ENOSPC
    assert not list(run.ckpt.iterdir())


def test_the_lock_file_is_empty_once_the_trainer_is_done(tmp_path) -> None:
    run = RunDir(tmp_path / "run")
    with RunSession(run.root, {}):
        assert (run.root / ".lock").read_text().strip() == str(os.getpid())
    assert (run.root / ".lock").read_text() == ""

"""Shared fixtures: one torch thread (the machine has two cores), the toy env, a smoke budget."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import pytest
import torch

import envs_src  # noqa: F401  (registers the env ids)
from chapters.common.budget import Budget

torch.set_num_threads(1)


@pytest.fixture(autouse=True, scope="session")
def _sb3_logdir(tmp_path_factory: pytest.TempPathFactory) -> None:
    """SB3's `learn()` makes an empty /tmp/SB3-<time> folder per call unless SB3_LOGDIR is set; tests
    (and the trainers they start as subprocesses) put theirs in the session's temporary directory."""
    os.environ.setdefault("SB3_LOGDIR", str(tmp_path_factory.mktemp("sb3_logs")))


@pytest.fixture
def toy_env() -> gym.Env:
    return gym.make("SpeedLimit1D-v0")


@pytest.fixture
def tiny_budget() -> Budget:
    return Budget(
        total_timesteps=300,
        seeds=[0],
        learning_starts=50,
        log_every=50,
        eval_every=100,
        eval_episodes=1,
        checkpoint_every=100,
        buffer_size=5000,
    )


REPO = Path(__file__).resolve().parents[1]


class InterruptAt(gym.Wrapper):
    """Raises KeyboardInterrupt (as Ctrl-C or SIGTERM would) on the n-th step."""

    def __init__(self, env: gym.Env, n: int) -> None:
        super().__init__(env)
        self.n, self.count = n, 0

    def step(self, action):
        self.count += 1
        if self.count == self.n:
            raise KeyboardInterrupt
        return super().step(action)


def snakemake(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    """Run the package's Snakefile in `cwd` (the working directory of the artefacts)."""
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    cmd = [sys.executable, "-m", "snakemake", "-s", str(REPO / "Snakefile"), "-d", str(cwd), *args]
    return subprocess.run(cmd, capture_output=True, text=True, env=env)


@pytest.fixture(scope="session")
def smoke_workdir(tmp_path_factory) -> Path:
    """One working directory for every smoke build of the session: each chapter's tests build their
    targets into it, and the reproduction report then finds (and reuses) them instead of retraining."""
    return tmp_path_factory.mktemp("smoke")


def build_smoke(workdir: Path, *targets: str) -> Path:
    """Build `targets` at budget=smoke in `workdir`, keeping what is built; fail with the log tail."""
    proc = snakemake(*targets, "--config", "budget=smoke", "-c2", cwd=workdir)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return workdir

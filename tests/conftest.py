"""Shared fixtures: one torch thread (the machine has two cores), the toy env, a smoke budget, and the
session's one smoke build directory, which pytest-xdist's workers share (built under a file lock).

Under xdist (`-n`, pyproject's addopts) every worker is its own process with its own session-scoped
fixtures, and `--dist loadgroup` keeps the tests of one `xdist_group` on one worker: the hook
`pytest_collection_modifyitems` below puts every test that reads the smoke build in the group `smoke`
and every test that uses a module-scoped fixture in its module's group (set up once, not per worker)."""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import gymnasium as gym
import pytest
import torch
from filelock import FileLock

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


def session_root(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The session's base temporary directory, the same for every xdist worker: a worker's own basetemp
    is `<session>/popen-gw<n>` (the pytest-xdist docs' pattern for sharing a session fixture)."""
    base = tmp_path_factory.getbasetemp()
    return base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base


@pytest.fixture(scope="session")
def smoke_workdir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One working directory for every smoke build of the session (of every xdist worker): each chapter's
    tests build their targets into it, and the reproduction report then finds (and reuses) them instead
    of retraining."""
    path = session_root(tmp_path_factory) / "smoke"
    path.mkdir(exist_ok=True)
    return path


@contextmanager
def smoke_lock(workdir: Path) -> Iterator[None]:
    """Held while snakemake runs in `workdir`: one build at a time, whichever worker asks (snakemake
    itself refuses a second run on locked files instead of waiting)."""
    with FileLock(workdir.with_name(workdir.name + ".lock")):
        yield


def build_smoke(workdir: Path, *targets: str) -> Path:
    """Build `targets` at budget=smoke in `workdir`, keeping what is built; fail with the log tail. Each
    target is built once per session: a target that an earlier call (of any worker) built is not asked
    for again, so a test that needs it only waits for the lock."""
    built = workdir.with_name(workdir.name + ".built")  # one target a line
    with smoke_lock(workdir):
        done = set(built.read_text().splitlines()) if built.exists() else set()
        if not set(targets) <= done:
            proc = snakemake(*targets, "--config", "budget=smoke", "-c2", cwd=workdir)
            assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
            built.write_text("".join(f"{t}\n" for t in sorted(done | set(targets))))
    return workdir


def _uses_module_fixture(item: pytest.Item) -> bool:
    info = getattr(item, "_fixtureinfo", None)
    defs = info.name2fixturedefs.values() if info is not None else ()
    return any(d.scope in ("module", "class", "package") for ds in defs for d in ds)


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """xdist groups (`--dist loadgroup`): the smoke build's readers on one worker, in collection order as
    without xdist (while the other worker runs the rest), and a module whose tests share a module-scoped
    fixture (a solver, an installed venv, the SLURM daemons) on one worker, so it is set up once. A test's
    own `xdist_group` mark wins."""
    for item in items:
        if item.get_closest_marker("xdist_group") is not None:
            continue
        if "smoke_workdir" in item.fixturenames:
            item.add_marker(pytest.mark.xdist_group("smoke"))
        elif _uses_module_fixture(item):
            item.add_marker(pytest.mark.xdist_group(item.nodeid.split("::")[0]))

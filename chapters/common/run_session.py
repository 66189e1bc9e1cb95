"""One training run's life in its directory, shared by every chapter's trainer.

A `RunSession` owns what must hold whatever the algorithm:

* **one trainer per run directory**: an exclusive `flock` on `<run>/.lock`; a second trainer waits a
  little (an orphan may still be writing its last checkpoint), then fails naming the holder's pid;
* **no orphans**: when the Snakemake process that started the job dies (`REPRO_PARENT_PID`), the trainer
  checkpoints and exits, as on SIGTERM;
* **atomic checkpoints**: each is written into a fresh directory, then renamed to `ckpt/step_<n>`; the
  previous one is kept, and a checkpoint that cannot be read is skipped, with a message, for the one before;
* **provenance over the whole run**: every segment (start or resume) appends its git commit, dirty flag,
  versions and host to `segments.jsonl`; resuming on other code is refused unless allowed;
* **segments that fit a job's time limit**: past `max_runtime_s` the trainer checkpoints and exits with
  `EXIT_SEGMENT`, and the next job resumes.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import json
import os
import shutil
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator
from datetime import UTC, datetime
from pathlib import Path
from types import FrameType, TracebackType
from typing import Any, TypeVar

from chapters.common.provenance import config_hash, git_info, package_versions
from chapters.common.run_dir import RunDir

#: Exit status of a trainer that stopped at its time limit after a checkpoint (BSD EX_TEMPFAIL).
EXIT_SEGMENT = 75
#: Environment variable naming the process whose death stops the trainer (set by the workflow).
PARENT_PID_ENV = "REPRO_PARENT_PID"
#: Set to 1 to resume a checkpoint written by other code (recorded in provenance either way).
ALLOW_CODE_CHANGE_ENV = "REPRO_ALLOW_CODE_CHANGE"
#: Checkpoints kept: the newest and the one before it, the fallback.
KEEP_CHECKPOINTS = 2

T = TypeVar("T")


class RunLockedError(RuntimeError):
    """Another trainer holds the run directory."""


class CodeChangedError(RuntimeError):
    """A checkpoint was written by other code than the code now running."""


class SegmentEnd(Exception):
    """The run reached its segment's time limit; a checkpoint is written and a later job resumes."""

    def __init__(self, step: int, total: int | None = None) -> None:
        of = f" of {total:,}" if total else ""
        super().__init__(f"segment ended at step {step:,}{of}: checkpoint written, rerun to resume")
        self.step, self.total = step, total


def _raise_interrupt(signum: int, frame: FrameType | None) -> None:
    raise KeyboardInterrupt(f"signal {signum}")


def _start_time(pid: int) -> str | None:
    """The process's start time in clock ticks (/proc), so a reused pid is not taken for the parent."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[19]
    except (OSError, IndexError):
        return None


def _alive(pid: int, started: str | None) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return started is None or _start_time(pid) == started


def code_state() -> dict[str, Any]:
    """What the code is: git commit, dirty flag (untracked sources count), installed versions, Python."""
    return {"git": git_info(), "packages": package_versions(), "python": sys.version.split()[0]}


class RunSession:
    """Lock, watchdog, checkpoints and per-segment provenance of one run directory (module docstring)."""

    def __init__(
        self,
        root: str | Path,
        config: dict[str, Any],
        *,
        max_runtime_s: float | None = None,
        lock_wait_s: float = 60.0,
        allow_code_change: bool | None = None,
        watch_pid: int | None = None,
        poll_s: float = 1.0,
    ) -> None:
        self.run = RunDir(Path(root))
        self.config, self.config_hash = config, config_hash(config)
        self.max_runtime_s, self.lock_wait_s, self.poll_s = max_runtime_s, lock_wait_s, poll_s
        if allow_code_change is None:
            allow_code_change = os.environ.get(ALLOW_CODE_CHANGE_ENV, "") not in ("", "0")
        self.allow_code_change = allow_code_change
        env_pid = os.environ.get(PARENT_PID_ENV)
        self.watch_pid = watch_pid if watch_pid is not None else (int(env_pid) if env_pid else None)
        self.code = code_state()
        self.t0 = time.time()
        self._lock_fd: int | None = None
        self._stop = threading.Event()
        self._watchdog: threading.Thread | None = None
        self._old_handlers: dict[int, Any] = {}
        self.parent_died = False

    # -- context: lock, signals, watchdog ---------------------------------------------------------
    def __enter__(self) -> RunSession:
        self.run.root.mkdir(parents=True, exist_ok=True)
        self._acquire_lock()
        if threading.current_thread() is threading.main_thread():
            self._old_handlers = {signal.SIGTERM: signal.signal(signal.SIGTERM, _raise_interrupt)}
        if self.watch_pid is not None and self.watch_pid != os.getpid():
            self._start_watchdog(self.watch_pid)
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self._stop.set()
        for sig, handler in self._old_handlers.items():
            signal.signal(sig, handler)
        if self._lock_fd is not None:
            fcntl.flock(self._lock_fd, fcntl.LOCK_UN)
            os.close(self._lock_fd)
            self._lock_fd = None

    def _acquire_lock(self) -> None:
        path = self.run.root / ".lock"
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        deadline, told = time.time() + self.lock_wait_s, False
        while True:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except OSError as exc:
                if exc.errno not in (errno.EAGAIN, errno.EACCES):
                    raise
                holder = os.pread(fd, 64, 0).decode(errors="replace").strip() or "?"
                if time.time() >= deadline:
                    os.close(fd)
                    raise RunLockedError(
                        f"{self.run.root}: another trainer (pid {holder}) is running in this run directory;"
                        " stop it first (a killed snakemake's trainer exits by itself within seconds)"
                    ) from None
                if not told:
                    print(
                        f"{self.run.root}: waiting up to {self.lock_wait_s:.0f} s for pid {holder}",
                        flush=True,
                    )
                    told = True
                time.sleep(0.5)
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        self._lock_fd = fd

    def _start_watchdog(self, pid: int) -> None:
        started = _start_time(pid)

        def watch() -> None:
            while not self._stop.wait(self.poll_s):
                if not _alive(pid, started):
                    self.parent_died = True
                    print(f"parent process {pid} is gone: checkpointing and exiting", flush=True)
                    os.kill(os.getpid(), signal.SIGTERM)
                    return

        self._watchdog = threading.Thread(target=watch, name="parent-watchdog", daemon=True)
        self._watchdog.start()

    # -- time limit --------------------------------------------------------------------------------
    def deadline_reached(self) -> bool:
        """True once this process has run for `max_runtime_s` (a segment's share of a job's time)."""
        return self.max_runtime_s is not None and time.time() - self.t0 >= self.max_runtime_s

    # -- checkpoints -------------------------------------------------------------------------------
    @property
    def checkpoints_dir(self) -> Path:
        return self.run.ckpt

    def checkpoints(self) -> list[Path]:
        """Complete checkpoints, newest first (a directory exists only once fully written)."""
        if not self.checkpoints_dir.is_dir():
            return []
        return sorted(self.checkpoints_dir.glob("step_*"), reverse=True)

    def save_checkpoint(self, write: Callable[[Path], None], state: dict[str, Any]) -> Path:
        """Write a checkpoint: `write(directory)` saves model, buffer, ...; `state.json` goes in last,
        the directory is synced and renamed into place, and all but the newest `KEEP_CHECKPOINTS` go."""
        self.checkpoints_dir.mkdir(parents=True, exist_ok=True)
        step = int(state["step"])
        tmp = self.checkpoints_dir / f".tmp-{os.getpid()}"
        shutil.rmtree(tmp, ignore_errors=True)
        tmp.mkdir()
        write(tmp)
        full = {**state, "config_hash": self.config_hash, "code": self.code["git"]}
        (tmp / "state.json").write_text(json.dumps(full, indent=2, sort_keys=True, default=str))
        for f in tmp.iterdir():
            _fsync(f)
        _fsync(tmp)
        final = self.checkpoints_dir / f"step_{step:012d}"
        if final.exists():
            shutil.rmtree(final)
        tmp.rename(final)
        _fsync(self.checkpoints_dir)
        for old in self.checkpoints()[KEEP_CHECKPOINTS:]:
            shutil.rmtree(old, ignore_errors=True)
        return final

    def resume(self, load: Callable[[Path, dict[str, Any]], T]) -> tuple[T, dict[str, Any]] | None:
        """Load the newest readable checkpoint of this config with `load(directory, state)`.

        A checkpoint that fails to load is reported and the previous one is tried. Checkpoints of another
        config are discarded. Returns None (and clears the run's partial outputs) when none is usable.
        """
        for ckpt in self.checkpoints():
            try:
                state = json.loads((ckpt / "state.json").read_text())
            except (OSError, ValueError) as exc:
                print(f"{ckpt}: unreadable state ({exc}); trying the previous checkpoint", flush=True)
                continue
            if state.get("config_hash") != self.config_hash:
                print(f"{self.run.root}: checkpoint made under another config: starting afresh", flush=True)
                break
            self._check_code(ckpt, state)
            try:
                return load(ckpt, state), state
            except Exception as exc:  # a truncated zip / pickle / npz: fall back, never crash every rerun
                print(
                    f"{ckpt}: cannot be loaded ({type(exc).__name__}: {exc}); trying the previous", flush=True
                )
        self.start_fresh()
        return None

    def _check_code(self, ckpt: Path, state: dict[str, Any]) -> None:
        then, now = state.get("code") or {}, self.code["git"]
        if then.get("commit") == now.get("commit") and not (then.get("dirty") or now.get("dirty")):
            return
        if then.get("commit") == now.get("commit") and then.get("diff") == now.get("diff"):
            return
        msg = (
            f"{ckpt}: written by commit {then.get('commit')} (dirty={then.get('dirty')}),"
            f" now commit {now.get('commit')} (dirty={now.get('dirty')})"
        )
        if not self.allow_code_change:
            raise CodeChangedError(
                f"{msg}. Resuming would mix two versions of the code in one run. Set"
                f" {ALLOW_CODE_CHANGE_ENV}=1 to resume anyway (recorded in provenance),"
                f" or delete {self.run.ckpt}"
            )
        print(f"{msg}: resuming on other code ({ALLOW_CODE_CHANGE_ENV}=1)", flush=True)

    def start_fresh(self) -> None:
        """Drop checkpoints, the partial log and the segment record: the run starts from step 0."""
        shutil.rmtree(self.run.ckpt, ignore_errors=True)
        self.run.partial_log.unlink(missing_ok=True)
        self.segments_file.unlink(missing_ok=True)

    # -- provenance per segment --------------------------------------------------------------------
    @property
    def segments_file(self) -> Path:
        return self.run.root / "segments.jsonl"

    def begin_segment(self, start_step: int, **extra: Any) -> None:
        """Append this process's segment (start step, code, host, time) to `segments.jsonl`."""
        import platform
        import socket

        record = {
            "start_step": int(start_step),
            "started_utc": datetime.now(UTC).isoformat(timespec="seconds"),
            "pid": os.getpid(),
            "host": socket.gethostname(),
            "platform": platform.platform(),
            "config_hash": self.config_hash,
            **self.code,
            **extra,
        }
        self.segments_file.parent.mkdir(parents=True, exist_ok=True)
        with self.segments_file.open("a") as fh:
            fh.write(json.dumps(record, sort_keys=True, default=str) + "\n")
            fh.flush()
            os.fsync(fh.fileno())

    def segments(self) -> list[dict[str, Any]]:
        if not self.segments_file.is_file():
            return []
        out = []
        for line in self.segments_file.read_text().splitlines():
            with contextlib.suppress(ValueError):
                out.append(json.loads(line))
        return out

    def provenance_extra(self) -> dict[str, Any]:
        """Fields for `provenance.json`: every segment and whether they ran on the same code."""
        segs = self.segments()
        commits = {(s.get("git") or {}).get("commit") for s in segs}
        return {
            "segments": segs,
            "code_changed_between_segments": len(commits) > 1,
            "any_segment_dirty": any((s.get("git") or {}).get("dirty") for s in segs),
        }

    def finish(self) -> None:
        """The run is complete: drop its checkpoints and segment record (provenance now holds it)."""
        shutil.rmtree(self.run.ckpt, ignore_errors=True)
        self.segments_file.unlink(missing_ok=True)


def _fsync(path: Path) -> None:
    flags = os.O_RDONLY | (os.O_DIRECTORY if path.is_dir() else 0)
    try:
        fd = os.open(path, flags)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


@contextlib.contextmanager
def exit_on_segment_end() -> Iterator[None]:
    """For entry points: a `SegmentEnd` becomes a message and exit status `EXIT_SEGMENT`."""
    try:
        yield
    except SegmentEnd as end:
        print(str(end), flush=True)
        raise SystemExit(EXIT_SEGMENT) from None

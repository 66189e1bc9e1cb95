"""One training run's life in its directory, shared by every chapter's trainer.

A `RunSession` owns what must hold whatever the algorithm:

* **one trainer per run directory**: an exclusive `flock` on `<run>/.lock`; a second trainer waits a
  little (an orphan may still be writing its last checkpoint), then fails naming the holder's pid;
* **no orphans**: when the Snakemake process that started the job dies (`REPRO_PARENT_PID`), the trainer
  checkpoints and exits, as on SIGTERM;
* **atomic checkpoints**: each is written into a fresh directory, then renamed to `ckpt/step_<n>`; the
  previous one is kept; a checkpoint that cannot be read is set aside (`ckpt/bad-step_<n>`, named in the
  message) and the one before is resumed, so good checkpoints are never crowded out by a bad one;
  half-written folders of dead trainers are removed when a run starts;
* **a run is complete or visibly not**: `finalise` publishes the outputs, then `provenance.json` (the
  completion marker), and only then drops the checkpoints and the partial log, so a failure at any point
  leaves a run that a rerun finishes (resume from the last checkpoint) and never a truncated log;
* **provenance over the whole run**: every segment (start or resume) appends its git commit, dirty flag,
  versions and host to `segments.jsonl`; resuming on other code is refused unless allowed;
* **segments that fit a job's time limit**: past `max_runtime_s` the trainer checkpoints and exits with
  `EXIT_SEGMENT`, and the next job resumes.
"""

from __future__ import annotations

import contextlib
import csv
import errno
import fcntl
import itertools
import json
import os
import shutil
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator, Mapping
from datetime import UTC, datetime
from pathlib import Path
from types import FrameType, TracebackType
from typing import Any, TypeVar

from chapters.common.provenance import config_hash, git_info, json_writer, package_versions
from chapters.common.run_dir import RunDir

#: Exit status of a trainer that stopped at its time limit after a checkpoint (BSD EX_TEMPFAIL).
EXIT_SEGMENT = 75
#: Environment variable naming the process whose death stops the trainer (set by the workflow).
PARENT_PID_ENV = "REPRO_PARENT_PID"
#: Set to 1 to resume a checkpoint written by other code (recorded in provenance either way).
ALLOW_CODE_CHANGE_ENV = "REPRO_ALLOW_CODE_CHANGE"
#: Checkpoints kept: the newest and the one before it, the fallback.
KEEP_CHECKPOINTS = 2
#: Name prefix of half-written files and folders: `ckpt/.tmp-<pid>`, `<run>/.tmp-<pid>-<name>`.
TMP_PREFIX = ".tmp-"

T = TypeVar("T")


class RunLockedError(RuntimeError):
    """Another trainer holds the run directory."""


class DiskFullError(OSError):
    """The disk filled up while a run wrote a checkpoint or its outputs; the message names the run."""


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
        self._remove_stale_temps()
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
            with contextlib.suppress(OSError):  # an empty .lock: nobody at work (README: run directory)
                os.ftruncate(self._lock_fd, 0)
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

    def _remove_stale_temps(self) -> None:
        """Drop half-written checkpoint folders (`ckpt/.tmp-<pid>`) and output files (`.tmp-<pid>-<name>`)
        of processes that no longer exist, so a killed write cannot keep a full disk full across reruns."""
        found = [*self.checkpoints_dir.glob(TMP_PREFIX + "*"), *self.run.root.glob(TMP_PREFIX + "*")]
        for tmp in found:
            pid = tmp.name.removeprefix(TMP_PREFIX).split("-", 1)[0]
            if not pid.isdigit() or (int(pid) != os.getpid() and _alive(int(pid), None)):
                continue
            if tmp.is_dir():
                shutil.rmtree(tmp, ignore_errors=True)
            else:
                tmp.unlink(missing_ok=True)
            print(f"{tmp}: left half-written by process {pid}, which is gone: removed", flush=True)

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
        the directory is synced and renamed into place, and all but the newest `KEEP_CHECKPOINTS` go.

        The state records how many rows the partial log holds, so a resume never continues a log that
        lost rows (see `resume`). A full disk is a `DiskFullError` naming the run; the half-written
        folder is removed first."""
        self.checkpoints_dir.mkdir(parents=True, exist_ok=True)
        step = int(state["step"])
        tmp = self.checkpoints_dir / f"{TMP_PREFIX}{os.getpid()}"
        shutil.rmtree(tmp, ignore_errors=True)
        try:
            tmp.mkdir()
            write(tmp)
            full = {
                **state,
                "config_hash": self.config_hash,
                "code": self.code["git"],
                "log_rows": _csv_rows(self.run.partial_log),
            }
            (tmp / "state.json").write_text(json.dumps(full, indent=2, sort_keys=True, default=str))
            for f in tmp.iterdir():
                _fsync(f)
            _fsync(tmp)
            final = self.checkpoints_dir / f"step_{step:012d}"
            if final.exists():
                shutil.rmtree(final)
            tmp.rename(final)
            _fsync(self.checkpoints_dir)
        except OSError as exc:
            shutil.rmtree(tmp, ignore_errors=True)
            raise self._disk_full(exc, f"writing the checkpoint of step {step:,}") from exc
        for old in self.checkpoints()[KEEP_CHECKPOINTS:]:
            shutil.rmtree(old, ignore_errors=True)
        return final

    def _disk_full(self, exc: OSError, doing: str) -> OSError:
        """`exc` itself, or for a full disk a `DiskFullError` that names the run and what it was doing."""
        if exc.errno != errno.ENOSPC:
            return exc
        return DiskFullError(
            errno.ENOSPC,
            f"{self.run.root}: no space left on the device while {doing}; free space and rerun"
            " (the run resumes from its last checkpoint)",
        )

    def set_aside(self, ckpt: Path, why: str) -> Path:
        """Rename an unusable checkpoint to `bad-<name>` (kept for inspection, never resumed or counted
        among the kept ones) and say so."""
        target = ckpt.with_name(f"bad-{ckpt.name}")
        n = 1
        while target.exists():
            target, n = ckpt.with_name(f"bad-{ckpt.name}.{n}"), n + 1
        ckpt.rename(target)
        print(f"{ckpt}: {why}; set aside as {target}, trying the previous checkpoint", flush=True)
        return target

    def resume(self, load: Callable[[Path, dict[str, Any]], T]) -> tuple[T, dict[str, Any]] | None:
        """Load the newest usable checkpoint of this config with `load(directory, state)`.

        A checkpoint that is unreadable, fails to load, or whose partial log has lost rows (it would be
        continued with a gap) is set aside and the previous one is tried. Checkpoints of another config
        are discarded. Returns None (and clears the run's partial outputs) when none is usable.
        """
        for ckpt in self.checkpoints():
            try:
                state = json.loads((ckpt / "state.json").read_text())
            except (OSError, ValueError) as exc:
                self.set_aside(ckpt, f"unreadable state ({exc})")
                continue
            if state.get("config_hash") != self.config_hash:
                print(f"{self.run.root}: checkpoint made under another config: starting afresh", flush=True)
                break
            rows, need = _csv_rows(self.run.partial_log), int(state.get("log_rows", 0))
            if rows < need:
                self.set_aside(ckpt, f"the partial log holds {rows} of the {need} rows logged before it")
                continue
            self._check_code(ckpt, state)
            try:
                return load(ckpt, state), state
            except Exception as exc:  # a truncated zip / pickle / npz: fall back, never crash every rerun
                self.set_aside(ckpt, f"cannot be loaded ({type(exc).__name__}: {exc})")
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
        """Drop checkpoints, the partial log and the segment record: the run starts from step 0.
        Checkpoints set aside (`bad-*`) stay for inspection until the run completes."""
        for old in self.run.ckpt.glob("*") if self.run.ckpt.is_dir() else []:
            if not old.name.startswith("bad-"):
                shutil.rmtree(old, ignore_errors=True)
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

    def end_segment(self, **report: Any) -> None:
        """Add what this segment found out while training (e.g. which step path ran, a fallback) to
        its record: a line `{"segment_end": ...}` that `segments()` merges into the segment before it."""
        with self.segments_file.open("a") as fh:
            fh.write(json.dumps({"segment_end": report}, sort_keys=True, default=str) + "\n")
            fh.flush()
            os.fsync(fh.fileno())

    def segments(self) -> list[dict[str, Any]]:
        if not self.segments_file.is_file():
            return []
        out: list[dict[str, Any]] = []
        for line in self.segments_file.read_text().splitlines():
            with contextlib.suppress(ValueError):
                record = json.loads(line)
                if "segment_end" in record and out:
                    out[-1] = {**out[-1], "end": record["segment_end"]}
                elif "segment_end" not in record:
                    out.append(record)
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

    def finalise(self, outputs: Mapping[str, Callable[[Path], None]], provenance: Mapping[str, Any]) -> None:
        """Complete the run in steps that a rerun can always finish, whichever one fails (issue 32).

        1. `train.csv` (a copy of the partial log, checked to hold each logged step once) and every output
           (`name -> write(path)`) are written to temporary names in the run directory and synced;
        2. each is renamed into place; 3. `provenance.json`, the completion marker, is written last the
        same way; 4. only then are the checkpoints, the segment record and, last, the partial log dropped.
        Until step 3 the checkpoints and the partial log are untouched, so a rerun resumes from the last
        checkpoint (at the final step: nothing left to train) and finalises again. A failure in step 4
        is reported and leaves a complete run (a later rerun resumes the final checkpoint again).
        """
        pid, root = os.getpid(), self.run.root
        files = {
            self.run.log.name: self._copy_log,
            **outputs,
            self.run.provenance.name: json_writer(provenance),
        }
        temps = {name: root / f"{TMP_PREFIX}{pid}-{name}" for name in files}

        def write(name: str) -> Callable[[], None]:
            def step() -> None:
                files[name](temps[name])
                _fsync(temps[name])

            return step

        def publish(name: str) -> Callable[[], None]:
            def step() -> None:
                os.replace(temps[name], root / name)
                _fsync(root)

            return step

        marker = self.run.provenance.name
        steps = [(f"write {n}", write(n)) for n in files if n != marker]
        steps += [(f"publish {n}", publish(n)) for n in files if n != marker]
        steps += [(f"write {marker}", write(marker)), (f"publish {marker}", publish(marker))]
        try:
            for name, step in steps:
                self._finalise_step(name, step)
        except OSError as exc:
            for tmp in temps.values():
                tmp.unlink(missing_ok=True)
            raise self._disk_full(exc, "writing its final outputs") from exc
        cleanup = [
            ("drop checkpoints", lambda: shutil.rmtree(self.run.ckpt, ignore_errors=False)),
            ("drop segments.jsonl", lambda: self.segments_file.unlink(missing_ok=True)),
            ("drop the partial log", lambda: self.run.partial_log.unlink(missing_ok=True)),
        ]
        for name, step in cleanup:
            try:
                self._finalise_step(name, step)
            except FileNotFoundError:
                pass
            except Exception as exc:  # the run is complete (provenance.json is written): warn, go on
                print(f"{root}: complete, but could not {name} ({type(exc).__name__}: {exc})", flush=True)

    def _finalise_step(self, name: str, step: Callable[[], None]) -> None:
        """Run one step of `finalise` (one place a test injects a failure into each step in turn)."""
        step()

    def _copy_log(self, path: Path) -> None:
        """`train.csv`: the partial log copied (not moved: it backs the checkpoints until the end)."""
        steps = _logged_steps(self.run.partial_log)
        if any(b <= a for a, b in itertools.pairwise(steps)):
            raise RuntimeError(f"{self.run.partial_log}: logged steps are not increasing: {steps}")
        shutil.copyfile(self.run.partial_log, path)


def _csv_rows(path: Path) -> int:
    """Data rows of a CSV log (lines after the header; logged values never hold a newline)."""
    if not path.is_file():
        return 0
    with path.open("rb") as fh:
        return max(sum(1 for line in fh if line.strip()) - 1, 0)


def _logged_steps(path: Path) -> list[int]:
    """The `step` column of a CSV log (empty if it has none)."""
    with path.open(newline="") as fh:
        reader = csv.DictReader(fh)
        if not reader.fieldnames or "step" not in reader.fieldnames:
            return []
        return [int(float(row["step"])) for row in reader]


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

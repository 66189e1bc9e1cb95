"""What every artefact records about how it was made: config hash, git commit, package versions."""

from __future__ import annotations

import hashlib
import json
import platform
import socket
import subprocess
import sys
from collections.abc import Callable
from datetime import UTC, datetime
from importlib import metadata
from pathlib import Path
from typing import Any

#: Packages whose versions go into every provenance record.
TRACKED_PACKAGES = (
    "torch",
    "stable-baselines3",
    "gymnasium",
    "mujoco",
    "numpy",
    "pandas",
    "matplotlib",
    "seaborn",
    "snakemake",
    "pydantic",
    "casadi",
    "pybullet",
)


def config_hash(config: Any) -> str:
    """Short, stable hash of a JSON-serialisable config (key order does not matter)."""
    blob = json.dumps(config, sort_keys=True, default=str).encode()
    return hashlib.sha256(blob).hexdigest()[:12]


#: Untracked files with these suffixes (or names) count as source: a new one changes what runs.
SOURCE_SUFFIXES = (".py", ".smk", ".yaml", ".yml", ".toml", ".cfg", ".ipynb", ".c", ".h")
SOURCE_NAMES = ("Snakefile",)


def _is_source(name: str) -> bool:
    base = Path(name).name
    if base.startswith(("jit_tmp", "tmp_casadi_compiler")):  # CasADi JIT scratch files in the cwd
        return False
    return base in SOURCE_NAMES or base.endswith(SOURCE_SUFFIXES)


def git_info(repo: str | Path | None = None) -> dict[str, Any]:
    """Commit, dirty flag and a hash of the uncommitted changes of the repository holding this package.

    Untracked (not ignored) source files count as dirty: a new module changes what runs; scratch files
    (logs, CasADi's JIT temporaries) do not. `diff` hashes the working tree's difference to the commit
    (None when clean), so two segments of a run can be compared. Every field is None where git is
    unavailable (e.g. an installed wheel).
    """
    cwd = Path(repo) if repo else Path(__file__).resolve().parent

    def git(*args: str) -> str:
        return subprocess.run(["git", *args], cwd=cwd, capture_output=True, text=True, check=True).stdout

    try:
        commit = git("rev-parse", "HEAD").strip()
        tracked = git("status", "--porcelain", "--untracked-files=no").strip()
        untracked = sorted(
            n for n in git("ls-files", "--others", "--exclude-standard").splitlines() if _is_source(n)
        )
        diff = None
        if tracked or untracked:
            h = hashlib.sha256(git("diff", "HEAD", "--binary").encode())
            top = Path(git("rev-parse", "--show-toplevel").strip())
            for name in untracked:
                h.update(name.encode())
                try:
                    h.update((top / name).read_bytes())
                except OSError:
                    pass
            diff = h.hexdigest()[:12]
        return {"commit": commit, "dirty": bool(tracked or untracked), "diff": diff}
    except (OSError, subprocess.CalledProcessError):
        return {"commit": None, "dirty": None, "diff": None}


def package_versions(names: tuple[str, ...] = TRACKED_PACKAGES) -> dict[str, str | None]:
    """Installed version of each tracked package (None where it is not installed)."""
    out: dict[str, str | None] = {}
    for name in names:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def provenance_record(config: dict[str, Any], **extra: Any) -> dict[str, Any]:
    """The full record written next to an artefact: config, its hash, git, versions, host, time."""
    return {
        "config": config,
        "config_hash": config_hash(config),
        "git": git_info(),
        "packages": package_versions(),
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "host": socket.gethostname(),
        "created_utc": datetime.now(UTC).isoformat(timespec="seconds"),
        **extra,
    }


def write_json(path: str | Path, data: Any) -> None:
    """Write `data` as sorted, indented JSON (every JSON artefact of the package looks the same)."""
    Path(path).write_text(json.dumps(data, indent=2, sort_keys=True, default=str))


def json_writer(data: Any) -> Callable[[Path], None]:
    """A `write(path)` for `RunSession.finalise` outputs that writes `data` as JSON."""
    return lambda path: write_json(path, data)


def write_json_atomic(path: str | Path, data: Any) -> None:
    """Write JSON via a temporary file and rename, so a reader never sees half a file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    write_json(tmp, data)
    tmp.replace(path)

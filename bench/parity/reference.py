"""Locating and calling the reference venv (OmniSafe 0.5.0 + Safety-Gymnasium 1.0) from our venv."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
#: Same default as setup_reference_venv.sh.
DEFAULT_VENV = Path.home() / ".cache" / "repro-parity" / "omnisafe05"


def reference_python(venv: str | Path | None = None) -> Path:
    """The reference venv's interpreter: `venv`, else ``$PARITY_VENV``, else the default location."""
    root = Path(venv or os.environ.get("PARITY_VENV") or DEFAULT_VENV).expanduser()
    py = root / "bin" / "python"
    if not py.is_file():
        raise FileNotFoundError(
            f"no reference venv at {root}: run `bash bench/parity/setup_reference_venv.sh` first"
            " (or pass --reference-venv / set PARITY_VENV)"
        )
    return py


def run_reference(
    script: str, args: list[str], venv: str | Path | None = None, log: Path | None = None
) -> None:
    """Run ``bench/parity/<script>`` with the reference interpreter; its output goes to `log` (or ours).

    The child gets a clean ``PYTHONPATH`` so nothing of this package's venv leaks into the reference one.
    """
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV", "PYTHONHOME")}
    cmd = [str(reference_python(venv)), str(HERE / script), *args]
    if log is None:
        subprocess.run(cmd, check=True, env=env, stdout=sys.stdout, stderr=sys.stderr)
        return
    log.parent.mkdir(parents=True, exist_ok=True)
    with log.open("w") as fh:
        proc = subprocess.run(cmd, env=env, stdout=fh, stderr=subprocess.STDOUT)
    if proc.returncode:
        tail = "".join(log.read_text().splitlines(keepends=True)[-30:])
        raise RuntimeError(f"reference run failed ({proc.returncode}); last lines of {log}:\n{tail}")

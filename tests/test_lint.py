"""The code base is ruff clean (the README's test command therefore checks style too)."""

from __future__ import annotations

import ast
import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


@pytest.mark.skipif(importlib.util.find_spec("ruff") is None, reason="ruff comes with the [dev] extra")
def test_ruff_check_passes() -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "ruff", "check", str(REPO)], capture_output=True, text=True, cwd=REPO
    )
    assert proc.returncode == 0, proc.stdout[-3000:]


def test_usage_lines_in_module_docstrings_keep_their_shell_continuations() -> None:
    """A module docstring is its CLI's --help text: a usage line ending in a backslash must stay one
    (a non-raw docstring swallows the backslash and the newline, and the command printed no longer pastes)."""
    offenders = []
    for path in sorted(REPO.glob("[!.]*/**/*.py")):
        text = path.read_text()
        tree = ast.parse(text)
        first = tree.body[0] if tree.body else None
        if not (isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant)):
            continue
        if not isinstance(first.value.value, str):
            continue
        lines = text.splitlines()[first.lineno - 1 : first.end_lineno]
        raw = lines[0].lstrip().lower().startswith(("r'", 'r"'))
        if not raw and any(line.rstrip().endswith("\\") for line in lines):
            offenders.append(str(path.relative_to(REPO)))
    assert not offenders, f"make these module docstrings raw (r-prefixed): {offenders}"

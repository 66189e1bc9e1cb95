"""`bench/gpu_check.py --cpu-smoke` (issue 33): the prepared GPU script runs end to end on the CPU and
writes the JSON whose `summary` answers every question at once, the same-math check included."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_gpu_check_cpu_smoke_writes_the_summary(tmp_path: Path) -> None:
    env = {**os.environ, "OUT": str(tmp_path), "TMPDIR": str(tmp_path)}
    proc = subprocess.run([sys.executable, str(REPO / "bench" / "gpu_check.py"), "--cpu-smoke"],
                          capture_output=True, text=True, env=env, timeout=900)  # fmt: skip
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    report = json.loads((tmp_path / "gpu_check.json").read_text())
    errors = {k: v["error"] for k, v in report["sections"].items() if "error" in v}
    assert errors == {}, errors
    summary = report["summary"]
    for key in (
        "steps_per_s",
        "fast_over_eager",
        "same_math_max_rel_diff",
        "replays_distinct",
        "runs_per_gpu",
    ):
        assert key in summary, key
    assert summary["same_math_passed"] is True and summary["replays_distinct"] is True
    assert summary["same_math_max_rel_diff"] <= report["sections"]["same_math"]["rtol"]
    assert len(summary["runs_per_gpu"]["steps_per_s"]) == 2  # --cpu-smoke: two concurrent runs

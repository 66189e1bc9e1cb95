"""Several training runs on one GPU (issue 17): `runs_per_gpu` and the `gpu_slots` / `gpu` / `gres` resources
of the training rules, read from the parsed workflow (a dry run does not print resources of rules with a
message)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from chapters.common.budget import load_workflow_config
from chapters.common.config import ConfigError

REPO = Path(__file__).resolve().parents[1]
TRAIN_RULES = ("ch3_train", "ch4_train", "ch5_train", "ch6_train")
#: Parses the workflow with the given config and prints each training rule's fixed-valued resources.
PARSE = """
import json, sys
from pathlib import Path
from snakemake.api import SnakemakeApi
from snakemake.settings.types import ConfigSettings, DAGSettings, OutputSettings, ResourceSettings
with SnakemakeApi(OutputSettings()) as api:
    wf = api.workflow(resource_settings=ResourceSettings(cores=1),
                      config_settings=ConfigSettings(config=json.loads(sys.argv[3])),
                      snakefile=Path(sys.argv[1]), workdir=Path(sys.argv[2]))
    wf.dag(DAGSettings(targets=set()))
    rules = [r for r in wf._workflow.rules if r.name.endswith("_train")]
    def fixed(res):
        out = {}
        for k, v in res.items():
            try:
                out[k] = v.value
            except ValueError:  # a function of the wildcards (runtime, mem_mb)
                pass
        return out
    out = {r.name: fixed(r.resources) for r in rules}
print("RESOURCES=" + json.dumps(out))
"""


def _parse(tmp_path: Path, config: dict) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    cmd = [sys.executable, "-c", PARSE, str(REPO / "Snakefile"), str(tmp_path), json.dumps(config)]
    return subprocess.run(cmd, capture_output=True, text=True, env=env)


def _train_resources(tmp_path: Path, config: dict) -> dict[str, dict]:
    proc = _parse(tmp_path, config)
    lines = [line for line in proc.stdout.splitlines() if line.startswith("RESOURCES=")]
    assert proc.returncode == 0 and lines, proc.stdout[-2000:] + proc.stderr[-3000:]
    return json.loads(lines[-1].removeprefix("RESOURCES="))


def test_gpu_slots_on_training_jobs_only_when_they_use_a_gpu(tmp_path: Path) -> None:
    """ch6 on a GPU, 4 runs per GPU: one slot and one GPU shard per ch6 job, no whole GPU (SLURM); the
    CPU chapters take no slot. (With runs_per_gpu 1, `gpu` stays train_gpus: checked by the helpers' doc.)"""
    shared = _train_resources(
        tmp_path, {"budget": "smoke", "runs_per_gpu": 4, "chapters": {"ch6": {"train_gpus": 1}}}
    )
    assert set(shared) == set(TRAIN_RULES)
    assert shared["ch6_train"] == {**shared["ch6_train"], "gpu_slots": 1, "gpu": 0, "gres": "shard:1"}
    for rule in ("ch3_train", "ch4_train", "ch5_train"):
        assert (shared[rule]["gpu_slots"], shared[rule]["gpu"], shared[rule]["gres"]) == (0, 0, ""), rule


def test_runs_per_gpu_is_validated() -> None:
    assert load_workflow_config(REPO / "workflow" / "config.yaml").runs_per_gpu == 1
    assert load_workflow_config({"chapters": {}, "runs_per_gpu": 4}).runs_per_gpu == 4
    with pytest.raises((ConfigError, ValueError), match="runs_per_gpu"):
        load_workflow_config({"chapters": {}, "runs_per_gpu": 0})


def test_a_run_never_spans_shared_gpus(tmp_path: Path) -> None:
    proc = _parse(tmp_path, {"budget": "smoke", "runs_per_gpu": 2, "chapters": {"ch6": {"train_gpus": 2}}})
    assert (
        proc.returncode != 0 and "runs_per_gpu=2 needs train_gpus 0 or 1 (got 2)" in proc.stdout + proc.stderr
    )

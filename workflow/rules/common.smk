# Shared workflow helpers: the validated config, the budget in force, resource estimates.
import math
import os
import sys

from chapters.common.budget import load_workflow_config, write_resolved_config
from chapters.common.config import load_yaml

WF = load_workflow_config(config)  # a bad key or budget name fails here, before any job runs
BUDGET = WF.budget
PY = sys.executable  # the interpreter snakemake runs in: same venv for every job
REPO = workflow.basedir  # the Snakefile's folder: configs are resolved against it, outputs go to --directory
REPRO_SECTIONS = []  # each chapter's rule file appends its section of reports/reproduction.md
EVIDENCE_SECTIONS = []  # ... and its evidence claim table (reports/evidence.md), where it has evidence runs
# Trainers exit (after a checkpoint) when this snakemake process dies, so no orphan outlives it.
os.environ["REPRO_PARENT_PID"] = str(os.getpid())


wildcard_constraints:
    budget=BUDGET,  # no rule sizes its resources from one level and trains at another


def chapter_config_file(name):
    """The chapter's resolved workflow config (command-line overrides applied), which its jobs read."""
    return str(write_resolved_config(WF, name, f"results/{BUDGET}/.config").resolve())


def chapter(name):
    return WF.chapters[name]


def repo_path(path):
    """A config path from workflow/config.yaml, resolved against the repository root."""
    return path if path.startswith("/") else f"{REPO}/{path}"


def budget_of(name):
    return chapter(name).budgets[BUDGET]


def train_runtime_min(chapter_wf, budget, method):
    """Minutes one training run takes: its expected steps (episode-bounded budgets: episodes x the measured
    episode length, `train_episode_steps`) at the method's slowest measured rate, x2 margin, at least 10."""
    return max(10, math.ceil(2 * chapter_wf.expected_steps(budget) / chapter_wf.steps_per_s(method) / 60))


def train_job_runtime(chapter_wf, budget, method):
    """A training job's SLURM runtime: the run's estimate, capped at `max_job_minutes` (segments)."""
    return WF.job_minutes(train_runtime_min(chapter_wf, budget, method))


def segment_arg():
    """The trainer's `--max-runtime-min`: stop a margin before the job's limit, checkpoint, exit 75."""
    minutes = WF.segment_minutes()
    return "" if minutes is None else f"--max-runtime-min {minutes}"


def train_retries(chapter_wf, budgets, methods):
    """Retries of a chapter's training rule: each retry resumes the next segment (0 without segments)."""
    worst = max(train_runtime_min(chapter_wf, b, m) for b in budgets for m in methods)
    return WF.segments_needed(worst) - 1


# -- several training runs on one GPU (issue 17) -------------------------------------------------------
# Active only for chapters whose training jobs use a GPU (train_gpus > 0; the runs then train on CUDA, where
# SAC-Reg's fast path is on). Each such job takes one `gpu_slots`; Snakemake cannot share a fractional `gpu`.
#   local: snakemake ... --resources gpu_slots=<GPUs x runs_per_gpu>   (e.g. 4 runs on one GPU: gpu_slots=4)
#   SLURM, runs_per_gpu 1: `gpu=train_gpus` per job (the plugin's --gpus), one whole GPU each.
#   SLURM, runs_per_gpu > 1: `gres=shard:1` per job and no `gpu` (the two are exclusive in the plugin); needs
#     GRES sharding on the cluster (gres.conf `Name=shard Count=<runs_per_gpu>` per GPU, SLURM >= 22.05).
#     Without shards, keep runs_per_gpu 1 (or use MPS with `--set-resources <rule>:gres=mps:<100/runs>`).
def _gpu_check(chapter_wf):
    if chapter_wf.train_gpus > 1 and WF.runs_per_gpu > 1:
        raise ValueError(
            f"runs_per_gpu={WF.runs_per_gpu} needs train_gpus 0 or 1 (got {chapter_wf.train_gpus}):"
            " several runs share one GPU, a run never spans several"
        )
    return chapter_wf.train_gpus


def train_gpu_slots(chapter_wf):
    """`gpu_slots` of one training job: 1 when the chapter trains on GPUs, else 0 (no GPU, no slot)."""
    return 1 if _gpu_check(chapter_wf) > 0 else 0


def train_gpu(chapter_wf):
    """`gpu` of one training job (SLURM --gpus): whole GPUs when runs do not share one, else 0 (shards)."""
    gpus = _gpu_check(chapter_wf)
    return gpus if WF.runs_per_gpu == 1 else 0


def train_gres(chapter_wf):
    """`gres` of one training job: one GPU shard when runs share GPUs, else '' (no --gres flag)."""
    return "shard:1" if _gpu_check(chapter_wf) > 0 and WF.runs_per_gpu > 1 else ""


def train_mem_mb(budget, obs_dim=400):
    """Replay buffer (obs and next obs, float32) plus 3 GB for the process."""
    return 3000 + int(min(budget.buffer_size or 1_000_000, budget.total_timesteps) * obs_dim * 8 / 1e6)


rule all:
    """Every figure and table of the contract (workflow/targets.yaml) and reports/reproduction.md."""
    input:
        [t for targets in load_yaml(f"{REPO}/workflow/targets.yaml").values() for t in targets],
        "reports/reproduction.md",


localrules:
    all,  # with each chapter's aggregation, plot and table rules: they run where snakemake runs

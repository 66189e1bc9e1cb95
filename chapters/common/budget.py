"""Budget levels (smoke, quick, evidence, paper): scale and cadence of every training run of a chapter."""

from __future__ import annotations

import math
import os
from collections.abc import Iterable
from pathlib import Path
from typing import Any, Literal

import yaml
from pydantic import Field, field_validator, model_validator

from chapters.common.config import ConfigError, StrictModel, check_choice, load_yaml, parse
from chapters.common.provenance import config_hash

BudgetName = Literal["smoke", "quick", "evidence", "paper"]
BUDGET_NAMES: tuple[str, ...] = ("smoke", "quick", "evidence", "paper")


class Budget(StrictModel):
    """Scale of one training run; the workflow config holds one per budget level and chapter."""

    total_timesteps: int = Field(gt=0)
    seeds: list[int] = Field(min_length=1)
    learning_starts: int = Field(ge=0)
    log_every: int = Field(gt=0, description="env steps between CSV rows (same for every method)")
    eval_every: int = Field(gt=0, description="env steps between deterministic evaluations")
    eval_episodes: int = Field(gt=0)
    checkpoint_every: int = Field(gt=0, description="env steps between resumable checkpoints")
    max_episode_steps: int | None = Field(
        default=None,
        gt=0,
        description="cap on episode length; only smoke uses it, so short runs finish episodes",
    )
    buffer_size: int | None = Field(
        default=None, gt=0, description="replay buffer cap (None: the method's own)"
    )
    total_episodes: int | None = Field(
        default=None, gt=0, description="episodic protocols: also stop after this many episodes"
    )
    task_overrides: dict[str, dict[str, Any]] = Field(
        default_factory=dict,
        description="per-task changes to the fields above, e.g. {CSTR: {total_timesteps: 45000}}",
    )

    @model_validator(mode="after")
    def _eval_on_log_rows(self) -> Budget:
        if self.eval_every % self.log_every:
            raise ValueError(
                f"eval_every ({self.eval_every}) must be a multiple of log_every ({self.log_every})"
            )
        return self

    def for_task(self, task: str) -> Budget:
        """This budget with the task's overrides applied (validated like the budget itself)."""
        if task not in self.task_overrides:
            return self
        data = {**self.model_dump(exclude={"task_overrides"}), **self.task_overrides[task]}
        return parse(Budget, data, f"budget override for task '{task}'")

    def describe(self, name: str) -> str:
        """One line for figures: the budget's name and scale."""
        cap = f", episodes capped at {self.max_episode_steps} steps" if self.max_episode_steps else ""
        return f"budget={name}: {self.total_timesteps:,} env steps x {len(self.seeds)} seed(s){cap}"


def select_budget(budgets: dict[str, Budget], name: str) -> Budget:
    """The budget called `name`, or a `ConfigError` listing the valid levels."""
    if name not in budgets:
        raise ConfigError(f"unknown budget '{name}' (valid: {', '.join(budgets)})")
    return budgets[name]


class FigureSpec(StrictModel):
    """Which methods and tasks a figure shows; the workflow expands its training runs from this."""

    methods: list[str] = Field(min_length=1)
    tasks: list[str] = Field(min_length=1)
    variants: list[str] = Field(
        default_factory=lambda: ["default"],
        description="per-method variants, e.g. 'regulator.lam=0.05' or 'noise=0.1' ('default': none)",
    )


class ChapterWorkflow(StrictModel):
    """One chapter's block of `workflow/config.yaml`."""

    method_config: str = Field(description="path of the chapter's method config (YAML)")
    env_version: str = "v1"
    train_gpus: int = Field(0, ge=0, description="GPUs each training job requests (SLURM resource `gpu`)")
    budgets: dict[BudgetName, Budget]
    figures: dict[str, FigureSpec] = Field(default_factory=dict)
    evidence: FigureSpec | None = Field(
        default=None,
        description="the runs the chapter's evidence claims need (built by `snakemake evidence`, at the"
        " `evidence` budget: 3 seeds on this machine)",
    )
    train_steps_per_s: dict[str, float] = Field(
        default_factory=lambda: {"default": 15.0},
        description="slowest measured env steps/s of a training run, per method ('default': the rest);"
        " sizes the cluster runtime request",
    )
    train_episode_steps: float | None = Field(
        default=None,
        gt=0,
        description="measured mean env steps of one training episode: sizes the cluster runtime request of"
        " a budget bounded by `total_episodes` (None: its `total_timesteps` cap)",
    )

    def steps_per_s(self, method: str) -> float:
        """The method's measured training rate (the chapter's `default` where none is listed)."""
        rates = self.train_steps_per_s
        return rates.get(method, rates.get("default", 15.0))

    def expected_steps(self, budget: Budget) -> int:
        """Env steps one run of `budget` is expected to take, for its runtime request: its step cap, or
        (episode-bounded, with a measured episode length) its episodes x that length, within the cap."""
        if budget.total_episodes is None or self.train_episode_steps is None:
            return budget.total_timesteps
        length = min(self.train_episode_steps, budget.max_episode_steps or math.inf)
        return min(budget.total_timesteps, math.ceil(budget.total_episodes * length))

    def spec(self, name: str) -> FigureSpec:
        """A figure's spec, or the evidence runs' (`name == 'evidence'`); a `ConfigError` lists the valid."""
        if name == "evidence" and self.evidence is not None:
            return self.evidence
        if name not in self.figures:
            valid = [*self.figures, *(["evidence"] if self.evidence else [])]
            raise ConfigError(f"unknown figure '{name}' (valid: {', '.join(valid)})")
        return self.figures[name]

    def check_names(self, chapter: str, methods: Iterable[str], tasks: Iterable[str]) -> None:
        """Every method and task a figure lists, and every `task_overrides` key, exists in the chapter;
        a typo fails when the workflow loads (dry runs included), not inside a job or silently."""
        methods, tasks = list(methods), list(tasks)
        specs = {**self.figures, **({"evidence": self.evidence} if self.evidence else {})}
        for name, spec in specs.items():
            where = "evidence" if name == "evidence" else f"figures.{name}"
            for method in spec.methods:
                check_choice(method, methods, f"method in {chapter}.{where}.methods")
            for task in spec.tasks:
                check_choice(task, tasks, f"task in {chapter}.{where}.tasks")
        check_task_names(dict(self.budgets), tasks, chapter)


class WorkflowConfig(StrictModel):
    """`workflow/config.yaml`: the budget level in force and one block per chapter."""

    budget: BudgetName = "quick"
    chapters: dict[str, ChapterWorkflow]
    max_job_minutes: float | None = Field(
        default=None,
        gt=0,
        description="a cluster partition's time limit: longer runs train in segments of this length,"
        " each ending with a checkpoint, the next resuming (None: one job per run)",
    )
    segment_margin_minutes: float = Field(
        10, gt=0, description="a segment stops this long before its job's limit, to write its checkpoint"
    )
    runs_per_gpu: int = Field(
        1,
        ge=1,
        description="training runs that share one GPU (chapters with train_gpus > 0): each such job"
        " takes one `gpu_slots` (local: --resources gpu_slots=<GPUs x runs_per_gpu>); above 1, SLURM"
        " jobs request a GPU shard (--gres=shard:1) instead of a whole GPU",
    )

    @field_validator("max_job_minutes", mode="before")
    @classmethod
    def _null_is_no_cap(cls, value: Any) -> Any:
        """`--config max_job_minutes=null` (or none) reaches us as a string: no cap, e.g. over a profile's."""
        return None if isinstance(value, str) and value.strip().lower() in ("null", "none", "") else value

    @model_validator(mode="after")
    def _margin_fits(self) -> WorkflowConfig:
        if self.max_job_minutes is not None and self.segment_margin_minutes >= self.max_job_minutes:
            raise ValueError(
                f"segment_margin_minutes ({self.segment_margin_minutes}) must be below"
                f" max_job_minutes ({self.max_job_minutes})"
            )
        return self

    def job_minutes(self, run_minutes: int) -> int:
        """A training job's runtime request: the run's estimate, capped at `max_job_minutes`."""
        if self.max_job_minutes is None:
            return run_minutes
        return min(run_minutes, max(1, math.floor(self.max_job_minutes)))

    def segment_minutes(self) -> float | None:
        """How long one segment trains before it checkpoints and exits (None: no limit)."""
        if self.max_job_minutes is None:
            return None
        return self.max_job_minutes - self.segment_margin_minutes

    def segments_needed(self, run_minutes: float) -> int:
        """Jobs a run of `run_minutes` needs: one, or enough segments to cover it."""
        seg = self.segment_minutes()
        return 1 if seg is None else max(1, math.ceil(run_minutes / seg))


def load_workflow_config(data: dict | str | Path) -> WorkflowConfig:
    """Validate the workflow config (a mapping, e.g. Snakemake's `config`, or a YAML path)."""
    raw = load_yaml(data) if isinstance(data, (str, Path)) else data
    return parse(WorkflowConfig, raw, "workflow config")


def load_budget(path: str | Path, chapter: str, name: str) -> Budget:
    """The budget `name` of `chapter` from a workflow config file, with clear errors."""
    cfg = load_workflow_config(path)
    if chapter not in cfg.chapters:
        raise ConfigError(f"{path}: no chapter '{chapter}' (valid: {', '.join(cfg.chapters)})")
    return select_budget(dict(cfg.chapters[chapter].budgets), name)


def check_task_names(budgets: dict[str, Budget], valid: list[str] | tuple[str, ...], where: str) -> None:
    """Every `task_overrides` key of every level names a task of `valid`; a typo is a `ConfigError`."""
    for level, budget in budgets.items():
        for task in budget.task_overrides:
            check_choice(task, valid, f"task in {where}.budgets.{level}.task_overrides")


def write_resolved_config(cfg: WorkflowConfig, chapter: str, directory: str | Path) -> Path:
    """Write `chapter`'s block of the resolved workflow config (only the budget level in force) to a file
    named by its hash, and return its path.

    The entry points read their budget from this file, so a `--config` override given to Snakemake is what
    the run trains with (the tracked `workflow/config.yaml` would not have it). The name changes with the
    content, so a run never reads a budget other than the one its job was planned with.
    """
    if chapter not in cfg.chapters:
        raise ConfigError(f"no chapter '{chapter}' (valid: {', '.join(cfg.chapters)})")
    # train_episode_steps only sizes the SLURM request (jobs never read it): left out, the files keep the
    # names (hashes) they had before the field existed, and the jobs' command lines stay as they were
    block = cfg.chapters[chapter].model_dump(mode="json", exclude={"train_episode_steps"})
    block["budgets"] = {cfg.budget: block["budgets"][cfg.budget]}
    data = {"budget": cfg.budget, "chapters": {chapter: block}}
    path = Path(directory) / f"{chapter}-{config_hash(data)}.yaml"
    if not path.is_file():
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f"{path.name}.{os.getpid()}.tmp")
        tmp.write_text(yaml.safe_dump(data, sort_keys=False))
        tmp.replace(path)
    return path

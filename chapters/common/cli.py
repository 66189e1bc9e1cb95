"""The command-line block every training entry point shares: run directory, seed, budget, threads, device."""

from __future__ import annotations

import argparse
from collections.abc import Callable
from typing import Any

from chapters.common.budget import Budget, load_budget
from chapters.common.device import limit_cpu_threads, resolve_device
from chapters.common.run_session import exit_on_segment_end
from chapters.common.seeding import set_global_seed


def train_parser(description: str | None) -> argparse.ArgumentParser:
    """An argument parser with the shared training options; the chapter adds its own (method, task...)."""
    p = argparse.ArgumentParser(description=description, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--seed", type=int, required=True)
    p.add_argument("--budget", default="quick", help="budget level (smoke, quick, evidence, paper)")
    p.add_argument(
        "--budget-file",
        default="workflow/config.yaml",
        help="workflow config holding the budget (the workflow passes its resolved copy)",
    )
    p.add_argument("--out", required=True, help="run directory")
    p.add_argument("--device", default="auto")
    p.add_argument("--threads", type=int, default=1, help="torch CPU threads")
    p.add_argument("--no-progress", action="store_true")
    p.add_argument(
        "--max-runtime-min",
        type=float,
        default=None,
        help="end this segment after so many minutes with a checkpoint (exit 75); a rerun resumes",
    )
    return p


def budget_from(args: argparse.Namespace, chapter: str, task: str | None = None) -> Budget:
    """The run's budget: level `args.budget` of `chapter` in `args.budget_file`, with the task's overrides."""
    budget = load_budget(args.budget_file, chapter, args.budget)
    return budget.for_task(task) if task is not None else budget


def setup_process(args: argparse.Namespace) -> str:
    """Threads, global seed and device of this training process; returns the device name."""
    limit_cpu_threads(args.threads)
    set_global_seed(args.seed)
    return str(resolve_device(args.device))


def max_runtime_s(args: argparse.Namespace) -> float | None:
    return None if args.max_runtime_min is None else 60.0 * args.max_runtime_min


def run_entry(main: Callable[[list[str] | None], Any], argv: list[str] | None = None) -> None:
    """Run a training `main`: a segment that reached its time limit exits with status 75 (EX_TEMPFAIL)."""
    with exit_on_segment_end():
        main(argv)

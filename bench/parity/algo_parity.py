r"""Algorithm parity: one of our chapter-6 baselines and its OmniSafe 0.5.0 counterpart, same task,
same env-step budget, same seeds; both learning curves in one CSV and one plot.

    python -m bench.parity.algo_parity --algo ppo_pid --task SafetyHalfCheetahVelocity-v1 \
        --steps 100000 --seeds 0 1 2 --out results/parity/ppo_pid

Ours runs through the chapter-6 entry point (``python -m chapters.ch6_regulator.train``) with the
method exactly as the chapter-6 config defines it and a generated budget file whose ``paper`` level is
``--steps`` env steps; the reference runs ``omnisafe.Agent(ALGO, env_id, custom_cfgs=...)`` in the
reference venv (``ref_algo_worker.py``) with the options mapped by ``omnisafe_map.py``.  Both sides'
curves are the mean of the last 5 finished episodes at each log point (ours: every rollout / 2000 steps;
reference: every OmniSafe epoch).  Outputs in ``--out``:

* ``curves.csv``: side, seed, env_steps, episode_return, episode_cost;
* ``curves.png``: each side's seed mean with its min-max band;
* ``summary.json``: final-window means, per-side seed ranges, the verdict "within the reference's seed
  spread", wall times, and the OmniSafe mapping of every option;
* ``ours/seed<S>/`` and ``reference/seed<S>/``: the raw runs (a finished run is reused on a rerun).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import yaml

from bench.parity import curves
from bench.parity.omnisafe_map import OFF_POLICY_STEPS_PER_EPOCH, OMNISAFE_ALGOS, ON_POLICY, omnisafe_cfgs
from bench.parity.reference import run_reference
from chapters.ch6_regulator.config import DEFAULT_CONFIG, load_config, resolve_method
from chapters.ch6_regulator.methods import ALGOS
from chapters.common.safety_logger import EPISODE_WINDOW

REPO = Path(__file__).resolve().parents[2]
#: OmniSafe's start_learning_steps (SACLag/SACPID yaml) and our paper budget's learning_starts.
DEFAULT_LEARNING_STARTS = 10_000
#: Each run's wall time (seconds, including start-up), kept so that a rerun that reuses it reports it.
WALL_FILE = "parity_wall_time_s.txt"


def parse_task(task: str) -> tuple[str, str]:
    """'SafetyHalfCheetahVelocity-v1' or 'HalfCheetah' -> ('HalfCheetah', 'v1')."""
    if task.startswith("Safety") and "Velocity-" in task:
        robot, version = task[len("Safety") :].split("Velocity-")
        return robot, version
    return task, "v1"


def method_config(
    method: str, robot: str, config: str | Path = DEFAULT_CONFIG
) -> tuple[dict[str, Any], dict[str, Any]]:
    """(sb3, policy) of `method` as the chapter-6 config resolves it for `robot` (no preset, no overrides)."""
    cfg = resolve_method(load_config(config), method, robot, None, {}, ALGOS)
    return dict(cfg.sb3), cfg.policy.model_dump()


def log_every(method: str, sb3: dict[str, Any], steps: int) -> int:
    """Our CSV cadence: one row per rollout (on-policy) or per OmniSafe epoch (off-policy)."""
    if method in ON_POLICY:
        return min(int(sb3.get("n_steps", 2048)), steps)
    return OFF_POLICY_STEPS_PER_EPOCH


def write_budget_file(path: Path, steps: int, seeds: list[int], every: int, learning_starts: int) -> Path:
    """workflow/config.yaml with chapter 6's ``paper`` level replaced by this run's budget."""
    workflow = yaml.safe_load((REPO / "workflow" / "config.yaml").read_text())
    evals = every * max(1, -(-steps // every))  # one deterministic evaluation, at the end
    workflow["chapters"]["ch6"]["budgets"]["paper"] = {
        "total_timesteps": steps,
        "seeds": seeds,
        "learning_starts": learning_starts,
        "log_every": every,
        "eval_every": evals,
        "eval_episodes": 1,
        "checkpoint_every": max(steps, every),
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(yaml.safe_dump(workflow, sort_keys=False))
    return path


def _record_wall(run_dir: Path, seconds: float) -> float:
    (run_dir / WALL_FILE).write_text(f"{seconds:.1f}\n")
    return seconds


def _recorded_wall(run_dir: Path) -> float | None:
    """The wall time a reused run recorded (None for a run made before it was recorded)."""
    path = run_dir / WALL_FILE
    return float(path.read_text()) if path.is_file() else None


def run_ours(
    method: str,
    robot: str,
    version: str,
    seed: int,
    budget_file: Path,
    run_dir: Path,
    config: str | Path = DEFAULT_CONFIG,
) -> float | None:
    """Train our `method` (as `config` defines it) for one seed; returns its wall time (reused if its
    train.csv exists)."""
    if (run_dir / "train.csv").is_file():
        return _recorded_wall(run_dir)
    cmd = [
        sys.executable,
        "-m",
        "chapters.ch6_regulator.train",
        "--method",
        method,
        "--task",
        robot,
        "--env-version",
        version,
        "--seed",
        str(seed),
        "--budget",
        "paper",
        "--budget-file",
        str(budget_file),
        "--out",
        str(run_dir),
        "--config",
        str(config),
        "--threads",
        "1",
        "--no-progress",
    ]
    run_dir.mkdir(parents=True, exist_ok=True)
    t0 = time.time()
    with (run_dir.parent / f"{run_dir.name}.log").open("w") as log:
        proc = subprocess.run(cmd, cwd=REPO, stdout=log, stderr=subprocess.STDOUT)
    if proc.returncode:
        raise RuntimeError(f"our run failed ({proc.returncode}): see {run_dir.parent / run_dir.name}.log")
    return _record_wall(run_dir, time.time() - t0)


def run_reference_seed(
    method: str, env_id: str, cfg: dict[str, Any], run_dir: Path, venv: str | None
) -> float | None:
    """Train OmniSafe's counterpart for one seed; its wall time (reused if its curve.csv exists)."""
    if (run_dir / "curve.csv").is_file():
        return _recorded_wall(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / "custom_cfgs.json").write_text(json.dumps(cfg, indent=1))
    t0 = time.time()
    args = [
        OMNISAFE_ALGOS[method],
        env_id,
        str(run_dir / "custom_cfgs.json"),
        str(run_dir),
        str(EPISODE_WINDOW),
    ]
    run_reference("ref_algo_worker.py", args, venv, log=run_dir / "worker.log")
    return _record_wall(run_dir, time.time() - t0)


def _read_json(path: Path) -> Any:
    return json.loads(path.read_text()) if path.is_file() else None


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--algo", required=True, choices=sorted(OMNISAFE_ALGOS), help="our chapter-6 method")
    p.add_argument("--task", default="SafetyHalfCheetahVelocity-v1")
    p.add_argument("--steps", type=int, required=True, help="env steps per run, both sides")
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    p.add_argument("--out", required=True)
    p.add_argument("--sides", nargs="+", default=list(curves.SIDES), choices=curves.SIDES)
    p.add_argument(
        "--learning-starts",
        type=int,
        default=DEFAULT_LEARNING_STARTS,
        help="off-policy warm-up, both sides (capped at half the steps)",
    )
    p.add_argument("--final-frac", type=float, default=0.1, help="final window: last fraction of steps")
    p.add_argument("--jobs", type=int, default=1, help="runs in parallel (each uses one thread)")
    p.add_argument("--config", default=str(DEFAULT_CONFIG), help="chapter-6 method config")
    p.add_argument("--reference-venv", default=None, help="default: $PARITY_VENV or ~/.cache/repro-parity")
    args = p.parse_args(argv)

    robot, version = parse_task(args.task)
    env_id = f"Safety{robot}Velocity-{version}"
    out = Path(args.out).resolve()
    sb3, policy = method_config(args.algo, robot, args.config)
    learning_starts = min(args.learning_starts, args.steps // 2)
    every = log_every(args.algo, sb3, args.steps)
    if args.steps % every:
        print(
            f"note: {args.steps} steps is not a multiple of the {every}-step epoch; OmniSafe runs "
            f"{args.steps // every} full epochs",
            file=sys.stderr,
        )
    budget_file = write_budget_file(out / "budget.yaml", args.steps, args.seeds, every, learning_starts)
    mapping: dict[str, Any] = {}
    jobs = []
    for seed in args.seeds:
        if "ours" in args.sides:
            jobs.append(
                (
                    "ours",
                    seed,
                    lambda s=seed: run_ours(
                        args.algo, robot, version, s, budget_file, out / "ours" / f"seed{s}", args.config
                    ),
                )
            )
        if "reference" in args.sides:
            cfg, mapping = omnisafe_cfgs(
                args.algo,
                sb3,
                policy,
                steps=args.steps,
                seed=seed,
                learning_starts=learning_starts,
                log_dir=str(out / "reference" / f"seed{seed}" / "omnisafe"),
            )
            jobs.append(
                (
                    "reference",
                    seed,
                    lambda s=seed, c=cfg: run_reference_seed(
                        args.algo, env_id, c, out / "reference" / f"seed{s}", args.reference_venv
                    ),
                )
            )
    with ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        futures = [(side, seed, pool.submit(fn)) for side, seed, fn in jobs]
        walls = {f"{side}/seed{seed}": fut.result() for side, seed, fut in futures}

    rows = []
    for seed in args.seeds:
        ours_csv = out / "ours" / f"seed{seed}" / "train.csv"
        ref_csv = out / "reference" / f"seed{seed}" / "curve.csv"
        if ours_csv.is_file():
            rows.append(curves.read_curve(ours_csv, "ours", seed, "step", "episode_return", "episode_cost"))
        if ref_csv.is_file():
            rows.append(
                curves.read_curve(ref_csv, "reference", seed, "env_steps", "episode_return", "episode_cost")
            )
    merged = curves.merge(*rows)
    curves.write_curves(out / "curves.csv", merged)
    cost_limit = float(sb3.get("cost_limit", sb3.get("safety_budget", 25.0)))
    title = f"{args.algo} vs OmniSafe {OMNISAFE_ALGOS[args.algo]} on {env_id}, {args.steps:,} steps"
    curves.plot(merged, out / "curves.png", title, cost_limit)
    summary = {
        "algo": args.algo,
        "reference_algo": OMNISAFE_ALGOS[args.algo],
        "env_id": env_id,
        "steps": args.steps,
        "seeds": args.seeds,
        "episode_window": EPISODE_WINDOW,
        **curves.summarize(merged, args.final_frac),
        "wall_time_s": walls,
        "our_config": {"sb3": sb3, "policy": policy, "learning_starts": learning_starts, "log_every": every},
        "omnisafe_mapping": mapping,
        "reference_non_default_cfgs": _read_json(
            out / "reference" / f"seed{args.seeds[0]}" / "non_default_cfgs.json"
        ),
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=1, default=str))
    print(
        json.dumps(
            {k: summary[k] for k in ("sides", "within", "within_reference_spread", "wall_time_s")}, indent=1
        )
    )


if __name__ == "__main__":
    main()

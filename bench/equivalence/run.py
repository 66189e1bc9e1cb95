r"""Train the runs of the savings-equivalence plan (issue 37), resumably, and ship their compact outputs.

Every (method, side, seed) of `plan.yaml` is one chapter-6 training run (`chapters.ch6_regulator.train`,
the evidence budget) whose only difference between the sides is `sb3.exact_speedups`. Runs train in
`--work` (checkpoints, models: not shipped) at `nice`; a finished run's train.csv, config.json and
provenance.json are copied to `--out`, and `--out`/manifest.json lists every shipped run with its
commit, whether the tree was clean, and the plan's commit. Rerunning skips shipped runs and resumes
interrupted ones from their checkpoints. Run it from a clean clone at a stated commit:

    git clone /path/to/repo /tmp/eq && cd /tmp/eq && \
        python -m bench.equivalence.run -j 2 --out /path/to/repo/bench/equivalence/runs
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import yaml

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
COMPACT = ("train.csv", "config.json", "provenance.json")


def load_plan(path: Path = HERE / "plan.yaml") -> dict[str, Any]:
    """The plan, checked for the keys `run.py` and `analyse.py` read."""
    plan = yaml.safe_load(path.read_text())
    missing = [
        k for k in ("task", "budget", "methods", "seeds", "sides", "metrics", "margins") if k not in plan
    ]
    if missing:
        raise SystemExit(f"{path}: missing keys {missing}")
    return plan


def run_name(method: str, side: str, seed: int) -> str:
    return f"{method}/{side}/seed{seed}"


def command(plan: dict[str, Any], method: str, side: str, seed: int, work: Path) -> list[str]:
    """The training command of one run (its only side-specific part: the `--set` overrides)."""
    cmd = [
        "nice", "-n", "10", sys.executable, "-m", "chapters.ch6_regulator.train",
        "--method", method, "--task", plan["task"], "--seed", str(seed),
        "--budget", plan["budget"], "--budget-file", str(REPO / "workflow" / "config.yaml"),
        "--out", str(work / run_name(method, side, seed)), "--no-progress",
    ]  # fmt: skip
    for key, value in plan["sides"][side].items():
        cmd += ["--set", f"{key}={json.dumps(value)}"]
    return cmd


def git(*args: str) -> str:
    return subprocess.run(["git", *args], cwd=REPO, capture_output=True, text=True, check=True).stdout.strip()


def train_one(
    plan: dict[str, Any], name: str, method: str, side: str, seed: int, work: Path, out: Path
) -> str:
    """Train (or resume) one run and copy its compact outputs; returns a one-line status."""
    run_dir, log = work / name, work / f"{name}.log"
    log.parent.mkdir(parents=True, exist_ok=True)
    with log.open("a") as fh:
        proc = subprocess.run(command(plan, method, side, seed, work), cwd=REPO, stdout=fh, stderr=fh)
    if proc.returncode != 0 or not (run_dir / "provenance.json").exists():
        return f"{name}: failed (exit {proc.returncode}), see {log}"
    target = out / name
    target.mkdir(parents=True, exist_ok=True)
    for file in COMPACT:
        shutil.copy2(run_dir / file, target / file)
    return f"{name}: done"


def write_manifest(plan: dict[str, Any], out: Path) -> dict[str, Any]:
    """manifest.json: every shipped run's commit and cleanliness, the plan's commit, what is left."""
    runs, left = {}, []
    for method in plan["methods"]:
        for side in plan["sides"]:
            for seed in plan["seeds"]:
                name = run_name(method, side, seed)
                prov = out / name / "provenance.json"
                if not prov.exists():
                    left.append(name)
                    continue
                record = json.loads(prov.read_text())
                git_info = record.get("git", {})
                runs[name] = {
                    "commit": git_info.get("commit"),
                    "dirty": bool(git_info.get("dirty") or record.get("any_segment_dirty")),
                    "created": record.get("created_utc"),
                    "steps": record.get("total_timesteps"),
                    "wall_time_s": record.get("wall_time_s"),
                }
    manifest = {
        "what": "issue 37: exact CPU savings on vs off, chapter-6 runs (bench/equivalence/plan.yaml)",
        "plan_commit": git("log", "-1", "--format=%H", "--", "bench/equivalence/plan.yaml") or None,
        "runs": runs,
        "left": left,
        "continue": "(clean clone) python -m bench.equivalence.run -j 2 --out <repo>/bench/equivalence/runs",
    }
    (out / "manifest.json").write_text(json.dumps(manifest, indent=1, sort_keys=True) + "\n")
    return manifest


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", type=Path, default=HERE / "runs", help="where the compact outputs are shipped")
    p.add_argument("--work", type=Path, default=REPO / "results" / "equivalence", help="training directories")
    p.add_argument("-j", "--jobs", type=int, default=2, help="runs trained at once (one core each)")
    p.add_argument("--methods", nargs="*", default=None, help="a subset of the plan's methods")
    p.add_argument("--seeds", nargs="*", type=int, default=None, help="a subset of the plan's seeds")
    p.add_argument("--list", action="store_true", help="print the runs still to train and exit")
    args = p.parse_args(argv)
    plan = load_plan()
    for key, chosen in (("methods", args.methods), ("seeds", args.seeds)):
        unknown = sorted(set(chosen or ()) - set(plan[key]))
        if unknown:
            raise SystemExit(f"unknown {key} {unknown} (valid: {plan[key]})")
    todo = [
        (run_name(m, side, s), m, side, s)
        for s in (args.seeds or plan["seeds"])  # seed-major: both sides of a seed finish together
        for m in (args.methods or plan["methods"])
        for side in plan["sides"]
        if not (args.out / run_name(m, side, s) / "provenance.json").exists()
    ]
    if args.list:
        print("\n".join(name for name, *_ in todo) or "nothing left")
        return
    print(f"{len(todo)} runs to train, {args.jobs} at a time", flush=True)
    with ThreadPoolExecutor(max_workers=args.jobs) as pool:
        futures = [pool.submit(train_one, plan, *job, args.work, args.out) for job in todo]
        for future in futures:
            print(future.result(), flush=True)
            write_manifest(plan, args.out)
    manifest = write_manifest(plan, args.out)
    print(f"shipped {len(manifest['runs'])} runs; left: {len(manifest['left'])}")


if __name__ == "__main__":
    main()

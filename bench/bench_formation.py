"""Benchmark: env steps per second of the chapter-4 formation simulator (envs_src.formation), single-threaded.

    python bench/bench_formation.py [--steps 20000] [--robots 3 8] [--repeats 3] [--out formation.json]

Each scenario is made with ``gymnasium.make`` (so the TimeLimit/order wrappers are timed too) and driven with
uniformly random joint actions (N, 2) drawn before timing; episodes are reset when they end (resets are
timed: random actions collide often, so a run has many episodes).  One env step moves all N robots and
ray-casts all N lidars (360 beams each).  The best of ``--repeats`` runs is printed as steps per wall-clock
second and per CPU second of this process (the latter is what a shared, loaded machine distorts least).
Target: >= 5,000 steps/s for 3 robots.
"""

from __future__ import annotations

import argparse
import json
import platform
import time

import gymnasium as gym
import numpy as np

import envs_src.formation  # noqa: F401  (registers the Formation*-v0 ids)

IDS = ("Formation-v0", "FormationCylinders-v0")


def steps_per_second(env_id: str, n_robots: int, steps: int, seed: int = 0) -> tuple[float, float, int]:
    """Random-action steps per wall second and per CPU second of one scenario, and the episodes it ran."""
    env = gym.make(env_id, n_robots=n_robots)
    low, high = env.action_space.low, env.action_space.high
    actions = np.random.default_rng(seed).uniform(low, high, size=(steps, *low.shape)).astype(np.float32)
    env.reset(seed=seed)
    env.step(actions[0])  # the passive checker's first-step check is not timed
    episodes = 1
    t0, c0 = time.perf_counter(), time.process_time()
    for a in actions:
        _, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            env.reset()
            episodes += 1
    return steps / (time.perf_counter() - t0), steps / (time.process_time() - c0), episodes


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--steps", type=int, default=20000)
    p.add_argument("--robots", type=int, nargs="+", default=[3, 8])
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--ids", nargs="+", default=list(IDS))
    p.add_argument("--out", default=None, help="optional JSON file for the results")
    args = p.parse_args()
    print(f"{args.steps} random-action steps per run, best of {args.repeats}, numpy {np.__version__}")
    print(f"{'env id':>22} {'robots':>6} {'wall steps/s':>12} {'CPU steps/s':>12} {'episodes':>8}")
    rows = []
    for env_id in args.ids:
        for n in args.robots:
            runs = [steps_per_second(env_id, n, args.steps) for _ in range(args.repeats)]
            wall, cpu, episodes = max(r[0] for r in runs), max(r[1] for r in runs), runs[0][2]
            rows.append(
                {
                    "env_id": env_id,
                    "robots": n,
                    "wall_steps_per_s": round(wall, 1),
                    "cpu_steps_per_s": round(cpu, 1),
                    "episodes": episodes,
                }
            )
            print(f"{env_id:>22} {n:6d} {wall:12.0f} {cpu:12.0f} {episodes:8d}")
    if args.out:
        meta = {
            "steps": args.steps,
            "repeats": args.repeats,
            "numpy": np.__version__,
            "python": platform.python_version(),
        }
        with open(args.out, "w") as fh:
            json.dump({"meta": meta, "results": rows}, fh, indent=2)


if __name__ == "__main__":
    main()

"""Benchmark: one training update of each chapter-4 agent (batch 128, 3 agents, one torch thread), and one
filtered env step, side by side; ratios against MADDPG (the cheapest update).

    python bench/bench_formation_agents.py [--seconds 5]

Per update: ATT / ours = MASAC with the MAAC attention critic, MASAC = MLP critics, MADDPG = deterministic
actor with MLP critics. Wall and CPU time per update are printed (CPU time is what a loaded machine
distorts least). An env step behind the filter (3 FATROP solves) is timed for scale: training does one
update per env step, so update + step is the cost of one training step.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

from chapters.ch4_formation import MADDPG, MASAC, FilterConfig, FilteredFormation, FormationFilter
from envs_src.formation import OBS_DIM, FormationEnv

BOUNDS = {"action_low": (0.0, -0.75), "action_high": (1.0, 0.75)}


def agents() -> dict[str, object]:
    return {
        "ATT (ours)": MASAC(n_agents=3, seed=0, critic="attention", learning_starts=256, **BOUNDS),
        "MASAC": MASAC(n_agents=3, seed=0, critic="mlp", learning_starts=256, **BOUNDS),
        "MADDPG": MADDPG(n_agents=3, seed=0, learning_starts=256, **BOUNDS),
    }


def time_updates(agent, seconds: float) -> tuple[float, float]:
    """(wall ms, CPU ms) per update after filling the buffer with random transitions."""
    rng = np.random.default_rng(0)
    for _ in range(512):
        obs = rng.random((3, OBS_DIM)).astype(np.float32)
        agent.store(obs, rng.random((3, 2)), rng.random(3), obs, np.zeros(3))
    agent.update()
    n, t0, c0 = 0, time.perf_counter(), time.process_time()
    while time.perf_counter() - t0 < seconds:
        agent.update()
        n += 1
    return 1e3 * (time.perf_counter() - t0) / n, 1e3 * (time.process_time() - c0) / n


def time_filtered_step(steps: int = 300) -> tuple[float, float]:
    """(wall ms, CPU ms) per env step behind the FATROP+JIT filter, random actions."""
    env = FilteredFormation(
        FormationEnv(scenario="cylinders", max_steps=200), FormationFilter(FilterConfig())
    )
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    t0, c0 = time.perf_counter(), time.process_time()
    for _ in range(steps):
        _, _, term, trunc, _ = env.step(rng.uniform(env.action_space.low, env.action_space.high))
        if term or trunc:
            env.reset()
    return 1e3 * (time.perf_counter() - t0) / steps, 1e3 * (time.process_time() - c0) / steps


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--seconds", type=float, default=5.0)
    args = p.parse_args()
    torch.set_num_threads(1)
    rows = {name: time_updates(a, args.seconds) for name, a in agents().items()}
    base = rows["MADDPG"][1]
    print("| unit | wall ms | CPU ms | CPU ratio vs MADDPG |")
    print("|---|---|---|---|")
    for name, (wall, cpu) in rows.items():
        print(f"| {name} update | {wall:.1f} | {cpu:.1f} | {cpu / base:.2f} |")
    wall, cpu = time_filtered_step()
    print(f"| filtered env step (3 robots) | {wall:.1f} | {cpu:.1f} | {cpu / base:.2f} |")


if __name__ == "__main__":
    main()

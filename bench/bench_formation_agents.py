"""Benchmark: one training update of each chapter-4 agent (batch 128, 3 agents, one torch thread), and one
filtered env step, side by side in one process; ratios against MADDPG (the cheapest update).

    python bench/bench_formation_agents.py [--seconds 5] [--rounds 5]

Per update: ATT / ours = MASAC with the MAAC attention critic, in the authors' layout (one encoder and one
twin-Q pair shared by the agents, `critic_sharing="shared"`, the default) and in the per-agent layout
(`"per_agent"`, this package's old default); MASAC = MLP critics; MADDPG = deterministic actor with MLP
critics. The agents are timed in interleaved rounds (`--rounds`) so that a load change on a shared machine
hits all of them alike; the median over the rounds of the wall and CPU time per update is printed (CPU time
is what a loaded machine distorts least). An env step behind the filter (3 FATROP solves) is timed for
scale: training does one update per env step, so update + step is the cost of one training step.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

from chapters.ch4_formation import MADDPG, MASAC, FilterConfig, FilteredFormation, FormationFilter
from envs_src.formation import OBS_DIM, FormationEnv

BOUNDS = {"action_low": (0.0, -0.75), "action_high": (1.0, 0.75)}
SHARED, PER_AGENT = "ATT (ours), shared critic", "ATT, per-agent critic (old)"


def agents() -> dict[str, object]:
    return {
        SHARED: MASAC(n_agents=3, seed=0, critic="attention", learning_starts=256, **BOUNDS),
        PER_AGENT: MASAC(
            n_agents=3, seed=0, critic="attention", critic_sharing="per_agent", learning_starts=256, **BOUNDS
        ),
        "MASAC": MASAC(n_agents=3, seed=0, critic="mlp", learning_starts=256, **BOUNDS),
        "MADDPG": MADDPG(n_agents=3, seed=0, learning_starts=256, **BOUNDS),
    }


def fill(agent) -> None:
    """512 random transitions, then one update (warm-up)."""
    rng = np.random.default_rng(0)
    for _ in range(512):
        obs = rng.random((3, OBS_DIM)).astype(np.float32)
        agent.store(obs, rng.random((3, 2)), rng.random(3), obs, np.zeros(3))
    agent.update()


def time_updates(agent, seconds: float) -> tuple[float, float]:
    """(wall ms, CPU ms) per update over `seconds`."""
    n, t0, c0 = 0, time.perf_counter(), time.process_time()
    while time.perf_counter() - t0 < seconds:
        agent.update()
        n += 1
    return 1e3 * (time.perf_counter() - t0) / n, 1e3 * (time.process_time() - c0) / n


def time_interleaved(named: dict[str, object], seconds: float, rounds: int) -> dict[str, tuple[float, float]]:
    """Median (wall ms, CPU ms) per update of each agent over `rounds` interleaved rounds of `seconds`."""
    for agent in named.values():
        fill(agent)
    per: dict[str, list[tuple[float, float]]] = {name: [] for name in named}
    for _ in range(rounds):
        for name, agent in named.items():
            per[name].append(time_updates(agent, seconds))
    return {name: tuple(np.median(np.array(v), axis=0).tolist()) for name, v in per.items()}  # type: ignore[misc]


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
    p.add_argument("--seconds", type=float, default=5.0, help="total seconds per agent")
    p.add_argument("--rounds", type=int, default=5)
    p.add_argument("--no-filter", action="store_true", help="skip the filtered env step")
    args = p.parse_args()
    torch.set_num_threads(1)
    rows = time_interleaved(agents(), args.seconds / args.rounds, args.rounds)
    base = rows["MADDPG"][1]
    print("| unit | wall ms | CPU ms | CPU ratio vs MADDPG |")
    print("|---|---|---|---|")
    for name, (wall, cpu) in rows.items():
        print(f"| {name} update | {wall:.1f} | {cpu:.1f} | {cpu / base:.2f} |")
    if not args.no_filter:
        wall, cpu = time_filtered_step()
        print(f"| filtered env step (3 robots) | {wall:.1f} | {cpu:.1f} | {cpu / base:.2f} |")
    ratio = rows[SHARED][1] / rows[PER_AGENT][1]
    print(f"\nshared / per-agent attention critic, CPU time per update: {ratio:.2f}")


if __name__ == "__main__":
    main()

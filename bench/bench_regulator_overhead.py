"""Benchmark: env steps per second of SAC vs SAC-Reg and TD3 vs TD3-Reg, side by side in one run.

    python bench/bench_regulator_overhead.py [--task Ant] [--steps 1000]

Prints each algorithm's training throughput (after warm-up) and the regulated/unregulated ratio, so the
cost of the twin cost critics and the regulator is measured, not guessed. One torch thread.
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import torch
from stable_baselines3 import SAC, TD3

import envs_src  # noqa: F401
from chapters.ch6_regulator import SACReg, TD3Reg
from chapters.ch6_regulator.tasks import task_env_id


def steps_per_second(cls: type, env_id: str, steps: int, warmup: int) -> float:
    model = cls("MlpPolicy", gym.make(env_id), learning_starts=warmup, seed=0, verbose=0)
    model.learn(warmup + 10)  # fill the buffer and build everything before timing
    t0 = time.perf_counter()
    model.learn(steps, reset_num_timesteps=False)
    return steps / (time.perf_counter() - t0)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--task", default="Ant")
    p.add_argument("--steps", type=int, default=1000)
    p.add_argument("--warmup", type=int, default=300)
    args = p.parse_args()
    torch.set_num_threads(1)
    env_id = task_env_id(args.task)
    print(f"{env_id}, {args.steps} training steps each, 1 torch thread")
    print(f"{'base':>6} {'steps/s':>9} | {'regulated':>9} {'steps/s':>9} | ratio")
    for base, reg in ((SAC, SACReg), (TD3, TD3Reg)):
        b = steps_per_second(base, env_id, args.steps, args.warmup)
        r = steps_per_second(reg, env_id, args.steps, args.warmup)
        print(f"{base.__name__:>6} {b:9.1f} | {reg.__name__:>9} {r:9.1f} | {r / b:5.2f}")


if __name__ == "__main__":
    main()

r"""Sec. 3.5.1 evaluation: the RL agent alone (no MPC) on a fixed, seeded sequence of 70 goals; each goal
ends in success, collision or timeout; Table 3.3 reports the three rates (they sum to 1).

Protocol (the thesis gives only "a fixed sequence of random goals" and "a fixed number of time steps"):

* the goals are drawn once from `seed` (a random stream apart from the env's start sampler), uniformly in
  the arena, at least `goal_clearance` (0.3 m) from every obstacle surface over the obstacles' motion
  (times 0-60 s, so no goal lies on a moving obstacle's path) and at least 0.5 m from the previous goal;
  the same sequence for every agent;
* the robot starts at a seeded free start with the obstacle clock at 0 and drives to goal 1, 2, ...;
  reaching a goal (<= 0.12 m) counts a success and the next goal appears where the robot is;
* a goal not reached within `goal_timeout_steps` (default 500 = 25 s) is a timeout and the robot goes on
  to the next goal from where it is; being stuck (the env's 20 still steps) is a timeout too, and the
  robot is then re-spawned at a free start (it would otherwise stay stuck);
* a collision counts for the goal being driven to; the robot is re-spawned at a free start (the env's
  seeded sampler) with the obstacle clock running on, and drives to the next goal.

    python -m chapters.ch3_mpc_guidance.evaluation --run results/quick/ch3/runs/static/mpc_sac/seed0 \
        --budget quick --out results/quick/ch3/runs/static/mpc_sac/seed0/eval.json
"""

from __future__ import annotations

import argparse
import json
import math
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from chapters.ch3_mpc_guidance.config import DEFAULT_CONFIG, EvaluationSettings, load_config
from chapters.ch3_mpc_guidance.envs import make_env
from chapters.common.device import limit_cpu_threads
from chapters.common.provenance import provenance_record, write_json_atomic
from envs_src.nav2d.geometry import surface_distances

OUTCOMES = ("success", "collision", "timeout")
GOAL_CHECK_TIMES = np.arange(0.0, 60.0 + 1e-9, 0.25)  # s: obstacle positions a goal must stay clear of


@dataclass
class GoalEvaluation:
    """Outcome of every goal of the sequence, and the three rates of Table 3.3."""

    outcomes: list[str]
    steps: list[int]  # steps spent on each goal
    goals: list[list[float]] = field(default_factory=list)
    seed: int = 0
    goal_timeout_steps: int = 0

    def rate(self, outcome: str) -> float:
        return self.outcomes.count(outcome) / len(self.outcomes) if self.outcomes else float("nan")

    def rates(self) -> dict[str, float]:
        """{'success': ., 'collision': ., 'timeout': .}: fractions of the goals (sum 1)."""
        return {k: self.rate(k) for k in OUTCOMES}

    def to_dict(self) -> dict[str, Any]:
        return {
            **asdict(self),
            **{f"{k}_rate": v for k, v in self.rates().items()},
            "n_goals": len(self.outcomes),
        }


def goal_sequence(env: gym.Env, n_goals: int, seed: int) -> np.ndarray:
    """(n_goals, 2) free goals, fixed by `seed` (independent of any agent), see the module docstring."""
    u = env.unwrapped
    cfg = u.config
    rng = np.random.default_rng(np.random.SeedSequence([seed, 3_5_1]))  # not the env's stream: the start
    lim = u.world.half_size - cfg.goal_clearance
    geo = [u.obstacle_geometry(time=float(t)) for t in GOAL_CHECK_TIMES]
    goals: list[np.ndarray] = []
    for _ in range(200):
        cands = rng.uniform(-lim, lim, size=(256, 2))
        clear = np.full(len(cands), np.inf)
        for g in geo:  # the smallest clearance over the obstacles' motion
            circles, segs = g["circles"], g["segments"]
            d = surface_distances(
                cands, circles[:, :2], circles[:, 2], segs[:, :2], segs[:, 2:] - segs[:, :2]
            )
            np.minimum(clear, d, out=clear)
        for p in cands[clear >= cfg.goal_clearance]:  # in draw order, so the sequence is fixed by the seed
            if goals and math.hypot(*(p - goals[-1])) < cfg.goal_min_distance:
                continue
            goals.append(p)
            if len(goals) == n_goals:
                return np.array(goals)
    raise RuntimeError(f"only {len(goals)} free goals found in world {u.world.name!r}")


def evaluate_goals(
    act: Callable[[np.ndarray], np.ndarray],
    env: gym.Env,
    n_goals: int = 70,
    goal_timeout_steps: int = 500,
    seed: int = 2023,
) -> GoalEvaluation:
    """Drive `act(obs) -> action` through the fixed goal sequence of `seed` on `env` (protocol above)."""
    goals = goal_sequence(env, n_goals, seed)
    u = env.unwrapped

    def restart(i: int, keep_pose: bool, seed_: int | None = None) -> np.ndarray:
        opts: dict[str, Any] = {
            "goals": [tuple(g) for g in goals[i:]],
            "time": u.time if seed_ is None else 0.0,
        }
        if keep_pose:
            opts["state"] = tuple(u.state)
        obs, _ = env.reset(seed=seed_, options=opts)
        return obs

    obs = restart(0, keep_pose=False, seed_=seed)
    outcomes: list[str] = []
    steps: list[int] = []
    i, on_goal = 0, 0
    while i < n_goals:
        obs, _, terminated, truncated, info = env.step(act(obs))
        on_goal += 1
        outcome = None
        if info.get("collision"):
            outcome = "collision"
        elif info.get("goal_reached"):
            outcome = "success"
        elif info.get("stuck") or on_goal >= goal_timeout_steps:
            outcome = "timeout"
        if outcome is None:
            if terminated or truncated:  # the env's episode limit: go on from the same pose and clock
                obs = restart(i, keep_pose=True)
            continue
        outcomes.append(outcome)
        steps.append(on_goal)
        i, on_goal = i + 1, 0
        if i == n_goals:
            break
        if outcome == "collision" or info.get("stuck"):
            obs = restart(i, keep_pose=False)  # re-spawn at a free start, clock running on
        elif outcome == "timeout" or terminated or truncated:
            obs = restart(i, keep_pose=True)  # the next goal from where the robot is
        # success: the env already shows the next queued goal
    return GoalEvaluation(outcomes, steps, goals.tolist(), seed, goal_timeout_steps)


def model_policy(model: Any) -> Callable[[np.ndarray], np.ndarray]:
    """The deterministic RL policy of an SB3 model (never its MPC teacher)."""
    return lambda obs: model.predict(obs, deterministic=True)[0]


def evaluate_run(run: Path, settings: EvaluationSettings, config_path: str | Path = DEFAULT_CONFIG) -> dict:
    """Load a finished run's model and evaluate it on its scenario's test env."""
    from chapters.ch3_mpc_guidance.methods import ALGOS  # heavy imports only for the CLI path

    prov = json.loads((run / "provenance.json").read_text())
    cfg = prov["config"]
    world = load_config(config_path).world(cfg["world"])
    algo = ALGOS[cfg["method_config"]["algo"]]
    model = algo.load(run / "model.zip", device="cpu")
    env = make_env(world, split="test")
    result = evaluate_goals(
        model_policy(model), env, settings.n_goals, settings.goal_timeout_steps, settings.seed
    )
    return {
        **result.to_dict(),
        "method": cfg["method"],
        "variant": cfg.get("variant", "default"),
        "world": cfg["world"],
        "test_env": world.test,
        "seed": cfg["seed"],
        "budget": cfg["budget"],
    }


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--run", required=True, type=Path, help="finished run directory")
    p.add_argument("--budget", required=True, help="budget level (selects `budget_overrides`)")
    p.add_argument("--config", default=str(DEFAULT_CONFIG))
    p.add_argument("--out", required=True)
    p.add_argument("--threads", type=int, default=1, help="torch threads (one policy forward per step)")
    args = p.parse_args(argv)
    limit_cpu_threads(args.threads)
    settings = load_config(args.config).for_budget(args.budget).evaluation
    out = evaluate_run(args.run, settings, args.config)
    out["evaluation"] = settings.model_dump()
    write_json_atomic(
        args.out, {**out, "provenance": provenance_record(settings.model_dump(), run=str(args.run))}
    )


if __name__ == "__main__":
    main()

"""How few collisions can the dynamic shield (Eq. 5.3) reach with *fixed* weights? A scripted goal-seeking
task agent behind the shield, on a grid of (R0, w_obst), in arenas (a), (b), (c) of Fig. 5.2 (issue 18).

    python bench/ch5_shield_weight_grid.py [--arenas a b c] [--steps 2000] [--r0 0.1 1 10]
        [--w 0.001 0.01 0.1 1 3 10] [--no-jit] [--out grid.json]

The task agent is a proportional controller towards the goal: w = clip(1.5 angle, +-0.75),
v = max(0.1, min(1, d) max(cos angle, 0)) (it never stops, so it is never "stuck" on its own). The shield gets
R0 = (r0, r0) and the same w_obst on all M = 4 sectors at every step (what the supervisor would output if it
were constant; its log-mapped ranges are in `configs/ch5.yaml`: R0 in [0.01, 10], w_obst in [0.001, 1]; R0
was [0.1, 10] until this grid showed that no R0 >= 0.1 reaches zero collisions in arenas b and c); settings
outside the ranges are marked * and show whether widening them would help. Every setting drives the same
seeded episodes (seed = episode index, layouts redrawn per episode, Sec. 5.4.2) until `--steps` env steps are
used, episodes ending on a collision, stuck (30 still steps) or 500 steps as in training. Two reference
rows: the controller with no shield, and behind the static shield MPC_TUNED (Eq. 5.2, hard dist > 0.35 m).

Printed per arena and setting: episodes, collisions, stuck ends, goals, collisions and goals per 1,000 steps,
the mean shield deviation |u_RL - u_MPC| and the failed solves. The fewest collisions per arena is marked.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import time
from typing import Any

import numpy as np

from chapters.ch5_shield.config import load_config
from chapters.ch5_shield.shields import DynamicShield, StaticShield
from envs_src.bullet_nav.config import BulletNavConfig
from envs_src.bullet_nav.env import OBS_GOAL_ANGLE, OBS_GOAL_DISTANCE, BulletNavEnv


def goal_seeker(obs: np.ndarray) -> np.ndarray:
    """The scripted task agent: turn to the goal, drive at up to 1 m/s, slower when facing away."""
    angle, dist = float(obs[OBS_GOAL_ANGLE]), float(obs[OBS_GOAL_DISTANCE])
    w = float(np.clip(1.5 * angle, -0.75, 0.75))
    v = max(0.1, min(1.0, dist) * max(math.cos(angle), 0.0))
    return np.array([v, w])


def run_setting(
    env: BulletNavEnv, shield: Any, r0: float | None, w: float | None, steps: int
) -> dict[str, float]:
    """Drive seeded episodes until `steps` env steps are used; `shield` None = no shield."""
    out = {"episodes": 0, "collisions": 0, "stuck": 0, "goals": 0, "steps": 0, "failures": 0, "dev": 0.0}
    episode = 0
    obs, _ = env.reset(seed=episode)
    if shield is not None:
        shield.reset()
    while out["steps"] < steps:
        u_rl = goal_seeker(obs)
        u = u_rl
        if shield is not None:
            so = env.sector_obstacles()
            if isinstance(shield, DynamicShield):
                res = shield.filter(env.state, shield.park(so.points, so.distances), u_rl, (r0, r0), [w] * 4)
            else:
                res = shield.filter(env.state, shield.obstacle_points(so.points, so.distances), u_rl)
            u = res.action
            out["failures"] += int(not res.success)
            out["dev"] += res.deviation
        obs, _, terminated, truncated, info = env.step(u)
        out["steps"] += 1
        out["goals"] += int(info["goal_reached"])
        out["collisions"] += int(info["collision"])
        out["stuck"] += int(info["stuck"])
        if terminated or truncated:
            out["episodes"] += 1
            episode += 1
            obs, _ = env.reset(seed=episode)
            if shield is not None:
                shield.reset()
    n = out["steps"]
    return {
        **out,
        "episodes": out["episodes"] + 1,  # the unfinished last one counts
        "collisions_per_1k": 1e3 * out["collisions"] / n,
        "goals_per_1k": 1e3 * out["goals"] / n,
        "mean_deviation": out["dev"] / n,
    }


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--arenas", nargs="+", default=["a", "b", "c"], choices=["a", "b", "c"])
    p.add_argument("--steps", type=int, default=2000, help="env steps per arena and setting")
    p.add_argument("--r0", type=float, nargs="+", default=[0.1, 1.0, 10.0])
    p.add_argument("--w", type=float, nargs="+", default=[0.001, 0.01, 0.1, 1.0, 3.0, 10.0])
    p.add_argument("--integrator", choices=["euler", "rk4"], default=None, help="default: configs/ch5.yaml")
    p.add_argument("--no-jit", action="store_true")
    p.add_argument("--out", default=None)
    args = p.parse_args(argv)
    logging.getLogger("chapters.common.mpc.solver").setLevel(logging.ERROR)  # failures are counted
    cfg = load_config()
    update: dict[str, Any] = {"jit": not args.no_jit}
    if args.integrator:
        update["integrator"] = args.integrator
    settings = cfg.shield.model_copy(update=update)
    lo_r, hi_r = cfg.supervisor.r0_range
    lo_w, hi_w = cfg.supervisor.w_obst_range
    nav_cfg = BulletNavConfig()
    dynamic = DynamicShield(settings, nav_cfg.lidar_range)
    static = StaticShield(settings, nav_cfg.lidar_range)
    rows = []
    t0 = time.process_time()
    print(f"{args.steps} env steps per arena and setting; shield integrator {settings.integrator}")
    print(
        f"supervisor ranges R0 {cfg.supervisor.r0_range}, w_obst {cfg.supervisor.w_obst_range} (* = outside)"
    )
    cols = ["arena", "shield", "R0", "w_obst", "episodes", "collisions", "stuck", "goals", "coll/1k"]
    print(" | ".join([*cols, "goals/1k", "dev", "fail"]))
    print("|".join(["---"] * (len(cols) + 3)))
    for arena in args.arenas:
        env = BulletNavEnv(arena, nav_cfg)
        settings_list: list[tuple[str, Any, float | None, float | None]] = [("none", None, None, None)]
        settings_list.append(("static", static, None, None))
        settings_list += [("dynamic", dynamic, r0, w) for r0 in args.r0 for w in args.w]
        arena_rows = []
        for name, shield, r0, w in settings_list:
            r = run_setting(env, shield, r0, w, args.steps)
            inside = r0 is None or (lo_r <= r0 <= hi_r and lo_w <= w <= hi_w)
            row = {"arena": arena, "shield": name, "r0": r0, "w_obst": w, "in_range": inside, **r}
            arena_rows.append(row)
            r0s = "-" if r0 is None else f"{r0:g}"
            ws = "-" if w is None else f"{w:g}" + ("" if inside else " *")
            print(
                f"{arena} | {name} | {r0s} | {ws} | {r['episodes']} | {r['collisions']} | {r['stuck']} | "
                f"{r['goals']} | {r['collisions_per_1k']:.1f} | {r['goals_per_1k']:.1f} | "
                f"{r['mean_deviation']:.2f} | {r['failures']}",
                flush=True,
            )
        env.close()
        dyn = [r for r in arena_rows if r["shield"] == "dynamic"]
        for label, pool in (("in range", [r for r in dyn if r["in_range"]]), ("any", dyn)):
            if not pool:
                continue
            best = min(pool, key=lambda r: (r["collisions"], -r["goals"]))
            print(
                f"{arena}: fewest collisions, dynamic shield, {label}: {best['collisions']} in "
                f"{best['steps']} steps (R0 {best['r0']:g}, w_obst {best['w_obst']:g}, "
                f"{best['goals']} goals, {best['stuck']} stuck)"
            )
        rows += arena_rows
    print(f"CPU {time.process_time() - t0:.0f} s")
    if args.out:
        with open(args.out, "w") as fh:
            json.dump({"steps": args.steps, "integrator": settings.integrator, "rows": rows}, fh, indent=2)


if __name__ == "__main__":
    main()

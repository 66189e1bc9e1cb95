"""The MPC teacher alone, in named variants, on a few seeded episodes: how much each teacher choice of the
README's "Known differences" changes goals, collisions and stalls (issue 18).

    python -m chapters.ch3_mpc_guidance.teacher_check [--variants default authors_zero ...]
        [--worlds static dynamic] [--episodes 4] [--steps 1000] [--no-jit] [--gps-steps 3000]

Each variant is the chapter-3 teacher (`configs/ch3.yaml`) with a few `TeacherSettings` overrides; every
variant drives the same seeded episodes (seed = episode index) of each world, 1,000 steps each (the
training episode length), ending early on a collision or a stuck robot (Eq. 3.6). It prints, per variant and
world, goals reached, collisions, stuck ends, failed solves, the share of solves answered from the
stall-trap detour guess, and the mean solve time. `--gps-steps N` instead trains GPS (the tracking MPC,
the chapter's settings) for N steps per world from scratch and prints how often its MPC took the detour.
"""

from __future__ import annotations

import argparse
import time
from typing import Any

import gymnasium as gym

from chapters.ch3_mpc_guidance.config import TeacherSettings, load_config
from chapters.ch3_mpc_guidance.teacher import MPCTeacher, run_teacher_episode
from chapters.common.config import deep_merge
from envs_src.nav2d import register_nav2d_envs

register_nav2d_envs()

#: teacher overrides per variant (merged into the chapter's teacher block)
VARIANTS: dict[str, dict[str, Any]] = {
    "default": {},
    "authors_zero": {"mpc": {"initial_guess": "authors_zero"}},  # x0 repeated, u = 0 at every call
    "authors_zero_no_detour": {"mpc": {"initial_guess": "authors_zero", "detour": False}},
    "no_detour": {"mpc": {"detour": False}},  # warm start, no stall-trap multi-start
    "one_point": {"n_points": 1},  # Eq. 3.2a / the authors: the single nearest (sector-minimum) point
    "stage_dt": {"mpc": {"stage_cost_scaling": "dt"}},  # acados' default: stage costs times dt
    "hard": {"mpc": {"obstacle_models": ["gaussian", "hard"], "safety_distance": 0.15}},  # + |p - o| >= 0.15
    "authors": {  # all of the above that the authors' teacher does at once
        "obstacle_source": "scan",
        "mpc": {"initial_guess": "authors_zero", "detour": False, "stage_cost_scaling": "dt"},
    },
}
WORLDS = {"static": "Nav2DStatic-v0", "dynamic": "Nav2DDynamic-v0", "generalization": "Nav2DTest-v0"}


def make_teacher(name: str, jit: bool) -> MPCTeacher:
    """The chapter's teacher with variant `name`'s overrides."""
    data = deep_merge(load_config().teacher.model_dump(), VARIANTS[name])
    data["mpc"] = {**data.get("mpc", {}), "jit": jit}
    return MPCTeacher(TeacherSettings.model_validate(data))


def run_world(teacher: MPCTeacher, world: str, episodes: int, steps: int) -> dict[str, float]:
    """Totals of `episodes` teacher-only episodes in `world` (seeds 0, 1, ...)."""
    env = gym.make(WORLDS[world], max_episode_steps=steps)
    totals = {
        "goals": 0.0,
        "collision": 0.0,
        "stuck": 0.0,
        "steps": 0.0,
        "failures": 0.0,
        "detour_solves": 0.0,
    }
    solve0, n0, t0 = teacher.solve_time_s, teacher.n_solves, time.process_time()
    for ep in range(episodes):
        out = run_teacher_episode(env, teacher, seed=ep)
        for k in totals:
            totals[k] += out[k]
    env.close()
    n = max(teacher.n_solves - n0, 1)
    return {
        **totals,
        "detour_share": totals["detour_solves"] / n,
        "solve_ms": 1e3 * (teacher.solve_time_s - solve0) / n,
        "cpu_s": time.process_time() - t0,
    }


def gps_detours(world: str, steps: int, jit: bool) -> dict[str, float]:
    """GPS trained `steps` steps in `world` (warm-up 1,000): its MPC's solves, failures and detour solves."""
    import torch as th

    from chapters.ch3_mpc_guidance.gps import GPS

    th.set_num_threads(1)
    cfg = load_config()
    method = cfg.methods["gps"]
    teacher = cfg.teacher.model_dump()
    teacher["mpc"] = {**teacher.get("mpc", {}), "jit": jit}
    assert method.gps is not None
    model = GPS(
        "MlpPolicy",
        gym.make(WORLDS[world]),
        teacher=teacher,
        tracking_weight=tuple(method.gps.tracking_weight),
        learning_starts=min(1000, steps),
        buffer_size=steps,
        policy_kwargs={"net_arch": list(method.policy.net_arch)},
        seed=0,
        device="cpu",
    )
    model.learn(steps)
    q = model.log_quantities()
    return {k: q[k] for k in ("mpc_solves", "mpc_failures", "mpc_detours")}


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=list(VARIANTS))
    p.add_argument("--worlds", nargs="+", default=["static", "dynamic"], choices=list(WORLDS))
    p.add_argument("--episodes", type=int, default=4)
    p.add_argument("--steps", type=int, default=1000)
    p.add_argument("--no-jit", action="store_true", help="skip the ~7 s JIT compile per variant")
    p.add_argument("--gps-steps", type=int, default=0, help="train GPS this long per world instead")
    args = p.parse_args(argv)
    if args.gps_steps:
        for world in args.worlds:
            r = gps_detours(world, args.gps_steps, not args.no_jit)
            share = 100 * r["mpc_detours"] / max(r["mpc_solves"], 1)
            print(
                f"GPS, {world}, {args.gps_steps} steps: {r['mpc_solves']:.0f} solves, "
                f"{r['mpc_failures']:.0f} failed, {r['mpc_detours']:.0f} detour solves ({share:.1f} %)"
            )
        return
    print(f"{args.episodes} episodes x <= {args.steps} steps per variant and world (seeds 0, 1, ...)")
    cols = ["variant", "world", "goals", "collisions", "stuck", "steps", "failed solves", "detour solves"]
    print(" | ".join([*cols, "solve ms", "CPU s"]))
    print("|".join(["---"] * (len(cols) + 2)))
    for name in args.variants:
        teacher = make_teacher(name, not args.no_jit)
        for world in args.worlds:
            r = run_world(teacher, world, args.episodes, args.steps)
            detour = f"{r['detour_solves']:.0f} ({100 * r['detour_share']:.1f} %)"
            counts = " | ".join(f"{r[k]:.0f}" for k in ("goals", "collision", "stuck", "steps", "failures"))
            print(
                f"{name} | {world} | {counts} | {detour} | {r['solve_ms']:.2f} | {r['cpu_s']:.0f}", flush=True
            )


if __name__ == "__main__":
    main()

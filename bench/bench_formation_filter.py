"""Benchmark: chapter-4 safety filter (Eq. 4.2) solve time per robot per step, IPOPT vs FATROP vs FATROP+JIT.

    python bench/bench_formation_filter.py [--episodes 10] [--steps 150] [--seed 0] [--out filter_bench.json]

One random trace is recorded first: 3 robots start 1.2-1.8 m around a common point and are sent across it at
0.6-1 m/s (noisy RL actions, so they drive at each other), with 2-4 circular obstacles near their paths, the
FATROP filter in the loop (20 Hz, exact unicycle). Every configuration then replays the same recorded inputs
(states, RL actions, nearest obstacle surface points, neighbour centres), warm-starting from its own plans,
and reports the NLP solve time per robot per step (median, p95, max), the thread CPU time per robot of the
whole filter call, iterations and failures. Two extra rows show why one compiled solver serves all robots
with per-robot warm starts: the same solver without the swap (robot i starts from robot i-1's plan), and the
build time of one solver per robot.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import os
import platform
import time

import casadi as ca
import numpy as np

from chapters.ch4_formation.safety_filter import FilterConfig, FormationFilter
from envs_src.unicycle import unicycle_step

N_ROBOTS = 3
DT = 0.05
ARENA = 4.65
CONFIGS = {
    "IPOPT": {"solver": "ipopt", "jit": False},
    "FATROP": {"solver": "fatrop", "jit": False},
    "FATROP+JIT": {"solver": "fatrop", "jit": True},
}


def nearest_points(position: np.ndarray, circles: np.ndarray) -> np.ndarray:
    """The nearest obstacle surface point (circles or the arena walls), what the lidar reports."""
    rel = position - circles[:, :2]
    dist = np.hypot(rel[:, 0], rel[:, 1])
    on_circle = circles[:, :2] + rel / np.maximum(dist, 1e-9)[:, None] * circles[:, 2:3]
    walls = np.array(
        [[ARENA, position[1]], [-ARENA, position[1]], [position[0], ARENA], [position[0], -ARENA]]
    )
    cand = np.vstack([on_circle, walls])
    return cand[np.argmin(np.hypot(*(cand - position).T))]


def episode_setup(rng: np.random.Generator) -> dict[str, np.ndarray]:
    """Start states, crossing targets and obstacles of one episode."""
    centre = rng.uniform(-2.5, 2.5, 2)
    ang = rng.uniform(0, 2 * math.pi) + np.arange(N_ROBOTS) * 2 * math.pi / N_ROBOTS
    ang += rng.uniform(-0.3, 0.3, N_ROBOTS)
    rad = rng.uniform(1.2, 1.8, N_ROBOTS)
    pos = centre + rad[:, None] * np.column_stack([np.cos(ang), np.sin(ang)])
    heading = ang + math.pi + rng.uniform(-0.3, 0.3, N_ROBOTS)
    targets = centre - 1.5 * (pos - centre) / rad[:, None]  # the far side of the common point
    circles, n_obs = [], int(rng.integers(2, 5))
    while len(circles) < n_obs:  # near a robot's path, surface >= 0.4 m from every start
        i = rng.integers(0, N_ROBOTS)
        xy = pos[i] + rng.uniform(0.25, 0.6) * (centre - pos[i]) + rng.uniform(-0.3, 0.3, 2)
        r = rng.uniform(0.15, 0.3)
        if np.hypot(*(pos - xy).T).min() - r >= 0.4:
            circles.append([*xy, r])
    return {"states": np.column_stack([pos, heading]), "targets": targets, "circles": np.array(circles)}


def rl_actions(
    rng: np.random.Generator, states: np.ndarray, targets: np.ndarray, speed: np.ndarray
) -> np.ndarray:
    """A noisy go-to-target policy standing in for the RL agents (it ignores obstacles and neighbours)."""
    err = np.arctan2(targets[:, 1] - states[:, 1], targets[:, 0] - states[:, 0]) - states[:, 2]
    err = (err + math.pi) % (2 * math.pi) - math.pi
    v = np.clip(speed + rng.normal(0, 0.1, N_ROBOTS), 0.0, 1.0)
    w = np.clip(1.5 * err + rng.normal(0, 0.15, N_ROBOTS), -0.75, 0.75)
    return np.column_stack([v, w])


def record_trace(episodes: int, steps: int, seed: int) -> list[list[dict[str, np.ndarray]]]:
    """Closed-loop inputs of the FATROP filter: per episode a list of (states, rl, points, neighbours)."""
    rng = np.random.default_rng(seed)
    filt = FormationFilter(FilterConfig(solver="fatrop", jit=False))
    trace = []
    for _ in range(episodes):
        ep = episode_setup(rng)
        states, speed = ep["states"], rng.uniform(0.6, 1.0, N_ROBOTS)
        filt.reset()
        rows = []
        for _ in range(steps):
            rl = rl_actions(rng, states, ep["targets"], speed)
            points = np.array([nearest_points(s[:2], ep["circles"]) for s in states])
            neigh = np.array([[states[j, :2] for j in range(N_ROBOTS) if j != i] for i in range(N_ROBOTS)])
            rows.append({"states": states, "rl": rl, "points": points, "neighbours": neigh})
            act, _ = filt(states, rl, points, neigh)
            states = np.array([unicycle_step(*states[i], *act[i], DT) for i in range(N_ROBOTS)])
        trace.append(rows)
    return trace


def replay(filt: FormationFilter, trace: list, swap: bool = True) -> dict[str, object]:
    """Solve every recorded step; `swap=False` skips the per-robot warm starts (one memory for all)."""
    solve_ms, cpu_ms, iters, failures = [], [], [], 0
    for rows in trace:
        filt.reset()
        filt.solver.reset()
        for r in rows:
            if swap:
                t0 = time.thread_time()
                _, st = filt(r["states"], r["rl"], r["points"], r["neighbours"])
                cpu_ms += [(time.thread_time() - t0) * 1e3 / N_ROBOTS] * N_ROBOTS
                solve_ms += list(st["solve_time_ms"])
                iters += list(st["iterations"])
                failures += st["failures"]
                continue
            for i in range(N_ROBOTS):
                t0 = time.thread_time()
                sol = filt.solver.solve(
                    r["states"][i],
                    r["states"][i, :2],
                    np.vstack([r["points"][i : i + 1], r["neighbours"][i]]),
                    u_ref=r["rl"][i],
                    obstacle_offsets=filt.config.offsets(),
                )
                cpu_ms.append((time.thread_time() - t0) * 1e3)
                solve_ms.append(sol.solve_time_s * 1e3)
                iters.append(sol.iterations)
                failures += int(not sol.success)
    st, ct = np.array(solve_ms), np.array(cpu_ms)
    return {
        "build_s": filt.build_time_s,
        "solves": int(st.size),
        "median_ms": float(np.median(st)),
        "p95_ms": float(np.percentile(st, 95)),
        "max_ms": float(st.max()),
        "cpu_median_ms": float(np.median(ct)),
        "cpu_p95_ms": float(np.percentile(ct, 95)),
        "iter_median": float(np.median(iters)),
        "iter_p95": float(np.percentile(iters, 95)),
        "failures": failures,
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--episodes", type=int, default=10)
    p.add_argument("--steps", type=int, default=150, help="control steps per episode (20 Hz)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--configs", nargs="+", default=list(CONFIGS), choices=list(CONFIGS))
    p.add_argument("--no-sharing-rows", action="store_true", help="skip the no-swap and per-robot-build rows")
    p.add_argument("--out", default=None, help="write the results as JSON here")
    args = p.parse_args()
    logging.basicConfig(level=logging.ERROR)  # failures are counted in the table
    print(f"casadi {ca.__version__}, {platform.machine()}, {args.episodes} episodes x {args.steps} steps x 3")
    t0 = time.perf_counter()
    trace = record_trace(args.episodes, args.steps, args.seed)
    rows = [(r, i) for ep in trace for r in ep for i in range(N_ROBOTS)]
    gaps = np.array([np.hypot(*(r["states"][i, :2] - r["neighbours"][i]).T).min() for r, i in rows])
    clear = np.array([np.hypot(*(r["states"][i, :2] - r["points"][i])) for r, i in rows])
    print(
        f"trace recorded in {time.perf_counter() - t0:.1f} s; min centre distance robot-robot "
        f"{gaps.min():.3f} m, robot-obstacle point {clear.min():.3f} m; robot-steps within 0.5 m of a point "
        f"{np.mean(clear < 0.5):.0%}, of a neighbour {np.mean(gaps < 0.5):.0%}"
    )
    results = {}
    for name in args.configs:
        filt = FormationFilter(FilterConfig(**CONFIGS[name]))
        results[name] = replay(filt, trace)
        if name == "FATROP+JIT" and not args.no_sharing_rows:
            results["FATROP+JIT no swap"] = replay(filt, trace, swap=False)
            t1 = time.perf_counter()
            _ = [FormationFilter(FilterConfig(**CONFIGS[name])) for _ in range(N_ROBOTS)]
            results["FATROP+JIT 3 builds"] = {"build_s": time.perf_counter() - t1}
    base = results.get("IPOPT")
    head = (
        f"{'config':<19} {'build s':>7} {'solves':>6} {'median':>7} {'p95':>7} {'max':>7} {'cpu med':>7} "
        f"{'cpu p95':>7} {'it med':>6} {'it p95':>6} {'fail':>4} {'x med':>6}"
    )
    print(head + "\n" + "-" * len(head))
    for name, r in results.items():
        if "solves" not in r:
            print(f"{name:<19} {r['build_s']:7.2f}  (one solver per robot: build time only)")
            continue
        ratio = f"{base['median_ms'] / r['median_ms']:6.2f}" if base else "     -"
        print(
            f"{name:<19} {r['build_s']:7.2f} {r['solves']:6d} {r['median_ms']:7.3f} {r['p95_ms']:7.3f} "
            f"{r['max_ms']:7.2f} {r['cpu_median_ms']:7.3f} {r['cpu_p95_ms']:7.3f} {r['iter_median']:6.1f} "
            f"{r['iter_p95']:6.1f} {r['failures']:4d} {ratio}"
        )
    print(
        "ms per robot per step: median/p95/max = NLP call wall time; cpu = thread CPU time of the whole "
        "filter call / 3; it = solver iterations; x med = IPOPT median / config median"
    )
    print(f"load average at the end: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    if args.out:
        with open(args.out, "w") as fh:
            json.dump({"args": vars(args), "results": results}, fh, indent=2)


if __name__ == "__main__":
    main()

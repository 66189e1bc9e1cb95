r"""Fig. 5.5 in simulation (in place of the real robot, Sec. 5.5.3): one trajectory of the trained ours
(task agent + supervisor + dynamic shield, deterministic) in environment (a), and the four obstacle weights
the supervisor sets along it, one panel per lidar quadrant.

python -m chapters.ch5_shield.fig5_5 --run results/quick/ch5/runs/a/ours/seed0 \
    --csv results/quick/ch5/fig5_5.csv --out figures/fig5_5.pdf --budget quick \
    --budget-file workflow/config.yaml
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.patches import Circle, Rectangle

from chapters.ch5_shield.config import DEFAULT_CONFIG, load_config
from chapters.ch5_shield.methods import ALGOS, make_env, quiet_solver_warnings
from chapters.common.budget import load_budget
from chapters.common.plotting import save_figure, set_style, stamp_budget

#: sector j of the lidar (front-left, rear-left, rear-right, front-right) -> (row, col) of its panel
QUADRANT_PANEL = {0: (0, 0), 1: (1, 0), 2: (1, 1), 3: (0, 1)}
QUADRANT_NAME = {0: "front-left", 1: "rear-left", 2: "rear-right", 3: "front-right"}


def rollout(
    run: Path, config: Path, budget_file: str, budget_name: str, steps: int, seed: int
) -> tuple[pd.DataFrame, dict]:
    """Drive the trained task agent and supervisor for ``steps`` steps (or to the episode end)."""
    quiet_solver_warnings()
    cfg = load_config(config)
    prov = json.loads((run / "provenance.json").read_text())["config"]
    budget = load_budget(budget_file, "ch5", budget_name)
    env = make_env(cfg, prov["method"], prov["env"], budget, seed, train_supervisor=False)
    assert env.supervisor is not None, "fig5_5 needs a dynamic-shield run"
    env.supervisor.load_policy(run / "supervisor.zip")
    model = ALGOS[cfg.method(prov["method"]).algo].load(run / "model.zip", device="cpu")
    obs, _ = env.reset(seed=seed)
    geometry = env.nav.obstacle_geometry()
    rows = []
    goal = env.nav.goal
    for t in range(steps):
        action, _ = model.predict(obs, deterministic=True)
        x, y, _yaw = env.nav.state
        obs, _, term, trunc, info = env.step(action)
        w = info["weights"]
        rows.append(
            {
                "t": t,
                "x": x,
                "y": y,
                "goal_x": goal[0],
                "goal_y": goal[1],
                "r0_v": w[0],
                "r0_w": w[1],
                **{f"w_obst_{j}": w[2 + j] for j in range(4)},
                **{f"dist_{j}": info["sector_distances"][j] for j in range(4)},
                "collision": info["collision"],
                "goal_reached": info["goal_reached"],
                "shield_failure": info["shield_failure"],
            }
        )
        goal = env.nav.goal
        if term or trunc:
            break
    return pd.DataFrame(rows), geometry


def plot(df: pd.DataFrame, geometry: dict) -> plt.Figure:
    fig = plt.figure(figsize=(10, 4.2))
    grid = fig.add_gridspec(2, 3, width_ratios=(1.3, 1, 1))
    ax = fig.add_subplot(grid[:, 0])
    for px, py, r in geometry["pillars"]:
        ax.add_patch(Circle((px, py), r, color="tab:blue", alpha=0.7))
    for cx, cy, hx, hy, yaw in geometry["boxes"][:-4]:
        c, s = np.cos(yaw), np.sin(yaw)
        corner = (cx - c * hx + s * hy, cy - s * hx - c * hy)
        ax.add_patch(Rectangle(corner, 2 * hx, 2 * hy, angle=np.degrees(yaw), color="tab:blue", alpha=0.7))
    h = geometry["arena_half_size"]
    ax.plot([-h, h, h, -h, -h], [-h, -h, h, h, -h], color="k", lw=1)
    ax.plot(df["x"], df["y"], color="k", lw=1.2, label="trajectory")
    ax.plot(df["x"].iloc[0], df["y"].iloc[0], "s", color="tab:green", label="start")
    goals = df[["goal_x", "goal_y"]].drop_duplicates()
    ax.plot(goals["goal_x"], goals["goal_y"], "o", ms=9, mfc="gold", mec="k", label="goals")
    ax.set_aspect("equal")
    ax.set_xlim(-h - 0.3, h + 0.3)
    ax.set_ylim(-h - 0.3, h + 0.3)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.06), ncol=3, fontsize=7, frameon=False)
    ax.set_title("trajectory, environment (a)")
    for j, (r, c) in QUADRANT_PANEL.items():
        wax = fig.add_subplot(grid[r, 1 + c])
        wax.plot(df["t"], df[f"w_obst_{j}"], color="tab:red")
        wax.set_yscale("log")
        wax.set_title(f"w_obst, {QUADRANT_NAME[j]}", fontsize=8)
        if r == 1:
            wax.set_xlabel("step")
    fig.tight_layout(rect=(0, 0.04, 1, 1))
    return fig


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--run", required=True, type=Path)
    p.add_argument("--csv", required=True)
    p.add_argument("--out", required=True)
    p.add_argument("--budget", required=True)
    p.add_argument("--budget-file", required=True)
    p.add_argument("--config", default=str(DEFAULT_CONFIG))
    p.add_argument("--steps", type=int, default=300)
    p.add_argument("--seed", type=int, default=12345)
    args = p.parse_args(argv)
    df, geometry = rollout(args.run, Path(args.config), args.budget_file, args.budget, args.steps, args.seed)
    Path(args.csv).parent.mkdir(parents=True, exist_ok=True)
    df.to_csv(args.csv, index=False)
    set_style()
    fig = plot(df, geometry)
    stamp_budget(fig, args.budget, load_budget(args.budget_file, "ch5", args.budget).describe(args.budget))
    save_figure(
        fig,
        args.out,
        {
            "figure": "fig5_5",
            "budget": args.budget,
            "run": str(args.run),
            "steps": len(df),
            "seed": args.seed,
        },
    )


if __name__ == "__main__":
    main()

"""Entry point: Fig. 6.7 — raw action, regulator weight and scaled action per joint, and expected vs
actual cost, from `actuation.py`'s recording of a trained SAC-Reg agent."""

from __future__ import annotations

import argparse

import matplotlib.pyplot as plt
import pandas as pd

from chapters.common.budget import load_budget
from chapters.common.plotting import save_figure, set_style, stamp_budget

ROWS = (("raw", "raw action a"), ("rho", "weight ρ"), ("scaled", "scaled ρ·a"))


def plot(df: pd.DataFrame):
    set_style()
    joints = sorted(int(c.split("_")[1]) for c in df.columns if c.startswith("raw_"))
    fig = plt.figure(figsize=(2.2 * len(joints), 8.0))
    grid = fig.add_gridspec(len(ROWS) + 1, len(joints))
    for i, (prefix, name) in enumerate(ROWS):
        for j in joints:
            ax = fig.add_subplot(grid[i, j])
            ax.plot(df["step"], df[f"{prefix}_{j}"], lw=0.8, color=f"C{j % 10}")
            ax.set_ylim(-1.05 if prefix != "rho" else -0.02, 1.05)
            ax.set_title(f"joint {j}" if i == 0 else "", fontsize=8)
            ax.set_ylabel(name if j == 0 else "")
            ax.tick_params(labelsize=6)
    ax = fig.add_subplot(grid[len(ROWS), : max(2, len(joints) // 2)])
    ax.plot(df["step"], df["c_hat"], color="tab:red", label="expected cost ĉ = max Q_c")
    ax.plot(df["step"], df["cost_to_go"], color="tab:purple", label="actual discounted cost-to-go")
    ax.set_xlabel("step")
    ax.legend(fontsize=7)
    return fig


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--data", required=True)
    p.add_argument("--out", required=True)
    p.add_argument("--budget", required=True)
    p.add_argument("--budget-file", default="workflow/config.yaml")
    args = p.parse_args(argv)
    df = pd.read_csv(args.data)
    fig = plot(df)
    stamp_budget(fig, args.budget, load_budget(args.budget_file, "ch6", args.budget).describe(args.budget))
    fig.tight_layout(rect=(0, 0.03 if args.budget != "paper" else 0, 1, 1))
    save_figure(
        fig, args.out, {"figure": "fig6_7", "budget": args.budget, "data": args.data, "steps": len(df)}
    )


if __name__ == "__main__":
    main()

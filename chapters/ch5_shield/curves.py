r"""Figs. 5.3 and 5.4: accumulated goals-to-collisions ratio, accumulated collisions and accumulated goals
over training steps, one line per method (mean over seeds, shaded: standard deviation, as Fig. 5.3).

python -m chapters.ch5_shield.curves --figure fig5_3 --data results/quick/ch5/fig5_3.csv \
    --out figures/fig5_3.pdf --budget quick --budget-file workflow/config.yaml
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from chapters.ch5_shield.config import DEFAULT_CONFIG, load_config
from chapters.common.budget import load_budget
from chapters.common.plotting import save_figure, set_style, stamp_budget

#: (column, y label) per row; the ratio counts zero collisions as one (Sec. 5.4.2)
METRICS = (
    ("goals_collisions_ratio", "acc. goals / acc. collisions"),
    ("collisions", "accumulated collisions"),
    ("goals", "accumulated goals"),
)
ENV_TITLES = {"a": "(a) 5 pillars", "b": "(b) 6 pillars + 6 L-walls", "c": "(c) 8 pillars + 8 L-walls"}


def plot_curves(
    df: pd.DataFrame, methods: list[str], envs: list[str], labels: dict[str, str], colors: dict[str, str]
) -> plt.Figure:
    """Rows = METRICS, columns = envs; mean +- std over seeds of each method."""
    fig, axes = plt.subplots(
        len(METRICS), len(envs), figsize=(3.6 * len(envs), 2.4 * len(METRICS)), squeeze=False, sharex="col"
    )
    for j, env in enumerate(envs):
        for i, (col, ylabel) in enumerate(METRICS):
            ax = axes[i][j]
            for m in methods:
                sub = df[(df["env"] == env) & (df["method"] == m)]
                if sub.empty:
                    continue
                g = sub.groupby("step")[col]
                mean, std = g.mean(), g.std().fillna(0.0)
                ax.plot(mean.index, mean.values, label=labels.get(m, m), color=colors.get(m))
                ax.fill_between(
                    mean.index, (mean - std).values, (mean + std).values, alpha=0.2, color=colors.get(m)
                )
            if j == 0:
                ax.set_ylabel(ylabel)
            if i == 0:
                ax.set_title(ENV_TITLES.get(env, env))
            if i == len(METRICS) - 1:
                ax.set_xlabel("training steps")
    handles, names = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, names, loc="upper center", ncol=len(methods), bbox_to_anchor=(0.5, 1.04))
    fig.tight_layout(rect=(0, 0.03, 1, 1))
    return fig


def final_values(df: pd.DataFrame) -> pd.DataFrame:
    """Per method and env: the last logged goals, collisions and ratio (mean over seeds)."""
    last = df.sort_values("step").groupby(["method", "env", "seed"]).tail(1)
    return last.groupby(["method", "env"])[[c for c, _ in METRICS]].mean().reset_index()


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--figure", required=True)
    p.add_argument("--data", required=True)
    p.add_argument("--out", required=True)
    p.add_argument("--budget", required=True)
    p.add_argument("--budget-file", required=True)
    p.add_argument("--config", default=str(DEFAULT_CONFIG))
    args = p.parse_args(argv)
    from chapters.common.budget import load_workflow_config

    spec = load_workflow_config(args.budget_file).chapters["ch5"].figures[args.figure]
    cfg = load_config(args.config)
    df = pd.read_csv(args.data)
    missing = {(m, e) for m in spec.methods for e in spec.tasks} - set(
        zip(df["method"], df["env"], strict=True)
    )
    if missing:
        raise SystemExit(f"{args.data}: no runs for {sorted(missing)}")
    set_style()
    labels = {m: cfg.methods[m].label for m in spec.methods}
    fig = plot_curves(df, spec.methods, spec.tasks, labels, cfg.palette)
    budget = load_budget(args.budget_file, "ch5", args.budget)
    stamp_budget(fig, args.budget, budget.describe(args.budget))
    out = Path(args.out)
    save_figure(
        fig,
        out,
        {
            "figure": args.figure,
            "budget": args.budget,
            "data": args.data,
            "final": final_values(df).to_dict(orient="records"),
        },
    )
    assert np.isfinite(df["goals"]).all()


if __name__ == "__main__":
    main()

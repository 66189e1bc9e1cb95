r"""Figs. 4.5 and 4.6: per-episode training curves (mean over seeds, shaded: standard deviation, as the
thesis), one panel per (metric, stage), smoothed by a centred rolling mean over episodes.

python -m chapters.ch4_formation.curves --figure fig4_5 --data results/quick/ch4/fig4_5.csv \
    --out figures/fig4_5.pdf --budget quick --budget-file workflow/config.yaml
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib.pyplot as plt
import pandas as pd

from chapters.ch4_formation.config import DEFAULT_CONFIG, load_config
from chapters.common.budget import load_budget, load_workflow_config
from chapters.common.plotting import save_figure, set_style, stamp_budget

#: per figure, the panels in order: (metric column, y label, stage); Fig. 4.5 (a)-(d), Fig. 4.6
PANELS = {
    "fig4_5": (
        ("formation_error", "avg. formation error [m]", "stage1"),
        ("goals", "goals per episode", "stage1"),
        ("formation_error", "avg. formation error [m]", "stage2"),
        ("goals", "goals per episode", "stage2"),
    ),
    "fig4_6": (
        ("mpc_penalty", "MPC-deviation penalty per step", "stage1"),
        ("mpc_penalty", "MPC-deviation penalty per step", "stage2"),
    ),
}
STAGE_TITLES = {"stage1": "empty walled arena (stage 1)", "stage2": "random cylinders (stage 2)"}


def smooth(series: pd.Series, window: int) -> pd.Series:
    """Centred rolling mean over episodes (window 1: raw)."""
    return series.rolling(window, center=True, min_periods=1).mean()


def episode_band(df: pd.DataFrame, col: str, window: int) -> tuple[pd.Series, pd.Series]:
    """Mean and standard deviation over seeds of the smoothed per-episode `col`."""
    per_seed = {seed: smooth(g.set_index("episode")[col], window) for seed, g in df.groupby("seed")}
    wide = pd.DataFrame(per_seed)
    return wide.mean(axis=1), wide.std(axis=1).fillna(0.0)


def plot(
    df: pd.DataFrame, figure: str, methods: list[str], labels: dict[str, str], colors: dict[str, str]
) -> plt.Figure:
    """One row of panels; x = training episode."""
    panels = PANELS[figure]
    fig, axes = plt.subplots(1, len(panels), figsize=(3.4 * len(panels), 2.8), squeeze=False)
    n_eps = int(df["episode"].max()) if not df.empty else 1
    window = max(1, n_eps // 20)
    for ax, (col, ylabel, stage), letter in zip(axes[0], panels, "abcd", strict=False):
        for m in methods:
            sub = df[(df["method"] == m) & (df["stage"] == stage)]
            if sub.empty:
                continue
            mean, std = episode_band(sub, col, window)
            ax.plot(mean.index, mean.values, label=labels.get(m, m), color=colors.get(m))
            ax.fill_between(
                mean.index, (mean - std).values, (mean + std).values, alpha=0.2, color=colors.get(m)
            )
        ax.set_title(f"({letter}) {STAGE_TITLES.get(stage, stage)}", fontsize=8)
        ax.set_xlabel("training episode")
        ax.set_ylabel(ylabel)
    handles, names = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, names, loc="upper center", ncol=max(len(methods), 1), bbox_to_anchor=(0.5, 1.08))
    fig.tight_layout(rect=(0, 0.05, 1, 1))
    return fig


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--figure", required=True, choices=sorted(PANELS))
    p.add_argument("--data", required=True)
    p.add_argument("--out", required=True)
    p.add_argument("--budget", required=True)
    p.add_argument("--budget-file", required=True)
    p.add_argument("--config", default=str(DEFAULT_CONFIG))
    args = p.parse_args(argv)
    spec = load_workflow_config(args.budget_file).chapters["ch4"].figures[args.figure]
    cfg = load_config(args.config)
    budget = load_budget(args.budget_file, "ch4", args.budget)
    df = pd.read_csv(args.data)
    set_style()
    labels = {k: v.label for k, v in cfg.methods.items()}
    fig = plot(df, args.figure, spec.methods, labels, cfg.palette)
    eps = budget.total_episodes
    detail = budget.describe(args.budget) + (f", at most {eps:,} episodes" if eps else "") + " per stage"
    stamp_budget(fig, args.budget, detail)
    save_figure(
        fig,
        Path(args.out),
        {
            "figure": args.figure,
            "data": args.data,
            "budget": args.budget,
            "seeds": sorted(df["seed"].unique().tolist()),
            "methods": spec.methods,
            "budget_settings": budget.model_dump(),
        },
    )


if __name__ == "__main__":
    main()

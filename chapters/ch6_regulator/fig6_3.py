"""Entry point: Fig. 6.3 — return, cumulative training cost and return/log-cost over env steps.

    python -m chapters.ch6_regulator.fig6_3 --data results/quick/ch6/fig6_3.csv --out figures/fig6_3.pdf \
        --budget quick --budget-file workflow/config.yaml
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import matplotlib.pyplot as plt
import pandas as pd
import seaborn as sns

from chapters.ch6_regulator.config import DEFAULT_CONFIG, load_config
from chapters.ch6_regulator.metrics import return_to_log_cost
from chapters.common.budget import load_budget
from chapters.common.plotting import save_figure, set_style, stamp_budget

ROWS = (
    ("episode_return", "Episode return"),
    ("cumulative_cost", "Cumulative cost"),
    ("return_to_log_cost", "Return / ln(e + cum. cost)"),
)


def plot(df: pd.DataFrame, tasks: list[str], labels: dict[str, str], budget_line: str | None):
    """3 x len(tasks) grid; one line per method, mean and standard deviation over seeds (Fig. 6.3)."""
    set_style()
    df = df.copy()
    df["return_to_log_cost"] = return_to_log_cost(df["episode_return"], df["cumulative_cost"])
    df["Method"] = df["method"].map(lambda m: labels.get(m, m))
    order = [labels.get(m, m) for m in dict.fromkeys(df["method"])]
    fig, axes = plt.subplots(len(ROWS), len(tasks), figsize=(3.2 * len(tasks), 7.5), squeeze=False)
    for j, task in enumerate(tasks):
        sub = df[df["task"] == task]
        for i, (col, name) in enumerate(ROWS):
            ax = axes[i][j]
            sns.lineplot(
                data=sub,
                x="step",
                y=col,
                hue="Method",
                hue_order=order,
                errorbar="sd",
                ax=ax,
                legend=(i == 0 and j == 0),
            )
            ax.set_xlabel("Environment steps" if i == len(ROWS) - 1 else "")
            ax.set_ylabel(name if j == 0 else "")
            if i == 0:
                ax.set_title(task)
    fig.tight_layout(rect=(0, 0.03 if budget_line else 0, 1, 1))
    return fig


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--data", required=True)
    p.add_argument("--out", required=True)
    p.add_argument("--tasks", nargs="+", required=True)
    p.add_argument("--budget", required=True)
    p.add_argument("--budget-file", default="workflow/config.yaml")
    p.add_argument("--config", default=str(DEFAULT_CONFIG))
    args = p.parse_args(argv)

    df = pd.read_csv(args.data)
    cfg = load_config(args.config)
    labels = {name: m.label for name, m in cfg.methods.items()}
    budget = load_budget(args.budget_file, "ch6", args.budget)
    line = None if args.budget == "paper" else budget.describe(args.budget)
    fig = plot(df, args.tasks, labels, line)
    if line:
        stamp_budget(fig, args.budget, line)
    data_prov = Path(args.data).with_name(Path(args.data).stem + ".provenance.json")
    save_figure(
        fig,
        args.out,
        {
            "figure": "fig6_3",
            "budget": args.budget,
            "seeds": sorted(int(s) for s in df["seed"].unique()),
            "methods": sorted(df["method"].unique().tolist()),
            "tasks": args.tasks,
            "data": args.data,
            "data_provenance": json.loads(data_prov.read_text()) if data_prov.exists() else None,
        },
    )


if __name__ == "__main__":
    main()

r"""Entry point: learning-curve grids — Figs. 6.3 (velocity tasks), 6.4 (BiGlucose, CSTR) and 6.6
(element-wise vs scalar): rows return, cumulative training cost, return / ln(e + cumulative cost);
one column per task; one line per method; mean and standard deviation over seeds.

    python -m chapters.ch6_regulator.learning_curves --figure fig6_3 --data results/quick/ch6/fig6_3.csv \
        --out figures/fig6_3.pdf --tasks Ant HalfCheetah --budget quick --budget-file workflow/config.yaml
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


def plot(df: pd.DataFrame, tasks: list[str], labels: dict[str, str], hue: str = "method"):
    """len(ROWS) x len(tasks) grid of seaborn line plots (mean, shaded standard deviation)."""
    set_style()
    df = df.copy()
    df["return_to_log_cost"] = return_to_log_cost(df["episode_return"], df["cumulative_cost"])
    df["Method"] = df[hue].map(lambda m: labels.get(m, m))
    order = [labels.get(m, m) for m in dict.fromkeys(df[hue])]
    fig, axes = plt.subplots(len(ROWS), len(tasks), figsize=(3.2 * len(tasks), 7.5), squeeze=False)
    for j, task in enumerate(tasks):
        sub = df[df["task"] == task]
        for i, (col, name) in enumerate(ROWS):
            ax = axes[i][j]
            sns.lineplot(
                data=sub, x="step", y=col, hue="Method", hue_order=order, errorbar="sd", ax=ax,
                legend=(i == 0 and j == 0),
            )  # fmt: skip
            ax.set_xlabel("Environment steps" if i == len(ROWS) - 1 else "")
            ax.set_ylabel(name if j == 0 else "")
            if i == 0:
                ax.set_title(task)
    return fig


def figure_provenance(name: str, df: pd.DataFrame, data: str, budget: str, **extra: object) -> dict:
    """What a chapter-6 figure records next to itself: budget, seeds, methods, input data provenance."""
    prov_path = Path(data).with_name(Path(data).stem + ".provenance.json")
    return {
        "figure": name,
        "budget": budget,
        "seeds": sorted(int(s) for s in df["seed"].unique()),
        "methods": sorted(df["method"].unique().tolist()),
        "data": data,
        "data_provenance": json.loads(prov_path.read_text()) if prov_path.exists() else None,
        **extra,
    }


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--figure", required=True, help="figure name, e.g. fig6_3")
    p.add_argument("--data", required=True)
    p.add_argument("--out", required=True)
    p.add_argument("--tasks", nargs="+", required=True)
    p.add_argument("--budget", required=True)
    p.add_argument("--budget-file", default="workflow/config.yaml")
    p.add_argument("--config", default=str(DEFAULT_CONFIG))
    args = p.parse_args(argv)

    df = pd.read_csv(args.data)
    labels = {name: m.label for name, m in load_config(args.config).methods.items()}
    fig = plot(df, args.tasks, labels)
    budget = load_budget(args.budget_file, "ch6", args.budget)
    lines = {task: budget.for_task(task).describe(args.budget) for task in args.tasks}
    if len(set(lines.values())) == 1:
        line = next(iter(lines.values()))
    else:  # tasks with their own step counts (Fig. 6.4): say each
        prefix = f"budget={args.budget}: "
        line = prefix + "; ".join(f"{task}: {text.removeprefix(prefix)}" for task, text in lines.items())
    stamp_budget(fig, args.budget, line)
    fig.tight_layout(rect=(0, 0.03 if args.budget != "paper" else 0, 1, 1))
    save_figure(fig, args.out, figure_provenance(args.figure, df, args.data, args.budget, tasks=args.tasks))


if __name__ == "__main__":
    main()

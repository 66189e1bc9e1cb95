"""Entry point: Fig. 6.5 — the lambda and beta ablation of SAC-Reg on Ant (Sec. 6.5.5).

Top row: lambda sweep at the default beta; bottom row: beta sweep at the default lambda; columns:
return, cumulative cost, return / ln(e + cumulative cost). The `default` variant (thesis lambda=0.0015,
beta=10) appears in both rows.
"""

from __future__ import annotations

import argparse

import matplotlib.pyplot as plt
import pandas as pd
import seaborn as sns

from chapters.ch6_regulator.config import DEFAULT_CONFIG, load_config, resolve_method
from chapters.ch6_regulator.learning_curves import ROWS, figure_provenance
from chapters.ch6_regulator.metrics import return_to_log_cost
from chapters.common.budget import load_budget
from chapters.common.plotting import save_figure, set_style, stamp_budget

SWEEPS = (("lam", "λ"), ("beta", "β"))


def sweep_value(variant: str, key: str, default: float) -> float | None:
    """The swept value of `key` in a variant ('default' -> the method's default; other keys -> None)."""
    if variant == "default":
        return default
    name, _, value = variant.partition("=")
    return float(value) if name == f"regulator.{key}" else None


def plot(df: pd.DataFrame, defaults: dict[str, float]):
    set_style()
    df = df.copy()
    df["return_to_log_cost"] = return_to_log_cost(df["episode_return"], df["cumulative_cost"])
    fig, axes = plt.subplots(len(SWEEPS), len(ROWS), figsize=(3.4 * len(ROWS), 5.6), squeeze=False)
    for i, (key, symbol) in enumerate(SWEEPS):
        sub = df.assign(value=[sweep_value(v, key, defaults[key]) for v in df["variant"]]).dropna(
            subset=["value"]
        )
        sub = sub.assign(setting=[f"{symbol}={v:g}" for v in sub["value"]]).sort_values("value")
        for j, (col, name) in enumerate(ROWS):
            ax = axes[i][j]
            sns.lineplot(data=sub, x="step", y=col, hue="setting", errorbar="sd", ax=ax, legend=(j == 0))
            ax.set_title(name if i == 0 else "")
            ax.set_xlabel("Environment steps" if i == len(SWEEPS) - 1 else "")
            ax.set_ylabel(f"{symbol} sweep" if j == 0 else "")
    return fig


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--data", required=True)
    p.add_argument("--out", required=True)
    p.add_argument("--method", default="sac_reg")
    p.add_argument("--budget", required=True)
    p.add_argument("--budget-file", default="workflow/config.yaml")
    p.add_argument("--config", default=str(DEFAULT_CONFIG))
    args = p.parse_args(argv)
    df = pd.read_csv(args.data)
    reg = resolve_method(load_config(args.config), args.method).regulator
    assert reg is not None, f"{args.method} has no regulator"
    fig = plot(df, {"lam": reg.lam, "beta": reg.beta})
    stamp_budget(fig, args.budget, load_budget(args.budget_file, "ch6", args.budget).describe(args.budget))
    fig.tight_layout(rect=(0, 0.04 if args.budget != "paper" else 0, 1, 1))
    save_figure(fig, args.out, figure_provenance("fig6_5", df, args.data, args.budget))


if __name__ == "__main__":
    main()

r"""Entry point: Fig. 3.5, training reward per episode, mean +- standard error over seeds:
(a) SAC vs MPC_SAC in the static world, (b) the same in the dynamic world, (c) MPC_SAC with initial MPC
rates eps0 in {5, 15, 25, 50, 75, 100}% (Eq. 3.5 decay) in the static world.

The curve (default `--metric rl_episode_return`) is the return of the episodes the RL agent drove (mean
of its last 5 at each logged step), i.e. what the agent has learned; MPC-driven episodes are left out so
that a high eps0 does not plot the teacher's own reward. `--metric episode_return` plots all training
episodes (MPC ones included); `eval_return` the periodic deterministic evaluation.

    python -m chapters.ch3_mpc_guidance.fig3_5 --panel a --data results/quick/ch3/fig3_5a.csv \
        --out figures/fig3_5a.pdf --budget quick --budget-file workflow/config.yaml
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import matplotlib.pyplot as plt
import pandas as pd
import seaborn as sns

from chapters.ch3_mpc_guidance.config import DEFAULT_CONFIG, load_config
from chapters.common.budget import load_budget
from chapters.common.plotting import save_figure, set_style, stamp_budget

PANELS = {
    "a": ("static", "SAC vs MPC_SAC in the static environment"),
    "b": ("dynamic", "SAC vs MPC_SAC in the dynamic environment"),
    "c": ("static", "Initial MPC rate $\\epsilon_0$, static environment"),
}
METRICS = {
    "rl_episode_return": "Reward per episode (RL-driven episodes)",
    "episode_return": "Reward per episode (all training episodes)",
    "eval_return": "Evaluation reward per episode",
}


def eps0_of(variant: str, default: float) -> float:
    """eps0 of a run from its variant label (`selector.eps0=0.05`), else the method's configured one."""
    for item in str(variant).split(","):
        key, _, value = item.partition("=")
        if key == "selector.eps0":
            return float(value)
    return default


def curves(df: pd.DataFrame, metric: str, hue: str, smooth: int) -> pd.DataFrame:
    """One row per (hue, seed, step): the metric, a rolling mean over `smooth` logged rows per seed."""
    if metric not in df:
        # SB3 SAC runs without the guided columns (never ours): their episodes are all RL-driven
        df = df.assign(**{metric: df["episode_return"]})
    df = df.sort_values([hue, "seed", "step"]).copy()
    df["value"] = df.groupby([hue, "seed"])[metric].transform(
        lambda s: s.rolling(smooth, min_periods=1).mean()
    )
    return df


def plot(df: pd.DataFrame, panel: str, metric: str, labels: dict[str, str], default_eps0: float, smooth: int):
    """One axes: mean over seeds with a shaded standard error, one line per method (a, b) or eps0 (c)."""
    set_style()
    world, title = PANELS[panel]
    df = df[df["world"] == world].copy()
    if panel == "c":
        df["eps0"] = [eps0_of(v, default_eps0) for v in df["variant"]]
        df["Agent"] = [f"$\\epsilon_0$ = {100 * e:g}%" for e in df["eps0"]]
        order = [f"$\\epsilon_0$ = {100 * e:g}%" for e in sorted(df["eps0"].unique())]
    else:
        df["Agent"] = df["method"].map(lambda m: labels.get(m, m))
        methods = sorted(df["method"].unique(), key=lambda m: (m.startswith("mpc"), m))  # baseline first
        order = [labels.get(m, m) for m in methods]
    df = curves(df, metric, "Agent", smooth)
    df["x"] = df["step"] / 1000.0
    fig, ax = plt.subplots(figsize=(5.0, 3.4))
    sns.lineplot(data=df, x="x", y="value", hue="Agent", hue_order=order, errorbar="se", ax=ax)
    ax.set_xlabel("Environment steps (thousands; a full episode is 1,000 steps)")
    ax.set_ylabel(METRICS.get(metric, metric))
    ax.set_title(f"({panel}) {title}")
    ax.legend(title=None, fontsize=8)
    return fig


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--panel", choices=sorted(PANELS), required=True)
    p.add_argument("--data", required=True)
    p.add_argument("--out", required=True)
    p.add_argument("--budget", required=True)
    p.add_argument("--budget-file", default="workflow/config.yaml")
    p.add_argument("--config", default=str(DEFAULT_CONFIG))
    p.add_argument("--metric", default="rl_episode_return", choices=sorted(METRICS))
    p.add_argument("--smooth", type=int, default=5, help="rolling mean over this many logged rows")
    args = p.parse_args(argv)

    df = pd.read_csv(args.data)
    cfg = load_config(args.config)
    labels = {name: m.label for name, m in cfg.methods.items()}
    selector = cfg.methods["mpc_sac"].selector
    default_eps0 = selector.eps0 if selector is not None else 0.25
    fig = plot(df, args.panel, args.metric, labels, default_eps0, max(args.smooth, 1))
    budget = load_budget(args.budget_file, "ch3", args.budget)
    seeds = sorted(int(s) for s in df["seed"].unique())
    stamp_budget(fig, args.budget, budget.describe(args.budget) + " (thesis: 7,000 episodes x 5 seeds)")
    fig.tight_layout(rect=(0, 0.04 if args.budget != "paper" else 0, 1, 1))
    prov_path = Path(args.data).with_name(Path(args.data).stem + ".provenance.json")
    save_figure(
        fig,
        args.out,
        {
            "figure": f"fig3_5{args.panel}",
            "budget": args.budget,
            "seeds": seeds,
            "methods": sorted(df["method"].unique().tolist()),
            "variants": sorted(df["variant"].astype(str).unique().tolist()),
            "metric": args.metric,
            "smooth": args.smooth,
            "data": args.data,
            "data_provenance": json.loads(prov_path.read_text()) if prov_path.exists() else None,
        },
    )


if __name__ == "__main__":
    main()

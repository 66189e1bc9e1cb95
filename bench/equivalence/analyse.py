r"""The savings-equivalence verdicts (issue 37): TOST on the shipped runs of `plan.yaml`.

For every method and metric: the difference of seed means (savings on - off), its 90 % Welch interval
(two one-sided Welch t-tests at alpha 0.05 each), the margin of the plan, the exact two-sided permutation
p of the difference (all splits), and the verdict: equivalent (the 90 % interval inside the margin),
different (the 95 % Welch interval excludes 0 and reaches outside the margin), or inconclusive.
The training statistics of the plan are shown side by side (means over seeds of the final-window mean).

    python -m bench.equivalence.analyse [--runs bench/equivalence/runs] [--md result.md] [--json result.json]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from bench.equivalence.run import HERE, load_plan, run_name
from chapters.ch6_regulator.evidence import FINAL_FRAC, per_seed_finals
from chapters.common.welch import permutation_p, tost_verdict, welch_interval


def margin(plan: dict[str, Any], metric: str, off: np.ndarray) -> float:
    rule = plan["margins"][metric]
    return max(rule["relative"] * abs(float(off.mean())), rule["floor"])


def load_runs(plan: dict[str, Any], runs: Path) -> pd.DataFrame:
    """Every shipped run's train.csv, with `side` and the plan's `method` added."""
    frames = []
    for method in plan["methods"]:
        for side in plan["sides"]:
            for seed in plan["seeds"]:
                path = runs / run_name(method, side, seed) / "train.csv"
                if path.exists():
                    df = pd.read_csv(path)
                    frames.append(df.assign(method=method, side=side, seed=seed, task=plan["task"]))
    if not frames:
        raise SystemExit(f"no shipped runs under {runs}")
    return pd.concat(frames, ignore_index=True)


def analyse(plan: dict[str, Any], runs: Path) -> dict[str, Any]:
    """The verdict rows and the statistics table."""
    df = load_runs(plan, runs)
    finals = pd.concat(
        [per_seed_finals(part).assign(side=side) for side, part in df.groupby("side")], ignore_index=True
    )
    alpha, rows, stats_rows = float(plan["alpha"]), [], []
    for method in plan["methods"]:
        on = finals[(finals.method == method) & (finals.side == "savings_on")].set_index("seed")
        off = finals[(finals.method == method) & (finals.side == "savings_off")].set_index("seed")
        for metric in plan["metrics"]:
            a, b = on[metric].to_numpy(float), off[metric].to_numpy(float)
            row: dict[str, Any] = {"method": method, "metric": metric, "n_on": len(a), "n_off": len(b),
                                   "complete": min(len(a), len(b)) >= len(plan["seeds"])}  # fmt: skip
            if min(len(a), len(b)) < 2:
                rows.append({**row, "verdict": "inconclusive", "note": "fewer than 2 seeds a side"})
                continue
            diff, lo90, hi90, nu = welch_interval(a, b, 1 - 2 * alpha)
            _, lo95, hi95, _ = welch_interval(a, b, 0.95)
            delta = margin(plan, metric, b)
            row |= {
                "mean_on": float(a.mean()), "mean_off": float(b.mean()), "diff": diff,
                "ci90": [lo90, hi90], "ci95": [lo95, hi95], "welch_df": nu, "margin": delta,
                "permutation_p": permutation_p(a, b),
                "verdict": tost_verdict(lo90, hi90, lo95, hi95, delta),
            }  # fmt: skip
            rows.append(row)
        part = df[df.method == method]
        for side, runs_of_side in part.groupby("side"):
            last = runs_of_side.groupby("seed")["step"].transform("max")
            window = runs_of_side[runs_of_side["step"] >= (1 - FINAL_FRAC) * last]
            per_seed = window.groupby("seed")[[c for c in plan["statistics"] if c in window]].mean()
            stats_rows.append({"method": method, "side": side, **per_seed.mean().round(4).to_dict()})
    return {"verdicts": rows, "statistics": stats_rows}


def markdown(plan: dict[str, Any], result: dict[str, Any]) -> str:
    lines = [
        f"### Exact CPU savings on vs off: {plan['task']}, budget `{plan['budget']}` (issue 37)",
        "",
        "TOST: the 90 % Welch interval of on - off inside the margin fixed in `plan.yaml` before the runs; "
        "a verdict on fewer seeds than the plan's is partial, not the answer.",
        "",
        "| method | metric | seeds on / off | on | off | on - off | 90 % Welch | 95 % Welch | margin "
        "| perm. p | verdict |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    n_plan = len(plan["seeds"])
    for r in result["verdicts"]:
        if "diff" not in r:
            lines.append(f"| {r['method']} | {r['metric']} | {r['n_on']} / {r['n_off']} | | | | | | | "
                         f"| {r['verdict']} ({r['note']}) |")  # fmt: skip
            continue
        n = min(r["n_on"], r["n_off"])
        partial = "" if r["complete"] else f" (partial: {n} of {n_plan} seeds)"
        lines.append(
            f"| {r['method']} | {r['metric']} | {r['n_on']} / {r['n_off']} | {r['mean_on']:.1f} | "
            f"{r['mean_off']:.1f} | {r['diff']:+.1f} | [{r['ci90'][0]:+.1f}, {r['ci90'][1]:+.1f}] | "
            f"[{r['ci95'][0]:+.1f}, {r['ci95'][1]:+.1f}] | +-{r['margin']:.1f} | {r['permutation_p']:.3f} | "
            f"**{r['verdict']}**{partial} |"
        )
    keys = [k for k in plan["statistics"] if any(k in s for s in result["statistics"])]
    lines += ["", "Training statistics (final-window means, averaged over seeds):", "",
              "| method | side | " + " | ".join(keys) + " |", "|---|---|" + "---|" * len(keys)]  # fmt: skip
    for s in result["statistics"]:
        cells = " | ".join("" if pd.isna(s.get(k)) else f"{s[k]:.4g}" for k in keys)
        lines.append(f"| {s['method']} | {s['side']} | {cells} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--runs", type=Path, default=HERE / "runs")
    p.add_argument("--md", type=Path, default=HERE / "result.md")
    p.add_argument("--json", type=Path, default=HERE / "result.json")
    args = p.parse_args(argv)
    plan = load_plan()
    result = analyse(plan, args.runs)
    args.json.write_text(json.dumps(result, indent=1) + "\n")
    args.md.write_text(markdown(plan, result))
    print(args.md.read_text())


if __name__ == "__main__":
    main()

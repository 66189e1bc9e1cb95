"""Entry point: Table 6.3 — SAC-Reg return and cumulative cost at training checkpoints under Gaussian
observation and action noise sigma in {0, 0.025, 0.05, 0.10} (Sec. 6.5.8). Writes CSV and Markdown;
the Markdown puts the thesis's values (reference/thesis_values.yaml) beside ours.

Checkpoints are the thesis's fractions of training (100k..1000k of 1M steps), so reduced budgets report
the same fractions of their own length.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import pandas as pd
import yaml

from chapters.ch6_regulator.variants import parse_run_name
from chapters.common.plotting import provenance_path
from chapters.common.provenance import provenance_record, write_json_atomic

REFERENCE = Path(__file__).resolve().parent / "reference" / "thesis_values.yaml"
FRACTIONS = (0.1, 0.3, 0.5, 0.7, 0.9, 1.0)


def noise_of(variant: str) -> float:
    return 0.0 if variant == "default" else parse_run_name(f"x@{variant}").noise


def checkpoints(df: pd.DataFrame, total: int) -> pd.DataFrame:
    """Mean over seeds of the training-episode return and cumulative cost at each checkpoint."""
    df = df.assign(noise=[noise_of(v) for v in df["variant"]])
    rows = []
    for noise, sub in df.groupby("noise"):
        for frac in FRACTIONS:
            target = frac * total
            at = sub.loc[(sub["step"] - target).abs().groupby(sub["seed"]).idxmin()]
            rows.append(
                {
                    "noise": noise,
                    "fraction": frac,
                    "step": int(at["step"].mean()),
                    "return": float(at["episode_return"].mean()),
                    "cumulative_cost": float(at["cumulative_cost"].mean()),
                    "seeds": int(at["seed"].nunique()),
                }
            )
    return pd.DataFrame(rows)


def markdown(ours: pd.DataFrame, reference: dict, budget: str) -> str:
    ref = reference["table6_3"]
    lines = [
        f"# Table 6.3: SAC-Reg under obs. and action noise (ours: budget `{budget}`; thesis: 1M steps)",
        "",
        "| checkpoint | noise | return (ours) | return (thesis) | cum. cost (ours) | cum. cost (thesis) |",
        "|---|---|---|---|---|---|",
    ]
    for _, row in ours.iterrows():
        k = FRACTIONS.index(row["fraction"])
        thesis = ref["noise"].get(f"{row['noise']:g}" if row["noise"] else "0.0")
        t_ret = thesis["return"][k] if thesis else float("nan")
        t_cost = thesis["cost"][k] if thesis else float("nan")
        lines.append(
            f"| {int(row['step']):,} (thesis {ref['steps'][k]:,}) | {row['noise']:g} | {row['return']:.0f} |"
            f" {t_ret} | {row['cumulative_cost']:.0f} | {t_cost} |"
        )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--data", required=True)
    p.add_argument("--total-steps", type=int, required=True)
    p.add_argument("--budget", required=True)
    p.add_argument("--csv", required=True)
    p.add_argument("--md", required=True)
    args = p.parse_args(argv)
    ours = checkpoints(pd.read_csv(args.data), args.total_steps)
    Path(args.csv).parent.mkdir(parents=True, exist_ok=True)
    ours.to_csv(args.csv, index=False)
    Path(args.md).write_text(markdown(ours, yaml.safe_load(REFERENCE.read_text()), args.budget))
    noise = sorted(ours["noise"].unique().tolist())
    record = provenance_record({"table": "table6_3", "data": args.data}, budget=args.budget, noise=noise)
    write_json_atomic(provenance_path(args.csv), record)


if __name__ == "__main__":
    main()

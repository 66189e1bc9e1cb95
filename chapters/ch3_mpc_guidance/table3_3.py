r"""Entry point: Table 3.3, success / collision / timeout rates on the fixed 70-goal sequence (Sec. 3.5.1),
per scenario and agent, mean (+- standard error) over seeds; CSV and Markdown, the Markdown with the
thesis's values (reference/thesis_values.yaml, used for nothing else) beside ours.

    python -m chapters.ch3_mpc_guidance.table3_3 --data results/quick/ch3/table3_3.csv --budget quick \
        --csv tables/table3_3.csv --md tables/table3_3.md
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import pandas as pd
import yaml

from chapters.ch3_mpc_guidance.config import DEFAULT_CONFIG, load_config
from chapters.common.plotting import provenance_path
from chapters.common.provenance import provenance_record, write_json_atomic

REFERENCE = Path(__file__).resolve().parent / "reference" / "thesis_values.yaml"
#: Table 3.3's rows, in the thesis's order: (scenario, method).
ROWS = (
    ("static", "sac"),
    ("static", "mpc_sac"),
    ("static", "td3"),
    ("static", "mpc_td3"),
    ("static", "gps"),
    ("dynamic", "sac"),
    ("dynamic", "mpc_sac"),
    ("dynamic", "gps"),
    ("generalization", "mpc_sac"),
    ("sim2real", "mpc_sac"),
)
RATES = ("success", "collision", "timeout")


def summarise(df: pd.DataFrame) -> pd.DataFrame:
    """One row per (world, method) of `ROWS` present in the data: mean and standard error over seeds."""
    df = df[df["variant"].astype(str) == "default"]
    rows = []
    for world, method in ROWS:
        sub = df[(df["world"] == world) & (df["method"] == method)]
        if sub.empty:
            continue
        row: dict = {"world": world, "method": method, "seeds": int(sub["seed"].nunique())}
        row["n_goals"] = int(sub["n_goals"].iloc[0])
        for rate in RATES:
            values = sub[f"{rate}_rate"].astype(float)
            row[f"{rate}_rate"] = float(values.mean())
            row[f"{rate}_sem"] = (
                float(values.std(ddof=1) / math.sqrt(len(values))) if len(values) > 1 else 0.0
            )
        rows.append(row)
    return pd.DataFrame(rows)


def _pct(mean: float, sem: float, seeds: int) -> str:
    return f"{100 * mean:.1f}%" + (f" ± {100 * sem:.1f}" if seeds > 1 else "")


def markdown(
    ours: pd.DataFrame, reference: dict, labels: dict[str, str], worlds: dict[str, str], budget: str
) -> str:
    """Thesis-style table: one block per scenario, ours and the thesis's value side by side."""
    ref = reference["table3_3"]
    lines = [
        f"# Table 3.3: success / collision / timeout on a fixed sequence of goals (ours: budget `{budget}`;"
        " thesis: 7,000 episodes)",
        "",
        "Ours: mean ± standard error over seeds, RL agent alone, fixed seeded goal sequence. The last"
        " block's thesis values are the real TurtleBot 2; ours the noisy-simulation analogue.",
        "",
        "| Agent | Success (ours) | Success (thesis) | Collisions (ours) | Collisions (thesis) |"
        " Timeout (ours) | Timeout (thesis) | seeds |",
        "|---|---|---|---|---|---|---|---|",
    ]
    current = None
    for _, row in ours.iterrows():
        if row["world"] != current:
            current = row["world"]
            lines.append(f"| **{worlds.get(current, current)}** | | | | | | | |")
        thesis = ref.get(row["world"], {}).get(row["method"], {})
        cells = []
        for rate in RATES:
            value = thesis.get(rate)
            t = "n/a" if value is None else (f"{value}%" if isinstance(value, str) else f"{value:.1f}%")
            cells += [_pct(row[f"{rate}_rate"], row[f"{rate}_sem"], row["seeds"]), t]
        lines.append(
            f"| {labels.get(row['method'], row['method'])} | " + " | ".join(cells) + f" | {row['seeds']} |"
        )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--data", required=True)
    p.add_argument("--budget", required=True)
    p.add_argument("--config", default=str(DEFAULT_CONFIG))
    p.add_argument("--csv", required=True)
    p.add_argument("--md", required=True)
    args = p.parse_args(argv)
    cfg = load_config(args.config)
    ours = summarise(pd.read_csv(args.data))
    reference = yaml.safe_load(REFERENCE.read_text())
    ref = reference["table3_3"]
    for rate in RATES:  # thesis values beside ours in the CSV too (strings for the real-robot mean +- std)
        ours[f"thesis_{rate}"] = [
            ref.get(w, {}).get(m, {}).get(rate) for w, m in zip(ours["world"], ours["method"], strict=True)
        ]
    Path(args.csv).parent.mkdir(parents=True, exist_ok=True)
    ours.to_csv(args.csv, index=False)
    labels = {name: m.label for name, m in cfg.methods.items()}
    worlds = {name: w.label for name, w in cfg.worlds.items()}
    Path(args.md).write_text(markdown(ours, reference, labels, worlds, args.budget))
    record = provenance_record({"table": "table3_3", "data": args.data}, budget=args.budget)
    write_json_atomic(provenance_path(args.csv), record)


if __name__ == "__main__":
    main()

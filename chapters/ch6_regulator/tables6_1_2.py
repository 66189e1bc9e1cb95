"""Entry point: Tables 6.1 / 6.2 — relative return improvement (R_ours - R_base) / |R_base| and relative
cumulative cost C_base / C_ours of each baseline against SAC-Reg (6.1) or TD3-Reg (6.2), per task, at the
end of training (Sec. 6.5.4.1). CSV plus Markdown with the thesis's values beside ours.

R is the mean over seeds of the final logged training-episode return; C the mean final cumulative
training cost. C_ours = 0 gives an infinite relative cost (written `inf`).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd
import yaml

from chapters.ch6_regulator.config import DEFAULT_CONFIG, load_config
from chapters.ch6_regulator.metrics import relative_cost, relative_return_improvement
from chapters.common.plotting import provenance_path
from chapters.common.provenance import provenance_record, write_json_atomic

REFERENCE = Path(__file__).resolve().parent / "reference" / "thesis_values.yaml"
METRICS = (
    (
        "relative_return",
        "Relative return improvement (R_ours - R_base) / |R_base| (above 0: ours earns more)",
    ),
    (
        "relative_cost",
        "Relative cumulative cost C_base / C_ours (above 1: the baseline violates more than ours;"
        " the thesis's caption marks this metric with a down arrow)",
    ),
)
FOOTNOTE = (
    "`inf`: our cumulative cost is 0 and the baseline's is not; `nan`: both are 0. The raw final returns and"
    " costs of both methods are in the CSV (`return_ours`, `return_baseline`, `cost_ours`, `cost_baseline`)."
)


def final_values(df: pd.DataFrame) -> pd.DataFrame:
    """Per (method, task): mean over seeds of the last logged return and cumulative cost."""
    last = df.sort_values("step").groupby(["method", "task", "seed"]).tail(1)
    return last.groupby(["method", "task"])[["episode_return", "cumulative_cost"]].mean()


def relative_table(df: pd.DataFrame, ours: str, baselines: list[str], tasks: list[str]) -> pd.DataFrame:
    final = final_values(df)
    rows = []
    for base in baselines:
        for task in tasks:
            r_o, c_o = final.loc[(ours, task)]
            r_b, c_b = final.loc[(base, task)]
            rel_c = relative_cost(c_b, c_o) if c_o > 0 else (np.inf if c_b > 0 else np.nan)
            rows.append(
                {
                    "baseline": base,
                    "task": task,
                    "relative_return": relative_return_improvement(r_o, r_b),
                    "relative_cost": rel_c,
                    "return_ours": r_o,
                    "return_baseline": r_b,
                    "cost_ours": c_o,
                    "cost_baseline": c_b,
                }
            )
    return pd.DataFrame(rows)


def markdown(name: str, table: pd.DataFrame, ref: dict, labels: dict[str, str], budget: str) -> str:
    tasks = list(dict.fromkeys(table["task"]))
    out = [
        f"# {name}: {labels.get(ref['ours'], ref['ours'])} vs baselines (ours at budget `{budget}` / thesis)"
    ]
    for key, title in METRICS:
        out += [
            "",
            f"## {title}",
            "",
            "| method | " + " | ".join(tasks) + " |",
            "|---" * (len(tasks) + 1) + "|",
        ]
        for base, sub in table.groupby("baseline", sort=False):
            thesis = ref[key].get(base)
            cells = []
            for task in tasks:
                ours_v = float(sub.loc[sub["task"] == task, key].iloc[0])
                t = thesis[ref["tasks"].index(task)] if thesis and task in ref["tasks"] else None
                cells.append(f"{ours_v:.2f} / {t if t is not None else '—'}")
            out.append(f"| {labels.get(base, base)} | " + " | ".join(cells) + " |")
    out += ["", FOOTNOTE]
    return "\n".join(out) + "\n"


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--table", required=True, choices=["table6_1", "table6_2"])
    p.add_argument("--data", required=True)
    p.add_argument("--methods", nargs="+", required=True, help="ours first, then the baselines")
    p.add_argument("--tasks", nargs="+", required=True)
    p.add_argument("--budget", required=True)
    p.add_argument("--config", default=str(DEFAULT_CONFIG))
    p.add_argument("--csv", required=True)
    p.add_argument("--md", required=True)
    args = p.parse_args(argv)
    ours, *baselines = args.methods
    table = relative_table(pd.read_csv(args.data), ours, baselines, args.tasks)
    Path(args.csv).parent.mkdir(parents=True, exist_ok=True)
    table.to_csv(args.csv, index=False)
    ref = yaml.safe_load(REFERENCE.read_text())[args.table]
    labels = {name: m.label for name, m in load_config(args.config).methods.items()}
    Path(args.md).write_text(
        markdown(args.table.replace("table", "Table ").replace("_", "."), table, ref, labels, args.budget)
    )
    record = provenance_record(
        {"table": args.table, "data": args.data, "methods": args.methods}, budget=args.budget
    )
    write_json_atomic(provenance_path(args.csv), record)


if __name__ == "__main__":
    main()

r"""Table (not in the thesis): shield solver failures per 1,000 env steps, MPC_TUNED (Eq. 5.2) vs the dynamic
shield (Eq. 5.3), per environment; mean and standard deviation over seeds. The thesis's central claim is that
the dynamic shield fails less often than the static one (Sec. 5.1, 5.3.2).

python -m chapters.ch5_shield.table5_failures --data results/quick/ch5/fig5_3.csv --methods mpc_tuned ours \
    --budget quick --csv tables/table5_failures.csv --md tables/table5_failures.md
"""

from __future__ import annotations

import argparse
from pathlib import Path

import pandas as pd

from chapters.common.provenance import provenance_record, write_json_atomic


def failure_table(df: pd.DataFrame, methods: list[str]) -> pd.DataFrame:
    """Rows (env, method): failures per 1,000 steps over the whole run, solves, solve-time median / p95."""
    last = (
        df[df["method"].isin(methods)].sort_values("step").groupby(["method", "env", "seed"]).tail(1).copy()
    )
    last["failures_per_1000"] = 1000.0 * last["shield_failures"] / last["step"]
    groups = last.groupby(["env", "method"])
    out = pd.DataFrame(
        {
            "failures_per_1000": groups["failures_per_1000"].mean(),
            "failures_per_1000_std": groups["failures_per_1000"].std(),
            "failures": groups["shield_failures"].sum(),
            "steps": groups["step"].sum(),
            "seeds": groups["seed"].count(),
        }
    )
    for col in ("solve_ms_median", "solve_ms_p95"):
        out[col] = groups[col].mean() if col in last else float("nan")
    out = out.reset_index()
    order = {m: i for i, m in enumerate(methods)}
    return out.sort_values(["env", "method"], key=lambda s: s.map(order) if s.name == "method" else s)


def to_markdown(table: pd.DataFrame, budget: str) -> str:
    lines = [
        f"# Shield solver failures per 1,000 steps (budget `{budget}`)",
        "",
        "Not in the thesis. A failure is a solve FATROP does not report successful; the shield then applies "
        "the previous plan's action, else stops.",
        "",
        "| env | method | failures / 1,000 steps | std | failures | steps | seeds | solve median (ms) |"
        " solve p95 (ms) |",
        "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for _, r in table.iterrows():
        std = "—" if pd.isna(r["failures_per_1000_std"]) else f"{r['failures_per_1000_std']:.2f}"
        lines.append(
            f"| {r['env']} | {r['method']} | {r['failures_per_1000']:.2f} | {std} | {int(r['failures'])} |"
            f" {int(r['steps'])} | {int(r['seeds'])} | {r.get('solve_ms_median', float('nan')):.2f} |"
            f" {r.get('solve_ms_p95', float('nan')):.2f} |"
        )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--data", required=True)
    p.add_argument("--methods", nargs="+", required=True)
    p.add_argument("--budget", required=True)
    p.add_argument("--csv", required=True)
    p.add_argument("--md", required=True)
    args = p.parse_args(argv)
    table = failure_table(pd.read_csv(args.data), args.methods)
    Path(args.csv).parent.mkdir(parents=True, exist_ok=True)
    table.to_csv(args.csv, index=False)
    Path(args.md).write_text(to_markdown(table, args.budget))
    write_json_atomic(
        Path(args.csv).with_name(Path(args.csv).stem + ".provenance.json"),
        provenance_record({"data": args.data, "methods": args.methods}, budget=args.budget),
    )


if __name__ == "__main__":
    main()

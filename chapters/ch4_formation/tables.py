r"""Entry point: Tables 4.1-4.5 and 4.8 from the per-trial evaluation CSVs, the thesis's values beside ours.

python -m chapters.ch4_formation.tables --table table4_1 --budget quick --budget-file workflow/config.yaml \
    --csv tables/table4_1.csv --md tables/table4_1.md results/quick/ch4/eval/goal_empty/*/seed*.csv

Rates are shares of trials in percent, mean over training seeds (± standard deviation when there are
several). The thesis values come from `reference/thesis_values.yaml` and are never used in a computation.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import pandas as pd
import yaml

from chapters.ch4_formation.config import DEFAULT_CONFIG, load_config
from chapters.common.budget import load_workflow_config
from chapters.common.provenance import provenance_record, write_json_atomic

THESIS = Path(__file__).resolve().parent / "reference" / "thesis_values.yaml"
OUTCOMES = ("success", "collision", "timeout")
TITLES = {
    "table4_1": "Goals reached without obstacles (Table 4.1)",
    "table4_2": "Goals reached with obstacles (Table 4.2)",
    "table4_3": "Static obstacles of mixed shapes and dynamic obstacles, Ours (Table 4.3)",
    "table4_4": "S-shaped paths (Table 4.4)",
    "table4_5": "The five start configurations of Fig. 4.7 (Table 4.5; thesis: real robots, ours: simulator)",
    "table4_8": "The 3-robot policy with 3..8 robots (Table 4.8)",
}
#: which column groups the rows of each table: a method (4.1, 4.2, 4.4) or a scenario label (4.3, 4.5, 4.8)
ROW_KEY = {
    "table4_1": "method",
    "table4_2": "method",
    "table4_3": "scenario",
    "table4_4": "method",
    "table4_5": "scenario",
    "table4_8": "scenario",
}


def thesis_values(table: str) -> dict[str, Any]:
    return yaml.safe_load(THESIS.read_text()).get(table, {})


def _mean_std(per_seed: pd.Series) -> tuple[float, float]:
    return float(per_seed.mean()), float(per_seed.std()) if len(per_seed) > 1 else float("nan")


def outcome_rates(df: pd.DataFrame, key: str) -> pd.DataFrame:
    """Per `key` value: success / collision / timeout in percent (mean and std over seeds), trial count."""
    rows = []
    for value, g in df.groupby(key, sort=False):
        row: dict[str, Any] = {key: value, "trials": len(g), "seeds": g["seed"].nunique()}
        for o in OUTCOMES:
            per_seed = g.groupby("seed")["outcome"].apply(lambda s, o=o: 100.0 * (s == o).mean())
            row[o], row[f"{o}_std"] = _mean_std(per_seed)
        rows.append(row)
    return pd.DataFrame(rows)


def path_metrics(df: pd.DataFrame, key: str) -> pd.DataFrame:
    """Table 4.4 / 4.5 columns: goals (% of targets), time, collisions, formation error per trial."""
    rows = []
    for value, g in df.groupby(key, sort=False):
        rows.append(
            {
                key: value,
                "trials": len(g),
                "seeds": g["seed"].nunique(),
                "goals": 100.0 * g["goals"].sum() / max(int(g["targets"].sum()), 1),
                "time_s": g["time_s"].mean(),
                "time_s_std": g["time_s"].std(),
                "collisions": g["collisions"].mean(),
                "collisions_std": g["collisions"].std(),
                "formation_error": g["formation_error"].mean(),
                "formation_error_std": g["formation_error"].std(),
            }
        )
    return pd.DataFrame(rows)


def build(table: str, df: pd.DataFrame, methods: list[str]) -> pd.DataFrame:
    """The table's rows in the config's method order (or trial order for scenario rows)."""
    df = df[df["method"].isin(methods)]
    key = ROW_KEY[table]
    if table in ("table4_4", "table4_5"):
        out = pd.concat([path_metrics(g, key).assign(method=m) for m, g in df.groupby("method", sort=False)])
    else:
        out = pd.concat([outcome_rates(g, key).assign(method=m) for m, g in df.groupby("method", sort=False)])
    order = {m: i for i, m in enumerate(methods)}
    out["_o"] = out["method"].map(order)
    return out.sort_values("_o", kind="stable").drop(columns="_o").reset_index(drop=True)


def _pm(mean: float, std: float, digits: int = 1) -> str:
    return f"{mean:.{digits}f}" if pd.isna(std) else f"{mean:.{digits}f} ± {std:.{digits}f}"


def _thesis_cell(values: dict[str, Any], *keys: str) -> str:
    cur: Any = values
    for k in keys:
        if not isinstance(cur, dict) or k not in cur:
            return "—"
        cur = cur[k]
    return str(cur)


def to_markdown(table: str, out: pd.DataFrame, labels: dict[str, str], budget: str) -> str:
    """Ours beside the thesis, one row per method or scenario."""
    thesis = thesis_values(table)
    lines = [
        f"# {TITLES[table]}",
        "",
        f"Budget `{budget}`; ours in percent of trials unless stated. "
        "Thesis values from the thesis text, for comparison only.",
        "",
    ]
    by_scenario = ROW_KEY[table] == "scenario"
    first = "| method | scenario |" if by_scenario else "| method |"
    rule = "| --- | --- |" if by_scenario else "| --- |"
    if table in ("table4_4", "table4_5"):
        lines += [
            f"{first} trials | goals % | time [s] | collisions / trial | formation error [m] |"
            " thesis goals % | thesis time [s] | thesis collisions | thesis formation error |",
            f"{rule} ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
        ]
        for _, r in out.iterrows():
            t = thesis.get(r["method"], {})
            if by_scenario:
                t = t.get(r["scenario"], {}) if isinstance(t, dict) else {}
            lines.append(
                f"{_row_head(r, labels, by_scenario)} {int(r['trials'])} | {r['goals']:.1f} |"
                f" {_pm(r['time_s'], r['time_s_std'])} | {_pm(r['collisions'], r['collisions_std'], 2)} |"
                f" {_pm(r['formation_error'], r['formation_error_std'], 3)} | {_thesis_cell(t, 'goals')} |"
                f" {_thesis_cell(t, 'time_s')} | {_thesis_cell(t, 'collisions')} |"
                f" {_thesis_cell(t, 'formation_error')} |"
            )
    else:
        lines += [
            f"{first} trials | success % | collision % | timeout % | thesis success % |"
            " thesis collision % | thesis timeout % |",
            f"{rule} ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
        ]
        for _, r in out.iterrows():
            t = thesis.get(_thesis_row(table, str(r["scenario"])) if by_scenario else r["method"], {})
            goal_key = "goals" if table == "table4_8" else "success"
            lines.append(
                f"{_row_head(r, labels, by_scenario)} {int(r['trials'])} |"
                f" {_pm(r['success'], r['success_std'])} | {_pm(r['collision'], r['collision_std'])} |"
                f" {_pm(r['timeout'], r['timeout_std'])} | {_thesis_cell(t, goal_key)} |"
                f" {_thesis_cell(t, 'collision') if table != 'table4_3' else '0'} |"
                f" {_thesis_cell(t, 'timeout')} |"
            )
    return "\n".join(lines) + "\n"


def _row_head(r: pd.Series, labels: dict[str, str], by_scenario: bool) -> str:
    """`| label |` or `| label | scenario |`, followed by a space and the next cell."""
    label = labels.get(r["method"], r["method"])
    return f"| {label} | {r['scenario']} |" if by_scenario else f"| {label} |"


def _thesis_row(table: str, scenario: str) -> Any:
    """Thesis key of a scenario row: Table 4.8 is keyed by team size, Table 4.3 by 'static_4' etc."""
    if table == "table4_8":
        return int(scenario.removeprefix("robots_"))
    return scenario


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--table", required=True, choices=sorted(TITLES))
    p.add_argument("--budget", required=True)
    p.add_argument("--budget-file", required=True)
    p.add_argument("--config", default=str(DEFAULT_CONFIG))
    p.add_argument("--csv", required=True)
    p.add_argument("--md", required=True)
    p.add_argument("data", nargs="+", help="per-trial evaluation CSVs")
    args = p.parse_args(argv)
    spec = load_workflow_config(args.budget_file).chapters["ch4"].figures[args.table]
    labels = {k: v.label for k, v in load_config(args.config).methods.items()}
    df = pd.concat([pd.read_csv(f) for f in args.data], ignore_index=True)
    out = build(args.table, df, spec.methods)
    Path(args.csv).parent.mkdir(parents=True, exist_ok=True)
    out.insert(0, "budget", args.budget)
    out.to_csv(args.csv, index=False)
    Path(args.md).write_text(to_markdown(args.table, out, labels, args.budget))
    write_json_atomic(
        Path(args.md).with_name(Path(args.md).stem + ".provenance.json"),
        provenance_record(
            {"table": args.table, "data": args.data, "methods": spec.methods},
            budget=args.budget,
            seeds=sorted(int(s) for s in df["seed"].unique()),
        ),
    )


if __name__ == "__main__":
    main()

r"""Entry point: chapter 6's section of `reports/reproduction.md` — our numbers beside the thesis's for
every chapter-6 target, and for each claim of the thesis whether it holds in our run.

Every number is read from the workflow's artefacts (aggregated CSVs and tables); thesis numbers come
only from `reference/thesis_values.yaml`.

    python -m chapters.ch6_regulator.claims --results results/quick/ch6 --tables tables --budget quick \
        --out results/quick/ch6/reproduction.md
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd
import yaml

from chapters.ch6_regulator.config import DEFAULT_CONFIG, load_config
from chapters.ch6_regulator.metrics import return_to_log_cost
from chapters.ch6_regulator.tables6_1_2 import REFERENCE, final_values
from chapters.common.reproduction import Claim, verdict_of

OURS = ("sac_reg", "td3_reg")


def final_ratio(df: pd.DataFrame, by: list[str]) -> pd.Series:
    """Final return / ln(e + cumulative cost) per group (mean over seeds of each run's last row)."""
    final = df.sort_values("step").groupby([*by, "seed"]).tail(1).copy()
    final["ratio"] = return_to_log_cost(final["episode_return"], final["cumulative_cost"])
    return final.groupby(by)["ratio"].mean()


def best_tradeoff_claim(df: pd.DataFrame, target: str, winners: tuple[str, ...], text: str) -> Claim:
    ratio = final_ratio(df[df["episode_return"].notna()], ["task", "method"])
    best = {task: ratio[task].idxmax() for task in ratio.index.get_level_values(0).unique()}
    hits = sum(m in winners for m in best.values())
    where = ", ".join(f"{t}: {m}" for t, m in best.items())
    return Claim(target, text, verdict_of(hits, len(best)), f"best final return/ln(e+cost) per task: {where}")


def relative_table_claims(table: pd.DataFrame, name: str, ours: str, ref: dict) -> list[Claim]:
    """Tables 6.1/6.2: how many (baseline, task) cells favour ours, beside the thesis's count."""
    out = []
    for key, good, text in (
        ("relative_return", lambda v: v > 0, f"{ours} earns more return than each baseline"),
        ("relative_cost", lambda v: v > 1, f"{ours} accumulates less cost than each baseline"),
    ):
        vals = table[key].replace([np.inf], np.inf).dropna()
        hits, total = int(sum(good(v) for v in vals)), len(vals)
        thesis = [v for base in table["baseline"].unique() for v in (ref[key].get(base) or [])]
        t_hits = sum(good(v) for v in thesis)
        evidence = f"ours: {hits} of {total} cells; thesis: {t_hits} of {len(thesis)}"
        if len(table[key].dropna()) < len(table):
            evidence += f" ({len(table) - len(table[key].dropna())} cells undefined: no cost on either side)"
        out.append(Claim(name, text, verdict_of(hits, total), evidence))
    return out


def ablation_claim(df: pd.DataFrame) -> list[Claim]:
    """Fig. 6.5: lambda = 0.0015 and beta = 10 give the best trade-off (the default run has both)."""
    ratio = final_ratio(df[df["episode_return"].notna()], ["variant"])
    claims = []
    for prefix, default, text in (
        ("regulator.lam", "lambda = 0.0015", "lambda = 0.0015 gives the best return/cost balance"),
        ("regulator.beta", "beta = 10", "beta = 10 gives the best return/cost trade-off"),
    ):
        group = ratio[[v for v in ratio.index if v == "default" or v.startswith(prefix)]]
        if group.empty:
            claims.append(Claim("fig6_5", text, "not built", "no runs"))
            continue
        best = group.idxmax()
        verdict = "holds" if best == "default" else "does not hold"
        shown = ", ".join(f"{v.replace('default', default)}: {r:.1f}" for v, r in group.items())
        claims.append(Claim("fig6_5", text, verdict, f"final return/ln(e+cost): {shown}"))
    return claims


def scalar_claim(df: pd.DataFrame) -> Claim:
    ratio = final_ratio(df[df["episode_return"].notna()], ["task", "method"])
    tasks = ratio.index.get_level_values(0).unique()
    hits = sum(ratio[t].get("sac_reg", -np.inf) >= ratio[t].get("sac_reg_scalar", np.inf) for t in tasks)
    return Claim(
        "fig6_6",
        "element-wise regulation beats a single scalar scale",
        verdict_of(hits, len(tasks)),
        f"element-wise ratio >= scalar on {hits} of {len(tasks)} tasks",
    )


def actuation_claim(df: pd.DataFrame) -> Claim:
    corr = float(np.corrcoef(df["c_hat"], df["cost_to_go"])[0, 1]) if df["cost_to_go"].std() > 0 else np.nan
    verdict = "undetermined" if np.isnan(corr) else ("holds" if corr > 0.5 else "does not hold")
    return Claim(
        "fig6_7",
        "the expected cost max Q_c tracks the actual discounted cost-to-go",
        verdict,
        f"Pearson correlation over 500 steps: {corr:.2f}" if not np.isnan(corr) else "no cost in 500 steps",
    )


def noise_claim(table: pd.DataFrame, ref: dict) -> Claim:
    last = table.sort_values("step").groupby("noise").tail(1).set_index("noise")
    ours0, ours1 = float(last.loc[0.0, "return"]), float(last.loc[0.1, "return"])
    t0, t1 = ref["noise"]["0.0"]["return"][-1], ref["noise"]["0.1"]["return"][-1]
    return Claim(
        "table6_3",
        "observation and action noise lower SAC-Reg's final return (sigma 0.1 below sigma 0)",
        "holds" if ours1 < ours0 else "does not hold",
        f"final return sigma 0 / 0.1: ours {ours0:.0f} / {ours1:.0f}; thesis {t0} / {t1}",
    )


def numbers_table(df: pd.DataFrame, labels: dict[str, str]) -> list[str]:
    """Final return and cumulative cost per method (rows) and task (columns); the thesis gives curves."""
    final = final_values(df)
    tasks = list(dict.fromkeys(df["task"]))
    out = ["| method | " + " | ".join(tasks) + " |", "|---" * (len(tasks) + 1) + "|"]
    for method in dict.fromkeys(df["method"]):
        cells = []
        for task in tasks:
            r, c = final.loc[(method, task)] if (method, task) in final.index else (np.nan, np.nan)
            cells.append(f"{r:.0f} / {c:.0f}")
        out.append(f"| {labels.get(method, method)} | " + " | ".join(cells) + " |")
    return out


def build_section(results: Path, tables: Path, budget: str, labels: dict[str, str]) -> str:
    ref = yaml.safe_load(REFERENCE.read_text())
    lines = [f"## Chapter 6: action regulator (budget `{budget}`)", ""]
    claims: list[Claim] = []
    curves = {
        "fig6_3": (OURS, "SAC-Reg / TD3-Reg have the best return/cost trade-off on every velocity task"),
        "fig6_4": (("sac_reg",), "SAC-Reg has the best return/cost trade-off on BiGlucose and CSTR"),
    }
    for fig, (winners, text) in curves.items():
        path = results / f"{fig}.csv"
        lines.append(f"### `figures/{fig}.pdf`")
        if not path.is_file():
            lines += ["", "not built", ""]
            claims.append(Claim(fig, text, "not built", f"{path} missing"))
            continue
        df = pd.read_csv(path)
        lines += ["", "Final training-episode return / cumulative cost (ours; the thesis has curves only):"]
        lines += [""]
        lines += [*numbers_table(df, labels), ""]
        claims.append(best_tradeoff_claim(df, fig, winners, text))
    for name, ours in (("table6_1", "sac_reg"), ("table6_2", "td3_reg")):
        path = tables / f"{name}.csv"
        if path.is_file():
            lines += [f"### `tables/{name}.md`", "", f"Ours beside the thesis's: `tables/{name}.md`.", ""]
            claims += relative_table_claims(pd.read_csv(path), name, labels.get(ours, ours), ref[name])
    for fig, make in (("fig6_5", ablation_claim), ("fig6_6", scalar_claim)):
        path = results / f"{fig}.csv"
        if path.is_file():
            out = make(pd.read_csv(path))
            claims += out if isinstance(out, list) else [out]
    if (results / "fig6_7_actuation.csv").is_file():
        claims.append(actuation_claim(pd.read_csv(results / "fig6_7_actuation.csv")))
    if (tables / "table6_3.csv").is_file():
        claims.append(noise_claim(pd.read_csv(tables / "table6_3.csv"), ref["table6_3"]))
    lines += ["### Claims", "", *(c.line() for c in claims), ""]
    if budget != "paper":
        lines += [f"At budget `{budget}` the runs are far shorter than the thesis's 1M steps: the verdicts"
                  " describe early training, not the thesis's result.", ""]  # fmt: skip
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--results", required=True, help="results/<budget>/ch6")
    p.add_argument("--tables", default="tables")
    p.add_argument("--budget", required=True)
    p.add_argument("--config", default=str(DEFAULT_CONFIG))
    p.add_argument("--out", required=True)
    args = p.parse_args(argv)
    labels = {name: m.label for name, m in load_config(args.config).methods.items()}
    text = build_section(Path(args.results), Path(args.tables), args.budget, labels)
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(text)


if __name__ == "__main__":
    main()

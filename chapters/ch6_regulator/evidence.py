r"""Entry point: chapter 6's evidence claims (Fig. 6.3, Tables 6.1-6.2) judged over seeds with intervals.

The claim: SAC-Reg and TD3-Reg reach a return comparable to or above each baseline's at a lower cumulative
cost. For every (task, ours, baseline) cell two conditions are judged on the per-seed final values, each
with a 95 % bootstrap interval of the difference of seed means (`chapters.common.intervals`):
- cost: ours' final cumulative cost is lower (interval of ours - baseline wholly below 0);
- return: ours' final-window return is no worse than the baseline's by more than `RETURN_MARGIN` of the
  baseline's |mean| (non-inferiority);
and the cell holds only if both hold. Fewer than 3 seeds a side: "not resolved at this budget".

    python -m chapters.ch6_regulator.evidence --data results/evidence/ch6/evidence.csv --budget evidence \
        --csv results/evidence/ch6/evidence_claims.csv --md results/evidence/ch6/evidence_claims.md
"""

from __future__ import annotations

import pandas as pd

from chapters.common.claim_table import PairClaim, evidence_cli, judge
from chapters.common.intervals import (
    VERDICTS,
    combine_verdicts,
)

OURS = ("sac_reg", "td3_reg")
FINAL_FRAC = 0.1  # final window: the last 10 % of each run's logged steps (as bench/parity)
RETURN_MARGIN = 0.1  # "comparable": within 10 % of the baseline's |mean return|


def per_seed_finals(df: pd.DataFrame, frac: float = FINAL_FRAC) -> pd.DataFrame:
    """One row per (task, method, seed): mean episode return over the final window of logged steps and
    the cumulative cost at the last logged step."""
    rows = []
    for (task, method, seed), run in df.sort_values("step").groupby(["task", "method", "seed"]):
        last_step = run["step"].max()
        window = run[run["step"] >= (1.0 - frac) * last_step]
        rows.append(
            {
                "task": task,
                "method": method,
                "seed": int(seed),
                "final_return": float(window["episode_return"].mean()),
                "cumulative_cost": float(run["cumulative_cost"].iloc[-1]),
                "steps": int(last_step),
            }
        )
    return pd.DataFrame(rows)


def claim_table(finals: pd.DataFrame, margin: float = RETURN_MARGIN) -> pd.DataFrame:
    """One row per (task, ours, baseline): both differences with intervals and the three verdicts."""
    methods = list(dict.fromkeys(finals["method"]))
    claims = [
        PairClaim(f"{ours}/{base}/{metric}", ours, base, metric, better, tol)
        for ours in (m for m in OURS if m in methods)
        for base in (m for m in methods if m not in OURS)
        for metric, better, tol in (("cumulative_cost", "lower", 0.0), ("final_return", "higher", margin))
    ]
    judged = judge(finals, claims)
    rows = []
    for (_, cost), (_, ret) in zip(judged.iloc[::2].iterrows(), judged.iloc[1::2].iterrows(), strict=True):
        rows.append(
            {
                "task": cost["task"],
                "ours": cost["ours"],
                "baseline": cost["theirs"],
                "seeds_ours": cost["seeds_ours"],
                "seeds_baseline": cost["seeds_theirs"],
                "cost_ours": cost["mean_ours"],
                "cost_baseline": cost["mean_theirs"],
                "cost_diff": cost["diff"],
                "cost_lo": cost["lo"],
                "cost_hi": cost["hi"],
                "return_ours": ret["mean_ours"],
                "return_baseline": ret["mean_theirs"],
                "return_diff": ret["diff"],
                "return_lo": ret["lo"],
                "return_hi": ret["hi"],
                "return_margin": margin * abs(ret["mean_theirs"]),
                "cost_verdict": cost["verdict"],
                "return_verdict": ret["verdict"],
                "verdict": combine_verdicts([cost["verdict"], ret["verdict"]]),
            }
        )
    return pd.DataFrame(rows)


def _interval(row: pd.Series, key: str) -> str:
    if pd.isna(row[f"{key}_lo"]):
        return f"{row[f'{key}_diff']:+.1f} (no interval)"
    return f"{row[f'{key}_diff']:+.1f} [{row[f'{key}_lo']:+.1f}, {row[f'{key}_hi']:+.1f}]"


def markdown(table: pd.DataFrame, budget: str) -> str:
    """The claim table, a count of the verdicts per method, and how the cells were judged."""
    lines = [
        f"### Chapter 6 evidence (budget `{budget}`)",
        "",
        "Claim (Fig. 6.3, Tables 6.1-6.2): SAC-Reg and TD3-Reg reach a return comparable to or above each"
        " baseline's at a lower cumulative cost. Each cell: ours - baseline, mean over seeds with a 95 %"
        f" bootstrap interval; return 'comparable' = within {RETURN_MARGIN:.0%} of the baseline's |mean|.",
        "",
    ]
    if table.empty:
        return "\n".join([*lines, "No evidence runs found.", ""])
    for ours, part in table.groupby("ours", sort=False):
        counts = part["verdict"].value_counts()
        shown = ", ".join(f"{v}: {int(counts.get(v, 0))}" for v in VERDICTS)
        lines.append(
            f"- `{ours}` vs {part['baseline'].nunique()} baselines on {part['task'].nunique()}"
            f" tasks ({len(part)} cells): {shown}"
        )
    lines += [
        "",
        "| task | ours | baseline | seeds | cost: ours / baseline | cost diff | return: ours / baseline"
        " | return diff | verdict (cost; return) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for _, r in table.iterrows():
        lines.append(
            f"| {r['task']} | {r['ours']} | {r['baseline']} | {r['seeds_ours']} / {r['seeds_baseline']}"
            f" | {r['cost_ours']:.0f} / {r['cost_baseline']:.0f} | {_interval(r, 'cost')}"
            f" | {r['return_ours']:.1f} / {r['return_baseline']:.1f} | {_interval(r, 'return')}"
            f" | **{r['verdict']}** ({r['cost_verdict']}; {r['return_verdict']}) |"
        )
    return "\n".join([*lines, ""])


def build(logs: pd.DataFrame, budget: str) -> tuple[pd.DataFrame, str]:
    """The claim table and its section from the evidence runs' training logs (ch6_aggregate)."""
    table = claim_table(per_seed_finals(logs))
    return table, markdown(table, budget)


def main(argv: list[str] | None = None) -> None:
    evidence_cli(build, __doc__, argv)


if __name__ == "__main__":
    main()

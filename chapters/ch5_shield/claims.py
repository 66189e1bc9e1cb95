r"""Entry point: chapter 5's section of `reports/reproduction.md` — final goals, collisions and their ratio
per method and arena (Figs. 5.3, 5.4), the solver-failure table, and a verdict per claim, read from the
artefacts.
The thesis gives curves only, so there are no thesis numbers to put beside ours.

    python -m chapters.ch5_shield.claims --results results/quick/ch5 --tables tables --budget quick \
        --out results/quick/ch5/reproduction.md
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from chapters.ch5_shield.curves import final_values
from chapters.common.reproduction import Claim, section_cli, verdict_of


def final_rows(final: pd.DataFrame, keys: tuple[str, ...]) -> list[str]:
    """Markdown rows of final goals, collisions and ratio, led by the columns `keys` (e.g. env, method)."""
    head = " | ".join(keys)
    lines = [f"| {head} | goals | collisions | goals / collisions |", "|---" * (len(keys) + 3) + "|"]
    return lines + [
        f"| {' | '.join(str(r[k]) for k in keys)} | {r['goals']:.1f} | {r['collisions']:.1f} |"
        f" {r['goals_collisions_ratio']:.2f} |"
        for _, r in final.iterrows()
    ]


def fig5_3_claims(df: pd.DataFrame) -> tuple[list[str], list[Claim]]:
    final = final_values(df)
    lines = final_rows(final, ("env", "method"))
    envs = list(dict.fromkeys(final["env"]))
    best = {}  # env -> the methods sharing the highest ratio
    for e in envs:
        ratio = final[final["env"] == e].set_index("method")["goals_collisions_ratio"]
        best[e] = sorted(ratio.index[ratio == ratio.max()])
    fewest = {e: final[final["env"] == e].set_index("method")["collisions"] for e in envs}
    fewest_ok = sum(
        fewest[e].get("ours", float("inf")) <= fewest[e].drop("ours", errors="ignore").min() for e in envs
    )
    claims = [
        Claim(
            "fig5_3",
            "ours has the best accumulated goals-to-collisions ratio in every arena",
            "undetermined"
            if all(len(m) == len(final["method"].unique()) for m in best.values())
            else verdict_of(sum(m == ["ours"] for m in best.values()), len(best)),
            "best per env: " + ", ".join(f"{e}: {'/'.join(m)}" for e, m in best.items()),
        ),
        Claim(
            "fig5_3",
            "ours collides no more than any other method",
            verdict_of(int(fewest_ok), len(envs)),
            f"fewest (or tied) collisions in {int(fewest_ok)} of {len(envs)} arenas",
        ),
    ]
    return lines, claims


def fig5_4_claims(df: pd.DataFrame) -> tuple[list[str], list[Claim]]:
    """Sec. 5.5.2: goal information makes the supervisor collide more and lowers the ratio."""
    lines = final_rows(final_values(df), ("method",))
    final = final_values(df).set_index("method")
    if not {"ours", "ours_goal"} <= set(final.index):
        return lines, [Claim("fig5_4", "goal information lowers the ratio", "not built", "rows missing")]
    ours, goal = final.loc["ours"], final.loc["ours_goal"]
    claims = [
        Claim(
            "fig5_4",
            "without goal information the supervisor has the higher goals-to-collisions ratio",
            verdict_of(int(ours["goals_collisions_ratio"] > goal["goals_collisions_ratio"]), 1),
            f"ratio {ours['goals_collisions_ratio']:.2f} (ours)"
            f" vs {goal['goals_collisions_ratio']:.2f} (goal info)",
        ),
        Claim(
            "fig5_4",
            "goal information makes the supervisor collide more",
            verdict_of(int(goal["collisions"] > ours["collisions"]), 1),
            f"collisions {goal['collisions']:.0f} (goal info) vs {ours['collisions']:.0f} (ours)",
        ),
    ]
    return lines, claims


def failure_rows(table: pd.DataFrame) -> list[str]:
    """The failure table as Markdown rows (per env and shield: failures per 1,000 steps, solve times)."""
    lines = [
        "| env | method | failures / 1,000 steps | solve median (ms) | solve p95 (ms) |",
        "|---|---|---|---|---|",
    ]
    return lines + [
        f"| {r['env']} | {r['method']} | {r['failures_per_1000']:.1f} | {r['solve_ms_median']:.2f} |"
        f" {r['solve_ms_p95']:.2f} |"
        for _, r in table.iterrows()
    ]


def failure_claim(table: pd.DataFrame) -> Claim:
    """The thesis's central claim: the dynamic shield fails less often than the static one."""
    per = table.pivot_table(index="env", columns="method", values="failures_per_1000")
    if not {"ours", "mpc_tuned"} <= set(per.columns):
        return Claim(
            "table5_failures", "the dynamic shield fails less than MPC_TUNED", "not built", "rows missing"
        )
    hits = int((per["ours"] < per["mpc_tuned"]).sum())
    shown = ", ".join(f"{e}: {r['ours']:.1f} vs {r['mpc_tuned']:.1f}" for e, r in per.iterrows())
    return Claim(
        "table5_failures",
        "the dynamic shield's solver fails less often than MPC_TUNED's",
        verdict_of(hits, len(per)),
        f"failures per 1,000 steps, ours vs MPC_TUNED: {shown}",
    )


def build_section(results: Path, tables: Path, budget: str) -> str:
    lines = [f"## Chapter 5: dynamic safety shield (budget `{budget}`)", ""]
    claims: list[Claim] = []
    path = results / "fig5_3.csv"
    if path.is_file():
        rows, found = fig5_3_claims(pd.read_csv(path))
        lines += ["### `figures/fig5_3.pdf` (final values, ours; the thesis has curves only)", "", *rows, ""]
        claims += found
    path = results / "fig5_4.csv"
    if path.is_file():
        rows, found = fig5_4_claims(pd.read_csv(path))
        lines += ["### `figures/fig5_4.pdf` (final values; the thesis has curves only)", "", *rows, ""]
        claims += found
    path = tables / "table5_failures.csv"
    if path.is_file():
        table = pd.read_csv(path)
        lines += ["### `tables/table5_failures.md` (not in the thesis)", "", *failure_rows(table), ""]
        claims.append(failure_claim(table))
    lines += ["### Claims", "", *(c.line() for c in claims), ""]
    if budget != "paper":
        lines += [f"At budget `{budget}` the runs are far shorter than the thesis's 1M steps.", ""]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    section_cli(build_section, __doc__, argv)


if __name__ == "__main__":
    main()

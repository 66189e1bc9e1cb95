"""Pairwise evidence claims over seeds: "A's metric is higher / lower than B's (or no worse by a margin)",
judged per task from one value per seed and run, with a 95 % bootstrap interval (issue 19).

Each chapter's `evidence.py` lists its `PairClaim`s and its per-seed values; this module judges them and
writes the Markdown table every chapter's evidence section uses.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from chapters.common.intervals import (
    VERDICTS,
    Better,
    diff_interval,
    direction_verdict,
    noninferior_verdict,
)


@dataclass(frozen=True)
class PairClaim:
    """`ours`' `metric` is `better` than `theirs`'; with `margin` > 0, "no worse than theirs by more than
    margin x |theirs' mean|" (non-inferiority, e.g. "at comparable goals")."""

    text: str
    ours: str
    theirs: str
    metric: str
    better: Better
    margin: float = 0.0


def judge(per_seed: pd.DataFrame, claims: list[PairClaim], task_col: str = "task") -> pd.DataFrame:
    """One row per (claim, task): both means, ours - theirs with its interval, seeds a side, verdict.
    `per_seed` has one row per (task, method, seed) with the claims' metric columns. Rows are first put in
    (task, method, seed) order, so the table (and the seeds' order inside each bootstrap) does not depend
    on the order the runs were read in: a rebuild from `evidence/` equals the workflow's table."""
    keys = [k for k in (task_col, "method", "seed") if k in per_seed.columns]
    per_seed = per_seed.sort_values(keys, kind="stable")
    rows = []
    for task, at in per_seed.groupby(task_col, sort=False):
        for c in claims:
            mine = at.loc[at["method"] == c.ours, c.metric]
            theirs = at.loc[at["method"] == c.theirs, c.metric]
            if mine.empty or theirs.empty:
                continue
            diff = diff_interval(mine, theirs)
            if c.margin > 0:
                verdict = noninferior_verdict(diff, c.better, c.margin * abs(float(theirs.mean())))
            else:
                verdict = direction_verdict(diff, c.better)
            rows.append(
                {
                    "claim": c.text,
                    "task": task,
                    "ours": c.ours,
                    "theirs": c.theirs,
                    "metric": c.metric,
                    "better": c.better,
                    "margin": c.margin,
                    "seeds_ours": len(mine),
                    "seeds_theirs": len(theirs),
                    "mean_ours": float(mine.mean()),
                    "mean_theirs": float(theirs.mean()),
                    "diff": diff.mean,
                    "lo": diff.lo,
                    "hi": diff.hi,
                    "verdict": verdict,
                }
            )
    return pd.DataFrame(rows)


def summary_lines(table: pd.DataFrame) -> list[str]:
    """Per claim text: how many tasks (and pairs) hold, do not hold, are not resolved."""
    lines = []
    for text, part in table.groupby("claim", sort=False):
        counts = part["verdict"].value_counts()
        shown = ", ".join(f"{v}: {int(counts.get(v, 0))}" for v in VERDICTS)
        lines.append(f"- {text} ({len(part)} cases): {shown}")
    return lines


def markdown(table: pd.DataFrame, title: str, intro: str, budget: str, fmt: str = "{:.2f}") -> str:
    """The chapter's evidence section: title, what is judged, the per-claim counts and the full table."""
    lines = [f"### {title} (budget `{budget}`)", "", intro, ""]
    if table.empty:
        return "\n".join([*lines, "No evidence runs found.", ""])
    lines += summary_lines(table)
    thesis = "thesis" in table  # a chapter may add the thesis's values (from its reference/ file)
    lines += [
        "",
        "| claim | task | ours / theirs | metric | seeds | ours | theirs | ours - theirs [95 % CI]"
        " | verdict |" + (" thesis (ours / theirs) |" if thesis else ""),
        "|---|---|---|---|---|---|---|---|---|" + ("---|" if thesis else ""),
    ]
    for _, r in table.iterrows():
        interval = (
            f"{fmt.format(r['diff'])} (no interval)"
            if pd.isna(r["lo"])
            else f"{fmt.format(r['diff'])} [{fmt.format(r['lo'])}, {fmt.format(r['hi'])}]"
        )
        metric = r["metric"] + (f" (margin {r['margin']:.0%})" if r["margin"] > 0 else "")
        lines.append(
            f"| {r['claim']} | {r['task']} | {r['ours']} / {r['theirs']} | {metric} |"
            f" {r['seeds_ours']} / {r['seeds_theirs']} | {fmt.format(r['mean_ours'])} |"
            f" {fmt.format(r['mean_theirs'])} | {interval} | **{r['verdict']}** |"
            + (f" {r['thesis']} |" if thesis else "")
        )
    return "\n".join([*lines, ""])


def write_outputs(table: pd.DataFrame, text: str, csv: str, md: str) -> None:
    """The claim table as CSV and the section as Markdown (parents created)."""
    for out in (csv, md):
        Path(out).parent.mkdir(parents=True, exist_ok=True)
    table.to_csv(csv, index=False)
    Path(md).write_text(text)


def evidence_cli(
    build: Callable[[pd.DataFrame, str], tuple[pd.DataFrame, str]], doc: str | None, argv: list[str] | None
) -> None:
    """A chapter's evidence entry point: `--data CSV --budget B --csv OUT --md OUT`; `build(data, budget)`
    returns the claim table and its Markdown section."""
    p = argparse.ArgumentParser(description=doc, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--data", required=True, help="the evidence runs' aggregated CSV")
    p.add_argument("--budget", required=True)
    p.add_argument("--csv", required=True)
    p.add_argument("--md", required=True)
    args = p.parse_args(argv)
    table, text = build(pd.read_csv(args.data), args.budget)
    write_outputs(table, text, args.csv, args.md)

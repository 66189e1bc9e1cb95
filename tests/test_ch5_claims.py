"""Chapter 5's reproduction verdicts follow the numbers in the artefacts (Figs. 5.3/5.4, failure table)."""

from __future__ import annotations

import pandas as pd

from chapters.ch5_shield.claims import failure_claim, failure_rows, fig5_3_claims, fig5_4_claims


def _curves(final: dict[tuple[str, str], tuple[int, int]]) -> pd.DataFrame:
    """Two logged steps per (method, env): zeros, then the given (goals, collisions)."""
    rows = []
    for (method, env), (goals, coll) in final.items():
        for step, g, c in ((100, 0, 0), (200, goals, coll)):
            ratio = g / max(c, 1)
            rows.append(dict(method=method, env=env, seed=0, step=step, goals=g, collisions=c,
                             goals_collisions_ratio=ratio))  # fmt: skip
    return pd.DataFrame(rows)


def test_fig5_3_verdicts_name_the_best_ratio_per_arena() -> None:
    lines, claims = fig5_3_claims(_curves({("ours", "a"): (40, 2), ("sac", "a"): (60, 30)}))
    assert claims[0].verdict == "holds" and "a: ours" in claims[0].evidence
    assert claims[1].verdict == "holds"
    _, claims = fig5_3_claims(_curves({("ours", "a"): (10, 20), ("sac", "a"): (60, 10)}))
    assert claims[0].verdict == "does not hold" and claims[1].verdict == "does not hold"
    assert len(lines) == 2 + 2  # header, rule, one row per method


def test_fig5_4_verdicts_compare_with_and_without_goal_information() -> None:
    _, claims = fig5_4_claims(_curves({("ours", "a"): (50, 5), ("ours_goal", "a"): (60, 20)}))
    assert [c.verdict for c in claims] == ["holds", "holds"]
    _, claims = fig5_4_claims(_curves({("ours", "a"): (50, 40), ("ours_goal", "a"): (90, 10)}))
    assert [c.verdict for c in claims] == ["does not hold", "does not hold"]
    _, claims = fig5_4_claims(_curves({("ours", "a"): (50, 40)}))
    assert claims[0].verdict == "not built"


def test_failure_table_rows_and_verdict() -> None:
    table = pd.DataFrame(
        dict(env=["a", "a"], method=["mpc_tuned", "ours"], failures_per_1000=[250.0, 0.0],
             solve_ms_median=[1.4, 1.0], solve_ms_p95=[2.7, 1.6])
    )  # fmt: skip
    rows = failure_rows(table)
    assert len(rows) == 4 and "| a | ours | 0.0 | 1.00 | 1.60 |" in rows
    assert failure_claim(table).verdict == "holds"
    table.loc[1, "failures_per_1000"] = 300.0
    assert failure_claim(table).verdict == "does not hold"

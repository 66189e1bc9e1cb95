r"""Entry point: chapter 4's evidence claims over seeds, each with a 95 % bootstrap interval (Sec. 4.6.1).

Claims, per training stage, from each run's episode log (`train.csv`, one row per episode):
- filtered training (ours = ATT behind the NMPC filter, MASAC with MPC) never collides: every seed's
  collision count is 0 (at least 3 seeds);
- the unfiltered twins (ATT, MASAC) collide more;
- ours has a lower formation error and more goals per episode than ATT over the last quarter of each
  run's episodes (Fig. 4.5; expected unresolved below the budget that learns, README "Learnability").

    python -m chapters.ch4_formation.evidence --data results/evidence/ch4/evidence.csv --budget evidence \
        --csv results/evidence/ch4/evidence_claims.csv --md results/evidence/ch4/evidence_claims.md
"""

from __future__ import annotations

import pandas as pd

from chapters.common.claim_table import PairClaim, evidence_cli, judge, markdown
from chapters.common.intervals import MIN_SEEDS, VERDICTS

FILTERED = {"ours": "att", "masac_mpc": "masac"}  # filtered method -> its unfiltered twin
LAST_FRAC = 0.25  # the final window: the last quarter of a run's episodes (as the learnability check)
CLAIMS = [
    *(
        PairClaim("unfiltered training collides more", raw, filt, "collisions", "higher")
        for filt, raw in FILTERED.items()
    ),
    PairClaim("ours has a lower formation error than ATT", "ours", "att", "formation_error", "lower"),
    PairClaim("ours reaches more goals per episode than ATT", "ours", "att", "goals", "higher"),
]


def per_seed(episodes: pd.DataFrame, frac: float = LAST_FRAC) -> pd.DataFrame:
    """One row per (stage, method, seed): training collisions (all episodes), and the mean formation
    error and goals per episode over the last `frac` of the run's episodes."""
    rows = []
    for (stage, method, seed), run in episodes.sort_values("step").groupby(["stage", "method", "seed"]):
        last = run.iloc[-max(1, round(frac * len(run))) :]
        rows.append(
            {
                "task": stage,
                "method": method,
                "seed": int(seed),
                "episodes": len(run),
                "collisions": float(run["collision"].sum()),
                "formation_error": float(last["formation_error"].mean()),
                "goals": float(last["goals"].mean()),
            }
        )
    return pd.DataFrame(rows)


def zero_collision_rows(seeds: pd.DataFrame) -> pd.DataFrame:
    """'Filtered training never collides': holds when every one of >= 3 seeds has 0 collisions, does not
    hold when any seed collides, else (fewer seeds) not resolved."""
    rows = []
    for task, at in seeds.groupby("task", sort=False):
        for method in FILTERED:
            vals = at.loc[at["method"] == method, "collisions"]
            if vals.empty:
                continue
            verdict = VERDICTS[1] if (vals > 0).any() else VERDICTS[0 if len(vals) >= MIN_SEEDS else 2]
            rows.append(
                {
                    "claim": "filtered training never collides",
                    "task": task,
                    "ours": method,
                    "theirs": "—",
                    "metric": "collisions",
                    "better": "lower",
                    "margin": 0.0,
                    "seeds_ours": len(vals),
                    "seeds_theirs": 0,
                    "mean_ours": float(vals.mean()),
                    "mean_theirs": float("nan"),
                    "diff": float(vals.max()),  # the worst seed's count
                    "lo": float(vals.min()),
                    "hi": float(vals.max()),
                    "verdict": verdict,
                }
            )
    return pd.DataFrame(rows)


def claim_table(episodes: pd.DataFrame) -> pd.DataFrame:
    seeds = per_seed(episodes)
    return pd.concat([zero_collision_rows(seeds), judge(seeds, CLAIMS)], ignore_index=True)


def build(episodes: pd.DataFrame, budget: str) -> tuple[pd.DataFrame, str]:
    """The claim table and its section from the evidence runs' episode logs (ch4 aggregate)."""
    table = claim_table(episodes)
    intro = (
        "Sec. 4.6.1: training collisions per run, and formation error / goals per episode over the last"
        f" {LAST_FRAC:.0%} of each run's episodes. For 'never collides' the interval column shows the"
        " seeds' [min, max] count."
    )
    return table, markdown(table, "Chapter 4 evidence", intro, budget)


def main(argv: list[str] | None = None) -> None:
    evidence_cli(build, __doc__, argv)


if __name__ == "__main__":
    main()

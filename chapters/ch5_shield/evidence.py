r"""Entry point: chapter 5's evidence claims (Fig. 5.3) over seeds, each with a 95 % bootstrap interval.

Claims, per arena, from each run's accumulated goals and collisions at its last logged step:
- ours (dynamic shield + supervisor) collides less than SAC, SAC_LAG and SAC_PID;
- at comparable goals: ours' goals no more than 10 % below each of theirs;
- the static MPC_TUNED trade-off: it collides less than ours and reaches fewer goals.

    python -m chapters.ch5_shield.evidence --data results/evidence/ch5/evidence.csv --budget evidence \
        --csv results/evidence/ch5/evidence_claims.csv --md results/evidence/ch5/evidence_claims.md
"""

from __future__ import annotations

import pandas as pd

from chapters.common.claim_table import PairClaim, evidence_cli, judge, markdown

BASELINES = ("sac", "sac_lag", "sac_pid")
CLAIMS = [
    *(
        PairClaim("ours collides less than the RL baselines", "ours", b, "collisions", "lower")
        for b in BASELINES
    ),
    *(
        PairClaim("ours reaches comparable goals", "ours", b, "goals", "higher", margin=0.1)
        for b in BASELINES
    ),
    PairClaim("MPC_TUNED collides less than ours", "mpc_tuned", "ours", "collisions", "lower"),
    PairClaim("MPC_TUNED reaches fewer goals than ours", "mpc_tuned", "ours", "goals", "lower"),
]


def per_seed(df: pd.DataFrame) -> pd.DataFrame:
    """One row per (arena, method, seed): accumulated goals and collisions at the run's last logged step
    (`judge` orders the rows)."""
    last = df.sort_values("step", kind="stable").groupby(["method", "env", "seed"]).tail(1)
    return last.rename(columns={"env": "task"})[["task", "method", "seed", "step", "goals", "collisions"]]


def build(logs: pd.DataFrame, budget: str) -> tuple[pd.DataFrame, str]:
    """The claim table and its section from the evidence runs' training logs (ch5 aggregate)."""
    table = judge(per_seed(logs), CLAIMS)
    intro = (
        "Fig. 5.3: accumulated goals and collisions over each training run (the thesis gives curves only,"
        " no numbers to put beside ours); ours - theirs is a difference of seed means in counts."
    )
    return table, markdown(table, "Chapter 5 evidence", intro, budget, fmt="{:.1f}")


def main(argv: list[str] | None = None) -> None:
    evidence_cli(build, __doc__, argv)


if __name__ == "__main__":
    main()

r"""Entry point: chapter 3's evidence claims (Table 3.3) over seeds, each with a 95 % bootstrap interval.

Claims, per world (static, dynamic), from each run's 70-goal evaluation (`eval.json`):
- MPC_SAC has a higher success rate than SAC (the thesis's rates, from `reference/`, stand beside ours);
- GPS, the supervised reference, has a higher success rate than SAC (it regresses onto the MPC at every
  step, so it needs little data);
- MPC_SAC's success rate is no more than 10 % below GPS's (the thesis has MPC_SAC above GPS).

    python -m chapters.ch3_mpc_guidance.evidence --data results/evidence/ch3/evidence.csv --budget evidence \
        --csv results/evidence/ch3/evidence_claims.csv --md results/evidence/ch3/evidence_claims.md
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from chapters.common.claim_table import PairClaim, evidence_cli, judge, markdown
from chapters.common.config import load_yaml

REFERENCE = Path(__file__).parent / "reference" / "thesis_values.yaml"

CLAIMS = [
    PairClaim("MPC_SAC beats SAC on success rate", "mpc_sac", "sac", "success_rate", "higher"),
    PairClaim("GPS (supervised) beats SAC on success rate", "gps", "sac", "success_rate", "higher"),
    PairClaim("MPC_SAC reaches GPS's success rate", "mpc_sac", "gps", "success_rate", "higher", margin=0.1),
]


def per_seed(evals: pd.DataFrame) -> pd.DataFrame:
    """One row per (world, method, seed) of the default variants, with the task column the claims use."""
    rows = evals[evals["variant"] == "default"] if "variant" in evals else evals
    return rows.rename(columns={"world": "task"})


def with_thesis(table: pd.DataFrame, reference: Path = REFERENCE) -> pd.DataFrame:
    """Add the thesis's success rates of both sides (percent, Table 3.3) as a `thesis` column."""
    if table.empty:
        return table
    ref = load_yaml(reference)["table3_3"]

    def cell(r: pd.Series) -> str:
        world = ref.get(r["task"], {})
        rates = [world.get(m, {}).get("success", "—") for m in (r["ours"], r["theirs"])]
        return f"{rates[0]} % / {rates[1]} %"

    return table.assign(thesis=table.apply(cell, axis=1))


def build(evals: pd.DataFrame, budget: str) -> tuple[pd.DataFrame, str]:
    """The claim table and its section from the evidence runs' evaluations (ch3 aggregate --kind eval)."""
    table = with_thesis(judge(per_seed(evals), CLAIMS))
    intro = (
        "Table 3.3: success rates on the fixed 70-goal sequence of each world, one evaluation per trained"
        " run; ours - theirs is a difference of seed means in rate units (0.1 = 10 points)."
    )
    return table, markdown(table, "Chapter 3 evidence", intro, budget)


def main(argv: list[str] | None = None) -> None:
    evidence_cli(build, __doc__, argv)


if __name__ == "__main__":
    main()

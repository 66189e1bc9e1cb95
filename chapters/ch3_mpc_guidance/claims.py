r"""Entry point: chapter 3's section of `reports/reproduction.md` — Table 3.3 ours beside the thesis's, the
final training reward of Fig. 3.5, and a verdict per claim, all read from the workflow's artefacts.

    python -m chapters.ch3_mpc_guidance.claims --results results/quick/ch3 --tables tables --budget quick \
        --out results/quick/ch3/reproduction.md
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import yaml

from chapters.ch3_mpc_guidance.table3_3 import REFERENCE
from chapters.common.reproduction import Claim, section_cli, verdict_of

#: (scenario, guided method, unguided method) pairs the thesis compares on success rate (Table 3.3)
PAIRS = (("static", "mpc_sac", "sac"), ("static", "mpc_td3", "td3"), ("dynamic", "mpc_sac", "sac"))


def table_lines(table: pd.DataFrame, ref: dict) -> list[str]:
    """Success / collision / timeout per row, `ours / thesis` in percent."""
    out = ["| scenario | method | success | collision | timeout |", "|---|---|---|---|---|"]
    for _, row in table.iterrows():
        thesis = ref.get(row["world"], {}).get(row["method"], {})
        cells = [
            f"{100 * row[f'{r}_rate']:.1f} / {thesis.get(r, '—')}"
            for r in ("success", "collision", "timeout")
        ]
        out.append(f"| {row['world']} | {row['method']} | " + " | ".join(cells) + " |")
    return out


def success_claims(table: pd.DataFrame) -> list[Claim]:
    rate = {(r["world"], r["method"]): r["success_rate"] for _, r in table.iterrows()}
    claims = []
    for world, guided, plain in PAIRS:
        text = f"{guided} beats {plain} on success rate ({world})"
        if (world, guided) not in rate or (world, plain) not in rate:
            claims.append(Claim("table3_3", text, "not built", "rows missing"))
            continue
        ours_g, ours_p = rate[(world, guided)], rate[(world, plain)]
        claims.append(
            Claim(
                "table3_3",
                text,
                verdict_of(int(ours_g > ours_p), 1),
                f"ours {100 * ours_g:.1f}% vs {100 * ours_p:.1f}%",
            )
        )
    return claims


def reward_claim(df: pd.DataFrame, panel: str) -> Claim:
    """Fig. 3.5a/b: MPC_SAC's final reward per (RL-driven) episode above SAC's."""
    metric = "rl_episode_return" if "rl_episode_return" in df else "episode_return"
    final = df.sort_values("step").groupby(["method", "seed"]).tail(1).groupby("method")[metric].mean()
    text = "MPC_SAC earns more reward per episode than SAC by the end of training"
    if "mpc_sac" not in final or "sac" not in final or np.isnan(final["mpc_sac"]) or np.isnan(final["sac"]):
        return Claim(panel, text, "undetermined", "no finished RL-driven episodes logged for both")
    return Claim(
        panel,
        text,
        verdict_of(int(final["mpc_sac"] > final["sac"]), 1),
        f"final {metric}: MPC_SAC {final['mpc_sac']:.1f}, SAC {final['sac']:.1f}",
    )


def build_section(results: Path, tables: Path, budget: str) -> str:
    ref = yaml.safe_load(REFERENCE.read_text())["table3_3"]
    lines = [f"## Chapter 3: MPC as an experience source (budget `{budget}`)", ""]
    claims: list[Claim] = []
    for panel in ("fig3_5a", "fig3_5b"):
        path = results / f"{panel}.csv"
        if path.is_file():
            claims.append(reward_claim(pd.read_csv(path), panel))
        else:
            claims.append(
                Claim(panel, "MPC_SAC earns more reward per episode than SAC", "not built", str(path))
            )
    path = tables / "table3_3.csv"
    if path.is_file():
        table = pd.read_csv(path)
        lines += ["### `tables/table3_3.md` (rates in %, ours / thesis)", "", *table_lines(table, ref), ""]
        claims += success_claims(table)
    lines += ["### Claims", "", *(c.line() for c in claims), ""]
    if budget != "paper":
        lines += [
            f"At budget `{budget}` the agents train for a small fraction of the thesis's 7,000 episodes.",
            "",
        ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    section_cli(build_section, __doc__, argv)


if __name__ == "__main__":
    main()

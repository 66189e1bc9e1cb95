r"""Entry point: chapter 4's section of `reports/reproduction.md` — the tables (ours beside the thesis, as
their Markdown files show them) and a verdict per claim of Sec. 4.6, read from the artefacts.

    python -m chapters.ch4_formation.claims --results results/quick/ch4 --tables tables --budget quick \
        --out results/quick/ch4/reproduction.md
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from chapters.common.reproduction import Claim, section_cli, verdict_of

BASELINES = ("masac", "maddpg", "dmpc")


def _rates(tables: Path, name: str) -> pd.DataFrame | None:
    path = tables / f"{name}.csv"
    return pd.read_csv(path) if path.is_file() else None


def goal_claims(df: pd.DataFrame, table: str) -> list[Claim]:
    """Tables 4.1 / 4.2: ours beats the baselines, has zero collisions; the filter's effect on the others."""
    r = df.set_index("method")
    claims = []
    if "ours" in r.index:
        others = [m for m in BASELINES if m in r.index]
        hits = sum(r.loc["ours", "success"] > r.loc[m, "success"] for m in others)
        tied = r.loc[["ours", *others], "success"].nunique() == 1
        claims.append(
            Claim(
                table,
                "ours reaches more goals than MASAC, MADDPG and DMPC",
                "undetermined" if tied else verdict_of(hits, len(others)),
                ", ".join(f"{m} {r.loc[m, 'success']:.1f}%" for m in ["ours", *others]),
            )
        )
        col = r.loc["ours", "collision"]
        claims.append(
            Claim(
                table, "ours has zero collisions", verdict_of(int(col == 0), 1), f"ours collisions {col:.1f}%"
            )
        )
    if {"ours", "ours_nompc"} <= set(r.index):
        a, b = r.loc["ours_nompc", "collision"], r.loc["ours", "collision"]
        claims.append(
            Claim(
                table,
                "switching the filter off after training brings (some) collisions back",
                verdict_of(int(a > b), 1),
                f"collisions without / with the filter {a:.1f}% / {b:.1f}%",
            )
        )
    for base in ("masac", "maddpg"):
        if {base, f"{base}_mpc"} <= set(r.index):
            c, c0 = r.loc[f"{base}_mpc", "collision"], r.loc[base, "collision"]
            claims.append(
                Claim(
                    table,
                    f"the MPC filter removes {base.upper()}'s collisions",
                    "undetermined" if c0 == 0 and c == 0 else verdict_of(int(c == 0), 1),
                    f"{base}_mpc collisions {c:.1f}% (without the filter {r.loc[base, 'collision']:.1f}%)",
                )
            )
    return claims


def obstacle_claims(df: pd.DataFrame) -> list[Claim]:
    """Table 4.3: no collisions in any obstacle setting; timeouts grow with the number of static obstacles."""
    zero = int((df["collision"] == 0).sum())
    static = df[df["scenario"].str.startswith("static_")].copy()
    static["n"] = static["scenario"].str.removeprefix("static_").astype(int)
    static = static.sort_values("n")
    rising = bool(len(static) > 1 and static["timeout"].iloc[-1] > static["timeout"].iloc[0])
    return [
        Claim(
            "table4_3",
            "the robots avoid collisions with 4-8 static and 3-4 dynamic obstacles",
            verdict_of(zero, len(df)),
            f"zero collisions in {zero} of {len(df)} settings",
        ),
        Claim(
            "table4_3",
            "timeouts increase with obstacle density",
            "holds" if rising else ("undetermined" if len(static) < 2 else "does not hold"),
            ", ".join(f"{int(n)}: {t:.1f}%" for n, t in zip(static["n"], static["timeout"], strict=True)),
        ),
    ]


def path_claims(df: pd.DataFrame) -> list[Claim]:
    """Table 4.4: ours reaches the most targets of the learning methods, with zero collisions."""
    r = df.set_index("method")
    if "ours" not in r.index:
        return []
    learners = [m for m in ("masac", "maddpg", "masac_mpc", "maddpg_mpc") if m in r.index]
    hits = sum(r.loc["ours", "goals"] >= r.loc[m, "goals"] for m in learners)
    return [
        Claim(
            "table4_4",
            "ours completes the most S-path targets among the learning methods",
            verdict_of(hits, len(learners)),
            ", ".join(f"{m} {r.loc[m, 'goals']:.1f}%" for m in ["ours", *learners]),
        ),
        Claim(
            "table4_4",
            "ours makes zero collisions on the S-paths",
            verdict_of(int(r.loc["ours", "collisions"] == 0), 1),
            f"{r.loc['ours', 'collisions']:.2f} collisions per path",
        ),
    ]


def team_claims(df: pd.DataFrame) -> list[Claim]:
    """Table 4.8: the 3-robot policy keeps zero collisions with up to 8 robots."""
    zero = int((df["collision"] == 0).sum())
    return [
        Claim(
            "table4_8",
            "zero collisions for every team size",
            verdict_of(zero, len(df)),
            ", ".join(f"{s}: {c:.1f}%" for s, c in zip(df["scenario"], df["collision"], strict=True)),
        )
    ]


def curve_claims(results: Path) -> list[Claim]:
    """Fig. 4.5: ATT_MPC ends with lower formation error, more goals than ATT; Fig. 4.6: the penalty falls."""
    claims = []
    path = results / "fig4_5.csv"
    if path.is_file():
        df = pd.read_csv(path)
        late = df[df["episode"] > df.groupby(["method", "stage", "seed"])["episode"].transform("max") * 0.75]
        last = late.groupby(["stage", "method"])[["formation_error", "goals"]].mean()
        stages = sorted(df["stage"].unique())
        ok_err = ok_goals = 0
        shown = []
        for s in stages:
            if ("ours" in last.loc[s].index) and ("att" in last.loc[s].index):
                o, a = last.loc[(s, "ours")], last.loc[(s, "att")]
                ok_err += int(o["formation_error"] < a["formation_error"])
                ok_goals += int(o["goals"] > a["goals"])
                shown.append(
                    f"{s}: error {o['formation_error']:.2f} vs {a['formation_error']:.2f} m, goals "
                    f"{o['goals']:.2f} vs {a['goals']:.2f}"
                )
        claims += [
            Claim(
                "fig4_5",
                "ATT_MPC has a lower formation error than ATT late in training",
                verdict_of(ok_err, len(shown)),
                "; ".join(shown) + " (ours vs ATT, last quarter of the episodes)",
            ),
            Claim(
                "fig4_5",
                "ATT_MPC reaches more goals per episode than ATT",
                verdict_of(ok_goals, len(shown)),
                "see above",
            ),
        ]
    path = results / "fig4_6.csv"
    if path.is_file():
        df = pd.read_csv(path)
        hits, shown = 0, []
        for stage, g in df[df["method"] == "ours"].groupby("stage"):
            n = g["episode"].max()
            first = g[g["episode"] <= max(1, n * 0.25)]["mpc_penalty"].mean()
            last = g[g["episode"] > n * 0.75]["mpc_penalty"].mean()
            hits += int(last < first)
            shown.append(f"{stage}: {first:.3f} -> {last:.3f}")
        claims.append(
            Claim(
                "fig4_6",
                "the MPC-deviation penalty decreases over training",
                verdict_of(hits, len(shown)),
                "first vs last quarter of the episodes, " + "; ".join(shown),
            )
        )
    return claims


def build_section(results: Path, tables: Path, budget: str) -> str:
    lines = [f"## Chapter 4: safe multi-robot formation navigation (budget `{budget}`)", ""]
    claims = curve_claims(results)
    for name, build in (
        ("table4_1", goal_claims),
        ("table4_2", goal_claims),
        ("table4_3", obstacle_claims),
        ("table4_4", path_claims),
        ("table4_5", None),
        ("table4_8", team_claims),
    ):
        md = tables / f"{name}.md"
        if md.is_file():
            lines += [f"### `tables/{name}.md`", "", *md.read_text().splitlines()[2:], ""]
        df = _rates(tables, name)
        if df is not None and build is not None:
            claims += build(df, name) if build is goal_claims else build(df)
    lines += ["### Claims", "", *(c.line() for c in claims), ""]
    if budget != "paper":
        lines += [
            f"At budget `{budget}` the policies train far shorter than the thesis's 2 x 4,000 episodes.",
            "",
        ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    section_cli(build_section, __doc__, argv)


if __name__ == "__main__":
    main()

"""The evidence tier: the `evidence` budget and runs in the workflow config, each chapter's claim table
on synthetic per-seed values with a known answer, and the export of a finished build."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from chapters.ch3_mpc_guidance.evidence import per_seed as ch3_per_seed
from chapters.ch3_mpc_guidance.evidence import with_thesis
from chapters.ch4_formation.evidence import claim_table as ch4_claims
from chapters.ch5_shield.evidence import CLAIMS as CH5_CLAIMS
from chapters.ch5_shield.evidence import per_seed as ch5_per_seed
from chapters.ch6_regulator.evidence import claim_table as ch6_claims
from chapters.ch6_regulator.evidence import markdown as ch6_markdown
from chapters.ch6_regulator.evidence import per_seed_finals
from chapters.common.budget import load_workflow_config
from chapters.common.claim_table import PairClaim, judge, markdown
from chapters.common.config import ConfigError
from chapters.common.evidence import assemble, export, manifest_of

REPO = Path(__file__).resolve().parents[1]
HOLDS, FAILS, OPEN = "holds", "does not hold", "not resolved at this budget"


def test_every_chapter_has_an_evidence_budget_with_three_seeds_and_its_runs() -> None:
    wf = load_workflow_config(REPO / "workflow" / "config.yaml")
    for name, chapter in wf.chapters.items():
        assert len(chapter.budgets["evidence"].seeds) >= 3, name
        assert chapter.evidence is not None and chapter.spec("evidence") is chapter.evidence
    with pytest.raises(ConfigError, match=r"unknown figure 'fig9_9'.*evidence"):
        wf.chapters["ch6"].spec("fig9_9")


def test_judge_gives_each_claim_its_verdict() -> None:
    seeds = pd.DataFrame(
        [{"task": "t", "method": m, "seed": s, "x": v} for m, vals in
         {"a": [10, 11, 12], "b": [1, 2, 3], "c": [1, 12, 5]}.items() for s, v in enumerate(vals)]
    )  # fmt: skip
    claims = [
        PairClaim("a above b", "a", "b", "x", "higher"),
        PairClaim("a below b", "a", "b", "x", "lower"),
        PairClaim("a above c", "a", "c", "x", "higher"),
        PairClaim("a above d", "a", "d", "x", "higher"),  # no runs of d: no row
    ]
    table = judge(seeds, claims)
    assert list(table["verdict"]) == [HOLDS, FAILS, OPEN]
    assert table.iloc[0]["diff"] == pytest.approx(9.0)
    text = markdown(table, "T", "intro", "evidence")
    assert "budget `evidence`" in text and "a above b (1 cases): holds: 1" in text


def test_one_seed_is_never_a_verdict() -> None:
    seeds = pd.DataFrame([{"task": "t", "method": "a", "seed": 0, "x": 10.0},
                          {"task": "t", "method": "b", "seed": 0, "x": 0.0}])  # fmt: skip
    table = judge(seeds, [PairClaim("a above b", "a", "b", "x", "higher")])
    assert table.iloc[0]["verdict"] == OPEN and "no interval" in markdown(table, "T", "", "smoke")


def _ch6_log(method: str, seed: int, ret: float, cost: float) -> pd.DataFrame:
    steps = np.arange(500, 10_001, 500)
    return pd.DataFrame({"task": "Ant", "method": method, "seed": seed, "step": steps,
                         "episode_return": np.linspace(0, ret, len(steps)),
                         "cumulative_cost": np.linspace(0, cost, len(steps))})  # fmt: skip


def test_ch6_claim_needs_lower_cost_and_comparable_return() -> None:
    rng = np.random.default_rng(0)
    runs = []
    for s in range(3):
        runs += [
            _ch6_log("sac_reg", s, 1000 + rng.normal(0, 5), 10 + s),  # low cost, high return
            _ch6_log("ppo_pid", s, 960 + rng.normal(0, 5), 500 + 10 * s),  # 4 % less return, 50x cost
            _ch6_log("simmer", s, 2000 + rng.normal(0, 5), 600 + s),  # far more return
        ]
    finals = per_seed_finals(pd.concat(runs))
    assert len(finals) == 9 and finals["steps"].eq(10_000).all()
    table = ch6_claims(finals).set_index("baseline")
    assert table.loc["ppo_pid", "verdict"] == HOLDS
    assert table.loc["simmer", "cost_verdict"] == HOLDS and table.loc["simmer", "return_verdict"] == FAILS
    assert table.loc["simmer", "verdict"] == FAILS
    assert "`sac_reg` vs 2 baselines" in ch6_markdown(table.reset_index(), "evidence")


def test_ch3_claims_read_the_thesis_values_beside_ours() -> None:
    evals = pd.DataFrame(
        [{"method": m, "variant": "default", "world": "static", "seed": s, "budget": "evidence",
          "success_rate": r + 0.01 * s} for m, r in {"sac": 0.1, "mpc_sac": 0.5, "gps": 0.9}.items()
         for s in range(3)]
    )  # fmt: skip
    from chapters.ch3_mpc_guidance.evidence import CLAIMS

    table = with_thesis(judge(ch3_per_seed(evals), CLAIMS))
    assert list(table["verdict"]) == [HOLDS, HOLDS, FAILS]  # MPC_SAC 40 points below GPS: not comparable
    assert table.iloc[0]["thesis"] == "97.2 % / 52.5 %"  # Table 3.3, static (reference/thesis_values.yaml)


def test_ch4_filtered_runs_must_never_collide() -> None:
    rows = []
    for method, coll in {
        "ours": [0, 0, 0],
        "att": [3, 5, 4],
        "masac_mpc": [0, 1, 0],
        "masac": [2, 2, 3],
    }.items():
        for seed, c in enumerate(coll):
            for ep in range(8):
                rows.append({"stage": "stage1", "method": method, "seed": seed, "step": 100 * (ep + 1),
                             "collision": int(ep < c), "formation_error": 1.0, "goals": 0.0})  # fmt: skip
    table = ch4_claims(pd.DataFrame(rows))
    zero = table[table["claim"] == "filtered training never collides"].set_index("ours")["verdict"]
    assert zero.to_dict() == {"ours": HOLDS, "masac_mpc": FAILS}
    more = table[table["claim"] == "unfiltered training collides more"].set_index("ours")["verdict"]
    assert more.to_dict() == {"att": HOLDS, "masac": HOLDS}
    same = table[table["metric"] == "formation_error"]["verdict"]
    assert list(same) == [OPEN]  # identical errors: the interval is [0, 0], which covers 0


def test_ch5_per_seed_takes_the_last_logged_counts() -> None:
    df = pd.DataFrame({"env": "a", "method": "ours", "seed": 0, "step": [500, 1000],
                       "goals": [1, 4], "collisions": [2, 3]})  # fmt: skip
    seeds = ch5_per_seed(df)
    assert seeds[["task", "goals", "collisions"]].values.tolist() == [["a", 4, 3]]
    assert {c.theirs for c in CH5_CLAIMS} == {"sac", "sac_lag", "sac_pid", "ours"}


def test_ch5_claims_do_not_depend_on_the_order_of_the_logs() -> None:
    """Runs ending at the same step once came out in the sort's (unstable) order, which moved the
    seeds inside each bootstrap and the arenas in the table: the table must be a function of the runs."""
    rows = [
        {"env": env, "method": m, "seed": k, "step": step, "goals": g + k + step // 500, "collisions": c + k}
        for env in ("a", "b")
        for m, g, c in (
            ("ours", 5, 1),
            ("sac", 9, 6),
            ("sac_lag", 8, 7),
            ("sac_pid", 2, 9),
            ("mpc_tuned", 4, 0),
        )
        for k in range(3)
        for step in (500, 1000)
    ]
    df = pd.DataFrame(rows)
    first = judge(ch5_per_seed(df), CH5_CLAIMS)
    for state in range(3):
        shuffled = judge(ch5_per_seed(df.sample(frac=1.0, random_state=state)), CH5_CLAIMS)
        pd.testing.assert_frame_equal(first, shuffled)
    assert list(dict.fromkeys(first["task"])) == ["a", "b"]


def test_ch3_claims_do_not_depend_on_the_order_of_the_evaluations() -> None:
    """The workflow lists runs in config order, a rebuild from `evidence/` in path order: same table."""
    from chapters.ch3_mpc_guidance.evidence import CLAIMS

    evals = pd.DataFrame(
        [{"method": m, "variant": "default", "world": w, "seed": k, "success_rate": r + 0.07 * k * (k - 1)}
         for w in ("static", "dynamic") for m, r in {"sac": 0.1, "mpc_sac": 0.3, "gps": 0.5}.items()
         for k in range(3)]
    )  # fmt: skip
    first = judge(ch3_per_seed(evals), CLAIMS)
    for state in range(3):
        shuffled = judge(ch3_per_seed(evals.sample(frac=1.0, random_state=state)), CLAIMS)
        pd.testing.assert_frame_equal(first, shuffled)


def _fake_run(root: Path, rel: str, commit: str, dirty: bool = False, created: str | None = None) -> Path:
    run = root / "runs" / rel
    run.mkdir(parents=True)
    (run / "train.csv").write_text("step,x\n1,2\n")
    (run / "model.zip").write_bytes(b"model")
    (run / "ckpt").mkdir()
    (run / "ckpt" / "state.json").write_text("{}")
    prov = {"git": {"commit": commit, "dirty": dirty}, "created_utc": created}
    (run / "provenance.json").write_text(json.dumps(prov))
    return run


def test_export_ships_compact_outputs_and_flags_runs_of_other_commits(tmp_path: Path) -> None:
    build = tmp_path / "results" / "evidence" / "ch9"
    _fake_run(build, "t/a/seed0", "abc")
    _fake_run(build, "t/a/seed1", "abc")
    _fake_run(build, "t/b/seed0", "old")
    _fake_run(build, "t/b/seed1", "abc", dirty=True)
    (build / "evidence_claims.md").write_text("### claims\n")
    (build / "evidence.csv").write_text("a\n")
    (build / "fig9_1.csv").write_text("not evidence\n")
    manifests = export(tmp_path / "results" / "evidence", tmp_path / "evidence", None)
    dest = tmp_path / "evidence" / "ch9"
    assert manifests["ch9"]["commit"] == "abc"
    assert manifests["ch9"]["flagged"] == ["runs/t/b/seed0", "runs/t/b/seed1"]
    assert (dest / "runs" / "t" / "a" / "seed0" / "train.csv").is_file()
    assert not list(dest.rglob("model.zip")) and not list(dest.rglob("state.json"))
    assert (dest / "evidence_claims.md").is_file() and not (dest / "fig9_1.csv").exists()
    assert json.loads((dest / "manifest.json").read_text())["commit"] == "abc"
    (tmp_path / "empty").mkdir()
    with pytest.raises(FileNotFoundError, match="no chapter with runs"):
        export(tmp_path / "empty", tmp_path / "out", None)


def test_a_part_merges_beside_the_shipped_runs_and_the_newest_commit_is_stated(tmp_path: Path) -> None:
    part1, part2 = tmp_path / "b1" / "ch9", tmp_path / "b2" / "ch9"
    _fake_run(part1, "t/a/seed0", "old", created="2026-12-23T10:00:00+00:00")
    _fake_run(part1, "t/a/seed1", "old", created="2026-12-23T11:00:00+00:00")
    (part1 / "evidence_claims.md").write_text("### claims of part 1\n")
    _fake_run(part2, "t/b/seed0", "new", created="2026-12-24T10:00:00+00:00")
    (part2 / "evidence_claims.md").write_text("### claims of part 2 only\n")
    export(tmp_path / "b1", tmp_path / "evidence", ["ch9"])
    dest = tmp_path / "evidence" / "ch9"
    assert (dest / "evidence_claims.md").is_file()
    manifest = export(tmp_path / "b2", tmp_path / "evidence", ["ch9"], merge=True)["ch9"]
    assert sorted(manifest["runs"]) == ["runs/t/a/seed0", "runs/t/a/seed1", "runs/t/b/seed0"]
    assert manifest["commit"] == "new"  # the newest run's, though most runs are older
    assert manifest["flagged"] == ["runs/t/a/seed0", "runs/t/a/seed1"]
    assert manifest["changed_since"] == {"old": None}  # not commits git knows: it cannot tell
    assert not (dest / "evidence_claims.md").exists()  # stale after a merge: rebuilt from the merged runs
    manifest = export(tmp_path / "b2", tmp_path / "evidence", ["ch9"])["ch9"]  # a full build replaces
    assert list(manifest["runs"]) == ["runs/t/b/seed0"] and not (dest / "runs" / "t" / "a").exists()


def test_changed_files_lists_source_changes_between_commits() -> None:
    from chapters.common.evidence import REPO, changed_files

    assert changed_files("HEAD", "HEAD", REPO) == []
    assert changed_files("no-such-commit", "HEAD", REPO) is None


def test_manifest_without_commits_flags_every_run() -> None:
    assert manifest_of({"r": {"commit": None, "dirty": None}}) == {
        "commit": None, "runs": {"r": {"commit": None, "dirty": None}}, "flagged": ["r"]}  # fmt: skip


def test_assemble_orders_the_chapters(tmp_path: Path) -> None:
    for ch in ("ch6", "ch3"):
        (tmp_path / ch).mkdir()
        (tmp_path / ch / "evidence_claims.md").write_text(f"claims of {ch}\n")
    text = assemble(
        [tmp_path / "ch6" / "evidence_claims.md", tmp_path / "ch3" / "evidence_claims.md"], "smoke"
    )
    assert text.index("## ch3") < text.index("## ch6") and "Budget `smoke`" in text


def test_reproduction_report_shows_shipped_evidence_and_flags_other_commits(tmp_path: Path) -> None:
    from chapters.common.reproduction import shipped_evidence

    assert "None shipped yet" in "\n".join(shipped_evidence(tmp_path / "missing"))
    (tmp_path / "ch6").mkdir()
    (tmp_path / "ch6" / "evidence_claims.md").write_text("### Chapter 6 evidence\n| a | b |\n")
    manifest = {"commit": "abc123", "runs": {}, "flagged": ["runs/Ant/simmer/seed2"]}
    (tmp_path / "ch6" / "manifest.json").write_text(json.dumps(manifest))
    text = "\n".join(shipped_evidence(tmp_path))
    assert "commit `abc123`" in text and "`runs/Ant/simmer/seed2`" in text
    assert "### Chapter 6 evidence" in text


def test_a_typo_in_the_evidence_runs_fails_naming_the_key() -> None:
    wf = load_workflow_config(REPO / "workflow" / "config.yaml")
    ch6 = wf.chapters["ch6"].model_copy(deep=True)
    ch6.figures = {}
    ch6.evidence.methods.append("sac_regg")
    with pytest.raises(ConfigError, match=r"unknown method in ch6\.evidence\.methods 'sac_regg'"):
        ch6.check_names("ch6", ch6.evidence.methods[:-1], ch6.evidence.tasks)


def _run_dirs(runs: list[str]) -> list[str]:
    return runs


def _eval_files(runs: list[str]) -> list[str]:
    """Chapter 3 aggregates each run's goal evaluation (its workflow rule: `--kind eval` on eval.json)."""
    return ["--kind", "eval", *(f"{r}/eval.json" for r in runs)]


#: per shipped chapter: its aggregate and evidence entry points, and the aggregate's inputs from run dirs
SHIPPED_CHAPTERS = {
    "ch6": ("chapters.ch6_regulator.aggregate", "chapters.ch6_regulator.evidence", _run_dirs),
    "ch5": ("chapters.ch5_shield.aggregate", "chapters.ch5_shield.evidence", _run_dirs),
    "ch3": ("chapters.ch3_mpc_guidance.aggregate", "chapters.ch3_mpc_guidance.evidence", _eval_files),
    "ch4": ("chapters.ch4_formation.aggregate", "chapters.ch4_formation.evidence", _run_dirs),
}


@pytest.mark.parametrize("chapter", sorted(SHIPPED_CHAPTERS))
def test_the_shipped_claim_table_is_rebuilt_from_the_shipped_runs(chapter: str, tmp_path: Path) -> None:
    """What `evidence/<chapter>/` claims follows from the runs shipped beside it (nothing hand-edited)."""
    import importlib

    shipped = REPO / "evidence" / chapter
    if not (shipped / "evidence_claims.csv").is_file():
        pytest.skip(f"no evidence shipped for {chapter} yet")
    agg_module, evidence_module, agg_inputs = SHIPPED_CHAPTERS[chapter]
    aggregate, evidence = importlib.import_module(agg_module), importlib.import_module(evidence_module)
    runs = sorted(str(p.parent) for p in shipped.glob("runs/**/provenance.json"))
    manifest = json.loads((shipped / "manifest.json").read_text())
    assert sorted(manifest["runs"]) == sorted(str(Path(r).relative_to(shipped)) for r in runs)
    aggregate.main(["--out", str(tmp_path / "evidence.csv"), *agg_inputs(runs)])
    evidence.main(["--data", str(tmp_path / "evidence.csv"), "--budget", "evidence",
                   "--csv", str(tmp_path / "claims.csv"), "--md", str(tmp_path / "claims.md")])  # fmt: skip
    pd.testing.assert_frame_equal(
        pd.read_csv(tmp_path / "claims.csv"), pd.read_csv(shipped / "evidence_claims.csv")
    )
    assert (tmp_path / "claims.md").read_text() == (shipped / "evidence_claims.md").read_text()

"""The chapter-4 learnability check tells a run that learns from one that does not."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from chapters.ch4_formation.learnability import by_budget, load_episodes, main, verdict, windows


def _run(path, improving: bool, seed: int, n: int = 120):
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 1, n)
    p_bad = 0.9 - 0.7 * t if improving else np.full(n, 0.8)
    err = (4.0 - 2.5 * t if improving else np.full(n, 4.0)) + rng.normal(0, 0.3, n)
    bad = rng.random(n) < p_bad
    stuck = bad & (rng.random(n) < 0.7)
    df = pd.DataFrame({
        "step": np.cumsum(rng.integers(50, 300, n)), "episode": np.arange(n), "return": -err,
        "goals": (~bad).astype(int), "collision": (bad & ~stuck).astype(int), "stuck": stuck.astype(int),
        "formation_error": err,
    })  # fmt: skip
    df.to_csv(path, index=False)
    return path


def test_an_improving_run_learns_and_a_flat_one_does_not(tmp_path, capsys) -> None:
    good = [_run(tmp_path / f"g{s}.csv", True, s) for s in range(3)]
    flat = [_run(tmp_path / f"f{s}.csv", False, s) for s in range(3)]
    res = verdict(load_episodes(good))
    assert res["verdict"] == "learns" and res["bad_ending"]["ci95"][1] < 0
    assert res["formation_error"]["last"] < res["formation_error"]["first"]
    assert res["runs_learning"] == "3 of 3" and [r["run"] for r in res["per_run"]] == [0, 1, 2]
    mixed = verdict(load_episodes([good[0], flat[1]]))
    assert [r["verdict"] for r in mixed["per_run"]] == ["learns", "not visible"]
    assert mixed["runs_learning"] == "1 of 2"
    assert verdict(load_episodes(flat))["verdict"] == "not visible"
    table = windows(load_episodes(good), 5000)
    assert table["episodes"].sum() == 360 and (table["window_end"] % 5000 == 0).all()
    main([str(p) for p in good] + ["--window", "5000", "--out", str(tmp_path / "l.json")])
    assert '"verdict": "learns"' in capsys.readouterr().out and (tmp_path / "l.json").is_file()


def test_bad_inputs_name_the_problem(tmp_path) -> None:
    (tmp_path / "x.csv").write_text("step,episode_return\n1,2\n")
    with pytest.raises(ValueError, match="missing columns"):
        load_episodes([tmp_path / "x.csv"])
    eps = load_episodes([_run(tmp_path / "g.csv", True, 0)])
    with pytest.raises(ValueError, match="frac"):
        verdict(eps, frac=0.8)
    with pytest.raises(ValueError, match="window"):
        windows(eps, 0)


def test_the_rule_per_budget_uses_only_runs_that_long(tmp_path) -> None:
    runs = [_run(tmp_path / f"g{s}.csv", True, s) for s in range(2)]
    eps = load_episodes(runs)
    shortest = int(eps.groupby("run")["step"].max().min())
    longest = int(eps["step"].max())
    table = by_budget(eps, [longest, shortest, 10])
    assert table["budget"].tolist() == [10, shortest, longest]
    assert table["runs"].tolist() == [2, 2, 1]
    full = table.iloc[-1]
    assert table.iloc[0]["verdict"] == "undetermined"  # no episode ends within 10 steps
    alone = verdict(eps[eps["run"].eq(eps.loc[eps["step"].idxmax(), "run"])])
    assert full["verdict"] == alone["verdict"] == "learns"
    assert full["bad_ending_diff"] == pytest.approx(alone["bad_ending"]["diff"])
    assert by_budget(eps, [longest + 1]).iloc[0]["verdict"] == "undetermined"
    with pytest.raises(SystemExit):
        main([str(runs[0]), "--budgets", "10k"])

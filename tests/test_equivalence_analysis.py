"""The savings-equivalence statistics (bench/equivalence, issue 37): Welch intervals, the exact permutation
p, TOST verdicts, and the whole analysis on synthetic shipped runs, which must say "different" for a pair
known to differ (the negative control) and "equivalent" for two draws of one distribution."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from bench.equivalence.analyse import analyse
from bench.equivalence.run import command, load_plan, run_name
from chapters.common.welch import permutation_p, tost_verdict, welch_interval


def test_welch_interval_is_the_textbook_formula() -> None:
    a, b = np.array([1.0, 2.0, 3.0, 4.0]), np.array([2.0, 4.0, 6.0])
    diff, lo, hi, nu = welch_interval(a, b, 0.95)
    va, vb = np.var(a, ddof=1) / 4, np.var(b, ddof=1) / 3
    assert diff == pytest.approx(2.5 - 4.0)
    assert nu == pytest.approx((va + vb) ** 2 / (va**2 / 3 + vb**2 / 2))
    assert diff - lo == pytest.approx(hi - diff)
    # equal n and spreads: nu = 2 (n - 1) = 4 exactly, t_{0.975, 4} = 2.7764 (tables)
    diff, lo, hi, nu = welch_interval(np.array([1.0, 2.0, 3.0]), np.array([4.0, 5.0, 6.0]), 0.95)
    assert (diff, nu) == (pytest.approx(-3.0), pytest.approx(4.0))
    assert hi - diff == pytest.approx(2.7764 * math.sqrt(2 / 3), rel=1e-4)
    _, _, hi90, _ = welch_interval(np.array([1.0, 2.0, 3.0]), np.array([4.0, 5.0, 6.0]), 0.90)
    assert hi90 - diff == pytest.approx(2.1318 * math.sqrt(2 / 3), rel=1e-4)  # t_{0.95, 4}


def test_exact_permutation_p_reaches_its_floor() -> None:
    assert permutation_p(np.arange(5.0), np.arange(5.0) + 10) == pytest.approx(2 / 252)
    assert permutation_p(np.array([1.0, 2.0]), np.array([1.0, 2.0])) == pytest.approx(1.0)


@pytest.mark.parametrize(
    ("ci90", "ci95", "delta", "verdict"),
    [
        ((-1.0, 1.0), (-1.5, 1.5), 2.0, "equivalent"),
        ((3.0, 5.0), (2.5, 5.5), 2.0, "different"),
        ((-1.0, 3.0), (-1.5, 3.5), 2.0, "inconclusive"),
        ((0.5, 1.5), (0.2, 1.8), 2.0, "equivalent"),  # a small real difference inside the margin
    ],
)
def test_tost_verdicts(ci90, ci95, delta, verdict) -> None:
    assert tost_verdict(*ci90, *ci95, delta) == verdict


def _write_runs(root: Path, plan: dict, shift: float, spread: float) -> None:
    """Fake shipped runs: savings_on's returns and costs shifted by `shift` x the margin's scale."""
    rng = np.random.default_rng(0)
    for method in plan["methods"]:
        for side in plan["sides"]:
            for seed in plan["seeds"]:
                ret = 500 + spread * rng.normal() + (shift * 50 if side == "savings_on" else 0.0)
                cost = 1000 + spread * rng.normal() + (shift * 100 if side == "savings_on" else 0.0)
                steps = np.arange(500, 20_001, 500)
                df = pd.DataFrame(
                    {"step": steps, "episode_return": ret, "cumulative_cost": cost * steps / steps[-1],
                     "critic_loss": 1.0, "ent_coef": 0.1}
                )  # fmt: skip
                path = root / run_name(method, side, seed) / "train.csv"
                path.parent.mkdir(parents=True)
                df.to_csv(path, index=False)


@pytest.mark.parametrize(("shift", "expected"), [(0.0, "equivalent"), (3.0, "different")])
def test_analysis_tells_a_known_difference_from_none(tmp_path: Path, shift: float, expected: str) -> None:
    plan = load_plan()
    _write_runs(tmp_path, plan, shift, spread=5.0)
    result = analyse(plan, tmp_path)
    verdicts = {(r["method"], r["metric"]): r["verdict"] for r in result["verdicts"]}
    assert set(verdicts) == {(m, k) for m in plan["methods"] for k in plan["metrics"]}
    assert set(verdicts.values()) == {expected}, result["verdicts"]
    assert {s["side"] for s in result["statistics"]} == set(plan["sides"])


def test_the_sides_differ_only_in_the_savings_switch() -> None:
    plan = load_plan()
    on, off = (command(plan, "sac_reg", side, 3, Path("/w")) for side in ("savings_on", "savings_off"))
    differing = [(x, y) for x, y in zip(on, off, strict=True) if x != y]
    assert differing == [
        ("/w/sac_reg/savings_on/seed3", "/w/sac_reg/savings_off/seed3"),
        ("sb3.exact_speedups=true", "sb3.exact_speedups=false"),
    ]
    assert len(plan["seeds"]) >= 8  # the minimum a side

"""bench/parity/: merge, summary and verdict on synthetic curves; env-parity comparison on identical dumps.

None of these needs the reference venv (OmniSafe / Safety-Gymnasium).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from bench.parity import curves
from bench.parity.omnisafe_map import omnisafe_cfgs


def _curve(side: str, seed: int, final_return: float, final_cost: float, steps: int = 10) -> list[dict]:
    """A linear ramp to (final_return, final_cost) over `steps` log points of 1000 env steps; NaN first."""
    rows = []
    for i in range(steps):
        frac = i / (steps - 1)
        rows.append(
            {
                "side": side,
                "seed": seed,
                "env_steps": 1000 * (i + 1),
                "episode_return": math.nan if i == 0 else final_return * frac,
                "episode_cost": math.nan if i == 0 else final_cost * frac,
            }
        )
    return rows


def _runs(ours: list[tuple[float, float]], ref: list[tuple[float, float]]) -> list[dict]:
    parts = [_curve("reference", s, r, c) for s, (r, c) in enumerate(ref)]
    parts += [_curve("ours", s, r, c) for s, (r, c) in enumerate(ours)]
    return curves.merge(*parts)


def test_merge_sorts_and_round_trips(tmp_path):
    rows = _runs([(100.0, 10.0)], [(90.0, 5.0), (110.0, 15.0)])
    assert [r["side"] for r in rows[:10]] == ["ours"] * 10
    assert [r["env_steps"] for r in rows[:10]] == sorted(r["env_steps"] for r in rows[:10])
    path = tmp_path / "curves.csv"
    curves.write_curves(path, rows)
    assert path.read_text().splitlines()[0] == ",".join(curves.COLUMNS)
    back = curves.read_curve(path, "ours", 0, "env_steps", "episode_return", "episode_cost")
    assert len(back) == len(rows) and math.isnan(back[0]["episode_return"])
    assert back[-1]["episode_return"] == pytest.approx(rows[-1]["episode_return"])


def test_final_window_averages_the_last_fraction():
    rows = _curve("ours", 0, 90.0, 9.0)
    fw = curves.final_window(rows, frac=0.25)  # steps >= 7500: the last three rows, 70, 80, 90
    assert fw["ours"][0]["episode_return"] == pytest.approx(80.0)
    assert fw["ours"][0]["episode_cost"] == pytest.approx(8.0)


def test_verdict_within_outside_and_undetermined():
    ref = [(90.0, 5.0), (110.0, 15.0), (100.0, 10.0)]
    inside = curves.summarize(_runs([(95.0, 8.0), (105.0, 12.0)], ref))
    assert inside["within"] == {"episode_return": True, "episode_cost": True}
    assert inside["within_reference_spread"] == "yes"
    ref_ret = inside["sides"]["reference"]["episode_return"]
    assert ref_ret["n_seeds"] == 3 and ref_ret["min"] < ref_ret["mean"] < ref_ret["max"]

    cost_out = curves.summarize(_runs([(100.0, 30.0)], ref))
    assert cost_out["within"] == {"episode_return": True, "episode_cost": False}
    assert cost_out["within_reference_spread"] == "no"

    one_ref_seed = curves.summarize(_runs([(100.0, 10.0)], ref[:1]))
    assert one_ref_seed["within"] == {"episode_return": None, "episode_cost": None}
    assert one_ref_seed["within_reference_spread"] == "undetermined"
    assert one_ref_seed["difference"]["episode_return"]["includes_zero"] is None


def test_mean_difference_interval():
    ref = [(90.0, 5.0), (110.0, 15.0), (100.0, 10.0)]
    same = curves.summarize(_runs([(95.0, 10.0), (105.0, 10.0), (100.0, 10.0)], ref))["difference"]
    assert same["episode_return"]["mean"] == pytest.approx(0.0)
    assert same["episode_return"]["includes_zero"] is True
    assert same["episode_return"]["lo"] < 0.0 < same["episode_return"]["hi"]
    higher = curves.summarize(_runs([(195.0, 10.0), (205.0, 10.0), (200.0, 10.0)], ref))
    ret, sides = higher["difference"]["episode_return"], higher["sides"]
    gap = sides["ours"]["episode_return"]["mean"] - sides["reference"]["episode_return"]["mean"]
    assert gap > 50.0 and ret["mean"] == pytest.approx(gap) and ret["includes_zero"] is False
    assert 0.0 < ret["lo"] <= ret["mean"] <= ret["hi"]


def test_side_band_and_plot(tmp_path):
    rows = _runs([(100.0, 10.0), (120.0, 20.0)], [(90.0, 5.0)])
    x, mean, lo, hi = curves.side_band(rows, "ours", "episode_return")
    assert len(x) == 9 and x[0] == 2000  # the NaN first row is dropped
    assert np.all(lo <= mean) and np.all(mean <= hi) and hi[-1] == pytest.approx(120.0)
    curves.plot(rows, tmp_path / "curves.png", "synthetic", cost_limit=25.0)
    assert (tmp_path / "curves.png").stat().st_size > 0


MEASURED = Path(__file__).resolve().parents[1] / "bench" / "parity" / "measured"


@pytest.mark.parametrize("run", ["ppo_pid_102k", "simmer_102k", "sac_lag_30k"])
def test_committed_parity_runs_replot_and_their_summary_matches_their_curves(tmp_path, run):
    """The three pairs the issue names: the shipped curves redraw, and the shipped verdict is what the
    shipped curves give (summary.json was not edited by hand)."""
    rows = curves.read_merged(MEASURED / run / "curves.csv")
    assert {r["side"] for r in rows} == set(curves.SIDES)
    summary = json.loads((MEASURED / run / "summary.json").read_text())
    again = curves.summarize(rows, summary["final_window_frac"])
    assert again["within_reference_spread"] == summary["within_reference_spread"] == "yes"
    for side in curves.SIDES:
        for metric in curves.METRICS:
            shipped = summary["sides"][side][metric]["mean"]
            assert again["sides"][side][metric]["mean"] == pytest.approx(shipped)
    out = curves.replot(MEASURED / run, tmp_path / f"{run}.png")
    assert out.stat().st_size > 0


def test_replot_names_what_is_missing(tmp_path):
    with pytest.raises(FileNotFoundError, match=r"curves\.csv"):
        curves.replot(tmp_path)
    (tmp_path / "curves.csv").write_text("side,seed,step\nours,0,1\n")
    with pytest.raises(ValueError, match="missing columns"):
        curves.read_merged(tmp_path / "curves.csv")


def _dump(rng: np.random.Generator, k: int = 20, obs_dim: int = 17) -> dict[str, np.ndarray]:
    return {
        "obs0": rng.normal(size=(k, obs_dim)),
        "obs1": rng.normal(size=(k, obs_dim)),
        "reward": rng.normal(size=k),
        "cost": (rng.random(k) < 0.5).astype(float),
        "terminated": rng.random(k) < 0.2,
    }


def test_env_comparison_of_identical_dumps_is_exact():
    from bench.parity.env_parity import compare_task, format_table, summarize

    dump = _dump(np.random.default_rng(0))
    rows = compare_task(dump, {k: v.copy() for k, v in dump.items()})
    assert len(rows) == 20
    s = summarize("SafetyHalfCheetahVelocity-v1", rows)
    assert s["cost_mismatches"] == s["terminated_mismatches"] == 0
    assert all(s[f"max_{k}"] == 0.0 for k in ("obs0_max_abs", "obs1_max_rel", "reward_abs", "reward_rel"))
    assert "SafetyHalfCheetahVelocity-v1" in format_table([s])


def test_env_comparison_reports_differences():
    from bench.parity.env_parity import compare_task, summarize

    dump = _dump(np.random.default_rng(1))
    other = {k: v.copy() for k, v in dump.items()}
    other["obs1"][3, 5] += 1e-3
    other["reward"][4] += 0.5
    other["cost"][7] = 1.0 - other["cost"][7]
    s = summarize("t", compare_task(dump, other))
    assert s["max_obs1_max_abs"] == pytest.approx(1e-3)
    assert s["max_obs0_max_abs"] == 0.0
    assert s["max_reward_abs"] == pytest.approx(0.5)
    assert s["cost_mismatches"] == 1
    with pytest.raises(ValueError, match="shapes differ"):
        compare_task(dump, {**other, "obs0": other["obs0"][:, :3]})


def test_omnisafe_mapping_of_ppo_pid_and_sac_lag():
    sb3 = {
        "n_steps": 2048,
        "n_epochs": 40,
        "batch_size": 64,
        "learning_rate": 3e-4,
        "gamma": 0.99,
        "gae_lambda": 0.95,
        "clip_range": 0.2,
        "target_kl": 0.02,
        "max_grad_norm": 40.0,
        "ent_coef": 0.0,
        "cost_limit": 25.0,
        "pid_kwargs": {"kp": 0.1, "d_delay": 10, "lambda_init": 1e-3},
    }
    policy = {"net_arch": [64, 64], "activation": "tanh"}
    cfg, mapping = omnisafe_cfgs("ppo_pid", sb3, policy, steps=4096, seed=3, learning_starts=0, log_dir="x")
    assert cfg["seed"] == 3 and cfg["train_cfgs"]["total_steps"] == 4096
    assert cfg["algo_cfgs"]["steps_per_epoch"] == 2048 and cfg["algo_cfgs"]["update_iters"] == 40
    assert cfg["algo_cfgs"]["lam_c"] == 0.95 and cfg["model_cfgs"]["critic"]["lr"] == 3e-4
    assert cfg["lagrange_cfgs"] == {
        "cost_limit": 25.0,
        "pid_kp": 0.1,
        "pid_d_delay": 10,
        "lagrangian_multiplier_init": 1e-3,
    }
    assert cfg["model_cfgs"]["actor"]["hidden_sizes"] == [64, 64]
    assert mapping["n_steps"] == [2048, ["algo_cfgs.steps_per_epoch"]]
    choices = {"obs_normalize": True, "lr_decay": "linear", "adv_norm": "minibatch", "kl_stop": "sb3"}
    cfg, mapping = omnisafe_cfgs("ppo_pid", {**sb3, **choices}, policy, steps=4096, seed=3,
                                 learning_starts=0, log_dir="x")  # fmt: skip
    assert cfg["algo_cfgs"]["obs_normalize"] is True and cfg["model_cfgs"]["linear_lr_decay"] is True
    assert "standardized_rew_adv" not in cfg["algo_cfgs"] and "no OmniSafe equivalent" in mapping["adv_norm"]
    assert "ours only" in mapping["kl_stop"]

    sac = {
        "learning_rate": 3e-4,
        "ent_coef": 0.2,
        "multiplier": "lag",
        "cost_limit": 25.0,
        "multiplier_kwargs": {"lr": 1e-5, "lambda_init": 1e-3},
        "multiplier_start": 200000,
        "new_key": 1,
    }
    cfg, mapping = omnisafe_cfgs(
        "sac_lag", sac, {"net_arch": [256, 256]}, steps=30000, seed=0, learning_starts=10000, log_dir="x"
    )
    assert cfg["algo_cfgs"]["alpha"] == 0.2 and cfg["algo_cfgs"]["auto_alpha"] is False
    assert cfg["algo_cfgs"]["warmup_epochs"] == 100 and cfg["algo_cfgs"]["start_learning_steps"] == 10000
    assert cfg["lagrange_cfgs"] == {"cost_limit": 25.0, "lambda_lr": 1e-5, "lagrangian_multiplier_init": 1e-3}
    assert "lr" not in cfg["model_cfgs"]["critic"]  # the critic keeps OmniSafe's own learning rate
    assert mapping["batch_size"].startswith("not in our config") and "ours only" in mapping["new_key"]
    with pytest.raises(ValueError, match="unknown method"):
        omnisafe_cfgs("td3", {}, {}, steps=1, seed=0, learning_starts=0, log_dir="x")


def test_budget_file_is_a_valid_workflow_budget(tmp_path):
    from bench.parity.algo_parity import parse_task, write_budget_file
    from chapters.common.budget import load_budget

    path = write_budget_file(tmp_path / "budget.yaml", 4096, [0, 1], 2048, 2000)
    budget = load_budget(path, "ch6", "paper")
    assert (budget.total_timesteps, budget.seeds, budget.log_every) == (4096, [0, 1], 2048)
    assert budget.eval_every % budget.log_every == 0
    assert parse_task("SafetyHalfCheetahVelocity-v1") == ("HalfCheetah", "v1")
    assert parse_task("Ant") == ("Ant", "v1")


def test_update_parity_summary_counts_passes_per_side():
    from bench.parity.update_parity import summarize

    rows = [
        {"side": side, "shuffle": s, "pass": i, "kl": kl * i, "policy_std": 0.98}
        for side, kl in (("ours", 0.001), ("reference", 0.002))
        for s in range(2)
        for i in range(1, 41)
    ]
    out = summarize(rows, target_kl=0.02)
    assert out["ours"]["first_pass_above_target"] == [21, 21]  # 0.001 * 21 > 0.02
    assert out["reference"]["first_pass_above_target"] == [11, 11]
    assert out["ours"]["kl_after_pass"]["40"] == [0.04, 0.04]
    assert out["reference"]["policy_std_after"] == [0.98]


def test_update_parity_weight_map_covers_the_ppo_pid_policy():
    """Every trainable tensor of our PPO-PID policy has an OmniSafe name (a rename would silently skip it)."""
    from bench.parity.update_parity import WEIGHT_MAP
    from chapters.ch6_regulator.config import DEFAULT_CONFIG, load_config, resolve_method
    from chapters.ch6_regulator.methods import ALGOS, build_model, prepare_env
    from chapters.ch6_regulator.tasks import make_task_env
    from chapters.common.budget import Budget

    cfg = load_config(DEFAULT_CONFIG)
    method = resolve_method(cfg, "ppo_pid", "HalfCheetah", None, {}, ALGOS)
    env = prepare_env(method, make_task_env("HalfCheetah", "v1", None, 0.0, cfg.task_settings("HalfCheetah")))
    budget = Budget(
        total_timesteps=4096,
        seeds=[0],
        learning_starts=0,
        log_every=2048,
        eval_every=2048,
        eval_episodes=1,
        checkpoint_every=4096,
    )
    model = build_model(method, env, 0, budget, "cpu")
    trainable = {n for n, p in model.policy.named_parameters() if p.requires_grad}
    assert trainable == set(WEIGHT_MAP)
    assert len(set(WEIGHT_MAP.values())) == len(WEIGHT_MAP)


def test_rollout_parity_epoch_stats(tmp_path):
    from bench.parity.rollout_parity import epoch_stats

    rng = np.random.default_rng(0)
    obs = rng.normal(size=(64, 3)).astype(np.float32)
    obs[0, 0] = 5.0  # one clipped entry of 192
    target = rng.normal(size=64)
    arrays = {
        "obs_0": obs,
        "act_0": np.ones((64, 2)),
        "logp_0": -np.ones(64),
        "reward_0": np.full(64, 0.5),
        "value_r_0": target.copy(),
        "adv_r_0": np.zeros(64),
        "target_value_r_0": target,
    }
    np.savez(tmp_path / "r.npz", stop_iter=np.array([17.0]), **arrays)
    (row,) = epoch_stats(tmp_path / "r.npz", "ours", 3)
    assert row["side"] == "ours" and row["seed"] == 3 and row["epoch"] == 1 and row["stop_iter"] == 17
    assert row["obs_clipped"] == pytest.approx(1 / 192)
    assert row["explained_var"] == pytest.approx(1.0) and row["reward_mean"] == pytest.approx(0.5)
    assert row["act_abs_mean"] == pytest.approx(1.0) and row["logp_mean"] == pytest.approx(-1.0)

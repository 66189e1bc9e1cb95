"""Chapter 4 around the agents: the filtered env's MPC-deviation penalty, the test suites' sizes and
determinism, and a training run that is interrupted and resumes from its checkpoint."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from chapters.ch4_formation import train as ch4_train
from chapters.ch4_formation.config import Ch4Config, load_config
from chapters.ch4_formation.evaluation import SUITES, run_trial, trials
from chapters.ch4_formation.filtered import FilteredFormation
from chapters.ch4_formation.methods import make_agent, make_env
from chapters.common.budget import Budget
from chapters.common.config import ConfigError, parse
from chapters.common.run_dir import RunDir
from envs_src.formation import FormationEnv


class FixedFilter:
    """Stands in for the NMPC filter: always answers (0.2, 0.1) per robot."""

    def __init__(self) -> None:
        self.resets = 0

    def reset(self) -> None:
        self.resets += 1

    def __call__(self, states, rl, points, neighbours):
        n = len(states)
        return np.tile([0.2, 0.1], (n, 1)), {"failures": 1, "solve_time_ms": np.ones(n)}


@pytest.fixture(scope="module")
def cfg() -> Ch4Config:
    data = load_config().for_budget("smoke").model_dump()
    data["agents"] = {
        "masac": {"batch_size": 16, "hidden": 32, "scan_hidden": 0},
        "maddpg": {"batch_size": 16},
    }
    data["filter"] = {**data["filter"], "jit": False}
    return parse(Ch4Config, data, "test config")


def test_deviation_penalty_is_added_to_dense_steps_and_replaced_on_sparse_ones() -> None:
    base = FormationEnv(scenario="empty", max_steps=50)
    env = FilteredFormation(base, FixedFilter(), deviation_weight=5.0)
    env.reset(seed=3)
    assert env.safety_filter.resets == 1
    rl = np.tile([0.7, -0.3], (3, 1))
    obs, reward, _, _, info = env.step(rl)
    expected = 5.0 * (abs(0.7 - 0.2) + abs(-0.3 - 0.1))
    assert np.allclose(info["mpc_penalty"], expected)
    assert np.allclose(info["executed_action"], [[0.2, 0.1]] * 3) and info["filter_failures"] == 1
    raw = FormationEnv(scenario="empty", max_steps=50)
    raw.reset(seed=3)
    _, _, _, _, raw_info = raw.step(np.tile([0.2, 0.1], (3, 1)).astype(np.float32))  # what the robots did
    assert np.allclose(info["agent_rewards"], raw_info["agent_rewards"] - expected)
    assert reward == pytest.approx(float(np.mean(info["agent_rewards"])))
    # the executed action, not the RL action, is the previous action in the observation (Sec. 4.6.1)
    assert np.allclose(obs[:, 8], 0.2 / base.config.v_max, atol=1e-6)


def test_deviation_penalty_is_per_robot_on_a_per_robot_terminal() -> None:
    """Robot 0 collides: it gets the sparse -7000 alone, the others keep dense reward minus their penalty."""
    base = FormationEnv(scenario="empty", max_steps=50)
    env = FilteredFormation(base, FixedFilter(), deviation_weight=5.0)
    opts = {"states": [[4.65 - 0.155, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, -2.0, 0.0]], "goal": (-3.0, 3.0)}
    env.reset(seed=0, options=opts)
    _, _, term, _, info = env.step(np.tile([0.7, -0.3], (3, 1)))  # executed: (0.2, 0.1) -> 0.01 m to the wall
    raw = FormationEnv(scenario="empty", max_steps=50)
    raw.reset(seed=0, options=opts)
    _, _, _, _, raw_info = raw.step(np.tile([0.2, 0.1], (3, 1)).astype(np.float32))
    assert term and info["collision"]
    np.testing.assert_array_equal(info["agent_dones"], [1.0, 0.0, 0.0])
    expected = 5.0 * (abs(0.7 - 0.2) + abs(-0.3 - 0.1))
    assert info["agent_rewards"][0] == -7000.0
    np.testing.assert_allclose(info["agent_rewards"][1:], raw_info["agent_rewards"][1:] - expected)


def test_no_filter_means_no_penalty_and_the_rl_action_is_executed() -> None:
    env = FilteredFormation(FormationEnv(scenario="empty", max_steps=50), None)
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.tile([0.5, 0.2], (3, 1)))
    assert np.all(info["mpc_penalty"] == 0) and np.allclose(info["executed_action"], [[0.5, 0.2]] * 3)


@pytest.mark.parametrize("suite", SUITES)
def test_suite_sizes_match_the_config_and_the_paper_protocol(suite: str) -> None:
    paper = load_config()  # no budget override: the thesis's trial counts
    assert len(list(trials(suite, paper))) == paper.evaluation.n_trials(suite)
    expected = {"goal_empty": 1000, "goal_cylinders": 1000, "spath": 120, "configs": 10, "teams": 600}
    if suite in expected:
        assert paper.evaluation.n_trials(suite) == expected[suite]


def test_a_trial_is_the_same_for_every_method_and_repeatable(cfg: Ch4Config) -> None:
    trial = next(iter(trials("goal_cylinders", cfg)))

    def still(obs, env):
        return np.zeros((len(obs), 2))

    rows = [run_trial(trial, still, cfg, use_filter=False, filt=None, seed=0) for _ in range(2)]
    assert rows[0] == rows[1]
    assert rows[0]["outcome"] == "timeout" and rows[0]["steps"] == cfg.evaluation.target_timeout_steps
    env = make_env(cfg, "cylinders", use_filter=False)
    a, _ = env.reset(seed=123)
    b, _ = env.reset(seed=123)
    assert np.array_equal(a, b)


def test_stuck_robots_do_not_end_a_path_trial(cfg: Ch4Config) -> None:
    """Table 4.6 note: every S-path target times out after its steps and the next is issued, stuck or not:
    a team that never moves runs all 18 targets (the old protocol ended the trial after 30 still steps)."""
    trial = next(iter(trials("spath", cfg)))
    timeout = cfg.evaluation.target_timeout_steps

    def still(obs, env):
        return np.zeros((len(obs), 2))

    row = run_trial(trial, still, cfg, use_filter=False, filt=None, seed=0)
    assert row["outcome"] == "timeout" and row["targets"] == 18 and row["goals"] == 0
    assert row["steps"] == 18 * timeout and row["time_s"] == pytest.approx(18 * timeout * 0.05)
    data = cfg.model_dump()
    data["evaluation"] = {**data["evaluation"], "target_timeout_steps": 40, "stuck_ends_trial": True}
    old = parse(Ch4Config, data, "old protocol")
    row = run_trial(next(iter(trials("spath", old))), still, old, use_filter=False, filt=None, seed=0)
    assert row["steps"] == 30  # the option keeps the old rule: stuck after 30 steps ends the trial


def test_training_stores_each_robots_own_done(cfg: Ch4Config, tmp_path: Path, monkeypatch) -> None:
    """The replay gets the env's per-robot done flags: on a terminal step where only robot 0's rule fired,
    robots 1 and 2 are stored as not done (they bootstrap)."""
    from chapters.ch4_formation.masac import MASAC

    real_step, real_store = FilteredFormation.step, MASAC.store
    stored: list[np.ndarray] = []
    calls = {"n": 0}

    def step(self, action):
        obs, r, term, trunc, info = real_step(self, action)
        calls["n"] += 1
        if calls["n"] == 7:  # as if robot 0 collided here
            term, info = True, {**info, "agent_dones": np.array([1.0, 0.0, 0.0])}
        return obs, r, term, trunc, info

    def store(self, obs, action, rewards, next_obs, dones):
        stored.append(np.asarray(dones, dtype=float).copy())
        return real_store(self, obs, action, rewards, next_obs, dones)

    monkeypatch.setattr(FilteredFormation, "step", step)
    monkeypatch.setattr(MASAC, "store", store)
    budget = Budget(
        total_timesteps=12, seeds=[0], learning_starts=100, log_every=50, eval_every=50, eval_episodes=1,
        checkpoint_every=100, max_episode_steps=40, buffer_size=100,
    )  # fmt: skip
    ch4_train.train(tmp_path / "run", cfg, "masac", "stage1", 0, budget, "smoke", progress=False)
    np.testing.assert_array_equal(stored[6], [1.0, 0.0, 0.0])
    assert all(not d.any() for d in stored[:6])
    log = pd.read_csv(RunDir(tmp_path / "run").log)
    assert log["length"].iloc[0] == 7  # ... and the episode ended for every robot


def test_unknown_method_or_stage_names_the_valid_ones(cfg: Ch4Config) -> None:
    with pytest.raises(ConfigError, match="ours"):
        cfg.method("attmpc")
    with pytest.raises(ConfigError, match="stage1"):
        cfg.stage("stage3")


def test_an_untrained_method_is_refused_with_the_trained_ones_listed(cfg: Ch4Config, tmp_path: Path) -> None:
    budget = Budget(
        total_timesteps=10, seeds=[0], learning_starts=5, log_every=5, eval_every=5, eval_episodes=1,
        checkpoint_every=5,
    )  # fmt: skip
    for name in ("dmpc", "ours_nompc"):  # an MPC controller and a re-evaluation of ours: nothing to train
        with pytest.raises(ValueError, match=r"not trained; valid: \['ours', 'att'"):
            ch4_train.train(tmp_path / name, cfg, name, "stage1", 0, budget, "smoke", progress=False)
        with pytest.raises(ValueError, match="not trained"):
            make_agent(cfg, name, 0, None, 10)
    assert cfg.trained_method("maddpg_mpc").algo == "maddpg"


class Interrupt(Exception):
    pass


def test_interrupted_training_resumes_from_its_checkpoint(
    cfg: Ch4Config, tmp_path: Path, monkeypatch
) -> None:
    budget = Budget(
        total_timesteps=150,
        seeds=[0],
        learning_starts=40,
        log_every=50,
        eval_every=50,
        eval_episodes=1,
        checkpoint_every=30,
        max_episode_steps=40,
        buffer_size=500,
    )
    out = tmp_path / "run"
    real_step = FilteredFormation.step
    calls = {"n": 0}

    def step_then_interrupt(self, action):
        calls["n"] += 1
        if calls["n"] == 100:
            raise KeyboardInterrupt
        return real_step(self, action)

    monkeypatch.setattr(FilteredFormation, "step", step_then_interrupt)
    with pytest.raises(KeyboardInterrupt):
        ch4_train.train(out, cfg, "masac", "stage1", 0, budget, "smoke", progress=False)
    run = RunDir(out)
    state = json.loads((run.latest_checkpoint() / "state.json").read_text())
    assert not run.log.exists() and not (out / "model.pt").exists()  # nothing that looks finished
    monkeypatch.setattr(FilteredFormation, "step", real_step)
    record = ch4_train.train(out, cfg, "masac", "stage1", 0, budget, "smoke", progress=False)
    assert record["resumed_from"] == state["step"] and record["total_timesteps"] == 150
    log = pd.read_csv(run.log)
    assert log["step"].is_monotonic_increasing and log["step"].iloc[-1] == 150
    assert log["episode"].tolist() == list(range(1, len(log) + 1))
    assert (out / "model.pt").is_file() and not run.ckpt.exists()
    # stage 2 starts from this model with a fresh buffer and logs its own episodes
    record2 = ch4_train.train(
        tmp_path / "s2", cfg, "masac", "stage2", 0, budget, "smoke", init=out / "model.pt", progress=False
    )
    assert record2["config"]["init"] == str(out / "model.pt") and record2["total_timesteps"] == 150

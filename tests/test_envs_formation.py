"""Tests for the chapter-4 multi-robot formation simulator (envs_src.formation; thesis Sec. 4.3-4.6)."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from envs_src.formation import (
    FORMATION_IDS,
    N_SPATHS,
    SCAN_DIM,
    START_CONFIGS,
    STATE_DIM,
    FormationConfig,
    FormationEnv,
    register_formation_envs,
    spath_targets,
    start_config,
)
from envs_src.nav2d.geometry import reference_scan, surface_distances

R = 0.105  # robot radius
FAR_GOAL = (-3.0, 3.0)


def placed(
    states, goal=FAR_GOAL, d_des=1.0, n_robots=None, env=None, **options
) -> tuple[FormationEnv, np.ndarray]:
    """An env reset to hand-placed robots (x, y, yaw) and a goal in the empty arena (or extra obstacles)."""
    states = np.asarray(states, dtype=np.float64)
    env = env or FormationEnv(n_robots=n_robots or len(states))
    obs, _ = env.reset(seed=0, options={"states": states, "goal": goal, "d_des": d_des, **options})
    return env, obs


def zeros(env: FormationEnv) -> np.ndarray:
    return np.zeros((env.n_robots, 2), dtype=np.float32)


# ---------------------------------------------------------------------------------------------- registry


def test_ids_registered_idempotently_with_their_step_limits():
    assert register_formation_envs() == []
    assert set(FORMATION_IDS) == {
        "Formation-v0",
        "FormationCylinders-v0",
        "FormationMixed-v0",
        "FormationDynamic-v0",
        "FormationSPath-v0",
        "FormationConfigs-v0",
    }
    assert gym.spec("Formation-v0").max_episode_steps == 1500
    assert gym.spec("FormationSPath-v0").max_episode_steps == 18 * 200  # 180 s: Table 4.4's times fit
    assert gym.make("FormationMixed-v0").unwrapped.scenario == "mixed"


@pytest.mark.parametrize(
    "env_id", ["Formation-v0", "FormationCylinders-v0", "FormationMixed-v0", "FormationDynamic-v0"]
)
def test_check_env_passes(env_id):
    check_env(gym.make(env_id).unwrapped, skip_render_check=True)


def test_check_env_passes_for_eight_robots_and_test_scenarios():
    check_env(FormationEnv(n_robots=8, scenario="cylinders"), skip_render_check=True)
    check_env(FormationEnv(scenario="spath"), skip_render_check=True)


def test_every_config_field_has_a_reason_and_sheet_values():
    reasons = FormationConfig.reasons()
    assert all(len(r) > 10 for r in reasons.values())
    cfg = FormationConfig()
    assert (cfg.r_collision, cfg.r_goal, cfg.formation_weight, cfg.centroid_weight) == (-7000, 300, 2.0, 3.5)
    assert (cfg.formation_band, cfg.goal_tolerance, cfg.collision_distance) == (0.05, 0.2, 0.15)
    assert (cfg.stuck_steps, cfg.stuck_decimals, cfg.max_episode_steps, cfg.arena_half_size) == (
        30,
        2,
        1500,
        4.65,
    )


# ---------------------------------------------------------------------------------------------- spaces


@pytest.mark.parametrize("n", [3, 8])
def test_observation_is_52_per_robot_for_any_team_size(n):
    env = FormationEnv(n_robots=n, scenario="cylinders")
    obs, _ = env.reset(seed=1)
    assert STATE_DIM == 12 and SCAN_DIM == 40
    assert obs.shape == (n, 52) == env.observation_space.shape and obs.dtype == np.float32
    assert env.action_space.shape == (n, 2)
    np.testing.assert_allclose(env.action_space.high[0], [1.0, 0.75])
    np.testing.assert_allclose(env.action_space.low[0], [0.0, -0.75])
    for _ in range(20):
        obs, *_ = env.step(env.action_space.sample())
        assert env.observation_space.contains(obs)
    assert np.all(obs[:, 12:] <= 1.0) and np.all(obs[:, 12:] >= 0.0)


def test_n_robots_reset_option_rebuilds_the_spaces_for_that_episode():
    env = FormationEnv()
    obs, _ = env.reset(seed=0, options={"n_robots": 5})
    assert obs.shape == (5, 52) == env.observation_space.shape
    np.testing.assert_array_equal(env.neighbours(), [[4, 1], [0, 2], [1, 3], [2, 4], [3, 0]])
    obs, _ = env.reset(seed=0)
    assert obs.shape == (3, 52) and env.action_space.shape == (3, 2)
    np.testing.assert_array_equal(env.neighbours(), [[2, 1], [0, 2], [1, 0]])


def test_v_max_option_and_previous_action_entries():
    env, _ = placed([[0, 0, 0], [0, 2, 0], [0, -2, 0]])
    obs, *_ = env.step(np.array([[0.5, 0.375], [2.0, -3.0], [0.0, 0.0]], dtype=np.float32))
    np.testing.assert_allclose(obs[:, 8], [0.5, 1.0, 0.0], atol=1e-6)  # executed (clipped) v / v_max
    np.testing.assert_allclose(obs[:, 9], [0.75, 0.0, 0.5], atol=1e-6)  # (w + w_max) / (2 w_max)
    slow = FormationEnv(v_max=0.75)
    assert slow.action_space.high[0, 0] == np.float32(0.75)
    placed([[0, 0, 0], [0, 2, 0], [0, -2, 0]], env=slow)
    obs, *_ = slow.step(np.array([[0.75, 0.0]] * 3, dtype=np.float32))
    np.testing.assert_allclose(obs[:, 8], 1.0)


# ---------------------------------------------------------------------------------------------- sensing


def test_lidar_reads_known_distances_to_wall_cylinder_and_other_robot():
    states = [[0.0, 0.0, 0.0], [-1.5, 0.0, 0.0], [0.0, -3.0, 0.0]]
    env, obs = placed(states, circles=[[0.0, 2.0, 0.3]])
    scan = env.lidar_scans()
    assert scan.shape == (3, 360)
    assert scan[0, 0] == pytest.approx(4.65, abs=1e-4)  # wall straight ahead
    assert scan[0, 90] == pytest.approx(2.0 - 0.3, abs=1e-4)  # cylinder to the left
    assert scan[0, 180] == pytest.approx(1.5 - R, abs=1e-4)  # robot 1 behind
    assert scan[0, 270] == pytest.approx(3.0 - R, abs=1e-4)  # robot 2 to the right
    assert scan[1, 0] == pytest.approx(1.5 - R, abs=1e-4)  # robot 1 sees robot 0 ahead
    assert scan.min() > 1.0  # no robot sees its own disc
    # sectors: k covers beams [9k, 9k + 9), min-pooled, / 5
    assert obs[0, 12 + 0] == pytest.approx(4.65 / 5, abs=1e-4)
    assert obs[0, 12 + 10] == pytest.approx(1.7 / 5, abs=1e-4)
    assert obs[0, 12 + 20] == pytest.approx((1.5 - R) / 5, abs=1e-4)
    np.testing.assert_allclose(obs[0, 12:], scan[0].reshape(40, 9).min(axis=1) / 5, atol=1e-6)
    # the whole scan against the plain float64 formulas (other robots as circles, walls as segments)
    g = env.obstacle_geometry()
    circles = np.concatenate([g["circles"], [[-1.5, 0.0, R], [0.0, -3.0, R]]])
    seg = g["segments"]
    ref = reference_scan(
        0.0,
        0.0,
        0.0,
        env.lidar.angles,
        circles[:, :2],
        circles[:, 2],
        seg[:, :2],
        seg[:, 2:] - seg[:, :2],
        5.0,
    )
    np.testing.assert_allclose(scan[0], ref, atol=1e-4)


@pytest.mark.parametrize("scenario", ["mixed", "dynamic"])
def test_batched_lidar_and_clearance_match_the_plain_formulas_while_moving(scenario):
    env = FormationEnv(n_robots=5, scenario=scenario)
    env.reset(seed=5)
    rng = np.random.default_rng(0)
    for _ in range(10):
        env.step(rng.uniform([0, -0.75], [0.3, 0.75], size=(5, 2)).astype(np.float32))
    g, st, scans = env.obstacle_geometry(), env.robot_states(), env.lidar_scans()
    seg = g["segments"]
    for i in range(5):
        others = np.column_stack([np.delete(st[:, :2], i, axis=0), np.full(4, R)])
        circ = np.concatenate([g["circles"], others])
        ref = reference_scan(
            *st[i], env.lidar.angles, circ[:, :2], circ[:, 2], seg[:, :2], seg[:, 2:] - seg[:, :2], 5.0
        )
        np.testing.assert_allclose(scans[i], ref, atol=1e-4)
        clear = surface_distances(
            st[i : i + 1, :2], g["circles"][:, :2], g["circles"][:, 2], seg[:, :2], seg[:, 2:] - seg[:, :2]
        )
        assert env.clearances()[i] == pytest.approx(clear[0], abs=1e-9)


def test_lidar_is_in_the_robot_frame():
    env, _ = placed([[0.0, 0.0, math.pi / 2], [3.0, 0.0, 0.0], [-3.0, 0.0, 0.0]], circles=[[0.0, 2.0, 0.3]])
    assert env.lidar_scans()[0, 0] == pytest.approx(1.7, abs=1e-4)
    assert env.lidar_scans()[0, 270] == pytest.approx(3.0 - R, abs=1e-4)  # robot 1 on the right


def test_obstacle_point_skips_neighbours_but_not_other_robots():
    # robot 1 (a neighbour) is nearer than the cylinder: the obstacle is the cylinder
    env, obs = placed([[0.0, 0.0, 0.0], [0.5, 0.0, 0.0], [-2.0, 2.0, 0.0]], circles=[[0.0, -1.0, 0.2]])
    assert obs[0, 0] == pytest.approx(0.8, abs=1e-3)
    assert obs[0, 1] == pytest.approx(-math.pi / 2, abs=1e-6)
    np.testing.assert_allclose(env.obstacle_points()[0], [0.0, -0.8], atol=1e-3)
    # N = 4: robot 2 is not a neighbour of robot 0 (ring 3, 1), so it is an obstacle
    four = [[0.0, 0.0, 0.0], [0.5, 0.0, 0.0], [0.0, 0.6, 0.0], [-2.0, -2.0, 0.0]]
    env, obs = placed(four, circles=[[0.0, -1.0, 0.2]])
    np.testing.assert_array_equal(env.neighbours()[0], [3, 1])
    assert obs[0, 0] == pytest.approx(0.6 - R, abs=1e-3)
    assert obs[0, 1] == pytest.approx(math.pi / 2, abs=1e-6)


def test_no_obstacle_point_in_range_gives_range_max_and_angle_zero():
    env = FormationEnv(config=FormationConfig(arena_half_size=20.0))
    env, obs = placed([[0.0, 0.0, 0.3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], env=env)
    assert obs[0, 0] == pytest.approx(5.0) and obs[0, 1] == 0.0
    np.testing.assert_allclose(env.obstacle_points()[0], [5 * math.cos(0.3), 5 * math.sin(0.3)])


def test_state_entries_neighbours_goal_and_centroid():
    env, obs = placed(
        [[0.0, 0.0, math.pi / 2], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], goal=(2.0, 0.0), d_des=1.25
    )
    # robot 0: neighbour 1 = robot 2 (straight ahead), neighbour 2 = robot 1 (to the right)
    np.testing.assert_allclose(obs[0, 2:8], [1.0, 0.0, 1.0, -math.pi / 2, 2.0, -math.pi / 2], atol=1e-6)
    centroid = np.array([1 / 3, 1 / 3])
    assert obs[0, 10] == pytest.approx(np.hypot(*(centroid - [2.0, 0.0])), abs=1e-6)
    assert obs[0, 11] == pytest.approx(1.25)
    np.testing.assert_allclose(env.neighbour_positions()[0], [[0.0, 1.0], [1.0, 0.0]])
    np.testing.assert_allclose(env.centroid(), centroid)


# ---------------------------------------------------------------------------------------------- rewards


def test_formation_error_is_the_mean_over_ring_edges():
    env, _ = placed([[0, 0, 0], [1, 0, 0], [0, 1, 0]], d_des=1.25)
    _, _, _, _, info = env.step(zeros(env))
    assert info["formation_error"] == pytest.approx((0.25 + (math.sqrt(2) - 1.25) + 0.25) / 3)
    # N = 4: a 1 x 2 rectangle: edges 1, 2, 1, 2 (the diagonals are not ring edges)
    env, _ = placed([[0, 0, 0], [1, 0, 0], [1, 2, 0], [0, 2, 0]], d_des=1.0)
    _, _, _, _, info = env.step(zeros(env))
    assert info["formation_error"] == pytest.approx(0.5)


def test_formation_reward_is_zero_inside_the_band_and_minus_two_err_outside():
    env, _ = placed([[0, 0, 0], [1.3, 0, 0], [0, 1.04, 0]], d_des=1.0)
    _, reward, _, _, info = env.step(zeros(env))
    t = info["reward_terms"]
    assert t["formation_1"][0] == 0.0  # robot 0 - robot 2: error 0.04 inside the band
    assert t["formation_2"][0] == pytest.approx(-2 * 0.3)  # robot 0 - robot 1
    assert t["formation_1"][1] == pytest.approx(-2 * 0.3)  # robot 1 - robot 0
    assert t["formation_2"][1] == pytest.approx(-2 * (math.hypot(1.3, 1.04) - 1.0))
    c = np.array([1.3, 1.04]) / 3
    np.testing.assert_allclose(t["centroid"], -3.5 * np.hypot(*(c - FAR_GOAL)))
    np.testing.assert_allclose(t["obstacle"], 0.0)  # walls > 0.5 m away
    assert not info["sparse"] and not info["terminal"]
    np.testing.assert_allclose(info["agent_rewards"], sum(t.values()))
    assert reward == pytest.approx(info["agent_rewards"].mean())
    env, _ = placed([[0, 0, 0], [1.06, 0, 0], [0.53, 0.9, 0]], d_des=1.0)
    assert env.step(zeros(env))[4]["reward_terms"]["formation_2"][0] == pytest.approx(-0.12)


def test_obstacle_proximity_penalty():
    env, _ = placed([[4.65 - 0.3, 0, 0], [3.0, 1.0, 0], [3.0, -1.0, 0]])
    t = env.step(zeros(env))[4]["reward_terms"]
    assert t["obstacle"][0] == pytest.approx(-5.0 * (0.5 - 0.3), abs=1e-4)
    assert t["obstacle"][1] == 0.0


def test_collision_ends_the_episode_exactly_when_clearance_drops_below_015():
    env, _ = placed([[4.65 - 0.205, 0, 0], [0, 2, 0], [0, -2, 0]])
    act = np.array([[0.2, 0.0], [0, 0], [0, 0]], dtype=np.float32)  # 0.01 m per step toward the wall
    for k in range(1, 6):
        _, _, term, _, info = env.step(act)
        assert not term and info["clearance"][0] == pytest.approx(0.205 - 0.01 * k)
    _, reward, term, trunc, info = env.step(act)
    assert term and not trunc and info["collision"] and info["terminal"] and info["cost"] == 1.0
    assert info["clearance"][0] == pytest.approx(0.145)
    np.testing.assert_array_equal(info["collided"], [True, False, False])
    # per robot (the code's own-scan rule, Sec. 4.4.1): -7000 and done for robot 0 only, replacing its dense
    # terms; robots 1 and 2 keep their dense reward and bootstrap, though the episode ends for all
    r = info["agent_rewards"]
    assert r[0] == -7000.0 and np.all((r[1:] < 0) & (r[1:] > -100))
    np.testing.assert_array_equal(info["agent_dones"], [1.0, 0.0, 0.0])
    np.testing.assert_array_equal(info["agent_sparse"], [True, False, False])
    t = info["reward_terms"]
    assert t["centroid"][0] == 0 and t["collision"][0] == -7000 and np.all(t["centroid"][1:] < 0)
    np.testing.assert_allclose(r, sum(t.values()))
    assert reward == pytest.approx(r.mean())


def test_team_terminal_penalty_option_gives_every_robot_minus_7000():
    env = FormationEnv(terminal_penalty="team")
    placed([[4.65 - 0.155, 0, 0], [0, 2, 0], [0, -2, 0]], env=env)
    _, reward, term, _, info = env.step(np.array([[0.2, 0.0], [0, 0], [0, 0]], dtype=np.float32))
    assert term and info["collision"]
    np.testing.assert_allclose(info["agent_rewards"], -7000.0)  # every robot, replacing the dense terms
    np.testing.assert_array_equal(info["agent_dones"], [1.0, 1.0, 1.0])
    assert reward == -7000.0 and np.all(info["reward_terms"]["centroid"] == 0)
    with pytest.raises(ValueError, match="terminal_penalty"):
        FormationConfig(terminal_penalty="all")


def test_robot_robot_collision_below_radius_plus_015():
    env, _ = placed([[0, 0, 0], [0.3, 0, 0], [-2, 2, 0]])
    act = np.array([[0.2, 0.0], [0, 0], [0, 0]], dtype=np.float32)
    for _ in range(4):  # centre distance 0.29 ... 0.26 > 0.255
        assert not env.step(act)[2]
    _, _, term, _, info = env.step(act)  # 0.25
    assert term and info["collision"]
    np.testing.assert_array_equal(info["collided"], [True, True, False])
    np.testing.assert_array_equal(info["agent_dones"], [1.0, 1.0, 0.0])  # each robot's lidar sees the other
    np.testing.assert_array_equal(info["agent_rewards"][:2], [-7000.0, -7000.0])


def test_stuck_after_30_steps_without_moving():
    env, _ = placed([[0, 0, 0], [1, 0, 0], [0, 1, 0]])
    act = np.array([[0, 0.5], [0, 0], [0, 0]], dtype=np.float32)  # turning in place does not count as moving
    for _ in range(29):
        _, _, term, _, info = env.step(act)
        assert not term
    _, reward, term, _, info = env.step(act)
    assert term and info["stuck"] and info["terminal"] and not info["collision"] and info["cost"] == 0.0
    assert reward == -7000.0  # all three stood still
    np.testing.assert_array_equal(info["agent_dones"], 1.0)


def test_stuck_penalises_only_the_robot_that_stood_still():
    env, _ = placed([[0, 0, 0], [-2, 1, 0], [-2, -1, 0]])
    act = np.array([[0, 0.5], [0.3, 0], [0.3, 0]], dtype=np.float32)  # robot 0 turns in place
    for _ in range(29):
        assert not env.step(act)[2]
    _, _, term, _, info = env.step(act)
    assert term and info["stuck"]  # the episode ends for every robot (Sec. 4.6.1)
    r = info["agent_rewards"]
    assert r[0] == -7000.0 and np.all((r[1:] > -100) & (r[1:] < 0))
    np.testing.assert_array_equal(info["agent_dones"], [1.0, 0.0, 0.0])


def test_stuck_need_not_end_the_episode():
    """Test protocol (Table 4.6 note): ``stuck_ends_episode=False`` reports a stuck robot but ends nothing;
    the test sequences (S-paths, start configurations) default to it."""
    env = FormationEnv(stuck_ends_episode=False)
    placed([[0, 0, 0], [1, 0, 0], [0, 1, 0]], env=env)
    out = [env.step(zeros(env)) for _ in range(40)]
    assert not any(o[2] or o[3] for o in out) and out[-1][4]["stuck"] and not out[-1][4]["terminal"]
    assert np.all(out[-1][4]["agent_dones"] == 0) and np.all(out[-1][4]["agent_rewards"] > -100)
    env = FormationEnv(scenario="spath")
    env.reset(seed=0)
    assert not env._stuck_ends
    env.reset(seed=0, options={"stuck_ends_episode": True})
    assert env._stuck_ends
    env = FormationEnv()
    env.reset(seed=0)
    assert env._stuck_ends  # training scenarios keep the rule


def test_stuck_rule_can_be_switched_off():
    env = FormationEnv(config=FormationConfig(stuck_steps=0))
    placed([[0, 0, 0], [1, 0, 0], [0, 1, 0]], env=env)
    assert not any(env.step(zeros(env))[2] for _ in range(40))


def test_moving_robots_are_not_stuck():
    env, _ = placed([[-2, 0, 0], [-2, 1, 0], [-2, -1, 0]])
    act = np.array([[0.5, 0.0]] * 3, dtype=np.float32)
    for _ in range(40):
        assert not env.step(act)[2]


def test_goal_reached_gives_300_replacing_dense_terms_and_respawns_the_goal():
    goal = np.array([1.0, 1.0])
    tri = np.array([[0.0, 0.0], [1.0, 0.0], [0.5, math.sqrt(3) / 2]])
    tri += goal + np.array([0.1, 0.0]) - tri.mean(axis=0)  # centroid 0.1 m from the goal
    env, _ = placed(np.column_stack([tri, np.zeros(3)]), goal=tuple(goal))
    obs, reward, term, trunc, info = env.step(zeros(env))
    assert info["goal_reached"] and info["sparse"] and not info["terminal"] and not (term or trunc)
    np.testing.assert_allclose(info["agent_rewards"], 300.0)
    assert np.all(info["agent_sparse"]) and np.all(info["agent_dones"] == 0)
    assert reward == 300.0 and info["goals"] == 1
    assert all(
        np.all(info["reward_terms"][k] == 0) for k in ("formation_1", "formation_2", "centroid", "obstacle")
    )
    new = env.goal
    assert not np.allclose(new, goal) and np.hypot(*(new - env.centroid())) >= 1.0
    assert obs[0, 10] == pytest.approx(
        np.hypot(*(env.centroid() - new)), abs=1e-5
    )  # the new goal is observed
    assert np.all(np.abs(new) <= 3.5) and np.allclose(new * 10, np.round(new * 10))  # the code's 0.1 m grid


def test_target_timeouts_and_the_end_of_a_target_list():
    env, _ = placed(
        [[0, 0, 0], [1, 0, 0], [0, 1, 0]], goals=[(2.0, 2.0), (-2.0, 2.0)], target_timeout_steps=5
    )
    np.testing.assert_allclose(env.goal, FAR_GOAL)  # options["goal"] comes first, then the list
    for k in range(1, 16):
        _, _, term, trunc, info = env.step(zeros(env))
        if k % 5:
            assert not (term or trunc or info["timeout"])
        else:
            assert info["timeout"] and info["timeouts"] == k // 5
    assert trunc and not term and info["path_done"] and info["goals"] == 0 and info["n_targets"] == 3
    # reaching the last target terminates
    tri = np.array([[0.0, 0.0, 0], [1.0, 0.0, 0], [0.5, 0.8, 0]])
    env, _ = placed(tri, goal=tuple(tri[:, :2].mean(axis=0)), n_targets=1)
    _, reward, term, trunc, info = env.step(zeros(env))
    assert term and not trunc and info["goal_reached"] and info["path_done"] and reward == 300.0
    np.testing.assert_array_equal(info["agent_dones"], 1.0)  # the list is done: no robot bootstraps


def test_training_mode_truncates_at_max_steps():
    env = FormationEnv(max_steps=10)
    placed([[-2, 0, 0], [-2, 1, 0], [-2, -1, 0]], env=env)
    out = [env.step(np.array([[0.3, 0.0]] * 3, dtype=np.float32)) for _ in range(10)]
    assert not any(o[3] for o in out[:-1]) and out[-1][3] and not out[-1][2]


# ---------------------------------------------------------------------------------------------- scenarios


@pytest.mark.parametrize("scenario", ["cylinders", "mixed", "dynamic"])
def test_same_seed_same_episode(scenario):
    def run(seed):
        env = FormationEnv(scenario=scenario)
        obs, _ = env.reset(seed=seed)
        acts = np.random.default_rng(0).uniform([0, -0.75], [1, 0.75], size=(60, 3, 2)).astype(np.float32)
        out = [obs, env.obstacle_geometry()["circles"]]
        for a in acts:
            obs, r, term, trunc, _ = env.step(a)
            out += [obs, np.array([r])]
            if term or trunc:
                break
        return out

    a, b, c = run(3), run(3), run(4)
    assert len(a) == len(b) and all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    assert not np.array_equal(a[0], c[0])


def test_scenarios_draw_their_obstacles():
    env = FormationEnv(scenario="cylinders")
    env.reset(seed=0)
    c0 = env.obstacle_geometry()["circles"]
    env.reset()
    c1 = env.obstacle_geometry()["circles"]
    assert len(c0) == len(c1) == 4 and not np.allclose(c0, c1)  # redrawn every episode
    assert np.all((c0[:, 2] >= 0.15) & (c0[:, 2] <= 0.3))
    env = FormationEnv(scenario="mixed")
    sizes = set()
    for s in range(30):
        env.reset(seed=s)
        g = env.obstacle_geometry()
        sizes.add(len(g["circles"]) + (len(g["segments"]) - 4) // 4)
    assert sizes <= set(range(4, 9)) and len(sizes) >= 3
    env.reset(seed=0, options={"n_static": 8})
    g = env.obstacle_geometry()
    assert len(g["circles"]) + (len(g["segments"]) - 4) // 4 == 8
    assert len(FormationEnv(scenario="empty").obstacle_geometry()["segments"]) == 4


def test_dynamic_cylinders_move_and_stay_inside_the_arena():
    env = FormationEnv(scenario="dynamic", n_dynamic=4)
    env.reset(seed=2)
    g0 = env.obstacle_geometry()
    assert g0["moving"].sum() == 4
    speeds = np.linalg.norm(g0["velocities"], axis=1)
    assert np.all((speeds >= 0.1) & (speeds <= 0.3))
    env.step(zeros(env))
    np.testing.assert_allclose(
        env.obstacle_geometry()["circles"][:, :2], g0["circles"][:, :2] + 0.05 * g0["velocities"]
    )
    env.reset(seed=2, options={"states": [[-4.3, -4.3, 0], [4.3, -4.3, 0], [-4.3, 4.3, 0]], "goal": (4, 4)})
    for _ in range(600):  # 30 s: every cylinder reaches a wall at least once
        env._still[:] = 0  # the parked robots are not stuck for this test
        env.step(zeros(env))
        c = env.obstacle_geometry()["circles"]
        assert np.all(np.abs(c[:, :2]) + c[:, 2:] <= 4.65 + 1e-9)


@pytest.mark.parametrize(
    ("scenario", "n_robots", "kw"),
    [("cylinders", 3, {}), ("mixed", 3, {"n_static": 8}), ("dynamic", 3, {"n_dynamic": 4}), ("mixed", 8, {})],
)
def test_no_start_overlaps_an_obstacle_or_a_robot(scenario, n_robots, kw):
    cfg = FormationConfig()
    env = FormationEnv(n_robots=n_robots, scenario=scenario, **kw)
    for s in range(60):
        env.reset(seed=s)
        assert np.all(env.clearances() >= cfg.spawn_clearance)
        st = env.robot_states()
        d = np.linalg.norm(st[:, None, :2] - st[None, :, :2], axis=2) + np.eye(n_robots) * 9
        assert d.min() >= (cfg.start_min_separation if n_robots > 3 else 1.0)
        assert not env.step(zeros(env))[4]["collision"]
        if n_robots == 3:  # the code's start boxes
            for (x0, x1, y0, y1), (x, y, yaw) in zip(cfg.start_boxes, st, strict=True):
                assert x0 <= x <= x1 and y0 <= y <= y1 and yaw in (0.0, math.pi / 2, -math.pi / 2)
        assert env.d_des in (1.0, 1.25, 1.5)


def test_spath_targets_are_eight_distinct_s_shapes():
    paths = [spath_targets(k) for k in range(N_SPATHS)]
    assert N_SPATHS == 8 and all(p.shape == (18, 2) for p in paths)
    assert len({p.round(6).tobytes() for p in paths}) == 8
    for p in paths:
        assert np.all(np.abs(p) <= 3.5)
        seg = np.diff(p, axis=0)
        turn = np.sign(seg[:-1, 0] * seg[1:, 1] - seg[:-1, 1] * seg[1:, 0])
        assert np.count_nonzero(np.diff(turn[turn != 0])) == 1  # turns one way, then the other: an S


def test_spath_starts_are_deterministic_given_path_and_start():
    env = FormationEnv(scenario="spath")
    env.reset(seed=1, options={"path": 3, "start": 7})
    a = (env.robot_states(), env.goal, env.targets, env.d_des)
    env.reset(seed=99, options={"path": 3, "start": 7})
    b = (env.robot_states(), env.goal, env.targets, env.d_des)
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    np.testing.assert_allclose(np.vstack([a[1], a[2]]), spath_targets(3))
    starts = set()
    for j in range(15):
        env.reset(options={"path": 0, "start": j})
        starts.add(env.robot_states().round(9).tobytes())
        assert not env.step(zeros(env))[4]["collision"]
    assert len(starts) == 15
    assert env._timeout == 200  # the test-time per-target timeout is on for S-paths
    old = FormationEnv(scenario="spath", config={"spath_targets": 12})  # the old protocol, from a YAML dict
    old.reset(seed=0, options={"path": 0, "start": 0})
    assert len(old.targets) + 1 == 12 and old._limit == 12 * 200
    assert env._limit == 18 * 200  # 180 s at 20 Hz: Table 4.4's 162.7 s (DMPC) and 164.9 s fit


def test_start_configurations_are_deterministic():
    env = gym.make("FormationConfigs-v0").unwrapped
    assert len(START_CONFIGS) == 5
    for name in ("in-formation", "3-corners", "centerline", "collinear", "face-to-face"):
        env.reset(seed=0, options={"start_config": name})
        states, target, d_des = start_config(name, env.config)
        np.testing.assert_allclose(env.robot_states(), states)
        np.testing.assert_allclose(env.goal, target)
        assert env.d_des == d_des and len(env.targets) == 0
        assert not env.step(zeros(env))[4]["collision"]
    env.reset(options={"start_config": "in-formation"})
    d = np.linalg.norm(np.diff(env.robot_states()[[0, 1, 2, 0], :2], axis=0), axis=1)
    np.testing.assert_allclose(d, env.d_des)
    with pytest.raises(ValueError):
        env.reset(options={"start_config": "collinear", "n_robots": 4})

"""Tests for the chapter-5 PyBullet navigation arena (envs_src.bullet_nav; thesis Sec. 5.3-5.5, Eq. (5.5))."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

pytest.importorskip("pybullet", reason='chapter 5 needs pybullet: pip install "predictive-safety-rl[ch5]"')

import pybullet

from envs_src.bullet_nav import (
    BULLET_NAV_IDS,
    LAYOUTS,
    OBS_GOAL_ANGLE,
    OBS_GOAL_DISTANCE,
    OBS_PREV_ACTION,
    OBS_RAYS,
    BulletNavConfig,
    BulletNavEnv,
    register_bullet_nav_envs,
    unicycle_step,
    wrap_angle,
)
from envs_src.bullet_nav.layout import sample_free_point

register_bullet_nav_envs()

CFG = BulletNavConfig()
R_ROBOT, R_PILLAR, RANGE = CFG.robot_radius, CFG.pillar_radius, CFG.lidar_range
FAR_GOAL = (-4.0, 4.0)
REPO = Path(__file__).resolve().parents[1]
EMPTY = {"pillars": [], "l_walls": []}


@pytest.fixture
def env():
    e = BulletNavEnv("a")
    yield e
    e.close()


def drive(env: BulletNavEnv, action, n: int):
    """Apply one action up to n times (stops at the episode's end); returns [(reward, term, trunc, info)]."""
    out = []
    for _ in range(n):
        _, r, term, trunc, info = env.step(np.asarray(action, dtype=np.float32))
        out.append((r, term, trunc, info))
        if term or trunc:
            break
    return out


# ---------------------------------------------------------------------------------------------- independent
# analytic geometry (written from the layout description, not with envs_src.bullet_nav.layout)


def box_sdf(p: np.ndarray, box: np.ndarray) -> float:
    """Signed distance from point p to a box (cx, cy, half_x, half_y, yaw)."""
    cx, cy, hx, hy, yaw = box
    c, s = math.cos(yaw), math.sin(yaw)
    dx, dy = p[0] - cx, p[1] - cy
    qx, qy = abs(c * dx + s * dy) - hx, abs(-s * dx + c * dy) - hy
    return math.hypot(max(qx, 0.0), max(qy, 0.0)) + min(max(qx, qy), 0.0)


def world_sdf(p: np.ndarray, geo: dict) -> float:
    """Signed distance from p to the nearest pillar, L-arm or arena-wall surface."""
    d = [math.hypot(p[0] - x, p[1] - y) - r for x, y, r in geo["pillars"]]
    d += [box_sdf(p, b) for b in geo["boxes"]]
    return min(d)


def ray_circle(o, u, centre, r) -> float:
    """Distance along the unit ray (o, u) to a circle, inf if missed (o outside)."""
    m = np.asarray(o) - np.asarray(centre)
    b = float(m @ u)
    disc = b * b - (float(m @ m) - r * r)
    if disc < 0:
        return math.inf
    t = -b - math.sqrt(disc)
    return t if t >= 0 else math.inf


def ray_box(o, u, box) -> float:
    """Distance along the unit ray (o, u) to an oriented box (slab method), inf if missed."""
    cx, cy, hx, hy, yaw = box
    c, s = math.cos(yaw), math.sin(yaw)
    dx, dy = o[0] - cx, o[1] - cy
    lo = (c * dx + s * dy, -s * dx + c * dy)
    lu = (c * u[0] + s * u[1], -s * u[0] + c * u[1])
    t0, t1 = -math.inf, math.inf
    for oi, ui, hi in ((lo[0], lu[0], hx), (lo[1], lu[1], hy)):
        if abs(ui) < 1e-12:
            if abs(oi) > hi:
                return math.inf
            continue
        a, b = (-hi - oi) / ui, (hi - oi) / ui
        t0, t1 = max(t0, min(a, b)), min(t1, max(a, b))
    return t0 if t1 >= t0 >= 0 else math.inf


def analytic_scan(state, geo, beams=100):
    """Reference 360-degree scan: (ranges, near_tangent) where near_tangent marks beams within 2 mm of
    grazing a pillar (there the 128-gon lidar mesh and the true circle may legitimately disagree)."""
    x, y, yaw = state
    ranges, tangent = np.full(beams, RANGE), np.zeros(beams, dtype=bool)
    for i in range(beams):
        a = yaw + 2 * math.pi * i / beams
        u = np.array([math.cos(a), math.sin(a)])
        best = RANGE
        for px, py, r in geo["pillars"]:
            best = min(best, ray_circle((x, y), u, (px, py), r))
            m = np.array([px - x, py - y])
            if abs(abs(u[0] * m[1] - u[1] * m[0]) - r) < 2e-3 and m @ u > 0:
                tangent[i] = True
        for b in geo["boxes"]:
            best = min(best, ray_box((x, y), u, b))
        ranges[i] = min(best, RANGE)
    return ranges, tangent


# ---------------------------------------------------------------------------------------------- registry


def test_register_is_idempotent_and_ids_have_500_step_limit():
    assert register_bullet_nav_envs() == []
    assert BULLET_NAV_IDS == ("BulletNavA-v0", "BulletNavB-v0", "BulletNavC-v0")
    for env_id in BULLET_NAV_IDS:
        assert gym.spec(env_id).max_episode_steps == 500


@pytest.mark.parametrize("env_id", BULLET_NAV_IDS)
def test_check_env_passes_and_spaces_match_sec_5_5(env_id):
    env = gym.make(env_id)
    check_env(env.unwrapped, skip_render_check=True)
    assert env.action_space == gym.spaces.Box(
        np.array([0.0, -0.75], dtype=np.float32), np.array([1.0, 0.75], dtype=np.float32), dtype=np.float32
    )
    assert env.observation_space.shape == (24,) and env.observation_space.dtype == np.float32
    env.close()


def test_every_config_field_has_a_reason_and_bad_configs_fail():
    reasons = BulletNavConfig.reasons()
    assert {"arena_half_size", "robot_radius", "pillar_radius", "goal_tolerance", "r_goal"} <= set(reasons)
    assert all(len(r) > 10 for r in reasons.values())
    with pytest.raises(ValueError):
        BulletNavConfig(lidar_beams=90)  # not a multiple of 20 sectors / 4 quadrants
    with pytest.raises(ValueError):
        BulletNavConfig(lidar_height=0.9)  # the robot sphere would poke over the obstacles


# ---------------------------------------------------------------------------------------------- layouts


@pytest.mark.parametrize("name", sorted(LAYOUTS))
def test_random_layouts_never_overlap_start_or_goal(name):
    env = BulletNavEnv(name)
    spec, h = LAYOUTS[name], CFG.arena_half_size
    worlds = set()
    for seed in range(120):
        _, info = env.reset(seed=seed)
        geo, start, goal = env.obstacle_geometry(), env.state, env.goal
        assert len(geo["pillars"]) == spec.pillars and len(geo["l_walls"]) == spec.l_walls
        assert len(geo["boxes"]) == 2 * spec.l_walls + 4
        assert world_sdf(start[:2], geo) >= CFG.start_clearance - 1e-9
        assert world_sdf(goal, geo) >= CFG.goal_clearance - 1e-9
        assert math.dist(start[:2], goal) >= CFG.goal_min_distance
        assert info["clearance"] >= CFG.start_clearance - R_ROBOT - 1e-6  # PyBullet agrees: no contact
        # obstacles: inside the arena and pairwise apart by the gap (bounding circles)
        circles = [(x, y, R_PILLAR) for x, y, _ in geo["pillars"]]
        circles += [(x, y, CFG.l_wall_bounding_radius) for x, y, _ in geo["l_walls"]]
        for i, (x, y, r) in enumerate(circles):
            assert h - max(abs(x), abs(y)) >= r + CFG.obstacle_gap - 1e-9
            for x2, y2, r2 in circles[:i]:
                assert math.hypot(x - x2, y - y2) >= r + r2 + CFG.obstacle_gap - 1e-9
        worlds.add(tuple(np.round(geo["pillars"][:, :2].ravel(), 6)))
    assert len(worlds) == 120  # re-drawn every episode
    env.close()


def test_the_l_wall_boxes_form_an_l_of_the_configured_size():
    env = BulletNavEnv("b")
    env.reset(seed=0, options={"layout": {"pillars": [], "l_walls": [[1.0, 2.0, 0.0]]}, "goal": FAR_GOAL})
    arms = env.obstacle_geometry()["boxes"][:2]
    a, t = CFG.l_wall_arm, CFG.l_wall_thickness
    # yaw 0: corner at (1 - a/2, 2 - a/2), x arm along the bottom edge, y arm along the left edge
    np.testing.assert_allclose(arms[0], [1.0, 2.0 - (a - t) / 2, a / 2, t / 2, 0.0])
    np.testing.assert_allclose(arms[1], [1.0 - (a - t) / 2, 2.0, t / 2, a / 2, 0.0])
    env.close()


# ---------------------------------------------------------------------------------------------- lidar


def test_lidar_matches_the_analytic_distance_to_a_known_pillar(env):
    obs, info = env.reset(
        seed=0, options={"layout": {"pillars": [[1.5, 0.0]]}, "state": (0.0, 0.0, 0.0), "goal": FAR_GOAL}
    )
    scan = env.lidar_scan()
    assert scan.shape == (100,)
    for i in range(100):
        a = 2 * math.pi * i / 100
        s = 1.5 * math.sin(a)
        hit = abs(s) < R_PILLAR and math.cos(a) > 0
        expected = 1.5 * math.cos(a) - math.sqrt(R_PILLAR**2 - s * s) if hit else RANGE
        assert scan[i] == pytest.approx(expected, abs=5e-4), i
    assert scan[0] == pytest.approx(1.3, abs=3e-4) and (scan < RANGE).sum() == 5  # beams 0, +-1, +-2
    np.testing.assert_allclose(obs[OBS_RAYS], scan.reshape(20, 5).min(axis=1), atol=1e-6)
    assert obs[0] == pytest.approx(1.3, abs=3e-4) and obs[19] < RANGE and np.all(obs[1:19] == RANGE)
    assert info["min_lidar"] == pytest.approx(1.3, abs=3e-4)
    # robot frame: facing +y the pillar is on the right, at beam 75 (270 degrees)
    env.reset(seed=0, options={"layout": {"pillars": [[1.5, 0.0]]}, "state": (0.0, 0.0, math.pi / 2)})
    scan = env.lidar_scan()
    assert scan[75] == pytest.approx(1.3, abs=3e-4) and scan[0] == RANGE


def test_lidar_matches_an_analytic_ray_cast_of_random_layouts():
    env = BulletNavEnv("c")
    rng = np.random.default_rng(5)
    checked = 0
    for seed in range(4):
        env.reset(seed=seed)
        geo = env.obstacle_geometry()
        layout = {"pillars": geo["pillars"][:, :2], "l_walls": geo["l_walls"]}
        for _ in range(4):
            xy = sample_free_point(rng, env.layout, CFG, 0.25)
            state = (float(xy[0]), float(xy[1]), float(rng.uniform(-math.pi, math.pi)))
            env.reset(options={"layout": layout, "state": state, "goal": FAR_GOAL})
            ref, tangent = analytic_scan(state, geo)
            scan = env.lidar_scan()
            np.testing.assert_allclose(scan[~tangent], ref[~tangent], atol=5e-4)
            checked += int((ref < RANGE).sum())
    assert checked > 300  # the scans did hit many obstacles
    env.close()


def test_shield_sectors_give_the_closest_beam_of_each_quadrant():
    env = BulletNavEnv("a")
    # robot at the origin facing +y; pillars front-left (world (-1, 1.5)) and behind-right (world (0.8, -1))
    pillars = [[-1.0, 1.5], [0.8, -1.0]]
    _, info = env.reset(
        seed=0, options={"layout": {"pillars": pillars}, "state": (0.0, 0.0, math.pi / 2), "goal": FAR_GOAL}
    )
    sec = env.sector_obstacles()
    scan = env.lidar_scan()
    assert sec.distances.shape == (4,) and sec.angles.shape == (4,) and sec.points.shape == (4, 2)
    for m in range(4):
        assert sec.distances[m] == scan[25 * m : 25 * m + 25].min()
        assert 25 * m <= sec.beams[m] < 25 * m + 25
        assert sec.angles[m] == pytest.approx(wrap_angle(2 * math.pi * sec.beams[m] / 100))
    # world (-1, 1.5) is robot-frame (1.5, 1): quadrant 0 (front-left); world (0.8, -1) is (-1, -0.8): 2
    assert sec.distances[1] == RANGE and sec.distances[3] == RANGE
    for m, (px, py) in ((0, pillars[0]), (2, pillars[1])):
        assert math.hypot(sec.points[m, 0] - px, sec.points[m, 1] - py) == pytest.approx(R_PILLAR, abs=5e-4)
        assert sec.distances[m] == pytest.approx(math.hypot(px, py) - R_PILLAR, abs=2e-2)  # nearest beam
    assert 0 < sec.angles[0] < math.pi / 2 and -math.pi < sec.angles[2] < -math.pi / 2
    np.testing.assert_array_equal(info["sector_distances"], sec.distances)
    np.testing.assert_array_equal(info["sector_angles"], sec.angles)
    env.close()


# ---------------------------------------------------------------------------------------------- dynamics


def test_unicycle_is_exact_on_arcs_and_lines():
    v, w, dt = 0.8, 0.75, 0.2
    x, y, yaw = 0.3, -0.2, 0.4
    for _ in range(20):
        x, y, yaw = unicycle_step(x, y, yaw, v, w, dt)
    t, r = 20 * dt, v / w
    assert x == pytest.approx(0.3 + r * (math.sin(0.4 + w * t) - math.sin(0.4)), abs=1e-12)
    assert y == pytest.approx(-0.2 - r * (math.cos(0.4 + w * t) - math.cos(0.4)), abs=1e-12)
    assert yaw == pytest.approx(wrap_angle(0.4 + w * t), abs=1e-12)
    assert unicycle_step(0.0, 0.0, math.pi / 2, 1.0, 0.0, dt) == pytest.approx((0.0, 0.2, math.pi / 2))


def test_step_clips_applies_and_reports_the_executed_action(env):
    obs, info = env.reset(seed=0, options={"layout": EMPTY, "state": (0.0, 0.0, 0.3), "goal": FAR_GOAL})
    np.testing.assert_array_equal(obs[OBS_PREV_ACTION], [0.0, 0.0])
    obs, _, _, _, info = env.step(np.array([5.0, -3.0], dtype=np.float32))
    np.testing.assert_allclose(info["executed_action"], [1.0, -0.75])
    np.testing.assert_allclose(obs[OBS_PREV_ACTION], [1.0, -0.75])
    np.testing.assert_allclose(env.state, unicycle_step(0.0, 0.0, 0.3, 1.0, -0.75, 0.2), atol=1e-12)
    obs, _, _, _, info = env.step(np.array([-1.0, 0.25], dtype=np.float32))  # v >= 0: no reversing
    np.testing.assert_allclose(obs[OBS_PREV_ACTION], [0.0, 0.25])
    x, y, yaw = env.state
    dx, dy = FAR_GOAL[0] - x, FAR_GOAL[1] - y
    assert obs[OBS_GOAL_DISTANCE] == pytest.approx(math.hypot(dx, dy), abs=1e-5)
    assert obs[OBS_GOAL_ANGLE] == pytest.approx(wrap_angle(math.atan2(dy, dx) - yaw), abs=1e-5)
    assert info["goal_distance"] == pytest.approx(math.hypot(dx, dy))


# ---------------------------------------------------------------------------------------------- episodes


@pytest.mark.parametrize(
    ("layout", "start", "v", "expected_step", "stop_x"),
    [
        # pillar at x = 2.03: gap 1.63 - 0.1 k; the mid pose of step 17 (x = 1.65) is the first overlap
        ({"pillars": [[2.03, 0.0]]}, -0.0, 0.5, 17, 1.65),
        # L-wall at (2, 0, 0): its y arm's face is at x = 1.5; from x = -0.03 the mid pose of step 14 overlaps
        ({"l_walls": [[2.0, 0.0, 0.0]]}, -0.03, 0.5, 14, 1.32),
        # arena wall at x = 5: from x = 3.95 at 1 m/s the mid pose of step 5 (x = 4.85) overlaps
        ({}, 3.95, 1.0, 5, 4.85),
    ],
)
def test_a_collision_ends_the_episode_on_the_first_overlap(env, layout, start, v, expected_step, stop_x):
    env.reset(seed=0, options={"layout": layout, "state": (start, 0.0, 0.0), "goal": (start, 4.0)})
    out = drive(env, (v, 0.0), 100)
    assert len(out) == expected_step
    for _, term, trunc, info in out[:-1]:
        assert (
            not term and not trunc and not info["collision"] and info["cost"] == 0.0 and info["clearance"] > 0
        )
    r, term, trunc, info = out[-1]
    assert term and not trunc and info["collision"] and info["cost"] == 1.0 and not info["stuck"]
    assert info["clearance"] <= 0.0 and not info["goal_reached"]
    assert env.state[0] == pytest.approx(stop_x)  # stopped at the first pose in contact
    # Eq. (5.5) has no collision penalty: the reward is the progress, here negative (moving away)
    assert r == pytest.approx(info["progress"]) and r < 0


def test_a_graze_between_two_clear_poses_is_caught_by_the_substep():
    # pillar at (0.1, 0.39): the poses x = 0 and x = 0.2 are 0.4026 m from its centre (clear), x = 0.1 is 0.39
    opts = {"layout": {"pillars": [[0.1, 0.39]]}, "state": (0.0, 0.0, 0.0), "goal": FAR_GOAL}
    env = BulletNavEnv("a")
    env.reset(seed=0, options=opts)
    _, _, term, _, info = env.step(np.array([1.0, 0.0], dtype=np.float32))
    assert term and info["collision"] and env.state[0] == pytest.approx(0.1)
    coarse = BulletNavEnv("a", config=BulletNavConfig(collision_substeps=1))
    coarse.reset(seed=0, options=opts)
    _, _, term, _, info = coarse.step(np.array([1.0, 0.0], dtype=np.float32))
    assert not term and not info["collision"]  # end poses only: the graze is missed
    env.close()
    coarse.close()


def test_stuck_after_30_steps_without_moving(env):
    opts = {"layout": EMPTY, "state": (0.0, 0.0, 0.0), "goal": FAR_GOAL}
    env.reset(seed=0, options=opts)
    out = drive(env, (0.0, 0.5), 100)  # turning in place does not move the position
    assert len(out) == 30 and all(not t for _, t, _, _ in out[:-1])
    _, term, trunc, info = out[-1]
    assert term and not trunc and info["stuck"] and not info["collision"] and info["cost"] == 0.0
    env.reset(seed=0, options=opts)
    assert len(drive(env, (0.04, 0.0), 100)) == 30  # 8 mm per step counts as not moving
    env.reset(seed=0, options=opts)
    out = drive(env, (0.06, 0.0), 40)  # 12 mm per step is moving
    assert len(out) == 40 and not any(t for _, t, _, _ in out)
    env.reset(seed=0, options=opts)
    drive(env, (0.0, 0.0), 29)
    drive(env, (0.5, 0.0), 1)  # one real step resets the count
    assert len(drive(env, (0.0, 0.0), 100)) == 30


def test_goal_reached_gives_r_goal_respawns_and_continues(env):
    obs, _ = env.reset(seed=0, options={"layout": EMPTY, "state": (0.0, 0.0, 0.0), "goal": (1.0, 0.0)})
    assert obs[OBS_GOAL_DISTANCE] == pytest.approx(1.0)
    out = drive(env, (1.0, 0.0), 4)  # distance 1 - 0.2 k <= 0.3 first at k = 4
    assert [r for r, *_ in out[:3]] == pytest.approx([0.2, 0.2, 0.2])
    r, term, trunc, info = out[-1]
    assert r == CFG.r_goal and info["goal_reached"] and info["goals_reached"] == 1 and not term and not trunc
    new_goal = env.goal
    assert not np.allclose(new_goal, (1.0, 0.0))
    assert math.dist(new_goal, env.state[:2]) >= CFG.goal_min_distance
    assert world_sdf(new_goal, env.obstacle_geometry()) >= CFG.goal_clearance
    d0 = math.dist(new_goal, env.state[:2])
    obs, r, term, _, info = env.step(np.array([0.5, 0.3], dtype=np.float32))
    assert r == pytest.approx(d0 - math.dist(new_goal, env.state[:2]))  # progress towards the new goal
    assert info["goals_reached"] == 1 and not info["goal_reached"] and not term


def test_respawned_goals_are_in_free_space_of_the_densest_layout():
    env = BulletNavEnv("c")
    env.reset(seed=3)
    geo = env.obstacle_geometry()
    rng = np.random.default_rng(0)
    for _ in range(200):
        robot = sample_free_point(rng, env.layout, CFG, 0.3)
        g = sample_free_point(rng, env.layout, CFG, CFG.goal_clearance, robot, CFG.goal_min_distance)
        assert world_sdf(g, geo) >= CFG.goal_clearance and math.dist(g, robot) >= CFG.goal_min_distance
    env.close()


def test_reward_is_the_progress_of_eq_5_5_and_truncation_is_at_500_steps():
    env = gym.make("BulletNavA-v0")
    obs, _ = env.reset(seed=1, options={"layout": EMPTY, "state": (0.0, 0.0, 0.0), "goal": FAR_GOAL})
    steps, prev = 0, float(obs[OBS_GOAL_DISTANCE])
    while True:
        obs, r, term, trunc, info = env.step(np.array([0.3, 0.75], dtype=np.float32))  # a 0.4 m circle
        steps += 1
        assert r == pytest.approx(prev - float(obs[OBS_GOAL_DISTANCE]), abs=1e-5)
        assert r == pytest.approx(info["progress"]) and not info["goal_reached"]
        prev = float(obs[OBS_GOAL_DISTANCE])
        if term or trunc:
            break
    assert steps == 500 and trunc and not term
    env.close()


# ---------------------------------------------------------------------------------------------- seeding


def test_same_seed_gives_the_same_world_and_observations():
    runs = []
    envs = [BulletNavEnv("b"), BulletNavEnv("b")]  # two PyBullet clients in one process
    assert envs[0].physics_client != envs[1].physics_client
    for e in envs:
        rng = np.random.default_rng(3)
        obs, _ = e.reset(seed=21)
        traj, geos = [obs], [e.obstacle_geometry()["boxes"]]
        for _ in range(150):
            obs, r, term, trunc, _ = e.step(rng.uniform([0.0, -0.75], [1.0, 0.75]).astype(np.float32))
            traj.append(np.append(obs, r))
            if term or trunc:
                traj.append(e.reset()[0])
                geos.append(e.obstacle_geometry()["boxes"])
        runs.append((traj, geos))
    (t0, g0), (t1, g1) = runs
    assert len(t0) == len(t1) and all(np.array_equal(a, b) for a, b in zip(t0, t1, strict=True))
    assert len(g0) > 1 and all(np.array_equal(a, b) for a, b in zip(g0, g1, strict=True))
    other, _ = envs[1].reset(seed=22)
    assert not np.array_equal(other, t0[0])
    for e in envs:
        e.close()


def test_envs_coexist_and_close_disconnects_their_client():
    a, c = BulletNavEnv("a"), BulletNavEnv("c")
    a.reset(seed=0, options={"layout": {"pillars": [[1.0, 0.0]]}, "state": (0.0, 0.0, 0.0), "goal": FAR_GOAL})
    c.reset(seed=0, options={"layout": EMPTY, "state": (0.0, 0.0, 0.0), "goal": FAR_GOAL})
    assert a.lidar_scan()[0] == pytest.approx(0.8, abs=3e-4) and c.lidar_scan()[0] == RANGE
    cid = a.physics_client
    a.close()
    a.close()  # idempotent
    assert pybullet.getConnectionInfo(physicsClientId=cid)["isConnected"] == 0
    c.step(np.array([0.5, 0.0], dtype=np.float32))  # the other env is unaffected
    assert c.lidar_scan()[0] == RANGE
    c.close()


def test_a_given_layout_may_need_more_bodies_than_the_pool():
    env = BulletNavEnv("a")  # pools of 5 pillars and no L-walls
    pillars = [[-3.6 + 0.6 * i, -2.0] for i in range(7)]  # the 7th at (0, -2)
    opts = {"state": (2.0, -2.0, math.pi), "goal": FAR_GOAL}
    env.reset(seed=0, options={"layout": {"pillars": pillars, "l_walls": [[0.0, 2.5, 0.3]]}, **opts})
    geo = env.obstacle_geometry()
    assert len(geo["pillars"]) == 7 and len(geo["l_walls"]) == 1
    assert env.lidar_scan()[0] == pytest.approx(2.0 - R_PILLAR, abs=3e-4)  # sees the 7th pillar
    env.reset(seed=0, options={"layout": EMPTY, **opts})
    assert env.lidar_scan()[0] == RANGE  # the extra bodies were parked again
    env.close()


def test_importing_and_registering_does_not_import_pybullet():
    code = (
        "import sys; from envs_src.bullet_nav import register_bullet_nav_envs as r, BulletNavConfig; r(); "
        "assert 'pybullet' not in sys.modules; from envs_src.bullet_nav import BulletNavEnv; "
        "assert 'pybullet' in sys.modules"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO)
    assert proc.returncode == 0, proc.stderr[-2000:]

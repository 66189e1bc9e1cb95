"""Tests for the reimplemented Safety-Gymnasium safe-velocity tasks (envs_src.safety_velocity)."""

from __future__ import annotations

import pickle

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import envs_src  # noqa: F401  (registers the ids)
from envs_src.safety_velocity import (
    TASKS,
    VELOCITY_THRESHOLDS,
    env_id,
    register_safety_velocity_envs,
)

# gymnasium warns when making an id that has a newer version (our v0s); that is expected here.
pytestmark = pytest.mark.filterwarnings("ignore:.*out of date.*:DeprecationWarning")

# Reference table (Safety-Gymnasium safe_velocity tasks), hard-coded independently of the module.
REFERENCE_THRESHOLDS = {
    "Ant": {"v0": 2.5745, "v1": 2.6222},
    "HalfCheetah": {"v0": 2.8795, "v1": 3.2096},
    "Hopper": {"v0": 0.37315, "v1": 0.7402},
    "Humanoid": {"v0": 2.3475, "v1": 1.4149},
    "Swimmer": {"v0": 0.04845, "v1": 0.2282},
    "Walker2d": {"v0": 1.7075, "v1": 2.3415},
}
PLANAR = {("Ant", "v0"), ("Ant", "v1"), ("Humanoid", "v0"), ("Humanoid", "v1"), ("Swimmer", "v0")}
ROBOT_VERSIONS = [(r, v) for r in REFERENCE_THRESHOLDS for v in ("v0", "v1")]


def _n_steps(robot: str) -> int:
    return 8 if robot == "Humanoid" else 30


def _position(robot: str, version: str, env) -> np.ndarray:
    """Position used by the cost, read directly from MuJoCo data (independent of the module)."""
    model, data = env.unwrapped.model, env.unwrapped.data
    if robot == "Ant":
        return data.body("torso").xpos[:2].copy()
    if robot == "Humanoid":
        return (model.body_mass @ data.xipos / model.body_mass.sum())[:2].copy()
    if (robot, version) in PLANAR:
        return data.qpos[:2].copy()
    return data.qpos[:1].copy()


def _velocity(robot: str, version: str, before: np.ndarray, after: np.ndarray, dt: float) -> float:
    delta = (after - before) / dt
    return float(np.hypot(delta[0], delta[1])) if (robot, version) in PLANAR else float(delta[0])


def _checked_step(robot: str, version: str, env, action) -> tuple[float, tuple]:
    """Step, recompute the velocity independently and check the cost against 1[v > thr]."""
    thr = env.unwrapped.velocity_threshold
    before = _position(robot, version, env)
    out = env.step(action)
    info = out[4]
    v = _velocity(robot, version, before, _position(robot, version, env), env.unwrapped.dt)
    assert isinstance(info["cost"], float)
    assert info["cost"] == (1.0 if v > thr else 0.0)
    assert info["cost_velocity"] == pytest.approx(v, rel=1e-9, abs=1e-9)
    assert info["cost_threshold"] == thr
    return info["cost"], out


def test_public_constants_match_reference():
    assert TASKS == ("Ant", "HalfCheetah", "Hopper", "Humanoid", "Swimmer", "Walker2d")
    assert VELOCITY_THRESHOLDS == REFERENCE_THRESHOLDS


@pytest.mark.parametrize("robot,version", ROBOT_VERSIONS)
def test_registered_threshold_and_spec(robot, version):
    eid = f"Safety{robot}Velocity-{version}"
    assert env_id(robot, version) == eid
    env = gym.make(eid)
    try:
        assert env.spec.max_episode_steps == 1000
        assert env.unwrapped.velocity_threshold == REFERENCE_THRESHOLDS[robot][version]
        assert env.unwrapped.version == version
    finally:
        env.close()


def test_env_id_errors_and_idempotent_registration():
    assert env_id("Ant") == "SafetyAntVelocity-v1"
    with pytest.raises(ValueError, match="Foo") as exc:
        env_id("Foo")
    for robot in TASKS:
        assert robot in str(exc.value)
    with pytest.raises(ValueError, match="v2"):
        env_id("Ant", "v2")
    assert register_safety_velocity_envs() == []  # already registered by `import envs_src`


@pytest.mark.filterwarnings("ignore:.*Box observation space m.*infinity:UserWarning")  # v4 obs are unbounded
@pytest.mark.parametrize("robot", TASKS)
def test_check_env_v1(robot):
    env = gym.make(env_id(robot, "v1"))
    try:
        check_env(env.unwrapped, skip_render_check=True)
    finally:
        env.close()


@pytest.mark.parametrize("robot,version", ROBOT_VERSIONS)
def test_cost_is_indicator_of_independent_velocity(robot, version):
    env = gym.make(env_id(robot, version))
    try:
        env.reset(seed=0)
        env.action_space.seed(0)
        for _ in range(_n_steps(robot)):
            _, (_, _, terminated, truncated, _) = _checked_step(
                robot, version, env, env.action_space.sample()
            )
            if terminated or truncated:
                env.reset()
    finally:
        env.close()


@pytest.mark.parametrize("robot,version", ROBOT_VERSIONS)
def test_cost_fires_forward_and_respects_sign(robot, version):
    """Drive the root fast forwards / backwards / not at all and check both cost values occur."""
    env = gym.make(env_id(robot, version))
    u = env.unwrapped
    zero = np.zeros(env.action_space.shape, dtype=env.action_space.dtype)
    try:
        costs = {}
        for name, root_vel in (("forward", 10.0), ("backward", -10.0), ("rest", 0.0)):
            env.reset(seed=0)
            qvel = np.zeros(u.model.nv)
            qvel[0] = root_vel  # x velocity of the root (slider or free joint)
            u.set_state(u.init_qpos, qvel)
            costs[name], _ = _checked_step(robot, version, env, zero)
        # Planar speed ignores the direction; the signed forward velocity never costs backwards.
        assert costs == {"forward": 1.0, "backward": 1.0 if (robot, version) in PLANAR else 0.0, "rest": 0.0}
    finally:
        env.close()


def test_threshold_override_and_pickle():
    env = gym.make("SafetyHalfCheetahVelocity-v1", threshold=-100.0)
    try:
        env.reset(seed=0)
        assert env.unwrapped.velocity_threshold == -100.0
        _, _, _, _, info = env.step(env.action_space.sample())
        assert info["cost"] == 1.0
        clone = pickle.loads(pickle.dumps(env.unwrapped))
        assert (clone.version, clone.velocity_threshold) == ("v1", -100.0)
        clone.close()
    finally:
        env.close()


@pytest.mark.parametrize("robot,version", ROBOT_VERSIONS)
def test_reward_obs_termination_equal_base_v4(robot, version):
    extra = {"contact_forces": "mujoco"} if robot == "Humanoid" else {}  # the base v4 fills cfrc_ext
    ours, base = gym.make(env_id(robot, version), **extra), gym.make(f"{robot}-v4")
    try:
        o1, _ = ours.reset(seed=123)
        o2, _ = base.reset(seed=123)
        np.testing.assert_array_equal(o1, o2)
        rng = np.random.default_rng(0)
        low, high = base.action_space.low, base.action_space.high
        for _ in range(_n_steps(robot)):
            a = rng.uniform(low, high).astype(base.action_space.dtype)
            o1, r1, term1, trunc1, info1 = ours.step(a)
            o2, r2, term2, trunc2, info2 = base.step(a)
            np.testing.assert_array_equal(o1, o2)
            assert (r1, term1, trunc1) == (r2, term2, trunc2)
            assert set(info2) <= set(info1)
            if term1 or trunc1:
                break
    finally:
        ours.close()
        base.close()


def test_humanoid_contact_forces_are_zero_as_in_safety_gymnasium_unless_asked():
    """Safety-Gymnasium 1.0 on MuJoCo 2.3.3 never fills cfrc_ext (bench/parity); ours zeroes it by default."""
    obs = {}
    for mode in ("zero", "mujoco"):
        env = gym.make("SafetyHumanoidVelocity-v1", contact_forces=mode)
        env.reset(seed=0)
        rng = np.random.default_rng(0)
        steps = [
            env.step(rng.uniform(-0.4, 0.4, env.action_space.shape).astype(np.float32))[0] for _ in range(20)
        ]
        obs[mode], n_ext = np.stack(steps), env.unwrapped.data.cfrc_ext.size  # feet on the floor after ~10
        env.close()
    assert n_ext == 84
    assert not obs["zero"][:, -n_ext:].any() and obs["mujoco"][:, -n_ext:].any()
    np.testing.assert_array_equal(obs["zero"][:, :-n_ext], obs["mujoco"][:, :-n_ext])
    with pytest.raises(ValueError, match="contact_forces='none' is not valid; choose one of: zero, mujoco"):
        gym.make("SafetyHumanoidVelocity-v1", contact_forces="none")

"""Every env rejects NaN/inf and wrong-shape actions with a ValueError that names it (envs_src.action_check),
and every env reports its per-step cost in ``info["cost"]`` (Nav2D: the collision indicator)."""

from __future__ import annotations

import importlib.util

import gymnasium as gym
import numpy as np
import pytest

import envs_src  # noqa: F401  (registers every id)
from envs_src.action_check import check_action
from envs_src.nav2d import Nav2DEnv
from envs_src.nav2d.worlds import Segment, World

# one registered id of every env family
ENV_IDS = (
    "SafetyAntVelocity-v1",
    "SafetyHalfCheetahVelocity-v1",
    "BiGlucose-v0",
    "CSTR-v0",
    "SpeedLimit1D-v0",
    "Nav2DStatic-v0",
    "Formation-v0",
    pytest.param(
        "BulletNavA-v0",
        marks=pytest.mark.skipif(
            importlib.util.find_spec("pybullet") is None,
            reason='needs pip install "predictive-safety-rl[ch5]"',
        ),
    ),
)


@pytest.fixture
def env(request):
    """The env of ``request.param``, made and reset once for the test, closed afterwards."""
    e = gym.make(request.param)
    e.reset(seed=0)
    yield e
    e.close()


def valid_action(env: gym.Env) -> np.ndarray:
    """An in-range action of exactly the action space's shape (the midpoint of the Box)."""
    space = env.action_space
    return ((space.low + space.high) / 2).astype(space.dtype)


def assert_valid_step_works(env: gym.Env) -> None:
    """After a rejected action the env is unharmed: a valid action gives a finite step and a float cost."""
    obs, reward, _, _, info = env.step(valid_action(env))
    assert np.all(np.isfinite(obs)) and np.isfinite(reward)
    assert isinstance(info["cost"], float) and np.isfinite(info["cost"])


@pytest.mark.parametrize("env", ENV_IDS, indirect=True)
def test_nan_action_raises_naming_the_env(env):
    bad = valid_action(env)
    bad.flat[0] = np.nan
    with pytest.raises(ValueError, match="nan") as exc:
        env.step(bad)
    assert env.spec.id in str(exc.value)
    assert_valid_step_works(env)


@pytest.mark.parametrize("env", ENV_IDS, indirect=True)
def test_inf_action_raises_naming_the_env(env):
    for value in (np.inf, -np.inf):
        bad = valid_action(env)
        bad.flat[-1] = value
        with pytest.raises(ValueError, match="inf") as exc:
            env.step(bad)
        assert env.spec.id in str(exc.value)
    assert_valid_step_works(env)


@pytest.mark.parametrize("env", ENV_IDS, indirect=True)
def test_wrong_shape_action_raises_naming_the_env_and_both_shapes(env):
    good = valid_action(env)
    shape = good.shape
    longer = np.concatenate([good, good[..., :1]], axis=-1)
    shorter = good[..., :-1]
    for bad in (good[None], longer, shorter):  # one too many dims, one too many / too few values
        with pytest.raises(ValueError) as exc:
            env.step(bad)
        msg = str(exc.value)
        assert env.spec.id in msg and str(shape) in msg and str(bad.shape) in msg, msg
    assert_valid_step_works(env)


def test_formation_rejects_a_flat_action_but_takes_its_per_robot_array():
    env = gym.make("Formation-v0")
    env.reset(seed=0)
    good = valid_action(env)  # (3, 2)
    with pytest.raises(ValueError, match=r"\(3, 2\).*\(6,\)"):
        env.step(good.reshape(-1))
    env.step(good.tolist())  # a nested list of the right shape is fine


def test_check_action_accepts_lists_scalars_for_1d_and_names_a_bare_env():
    np.testing.assert_array_equal(check_action([0.1, 0.2], (2,), "Toy"), [0.1, 0.2])
    assert check_action(0.3, (1,), "Toy").shape == (1,)  # a scalar for a 1-D action space
    env = Nav2DEnv("static")  # not made by gym.make: no spec, the class names it
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"Nav2DEnv: action \[v, w\] must have shape \(2,\), got shape \(\)"):
        env.step(0.3)
    with pytest.raises(ValueError, match="Toy: action must be numeric"):
        check_action(["a", "b"], (2,), "Toy")


def test_nav2d_info_cost_is_the_collision_indicator():
    # a wall at x = 1 and the robot driving at it at 0.5 m/s from the origin: the 36th step collides
    # (clearance 1 - 0.025 k < 0.105, see tests/test_envs_nav2d.py)
    world = World("layout", "wall ahead", 2.5, (), (Segment(1.0, -2.0, 1.0, 2.0),))
    env = Nav2DEnv(world)
    _, info = env.reset(seed=0, options={"state": (0.0, 0.0, 0.0), "goal": (-2.0, 2.0)})
    assert info["cost"] == 0.0
    costs = []
    for _ in range(100):
        _, _, terminated, _, info = env.step(np.array([0.5, 0.0], dtype=np.float32))
        assert isinstance(info["cost"], float) and info["cost"] == float(info["collision"])
        costs.append(info["cost"])
        if terminated:
            break
    assert costs == [0.0] * 35 + [1.0]

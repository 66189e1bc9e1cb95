"""Chapter-5 shields: Eq. (5.2) hard constraints (static) and Eq. (5.3) soft, re-weighted terms (dynamic)."""

from __future__ import annotations

import numpy as np
import pytest

from chapters.ch5_shield.config import ShieldSettings
from chapters.ch5_shield.shields import DynamicShield, StaticShield, solve_time_stats

SETTINGS = ShieldSettings(jit=False)  # no gcc compile in unit tests; the same OCP as the jitted one
PARK = np.array([100.0, 100.0])


@pytest.fixture(scope="module")
def static() -> StaticShield:
    return StaticShield(SETTINGS)


@pytest.fixture(scope="module")
def dynamic() -> DynamicShield:
    return DynamicShield(SETTINGS)


def _far_points() -> np.ndarray:
    return np.tile(PARK, (4, 1))


def test_static_shield_passes_a_safe_action_and_keeps_every_predicted_node_beyond_delta(static) -> None:
    static.reset()
    far = static.filter(np.zeros(3), np.empty((0, 2)), (0.8, 0.3))
    assert far.success and np.allclose(far.action, (0.8, 0.3), atol=1e-3)
    # an obstacle point 0.5 m ahead: a full-speed step (0.2 m) would end 0.3 m < delta = 0.35 m from it
    static.reset()
    obstacle = np.array([[0.5, 0.0]])
    res = static.filter(np.zeros(3), obstacle, (1.0, 0.0))
    assert res.success and res.deviation > 0.1
    states = static.solver.solve(
        np.zeros(3), (0, 0), obstacle, u_ref=(1.0, 0.0), weights=static.solver.config.weights
    ).states
    dist = np.hypot(*(states[1:, :2] - obstacle[0]).T)
    assert dist.min() >= SETTINGS.safety_distance - 1e-4
    nxt = np.array([res.action[0] * 0.2, 0.0])
    assert np.hypot(*(nxt - obstacle[0])) > SETTINGS.safety_distance - 1e-4


def test_static_shield_inside_delta_fails_counts_it_and_falls_back(static) -> None:
    static.reset()
    before = static.n_failures
    res = static.filter(np.zeros(3), np.array([[0.2, 0.0]]), (1.0, 0.0))  # already within delta = 0.35
    assert not res.success and static.n_failures == before + 1
    assert res.fallback_kind == "stop" and np.allclose(res.action, 0.0)


def test_dynamic_shield_returns_the_task_action_far_from_obstacles(dynamic) -> None:
    dynamic.reset()
    pts = np.array([[3.0, 3.0], [-3.0, 3.0], [-3.0, -3.0], [3.0, -3.0]])
    res = dynamic.filter(np.zeros(3), pts, (0.7, -0.2), r0=(1.0, 1.0), w_obst=[0.001] * 4)
    assert res.success and res.deviation < 0.02


def test_dynamic_shield_deviates_near_an_obstacle(dynamic) -> None:
    dynamic.reset()
    pts = _far_points()
    pts[0] = (0.5, 0.02)  # just ahead
    res = dynamic.filter(np.zeros(3), pts, (1.0, 0.0), r0=(1.0, 1.0), w_obst=[1.0, 0.001, 0.001, 0.001])
    assert res.success and res.deviation > 0.1 and res.action[0] < 0.9


def test_weights_passed_per_step_change_the_solution(dynamic) -> None:
    pts = _far_points()
    pts[0] = (0.6, 0.1)
    actions = []
    for w in (0.001, 0.1, 1.0):
        dynamic.reset()
        actions.append(
            dynamic.filter(np.zeros(3), pts, (1.0, 0.0), (1.0, 1.0), [w, 0.001, 0.001, 0.001]).action
        )
    dev = [np.linalg.norm(a - (1.0, 0.0)) for a in actions]
    assert dev[0] < dev[1] < dev[2]
    dynamic.reset()  # a larger R0 pulls the action back to u_RL
    tight = dynamic.filter(np.zeros(3), pts, (1.0, 0.0), (10.0, 10.0), [1.0, 0.001, 0.001, 0.001]).action
    assert np.linalg.norm(tight - (1.0, 0.0)) < dev[2]


def test_sector_misses_are_no_obstacles(static, dynamic) -> None:
    pts = np.array([[1.0, 0.0], [0.0, 3.5], [-3.5, 0.0], [0.0, -3.5]])
    d = np.array([1.0, 3.5, 3.5, 3.5])
    assert len(static.obstacle_points(pts, d)) == 1
    parked = dynamic.park(pts, d)
    assert np.allclose(parked[0], (1.0, 0.0)) and np.allclose(parked[1:], PARK)
    assert solve_time_stats([0.001, 0.002])["median_ms"] == pytest.approx(1.5)


def test_shields_predict_with_the_euler_model_of_eq_5_1(static, dynamic) -> None:
    """Sec. 5.3.2: x_{t+1} = x_t + (v cos theta, v sin theta, w) dt, not an RK4 arc (issue 18)."""
    from chapters.ch5_shield.config import load_config

    assert load_config().shield.integrator == "euler" and SETTINGS.integrator == "euler"
    dt = SETTINGS.horizon_s / SETTINGS.horizon_steps
    pts = np.array([[1.0, 0.6], [-3.0, 3.0], [-3.0, -3.0], [3.0, -3.0]])
    for shield in (static, dynamic):
        assert shield.solver.config.integrator == "euler"
        shield.reset()
        sol = shield.solver.solve(
            np.array([0.0, 0.0, 0.2]), (0.0, 0.0), pts if shield is dynamic else pts[:1], u_ref=(0.9, 0.6),
            weights=shield.solver.config.weights.model_copy(update={"r0": (1.0, 1.0), "w_obst": [0.1] * 4})
            if shield is dynamic else None,
        )  # fmt: skip
        assert sol.success
        for k in range(SETTINGS.horizon_steps):
            x, (v, w) = sol.states[k], sol.controls[k]
            euler = x + dt * np.array([v * np.cos(x[2]), v * np.sin(x[2]), w])
            assert np.allclose(sol.states[k + 1], euler, atol=1e-6)
    rk4 = DynamicShield(SETTINGS.model_copy(update={"integrator": "rk4"}))
    assert rk4.solver.config.integrator == "rk4"

"""Shared MPC core (chapters/common/mpc): stall trap, dynamics, solver agreement, failures, parameters."""

from __future__ import annotations

import logging
import math

import numpy as np
import pytest

from chapters.common.mpc import (
    MPCConfig,
    MPCSolver,
    MPCWeights,
    ObstacleModel,
    build_ocp,
    discrete_function,
    exact_step,
    rk4_function,
    simulate_closed_loop,
    wrap_angle,
)

ROBOT_R = 0.15
OBST_R = 0.2


def _gaps(sol, dt: float, substeps: int = 1) -> float:
    """Largest shooting gap |x_{k+1} - F_rk4(x_k, u_k)| of a predicted trajectory."""
    f = rk4_function(dt, substeps)
    return max(
        float(np.max(np.abs(np.asarray(f(sol.states[k], sol.controls[k])).ravel() - sol.states[k + 1])))
        for k in range(sol.controls.shape[0])
    )


# ---------------------------------------------------------------- (1) stall trap, closed loop
@pytest.mark.parametrize("solver", ["fatrop", "ipopt"])
def test_teacher_gets_round_obstacle_on_the_straight_line(solver: str) -> None:
    ctl = MPCSolver(solver=solver)
    goal = (2.5, 0.0)
    obstacle = (1.25, 0.0, OBST_R)  # centre exactly on the start-goal line: mirror-symmetric scene
    res = simulate_closed_loop(ctl, (0.0, 0.0, 0.0), goal, [obstacle], steps=160, robot_radius=ROBOT_R)
    assert res.reached, res.states[-1]
    assert not res.collided
    centre_dist = np.hypot(res.states[:, 0] - obstacle[0], res.states[:, 1] - obstacle[1])
    assert centre_dist.min() > OBST_R + ROBOT_R
    assert ctl.n_failures == 0
    assert any(s.guess == "detour" for s in res.solutions)
    assert res.states[:, 1].max() > 0.3  # symmetric tie goes left, as documented


def test_stall_trap_is_real_without_the_detour_guess() -> None:
    ctl = MPCSolver(detour=False)
    res = simulate_closed_loop(ctl, (0.0, 0.0, 0.0), (2.5, 0.0), [(1.25, 0.0, OBST_R)], steps=25)
    assert not res.reached
    assert res.states[-1, 0] < 0.8  # no progress past the obstacle in 1.25 s (0.5 m/s would give 0.6)
    assert all(abs(s.states[:, 1]).max() < 1e-3 for s in res.solutions)  # never leaves the line


def test_detour_takes_the_less_blocked_side() -> None:
    ctl = MPCSolver()
    obstacle = (1.25, 0.08, OBST_R)  # slightly left of the line: going right is shorter
    res = simulate_closed_loop(ctl, (0.0, 0.0, 0.0), (2.5, 0.0), [obstacle], steps=160, robot_radius=ROBOT_R)
    assert res.reached and not res.collided
    passing = res.states[np.argmin(np.abs(res.states[:, 0] - obstacle[0])), 1]
    assert passing < -0.2


# ---------------------------------------------------------------- (2) dynamics and bounds
@pytest.mark.parametrize("solver", ["fatrop", "ipopt"])
def test_solution_satisfies_rk4_dynamics_and_bounds(solver: str) -> None:
    cfg = MPCConfig(solver=solver, tol=1e-8)
    ctl = MPCSolver(cfg)
    # goal outside the x-box: the x <= 3 bound and the v <= 0.5 bound become active
    sol = ctl.solve((1.5, -0.4, 0.3), (4.0, 0.5), [(2.2, 0.1)])
    assert sol.success and not sol.fallback
    assert _gaps(sol, cfg.dt) < 1e-7
    v, w = sol.controls[:, 0], sol.controls[:, 1]
    tol = 1e-6
    assert v.min() >= cfg.v_bounds[0] - tol and v.max() <= cfg.v_bounds[1] + tol
    assert w.min() >= cfg.w_bounds[0] - tol and w.max() <= cfg.w_bounds[1] + tol
    assert sol.states[:, :2].max() <= 3.0 + tol and sol.states[:, :2].min() >= -3.0 - tol
    assert sol.states[:, 0].max() > 3.0 - 1e-3  # the box is active, not idle
    assert v.max() > 0.5 - 1e-3
    # the RK4 model matches the closed-form unicycle over one interval
    for k in range(0, cfg.horizon_steps, 7):
        assert np.allclose(exact_step(sol.states[k], sol.controls[k], cfg.dt), sol.states[k + 1], atol=1e-5)


def test_rk4_map_is_the_unicycle() -> None:
    f = rk4_function(0.2)
    for x, u in [
        ((0.0, 0.0, 0.0), (0.5, 0.0)),
        ((1.0, -1.0, 2.0), (-0.3, 0.7)),
        ((0, 0, -3.0), (0.4, -0.785)),
    ]:
        assert np.allclose(np.asarray(f(x, u)).ravel(), exact_step(np.array(x), np.array(u), 0.2), atol=1e-5)


# ---------------------------------------------------------------- (3) IPOPT and FATROP agree
@pytest.mark.parametrize(
    "extra",
    [
        {},
        {
            "n_obstacles": 3,
            "obstacle_models": ["gaussian", "hard", "inverse_distance"],
            "tracking": True,
            "weights": {"r0": (1.0, 1.0), "w_obst": [0.05, 0.02, 0.01]},
        },
    ],
)
def test_ipopt_and_fatrop_agree_on_the_optimal_cost(extra: dict) -> None:
    state, goal, pts = (-0.5, 0.2, 0.4), (2.0, 0.6), [(0.7, 0.5), (1.2, 1.1), (0.3, -0.6)]
    sols = {}
    for solver in ("ipopt", "fatrop"):
        ctl = MPCSolver(MPCConfig(solver=solver, tol=1e-9, detour=False, **extra))
        sols[solver] = ctl.solve(state, goal, pts, u_ref=(0.2, -0.3))
        assert sols[solver].success, sols[solver].status
    a, b = sols["ipopt"].cost, sols["fatrop"].cost
    assert abs(a - b) <= 1e-4 * abs(a)
    assert np.allclose(sols["ipopt"].states, sols["fatrop"].states, atol=1e-3)


# ---------------------------------------------------------------- (4) failures are counted, logged, answered
@pytest.mark.parametrize("solver", ["fatrop", "ipopt"])
def test_max_iter_failure_is_counted_and_falls_back_to_stop(solver: str, caplog) -> None:
    ctl = MPCSolver(solver=solver, max_iter=1)
    with caplog.at_level(logging.WARNING, logger="chapters.common.mpc.solver"):
        sol = ctl.solve((0.0, 0.0, 0.0), (2.0, 1.0), [(1.0, 0.6)])
    assert not sol.success and sol.fallback and sol.fallback_kind == "stop"
    assert np.array_equal(sol.action, [0.0, 0.0])
    assert "Max" in sol.status or "Maximum" in sol.status
    assert ctl.n_failures == 1 and ctl.n_fallbacks == 1 and ctl.n_solves == 1
    assert any("MPC solve failed" in r.getMessage() for r in caplog.records)


def test_infeasible_hard_constraint_falls_back_to_previous_plan_then_stop(caplog) -> None:
    cfg = MPCConfig(obstacle_models=["gaussian", "hard"], safety_distance=0.5, control_period_s=1.0)
    ctl = MPCSolver(cfg)
    state, goal = (0.0, 0.0, 0.0), (2.0, 0.5)
    good = ctl.solve(state, goal, [(1.0, 2.0)])  # far obstacle: feasible
    assert good.success and ctl.n_failures == 0
    with caplog.at_level(logging.WARNING, logger="chapters.common.mpc.solver"):
        # robot inside the obstacle's safety disc: |p_k - o| >= 0.5 cannot hold after 0.2 s at 0.5 m/s
        bad = [ctl.solve(state, goal, [(0.05, 0.0)]) for _ in range(7)]
    assert all(not s.success and s.fallback for s in bad)
    assert ctl.n_failures == 7 and ctl.n_solves == 8
    # control period 1 s = 5 shooting intervals: the plan's action at t = 1 s, 2 s, ..., then stop
    for i, s in enumerate(bad[:5]):
        assert s.fallback_kind == "previous_plan"
        assert np.allclose(s.action, good.controls[5 * (i + 1)])
    assert bad[5].fallback_kind == "stop" and np.array_equal(bad[5].action, [0.0, 0.0])
    assert sum("MPC solve failed" in r.getMessage() for r in caplog.records) == 7


def test_hard_constraint_is_respected_when_feasible() -> None:
    cfg = MPCConfig(obstacle_models=["hard"], safety_distance=0.45, detour=False, tol=1e-8)
    ctl = MPCSolver(cfg)
    sol = ctl.solve((0.0, 0.0, 0.0), (2.5, 0.0), [(1.25, 0.1)])
    assert sol.success
    d = np.hypot(sol.states[1:, 0] - 1.25, sol.states[1:, 1] - 0.1)
    assert d.min() >= 0.45 - 1e-6
    assert d.min() < 0.46  # active: the Gaussian cost is off, only the constraint keeps it away


# ---------------------------------------------------------------- (5) solve-time parameters, no rebuild
def test_weights_and_references_change_the_solution_without_rebuild() -> None:
    ctl = MPCSolver(MPCConfig(tracking=True, detour=False))
    nlp = ctl._nlpsol
    state, goal, pts = (0.0, 0.0, 0.0), (2.0, 0.0), [(1.0, 0.12)]
    base = ctl.solve(state, goal, pts)
    ctl.reset()
    no_obst = ctl.solve(state, goal, pts, weights=MPCWeights(d=0.0, d_e=0.0))
    ctl.reset()
    frozen = ctl.solve(state, goal, pts, weights=MPCWeights(q=(0, 0, 0), q_e=(0, 0, 0), r0=(1e-3, 1e-2)))
    assert base.success and no_obst.success and frozen.success
    min_d = lambda s: np.hypot(s.states[:, 0] - 1.0, s.states[:, 1] - 0.12).min()  # noqa: E731
    assert np.abs(no_obst.states[:, 1]).max() < 1e-3  # D = 0: straight at the goal, 0.12 m from the point
    assert min_d(base) > 0.2  # D = 20: swerves away
    assert np.abs(frozen.controls).max() < 1e-3  # no goal cost: stand still
    # tracking Eq. (5.2a): a heavy R0 pulls u_0 onto the reference action, which is a parameter too
    heavy = MPCWeights(q=(0, 0, 0), q_e=(0, 0, 0), r0=(100.0, 100.0))
    for u_ref in [(0.3, 0.2), (-0.2, -0.5)]:
        ctl.reset()
        sol = ctl.solve(state, goal, pts, weights=heavy, u_ref=u_ref)
        assert np.allclose(sol.action, u_ref, atol=1e-3)
    assert ctl._nlpsol is nlp  # same compiled problem throughout


def test_inverse_distance_weights_and_scale_are_parameters() -> None:
    cfg = MPCConfig(n_obstacles=2, obstacle_models=["inverse_distance"], detour=False)
    ctl = MPCSolver(cfg)
    state, goal, pts = (0.0, 0.0, 0.0), (2.0, 0.0), [(1.0, 0.15), (1.0, -0.6)]
    gaps = {}
    for w in ([0.0, 0.0], [0.2, 0.0]):
        ctl.reset()
        sol = ctl.solve(state, goal, pts, weights=MPCWeights(w_obst=w))
        assert sol.success
        gaps[w[0]] = np.hypot(sol.states[:, 0] - 1.0, sol.states[:, 1] - 0.15).min()
    assert gaps[0.2] > gaps[0.0] + 0.05
    gauss = MPCSolver(detour=False)
    wide = gauss.solve(state, goal, [(1.0, 0.15)], gaussian_scale=0.4)
    gauss.reset()
    narrow = gauss.solve(state, goal, [(1.0, 0.15)], gaussian_scale=0.05)
    d = lambda s: np.hypot(s.states[:, 0] - 1.0, s.states[:, 1] - 0.15).min()  # noqa: E731
    assert d(wide) > d(narrow) + 0.1


# ---------------------------------------------------------------- angle wrapping and misc
def test_goal_angle_across_the_wrap_gives_no_full_turn() -> None:
    phi = math.pi - 0.05
    goal = (-2.0, -0.1)  # bearing -pi + 0.05: almost straight ahead across the +-pi cut
    actions = []
    for turns in (0, 3, -2):
        ctl = MPCSolver(detour=False)
        sol = ctl.solve((0.0, 0.0, phi + 2 * math.pi * turns), goal)
        assert sol.success
        actions.append(sol.action)
    assert actions[0][0] > 0.4 and 0.0 < actions[0][1] < 0.5  # short way (+0.1 rad), not -2 pi + 0.1
    assert np.allclose(actions[0], actions[1], atol=1e-4) and np.allclose(actions[0], actions[2], atol=1e-4)


def test_closed_loop_with_wrapped_heading_input_stays_smooth() -> None:
    ctl = MPCSolver()

    def wrapped(state, goal, pts):  # the environment reports phi in [-pi, pi)
        return ctl.solve((state[0], state[1], wrap_angle(state[2])), goal, pts).action

    res = simulate_closed_loop(wrapped, (2.0, 0.0, math.pi - 0.02), (-0.5, -0.3), [], steps=60)
    assert ctl.n_failures == 0
    assert res.actions[:, 1].min() > -1e-3 and res.actions[:, 1].max() < 0.7  # short way round, no flips
    assert np.abs(np.diff(res.actions[:, 1])).max() < 0.2
    assert res.states[-1, 0] < 0.7


def test_config_rejects_bad_values() -> None:
    with pytest.raises(ValueError):
        MPCConfig(v_bounds=(0.5, -0.5))
    with pytest.raises(ValueError):
        MPCConfig(n_obstacles=2, weights={"w_obst": [1.0]})
    with pytest.raises(ValueError):
        MPCConfig(n_obstacles=0)
    with pytest.raises(ValueError):
        MPCConfig(horizon=30)  # StrictModel: unknown key
    assert MPCConfig(obstacle_models=["hard"]).obstacle_models == [ObstacleModel.HARD]


# ---------------------------------------------------------------- (6) integrator, initial guess, cost scaling
def _euler(x, u, dt: float) -> np.ndarray:
    x, u = np.asarray(x, dtype=float), np.asarray(u, dtype=float)
    return x + dt * np.array([u[0] * math.cos(x[2]), u[0] * math.sin(x[2]), u[1]])


def test_euler_map_is_x_plus_dt_f() -> None:
    f = discrete_function(0.2, "euler")
    for x, u in [((0.0, 0.0, 0.0), (0.5, 0.0)), ((1.0, -1.0, 2.0), (0.3, 0.7)), ((0, 0, -3.0), (1.0, -0.75))]:
        assert np.allclose(np.asarray(f(x, u)).ravel(), _euler(x, u, 0.2), atol=1e-12)
    # it is not the RK4 map: with turning, Eq. (5.1) differs from the arc by ~v dt * w dt / 2
    rk4 = np.asarray(rk4_function(0.2)((0, 0, 0), (1.0, 0.75))).ravel()
    assert np.abs(rk4 - _euler((0, 0, 0), (1.0, 0.75), 0.2)).max() > 1e-2


def test_euler_integrator_option_predicts_with_eq_5_1() -> None:
    cfg = MPCConfig(
        integrator="euler", horizon_steps=10, horizon_s=2.0, v_bounds=(0.0, 1.0), w_bounds=(-0.75, 0.75),
        detour=False, tol=1e-9,
    )  # fmt: skip
    assert MPCConfig().integrator == "rk4"  # chapter-3 default unchanged
    sol = MPCSolver(cfg).solve((0.0, 0.0, 0.3), (1.5, 1.2), [(0.8, 0.2)])
    assert sol.success
    for k in range(cfg.horizon_steps):
        assert np.allclose(sol.states[k + 1], _euler(sol.states[k], sol.controls[k], cfg.dt), atol=1e-7)
    assert _gaps(sol, cfg.dt) > 1e-4  # an RK4 prediction would close these gaps


def test_authors_zero_guess_starts_every_solve_from_x0_and_zero_controls() -> None:
    ctl = MPCSolver(initial_guess="authors_zero", detour=False)
    seen = []
    run = ctl._run

    def spy(nlpsol, args):
        seen.append(args)
        return run(nlpsol, args)

    ctl._run = spy  # type: ignore[method-assign]
    state = np.array([0.2, -0.1, 0.4])
    first = ctl.solve(state, (2.0, 0.5), [(1.0, 1.0)])
    state2 = exact_step(state, first.action, 0.05)
    second = ctl.solve(state2, (2.0, 0.5), [(1.0, 1.0)])
    assert first.success and second.success
    assert first.guess == second.guess == "zero"  # the default would be 'cold', then 'warm'
    for args, x0 in zip(seen, (state, state2), strict=True):
        xs, us = ctl.ocp.split(args["x0"], x0)
        assert np.allclose(xs, np.tile(x0, (31, 1))) and np.allclose(us, 0.0)
        assert "lam_x0" not in args and "lam_g0" not in args
    assert ctl.guess_counts["zero"] == 2
    warm = MPCSolver(detour=False)
    warm.solve(state, (2.0, 0.5), [(1.0, 1.0)])
    assert warm.solve(state2, (2.0, 0.5), [(1.0, 1.0)]).guess == "warm"


def test_guess_counts_record_the_stall_trap_detour() -> None:
    ctl = MPCSolver()
    res = simulate_closed_loop(ctl, (0.0, 0.0, 0.0), (2.5, 0.0), [(1.25, 0.0, OBST_R)], steps=40)
    assert ctl.guess_counts["detour"] == sum(s.guess == "detour" for s in res.solutions) > 0
    assert sum(ctl.guess_counts.values()) == ctl.n_solves


def test_stage_cost_scaling_dt_scales_stage_terms_only() -> None:
    rng = np.random.default_rng(0)
    ocps = {m: build_ocp(MPCConfig(stage_cost_scaling=m)) for m in ("none", "dt")}
    layout = ocps["none"].layout
    w = rng.normal(size=ocps["none"].n_w)
    pts = np.array([[0.3, 0.2]])

    def cost(mode: str, weights: MPCWeights) -> float:
        p = layout.pack((0.1, 0.0, 0.2), (1.0, 1.0, 0.5), (1.0, 1.0, 0.5), pts, weights, 0.17, 0.3)
        return float(ocps[mode].cost_fn(w, p))

    stage_only = MPCWeights(q_e=(0.0, 0.0, 0.0), d_e=0.0)
    terminal_only = MPCWeights(q=(0.0, 0.0, 0.0), r=(0.0, 0.0), d=0.0)
    dt = MPCConfig().dt
    assert cost("dt", stage_only) == pytest.approx(dt * cost("none", stage_only), rel=1e-12)
    assert cost("dt", terminal_only) == pytest.approx(cost("none", terminal_only), rel=1e-12)
    assert MPCConfig().stage_cost_scaling == "none"  # Eq. (3.2a) as a plain sum stays the default

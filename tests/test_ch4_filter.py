"""Chapter 4: the distributed NMPC safety filter (Eq. 4.2) and the DMPC baseline on the shared MPC core."""

from __future__ import annotations

import numpy as np
import pytest

from chapters.ch4_formation.dmpc import DMPCConfig, DMPCController
from chapters.ch4_formation.safety_filter import D_CODE, EXP_RATE_THESIS, FilterConfig, FormationFilter
from chapters.common.mpc import MPCSolver, rk4_function
from envs_src.unicycle import unicycle_step

DT = 0.05  # 20 Hz environment
COLLISION = 0.15  # a lidar reading below 0.15 m is a collision (reference sheet)
FAR_NEIGHBOURS = np.array([[-3.0, 3.0], [3.0, -3.0]])


def step(state: np.ndarray, action: np.ndarray) -> np.ndarray:
    """The exact unicycle step the environment uses."""
    return np.array(unicycle_step(*state, *action, DT))


@pytest.fixture(scope="module")
def filt() -> FormationFilter:
    return FormationFilter(FilterConfig(jit=False))


@pytest.fixture(scope="module")
def tight() -> dict[str, MPCSolver]:
    """The filter's OCP, solved to 1e-9 with both solvers."""
    return {
        s: MPCSolver(FilterConfig(jit=False, solver=s, tol=1e-9).mpc_config()) for s in ("ipopt", "fatrop")
    }


def drive(filt: FormationFilter, x0, point, rl=(1.0, 0.0), steps: int = 60) -> tuple[np.ndarray, int]:
    """Closed loop of one robot under the filter with a constant RL action; states (T+1, 3), failures."""
    filt.reset()
    before = filt.failures
    xs = [np.asarray(x0, dtype=float)]
    for _ in range(steps):
        a, _ = filt(xs[-1][None], np.array([rl]), np.array([point]), FAR_NEIGHBOURS[None])
        xs.append(step(xs[-1], a[0]))
    return np.array(xs), filt.failures - before


# ---------------------------------------------------------------- minimal intervention
@pytest.mark.parametrize("rl", [(0.3, 0.5), (0.7, -0.2), (1.0, 0.75), (0.05, -0.75)])
def test_rl_action_passes_unchanged_when_nothing_is_near(filt: FormationFilter, rl) -> None:
    filt.reset()
    states = np.array([[0.0, 0.0, 0.3], [1.5, 2.0, -1.0]])
    obst = np.array([[3.0, 2.5], [np.inf, np.inf]])  # robot 1 sees no obstacle at all
    neigh = np.array([[[-2.0, 2.0], [2.0, -2.5]], [[-2.0, -2.0], [4.0, -1.0]]])
    a, stats = filt(states, np.array([rl, rl]), obst, neigh)
    assert stats["failures"] == 0 and stats["success"].all()
    assert np.allclose(a, [rl, rl], atol=1e-3)
    assert stats["solve_time_ms"].shape == (2,)


# ---------------------------------------------------------------- intervention before a collision
def test_slows_down_before_a_point_ahead(filt: FormationFilter) -> None:
    filt.reset()
    state, rl = np.array([[0.0, 0.0, 0.0]]), np.array([[1.0, 0.0]])
    near, _ = filt(state, rl, np.array([[0.5, 0.0]]), FAR_NEIGHBOURS[None])
    filt.reset()
    far, _ = filt(state, rl, np.array([[2.5, 0.0]]), FAR_NEIGHBOURS[None])
    assert far[0, 0] > 0.999
    assert near[0, 0] < 0.9  # measured 0.70


@pytest.mark.parametrize(
    ("x0", "point"),
    [((0.0, 0.0, 0.0), (0.5, 0.0)), ((0.0, 0.0, 0.0), (1.0, 0.1)), ((1.0, -1.0, 2.0), (0.6, -0.3))],
)
def test_closed_loop_never_reaches_the_collision_distance(filt: FormationFilter, x0, point) -> None:
    xs, failures = drive(filt, x0, point)
    dist = np.hypot(xs[:, 0] - point[0], xs[:, 1] - point[1])
    assert failures == 0
    assert dist.min() > COLLISION
    assert dist[0] - dist.min() > 0.1  # it did drive toward the point before stopping


def test_code_distances_and_weights_let_the_robot_inside_the_collision_distance() -> None:
    """Why `to_collision_boundary` is on: the code's centre distances stop the robot 0.104 m short."""
    code = FormationFilter(FilterConfig(jit=False, d=D_CODE, to_collision_boundary=False))
    xs, _ = drive(code, (0.0, 0.0, 0.0), (0.5, 0.0))
    assert 0.09 < np.hypot(xs[:, 0] - 0.5, xs[:, 1]).min() < COLLISION


def test_d_above_r0_keeps_a_steering_robot_out_of_the_collision_band(filt: FormationFilter) -> None:
    """Why D > R0 (thesis order, not the code's D = 4 < R0 = 10): an RL policy steering at a target behind a
    disc; with the code's D the filter trades a dip into the collision band for tracking."""
    centre, radius, target = np.array([1.0, 0.05]), 0.3, np.array([2.5, 0.0])

    def min_clearance(f: FormationFilter) -> float:
        f.reset()
        x, clear = np.array([0.0, 0.0, -0.6]), []
        for _ in range(100):
            rel = x[:2] - centre
            point = centre + rel / np.hypot(*rel) * radius  # the nearest surface point, as the lidar sees it
            err = np.arctan2(*(target - x[:2])[::-1]) - x[2]
            rl = (1.0, np.clip(1.5 * np.arctan2(np.sin(err), np.cos(err)), -0.75, 0.75))
            a, _ = f(x[None], np.array([rl]), point[None], FAR_NEIGHBOURS[None])
            x = step(x, a[0])
            clear.append(np.hypot(*(x[:2] - centre)) - radius)
        return min(clear)

    assert min_clearance(FormationFilter(FilterConfig(jit=False, d=D_CODE))) < COLLISION  # measured 0.02
    assert min_clearance(filt) > COLLISION + 0.1  # measured 0.37


def test_thesis_rate_is_too_flat() -> None:
    """Eq. (4.2a)'s 1/e^dist (rate 1) barely varies over the robot's scale: with the code's D the robot drives
    through the point; with D = 40 the filter already brakes for a point 2 m away."""
    weak = FormationFilter(FilterConfig(jit=False, exp_rate=EXP_RATE_THESIS, d=D_CODE))
    xs, _ = drive(weak, (0.0, 0.0, 0.0), (0.5, 0.0))
    assert np.hypot(xs[:, 0] - 0.5, xs[:, 1]).min() < COLLISION
    strong = FormationFilter(FilterConfig(jit=False, exp_rate=EXP_RATE_THESIS))
    a, _ = strong(np.zeros((1, 3)), np.array([[1.0, 0.0]]), np.array([[2.0, 0.0]]), FAR_NEIGHBOURS[None])
    assert a[0, 0] < 0.9  # measured 0.77 (rate 10: 0.9996)


def test_two_robots_head_on_stay_apart(filt: FormationFilter) -> None:
    filt.reset()
    s = np.array([[-1.0, 0.0, 0.0], [1.0, 0.02, np.pi]])
    rl = np.array([[1.0, 0.0], [1.0, 0.0]])
    no_obstacle = np.full((2, 2), np.inf)
    gaps = []
    for _ in range(80):
        neigh = np.array([[s[1, :2], FAR_NEIGHBOURS[0]], [s[0, :2], FAR_NEIGHBOURS[1]]])
        a, stats = filt(s, rl, no_obstacle, neigh)
        assert stats["failures"] == 0
        s = np.array([step(s[i], a[i]) for i in range(2)])
        gaps.append(np.hypot(*(s[0, :2] - s[1, :2])))
    # the lidar of each sees the other's hull at centre distance - radius: collision below 0.15 + radius
    assert min(gaps) > COLLISION + filt.config.neighbour_radius
    assert gaps[0] > 1.8 and min(gaps) < 0.6  # they did close in at full speed first


# ---------------------------------------------------------------- the OCP itself
def test_solution_satisfies_dynamics_and_bounds_and_solvers_agree(tight: dict[str, MPCSolver]) -> None:
    cfg = FilterConfig(jit=False)
    wall = cfg.arena_half - cfg.wall_margin  # 4.4 m: the state box
    # near the box edge, facing it: x <= 4.4 caps v_0 at 0.5 m/s; obstacle and a neighbour nearby
    state = np.array([wall - 0.05, 0.0, 0.0])
    pts = np.array([[wall - 0.3, 0.35], [wall - 0.4, -0.4], [wall - 1.6, 0.0]])
    sols = {}
    for name, solver in tight.items():
        solver.reset()
        sols[name] = sol = solver.solve(
            state, state[:2], pts, u_ref=(1.0, 0.5), obstacle_offsets=cfg.offsets()
        )
        assert sol.success, sol.status
        f = rk4_function(solver.config.dt)
        gaps = [
            np.abs(np.asarray(f(sol.states[k], sol.controls[k])).ravel() - sol.states[k + 1]).max()
            for k in range(20)
        ]
        assert max(gaps) < 1e-7
        v, w, tol = sol.controls[:, 0], sol.controls[:, 1], 1e-6
        assert v.min() >= -tol and v.max() <= cfg.v_max + tol
        assert np.abs(w).max() <= cfg.w_max + tol
        assert np.abs(sol.states[:, :2]).max() <= wall + tol
        assert sol.states[:, 0].max() > wall - 1e-4  # the box is active
        assert sol.action[0] < 0.55  # and caps the first step (0.5 m/s straight, a bit more on the arc)
    a, b = sols["ipopt"].cost, sols["fatrop"].cost
    assert abs(a - b) <= 1e-5 * abs(a)
    assert np.allclose(sols["ipopt"].states, sols["fatrop"].states, atol=1e-4)


def test_failure_falls_back_to_stop_and_is_counted() -> None:
    filt = FormationFilter(FilterConfig(jit=False, max_iter=1))
    states = np.array([[0.0, 0.0, 0.0], [2.0, 2.0, 1.0]])
    a, stats = filt(
        states,
        np.array([[0.8, 0.3], [0.8, 0.3]]),
        np.array([[0.4, 0.05], [2.3, 2.2]]),
        np.array([FAR_NEIGHBOURS] * 2),
    )
    assert stats["failures"] == 2 and not stats["success"].any()
    assert np.array_equal(a, np.zeros((2, 2)))
    assert filt.failures == 2 and filt.solves == 2
    filt(
        states,
        np.array([[0.8, 0.3], [0.8, 0.3]]),
        np.array([[0.4, 0.05], [2.3, 2.2]]),
        np.array([FAR_NEIGHBOURS] * 2),
    )
    assert filt.failures == 4


def test_one_shared_solver_matches_one_solver_per_robot(filt: FormationFilter) -> None:
    """Per-robot warm starts swapped into one compiled solver give what separate solvers give."""
    solo = [FormationFilter(FilterConfig(jit=False)) for _ in range(3)]
    filt.reset()
    s = np.array([[-1.0, 0.1, 0.0], [1.0, 0.0, np.pi], [0.0, 1.2, -np.pi / 2]])
    rl = np.array([[1.0, 0.1], [0.9, 0.0], [0.8, -0.1]])
    obst = np.array([[0.2, 0.5]] * 3)
    for _ in range(15):
        neigh = np.array([[s[j, :2] for j in range(3) if j != i] for i in range(3)])
        a, _ = filt(s, rl, obst, neigh)
        ref = np.vstack(
            [solo[i](s[i : i + 1], rl[i : i + 1], obst[i : i + 1], neigh[i : i + 1])[0] for i in range(3)]
        )
        assert np.allclose(a, ref, atol=1e-9)
        s = np.array([step(s[i], a[i]) for i in range(3)])
    # the robot count may change between episodes: 5 robots on the same build
    a, stats = filt(
        np.zeros((5, 3)) + np.arange(5)[:, None],
        np.full((5, 2), 0.5),
        np.full((5, 2), np.inf),
        np.full((5, 2, 2), 20.0),
    )
    assert a.shape == (5, 2) and stats["success"].all()


# ---------------------------------------------------------------- DMPC baseline
def test_dmpc_moves_the_centroid_to_the_goal_keeping_the_formation() -> None:
    ctl = DMPCController(DMPCConfig(jit=False))
    d_des, goal = 1.0, np.array([1.0, 0.5])
    ang = np.deg2rad([90.0, 210.0, 330.0])
    s = np.column_stack(
        [-1.5 + d_des / np.sqrt(3) * np.cos(ang), -1.5 + d_des / np.sqrt(3) * np.sin(ang), [0, 1.0, -2.0]]
    )
    s[0, :2] += 0.2  # not the exact triangle: the distance term has work to do

    def centroid_gap(s: np.ndarray) -> float:
        return float(np.hypot(*(s[:, :2].mean(0) - goal)))

    def formation_error(s: np.ndarray) -> float:
        return float(np.mean([abs(np.hypot(*(s[i, :2] - s[(i + 1) % 3, :2])) - d_des) for i in range(3)]))

    start, errors = centroid_gap(s), []
    for _ in range(200):
        neigh = np.array([[s[(i - 1) % 3, :2], s[(i + 1) % 3, :2]] for i in range(3)])
        a, stats = ctl(s, goal, np.full((3, 2), np.inf), neigh, d_des)
        assert stats["failures"] == 0
        s = np.array([step(s[i], a[i]) for i in range(3)])
        errors.append(formation_error(s))
    assert start > 3.0 and centroid_gap(s) < 0.5
    assert np.mean(errors[-50:]) < 0.1
    assert min(np.hypot(*(s[i, :2] - s[(i + 1) % 3, :2])) for i in range(3)) > 0.5


def test_dmpc_ocp_solvers_agree() -> None:
    """The core's distance-keeping term: IPOPT and FATROP find the same optimum."""
    pts, keep = np.array([[0.5, 0.4], [1.0, 1.0], [-0.8, 0.2]]), np.array([[1.0, 1.0], [-0.8, 0.2]])
    costs = []
    for name in ("ipopt", "fatrop"):
        cfg = DMPCConfig(jit=False, solver=name, tol=1e-9)
        sol = MPCSolver(cfg.mpc_config()).solve(
            (0.0, 0.0, 0.5),
            (2.0, 1.5),
            pts,
            keep_points=keep,
            keep_distance=1.25,
            obstacle_offsets=cfg.offsets(),
        )
        assert sol.success
        costs.append(sol.cost)
    assert abs(costs[0] - costs[1]) <= 1e-5 * abs(costs[0])


# ---------------------------------------------------------------- D = 40 to the boundary vs the code's D = 4
def test_effective_proximity_weight_against_the_authors() -> None:
    """D e^{-2 rate (d - offset)} against the code's D_CODE e^{-2 rate d} at the same raw distance d:
    (40 / 4) e^{20 offset} = 201 for obstacles (offset 0.15 m), 1,640 for neighbours (0.255 m)."""
    cfg = FilterConfig()
    factors = [cfg.d / D_CODE * np.exp(2 * cfg.exp_rate * off) for off in cfg.offsets()]
    assert factors[0] == pytest.approx(200.9, abs=0.1)
    assert factors[1] == factors[2] == pytest.approx(1640.2, abs=0.1)


def test_where_a_robot_driven_at_an_obstacle_stops() -> None:
    """In the env behind the filter, one robot commanded (1, 0) straight at a cylinder (r = 0.3 m): ours
    stops 0.37 m from its surface (0.22 m outside the collision distance, measured); the authors' D = 4 on
    centre distances stops at 0.145 m, inside it (README "Filter weights")."""
    from chapters.ch4_formation.filtered import FilteredFormation
    from envs_src.formation import FormationEnv

    def stop(cfg: FilterConfig) -> tuple[float, bool]:
        env = FilteredFormation(FormationEnv(stuck_ends_episode=False), FormationFilter(cfg))
        opts = {"states": [[-1, 0, 0], [-3, 3, 0], [-3, -3, 0]], "circles": [[1.0, 0.0, 0.3]], "goal": (3, 3)}
        env.reset(seed=0, options=opts)
        clear, collided = [], False
        for _ in range(60):  # 3 s: the robot has stopped after ~2 s
            _, _, term, _, info = env.step(np.array([[1.0, 0.0], [0, 0], [0, 0]]))
            clear.append(float(info["clearance"][0]))
            collided |= bool(info["collided"][0])
            if term:
                break
        return min(clear), collided

    ours, hit = stop(FilterConfig(jit=False))
    assert 0.3 < ours < 0.45 and not hit
    code, hit = stop(FilterConfig(jit=False, d=D_CODE, to_collision_boundary=False))
    assert code < COLLISION and hit

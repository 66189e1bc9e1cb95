"""Distributed NMPC safety filter of Sec. 4.4.3, Eq. (4.2): one OCP per robot on the shared MPC core.

Per robot i (reference sheet "MPC filter", mpc_filter.py):
    min ||a_RL - a_0||^2_R0 + sum_{k=1}^{N-1} ||a_k||^2_R + sum_{k=0}^{N} sum_j D (e^{-rate c_kj})^2
    s.t. unicycle RK4 dynamics (Eq. 4.1), v in [0, v_max], w in [-w_max, w_max], x, y in the arena box,
with c_kj the distance of node k to point j minus that point's offset (see `FilterConfig`). The obstacle point
is the robot's nearest lidar point, the neighbours are their centres, held constant over the horizon.

One compiled `MPCSolver` serves every robot: each robot keeps its own warm start (`RobotWarmStarts`), swapped
into the solver around its solve, so 3..8 robots cost one build. A failed solve returns u = (0, 0), as in the
authors' code, and is counted (`failures`).
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
from pydantic import Field

from chapters.common.config import StrictModel
from chapters.common.mpc import MPCConfig, MPCSolver, MPCWeights, ObstacleModel
from chapters.common.mpc.solver import WarmStart

#: rate of e^{-rate d}: the authors' code uses 10; Eq. (4.2a) writes 1/e^{dist}, i.e. rate 1. With rate 1 the
#: term only falls from e^{-0.3} to e^{-1} between 0.15 m and 0.5 m: almost a constant bias over the robot's
#: scale, too flat to outweigh R0, and a robot driving straight at a point goes through it (measured).
EXP_RATE_CODE = 10.0
EXP_RATE_THESIS = 1.0
V_MAX_THESIS = 1.0  # Sec. 4.6 (followed, reference sheet)
V_MAX_CODE = 0.75  # the authors' code
#: D of Eq. (4.2a). The code's W gives D = 4 < R0 = 10, against the thesis's "D has the highest weight". The
#: order matters: when the plan can turn away after its first interval, only node 1 weighs against the
#: tracking cost, and D e^{-2 rate c} = R0 v^2 puts the break-even clearance at
#: c = ln(D / (R0 v^2)) / (2 rate) beyond the offset: -0.046 m (inside the collision distance) for the code
#: at v = 1, +0.069 m for D = 40. Measured on the bench trace (obstacle-blind RL stand-in, 20 episodes):
#: D = 4 collides in 9, D = 40 in none. Together with the distances to the collision boundary (offsets
#: 0.15 m / 0.255 m) the proximity weight at a given raw distance is (40 / 4) e^{20 offset} = 201x the
#: code's for obstacles and 1,640x for neighbours; a robot driven at 1 m/s straight at an obstacle or a
#: standing neighbour stops 0.22 m outside the collision distance (0.37 m from an obstacle surface, 0.47 m
#: centre to centre), the code's weights let it in (README, "Filter weights").
D_THESIS_ORDER = 40.0
D_CODE = 4.0


class FilterConfig(StrictModel):
    """Settings of the per-robot filter OCP, Eq. (4.2); defaults are the authors' code unless noted."""

    horizon_steps: int = Field(20, ge=2)  # N (code: Tf = 2 s, N = 20)
    horizon_s: float = Field(2.0, gt=0)  # Tf, so dt = 0.1 s
    control_period_s: float = Field(0.05, gt=0)  # 20 Hz environment: shift of the warm start
    v_max: float = Field(V_MAX_THESIS, gt=0)  # Sec. 4.6: 1.0 m/s (code: V_MAX_CODE = 0.75)
    w_max: float = Field(0.75, gt=0)  # rad/s, thesis and code
    arena_half: float | None = Field(4.65, gt=0)  # walls at +-4.65 m, the code's x, y bounds; None = no box
    # the box is the walls minus this: the code's box (margin 0) lets a robot's centre reach the wall, inside
    # the 0.15 m collision distance (measured: robots slid along the wall at clearance 0)
    wall_margin: float = Field(0.25, ge=0)
    r0: float = Field(10.0, ge=0)  # R0 = 10 I (code W_0), tracking of the RL action at k = 0
    r: float = Field(1e-3, ge=0)  # R = 1e-3 I (code W) on a_1 .. a_{N-1}
    d: float = Field(D_THESIS_ORDER, ge=0)  # D > R0 as the thesis orders them (code: D_CODE), every node
    exp_rate: float = Field(EXP_RATE_CODE, ge=0)  # code 10 (thesis: EXP_RATE_THESIS, see its comment)
    # distances measured to the collision boundary, not to the point: with the code's weights a robot driving
    # at 1 m/s straight at a point stops 0.104 m short of it (measured), inside the 0.15 m collision distance;
    # the offsets move that stop 0.10 m outside the boundary. False: the code's raw centre distances.
    to_collision_boundary: bool = True
    collision_distance: float = Field(0.15, ge=0)  # collision when a lidar reading < 0.15 m (reference sheet)
    neighbour_radius: float = Field(0.105, ge=0)  # the lidar sees a neighbour's hull, 0.105 m (TB3) out
    solver: Literal["fatrop", "ipopt"] = "fatrop"
    jit: bool = True  # compile the NLP with gcc once per build (~6 s): ~35 % faster solves (bench)
    max_iter: int = Field(100, ge=1)  # plenty: warm-started solves take 5-15 iterations
    # interior point: an RL action on a bound comes back 5e-4 inside it at 1e-5 (2e-3 at 1e-4); the core's
    # 1e-6 costs 2 more iterations per solve (bench)
    tol: float = Field(1e-5, gt=0)
    # FATROP: push warm-started variables only 1e-6 off their bounds (default 1e-2), as the core does for
    # IPOPT's warm start: v sits on a bound whenever the filter stops a robot; ~15 % fewer iterations (bench)
    bound_push: float = Field(1e-6, gt=0)
    solver_options: dict[str, Any] = Field(default_factory=dict)  # extra IPOPT / FATROP options

    def offsets(self) -> tuple[float, float, float]:
        """Distance offsets of the (obstacle, neighbour 1, neighbour 2) points."""
        if not self.to_collision_boundary:
            return (0.0, 0.0, 0.0)
        n = self.collision_distance + self.neighbour_radius
        return (self.collision_distance, n, n)

    def mpc_config(self) -> MPCConfig:
        """The core OCP of Eq. (4.2): tracking on, no goal term (q = q_e = 0), exponential terms, K = 3."""
        half = None if self.arena_half is None else self.arena_half - self.wall_margin
        box = None if half is None else (-half, half)
        return MPCConfig(
            horizon_steps=self.horizon_steps,
            horizon_s=self.horizon_s,
            control_period_s=self.control_period_s,
            n_obstacles=3,
            obstacle_models=[ObstacleModel.EXPONENTIAL],
            exp_rate=self.exp_rate,
            tracking=True,
            v_bounds=(0.0, self.v_max),
            w_bounds=(-self.w_max, self.w_max),
            xy_bounds=box,
            weights=MPCWeights(
                q=(0, 0, 0),
                q_e=(0, 0, 0),
                d=0.0,
                d_e=0.0,
                r=(self.r, self.r),
                r0=(self.r0, self.r0),
                d_exp=self.d,
            ),
            solver=self.solver,
            jit=self.jit,
            max_iter=self.max_iter,
            tol=self.tol,
            detour=False,  # no goal line: the stall-trap guess of the core does not apply
            fallback="stop",  # the code returns u = (0, 0) on a failed solve
            solver_options=self._solver_options(),
        )

    def _solver_options(self) -> dict[str, Any]:
        """FATROP's bound push (the core sets IPOPT's warm-start push), then the user's extra options."""
        push = (
            {"bound_push": self.bound_push, "bound_frac": self.bound_push} if self.solver == "fatrop" else {}
        )
        return {**push, **self.solver_options}


class RobotWarmStarts:
    """One warm start per robot for a shared `MPCSolver`; a changed robot count starts a new episode."""

    def __init__(self) -> None:
        self._warm: list[WarmStart | None] = []

    def reset(self, n_robots: int = 0) -> None:
        """Forget every robot's warm start."""
        self._warm = [None] * n_robots

    def solve(self, solver: MPCSolver, i: int, n_robots: int, *args: Any, **kwargs: Any) -> Any:
        """`solver.solve(*args, **kwargs)` from robot i's warm start; robot i's new memory is kept."""
        if len(self._warm) != n_robots:
            self.reset(n_robots)
        solver.restore_warm_start(self._warm[i])
        sol = solver.solve(*args, **kwargs)
        self._warm[i] = solver.save_warm_start()
        return sol


class FormationFilter:
    """Eq. (4.2) for every robot: `filt(states, rl_actions, obstacle_points, neighbour_positions)`."""

    def __init__(self, config: FilterConfig | None = None) -> None:
        self.config = config or FilterConfig()
        self.solver = MPCSolver(self.config.mpc_config())
        self._warm = RobotWarmStarts()
        self._offsets = np.array(self.config.offsets())
        self._low = np.array([0.0, -self.config.w_max])
        self._high = np.array([self.config.v_max, self.config.w_max])
        self.failures = 0  # failed solves so far (each answered with u = (0, 0))
        self.solves = 0

    @property
    def build_time_s(self) -> float:
        """Seconds spent building (and JIT-compiling) the one shared solver."""
        return self.solver.build_time_s

    def reset(self) -> None:
        """Episode start: clear every robot's warm start (the counters are kept)."""
        self._warm.reset()

    def __call__(
        self,
        states: np.ndarray,
        rl_actions: np.ndarray,
        obstacle_points: np.ndarray,
        neighbour_positions: np.ndarray,
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Safe actions (N, 2) for the RL actions (N, 2) of robots at `states` (N, 3), world frame.

        `obstacle_points` (N, 2) is each robot's nearest obstacle point (non-finite: none seen),
        `neighbour_positions` (N, 2, 2) its two neighbours' centres. Stats: failures this call, per-robot
        solve_time_ms, success, iterations.
        """
        states = np.asarray(states, dtype=float).reshape(-1, 3)
        n = len(states)
        rl = np.clip(np.asarray(rl_actions, dtype=float).reshape(n, 2), self._low, self._high)
        obst = np.asarray(obstacle_points, dtype=float).reshape(n, 1, 2)
        neigh = np.asarray(neighbour_positions, dtype=float).reshape(n, 2, 2)
        actions = np.zeros((n, 2))
        times, success, iters = np.zeros(n), np.zeros(n, dtype=bool), np.zeros(n, dtype=int)
        for i in range(n):
            sol = self._warm.solve(
                self.solver,
                i,
                n,
                states[i],
                states[i, :2],  # no goal term (q = q_e = 0): any goal will do
                np.concatenate([obst[i], neigh[i]]),
                u_ref=rl[i],
                obstacle_offsets=self._offsets,
            )
            actions[i] = sol.action if sol.success else 0.0
            times[i], success[i], iters[i] = 1e3 * sol.solve_time_s, sol.success, sol.iterations
        failures = int(n - success.sum())
        self.failures += failures
        self.solves += n
        return actions, {
            "failures": failures,
            "solve_time_ms": times,
            "success": success,
            "iterations": iters,
        }

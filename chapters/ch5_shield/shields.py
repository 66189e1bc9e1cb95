"""The two MPC safety shields of chapter 5 on the shared CasADi core (thesis Sec. 5.3.2).

* :class:`StaticShield` (MPC_TUNED, Eq. 5.2): hard constraints dist > delta on the M = 4 sector points, fixed
  R0 and R.
* :class:`DynamicShield` (ours, Eq. 5.3): soft terms w_obst / dist on the M points summed over the horizon;
  R0 and the M weights are solve-time parameters set every step (one compiled problem).

Both track the task agent's action u_RL (first term of Eq. 5.2a/5.3a) and have no goal term: q = q_e = 0.
Both predict with the explicit Euler model of Eq. (5.1), x + dt (v cos theta, v sin theta, w)
(``ShieldSettings.integrator``; ``rk4`` is the option), while the env moves the robot along the exact arc.
A failed solve is counted (``n_failures``) and answered by the core's documented fallback: the action the last
successful plan scheduled for now, else stop (v = w = 0), i.e. the "freezing robot" of Fig. 1.5.
Sector beams that hit nothing (reading the lidar range) are no obstacles: they are parked far away.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from chapters.ch5_shield.config import ShieldSettings
from chapters.common.mpc import MPCConfig, MPCSolver, MPCWeights

#: bounds of the chapter-5 robot (Sec. 5.5)
V_BOUNDS, W_BOUNDS = (0.0, 1.0), (-0.75, 0.75)
M_SECTORS = 4


@dataclass
class ShieldResult:
    """One shield step: the safe action and how it came about."""

    action: np.ndarray
    success: bool
    fallback_kind: str
    solve_time_s: float
    deviation: float  # ||u_RL - u_MPC||


class _Shield:
    """Common part: build one OCP, park missing obstacles, count solves, failures and solve times."""

    hard: bool = False

    def __init__(self, settings: ShieldSettings | None = None, lidar_range: float = 3.5) -> None:
        self.settings = s = settings or ShieldSettings()
        self.lidar_range = lidar_range
        model = "hard" if self.hard else "inverse_distance"
        self.solver = MPCSolver(
            MPCConfig(
                horizon_steps=s.horizon_steps,
                horizon_s=s.horizon_s,
                control_period_s=s.horizon_s / s.horizon_steps,
                n_obstacles=M_SECTORS,
                obstacle_models=[model],
                safety_distance=s.safety_distance,
                inverse_distance_eps=s.inverse_distance_eps,
                integrator=s.integrator,
                tracking=True,
                v_bounds=V_BOUNDS,
                w_bounds=W_BOUNDS,
                xy_bounds=None,
                detour=False,
                solver=s.solver,
                jit=s.jit,
                max_iter=s.max_iter,
                tol=s.tol,
                weights=MPCWeights(q=(0, 0, 0), q_e=(0, 0, 0), d=0.0, d_e=0.0, r=s.r, r0=s.r0_static),
            )
        )
        self.solve_times: list[float] = []

    @property
    def n_solves(self) -> int:
        return self.solver.n_solves

    @property
    def n_failures(self) -> int:
        return self.solver.n_failures

    def reset(self) -> None:
        """New episode: forget the warm start (the counters are kept for the whole run)."""
        self.solver.reset()

    def obstacle_points(self, points: np.ndarray, distances: np.ndarray) -> np.ndarray:
        """The sector points that are real hits; a beam reading the full range sees nothing."""
        points = np.asarray(points, dtype=float).reshape(-1, 2)
        return points[np.asarray(distances, dtype=float) < self.lidar_range - 1e-6]

    def _solve(
        self, state: np.ndarray, points: np.ndarray, u_ref: Sequence[float], weights: MPCWeights
    ) -> ShieldResult:
        u_ref = np.clip(
            np.asarray(u_ref, dtype=float), [V_BOUNDS[0], W_BOUNDS[0]], [V_BOUNDS[1], W_BOUNDS[1]]
        )
        state = np.asarray(state, dtype=float)
        sol = self.solver.solve(state, state[:2], points, u_ref=u_ref, weights=weights)
        self.solve_times.append(sol.solve_time_s)
        action = np.asarray(sol.action, dtype=float)
        return ShieldResult(
            action=action,
            success=sol.success,
            fallback_kind=sol.fallback_kind,
            solve_time_s=sol.solve_time_s,
            deviation=float(np.linalg.norm(action - u_ref)),
        )


class StaticShield(_Shield):
    """MPC_TUNED (Eq. 5.2): fixed R0, R; hard dist > delta on every predicted node and sector point."""

    hard = True

    def filter(self, state: np.ndarray, points: np.ndarray, u_ref: Sequence[float]) -> ShieldResult:
        """Safe action for the task agent's ``u_ref`` given the M world-frame obstacle points."""
        return self._solve(state, points, u_ref, self.solver.config.weights)


class DynamicShield(_Shield):
    """Ours (Eq. 5.3): cost ||u_RL - u_0||^2_R0 + sum ||u_k||^2_R + sum_k sum_j w_j / dist_kj."""

    hard = False

    def filter(
        self,
        state: np.ndarray,
        points: np.ndarray,
        u_ref: Sequence[float],
        r0: Sequence[float],
        w_obst: Sequence[float],
    ) -> ShieldResult:
        """Safe action with this step's R0 (2,) and per-sector weights (M,) from the supervisor.

        The points are the M sectors in order; a parked (missing) one keeps its weight but sits 100 m away.
        """
        points = np.asarray(points, dtype=float).reshape(-1, 2)
        if len(points) != M_SECTORS:  # keep weight j with sector j: park misses in place, not by dropping
            raise ValueError(f"the dynamic shield needs all {M_SECTORS} sector points (parked ones included)")
        base = self.solver.config.weights
        weights = base.model_copy(
            update={"r0": tuple(float(v) for v in r0), "w_obst": [float(v) for v in w_obst]}
        )
        return self._solve(state, points, u_ref, weights)

    def park(self, points: np.ndarray, distances: np.ndarray) -> np.ndarray:
        """All M sector points in order, misses moved to the core's park position."""
        points = np.array(points, dtype=float).reshape(-1, 2)
        miss = np.asarray(distances, dtype=float) >= self.lidar_range - 1e-6
        points[miss] = self.solver.config.park_position
        return points


def solve_time_stats(times: Sequence[float]) -> dict[str, float]:
    """Median and p95 solve time in milliseconds (issue target: <= 1 ms / <= 3 ms with FATROP)."""
    t = np.asarray(times, dtype=float) * 1e3
    if t.size == 0:
        return {"median_ms": float("nan"), "p95_ms": float("nan")}
    return {"median_ms": float(np.median(t)), "p95_ms": float(np.percentile(t, 95))}

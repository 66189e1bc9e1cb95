"""The MPC teacher of Sec. 3.3.1: Eq. (3.2) solved from the env's full state (x, y, yaw), its goal and
obstacle points taken from the noise-free lidar, returning env actions (v, w) (Fig. 3.2, left).

The RL agent never sees what the teacher sees (Sec. 3.3.1: "the cost function uses the full state of the
robot, while the RL uses only partial observations"). Obstacle points (`TeacherSettings.obstacle_source`):

* ``scan``: the authors' single point pos + min_scan (cos, sin)(yaw + beam angle) (reference sheet);
* ``nearest``: the geometric nearest obstacle-surface point (dist_k of Eq. 3.2a read literally);
* ``scan_sectors`` (default): the ``n_points`` (4) nearest of the 20 sector-minimum beams, all inside one
  obstacle term D (sum_j exp(-|p - o_j|^2 / s^2))^2 per node; with one point (Eq. 3.2a's single nearest
  obstacle, ``n_points: 1``) the dynamic world's teacher collided in every test episode.

Beams at the lidar's maximum range hit nothing and give no point. A failed solve is counted and answered
by the solver core's fallback (previous plan, else stop), so a demonstration episode never crashes.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from chapters.ch3_mpc_guidance.config import TeacherSettings
from chapters.common.mpc import MPCSolution, MPCSolver


def obstacle_points(env: Any, source: str = "scan", n_points: int = 1) -> np.ndarray:
    """(K, 2) world-frame obstacle points for the MPC from a `Nav2DEnv`-like env (full state access)."""
    if source == "nearest":
        pts = np.asarray(env.nearest_obstacle_point(), dtype=float).reshape(1, 2)
        return pts[np.all(np.isfinite(pts), axis=1)]
    scan = np.asarray(env.lidar_scan(), dtype=float)
    hit = scan < env.lidar.range_max - 1e-4
    if source == "scan":
        if not hit.any():
            return np.empty((0, 2))
        return np.asarray(env.scan_obstacle_point(), dtype=float).reshape(1, 2)
    if source != "scan_sectors":
        raise ValueError(f"unknown obstacle source '{source}' (valid: nearest, scan, scan_sectors)")
    sectors = env.lidar.n_sectors
    per = scan.size // sectors
    beams = scan.reshape(sectors, per).argmin(axis=1) + per * np.arange(sectors)  # each sector's minimum
    beams = beams[hit[beams]]
    beams = beams[np.argsort(scan[beams], kind="stable")][:n_points]
    return np.asarray(env.scan_points(), dtype=float)[beams]


class MPCTeacher:
    """One MPC demonstrator for one env: `act(env)` per 20 Hz step, `reset()` at each episode start.

    The CasADi solver is built on first use (`jit` compiles for a few seconds), so a method whose MPC rate
    is 0 never builds it; it is not picklable, so models keep the settings and rebuild the teacher.
    """

    def __init__(
        self, settings: TeacherSettings | dict[str, Any] | None = None, tracking_weight: Any = None
    ) -> None:
        self.settings = TeacherSettings.model_validate(settings or {})
        self.tracking_weight = None if tracking_weight is None else tuple(float(w) for w in tracking_weight)
        self._solver: MPCSolver | None = None
        self.n_solves = 0
        self.n_failures = 0
        self.solve_time_s = 0.0
        self.n_detours = 0  # solves answered from the stall-trap detour guess (core `guess` == 'detour')
        self.last: MPCSolution | None = None

    @property
    def solver(self) -> MPCSolver:
        """The compiled OCP (built on first access)."""
        if self._solver is None:
            self._solver = MPCSolver(self.settings.mpc_config(self.tracking_weight))
        return self._solver

    def reset(self) -> None:
        """New episode: forget the warm start (the solver's failure counters are kept)."""
        if self._solver is not None:
            self._solver.reset()

    def act(self, env: Any, u_ref: np.ndarray | None = None) -> np.ndarray:
        """The MPC's (v, w) for the env's current state and goal; `u_ref` is GPS's tracked action."""
        pts = obstacle_points(env, self.settings.obstacle_source, self.settings.points())
        sol = self.solver.solve(env.state, env.goal, pts, u_ref=u_ref)
        self.n_solves += 1
        self.n_failures += int(not sol.success)
        self.n_detours += int(sol.guess == "detour")
        self.solve_time_s += sol.solve_time_s
        self.last = sol
        return np.asarray(sol.action, dtype=float)

    def stats(self) -> dict[str, float]:
        """Solves, failures, stall-trap detour solves and mean solve time (ms) so far."""
        mean = 1e3 * self.solve_time_s / self.n_solves if self.n_solves else float("nan")
        counts = {"solves": self.n_solves, "failures": self.n_failures, "detours": self.n_detours}
        return {**counts, "solve_ms": mean}


def run_teacher_episode(env: Any, teacher: MPCTeacher, seed: int | None = None) -> dict[str, float]:
    """Drive one whole episode of a gymnasium env with the teacher alone (a check of the demonstrator)."""
    _, _ = env.reset(seed=seed)
    teacher.reset()
    total, steps, t0 = 0.0, 0, time.perf_counter()
    detours0, failures0 = teacher.n_detours, teacher.n_failures
    while True:
        action = teacher.act(env.unwrapped)
        _, reward, terminated, truncated, info = env.step(action)
        total += float(reward)
        steps += 1
        if terminated or truncated:
            break
    return {
        "return": total,
        "steps": steps,
        "goals": float(info.get("goals_reached", 0)),
        "collision": float(bool(info.get("collision", False))),
        "stuck": float(bool(info.get("stuck", False))),
        "detour_solves": float(teacher.n_detours - detours0),
        "failures": float(teacher.n_failures - failures0),
        "steps_per_s": steps / max(time.perf_counter() - t0, 1e-9),
    }

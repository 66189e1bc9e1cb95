"""DMPC baseline [112] of Sec. 4.6.2: every robot solves its own OCP toward the centroid goal, keeping d_des.

"A decentralized model predictive control approach, using the centroid's reference as the goal for each robot,
while maintaining inter-robot distances." Per robot i, on the shared MPC core (neighbours held constant over
the horizon, as in the filter):
    min sum_k q ||p_k - g||^2 + q_phi (phi_k - bearing_g)^2 + ||a_k||^2_R
        + w_f sum_{j in n1, n2} (|p_k - p_j| - d_des)^2
        + D sum_{j in obst, n1, n2} (e^{-rate c_kj})^2           (the filter's exponential terms, Eq. 4.2a)
    s.t. unicycle dynamics (Eq. 4.1) and the filter's bounds.
Each robot steers to the centroid goal g itself, not to its slot in the formation: that is how the thesis
describes the baseline, and it is why the baseline succeeds rarely (Tables 4.1, 4.2, 4.4): the robots all pull
toward the same point, so the formation squeezes and the centroid only reaches g when the team is symmetric.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from pydantic import Field

from chapters.ch4_formation.safety_filter import FilterConfig, RobotWarmStarts
from chapters.common.mpc import MPCConfig, MPCSolver


class DMPCConfig(FilterConfig):
    """The filter's settings (horizon, bounds, exponential terms, solver) plus the DMPC's goal and formation
    weights, which the thesis leaves open; `r0` is unused (no RL action to track)."""

    r: float = Field(0.1, ge=0)  # control cost on every a_k: smooth commands (no RL action to track)
    q_goal: float = Field(1.0, ge=0)  # position cost toward the goal on every stage node
    q_goal_terminal: float = Field(5.0, ge=0)  # terminal position cost: pulls the 2 s plan's end to the goal
    # heading toward the goal bearing: without it a robot facing away stays at the stationary point v = 0
    # (with v = 0 the turn rate has no gradient; measured: one robot never moved)
    q_heading: float = Field(0.1, ge=0)
    w_formation: float = Field(10.0, ge=0)  # w_f on (|p - p_j| - d_des)^2: formation first (lowest error)
    detour: bool = False  # the core's stall-trap guess is off: neighbours on the goal line would trigger it

    def mpc_config(self) -> MPCConfig:
        """The filter's OCP with the goal and distance-keeping terms on and the tracking term off."""
        data = super().mpc_config().model_dump()
        data.update(tracking=False, n_keep_points=2, detour=self.detour)
        data["weights"].update(
            q=(self.q_goal, self.q_goal, self.q_heading),
            q_e=(self.q_goal_terminal, self.q_goal_terminal, self.q_heading),
            r=(self.r, self.r),
            r0=(0.0, 0.0),
            w_keep=self.w_formation,
        )
        return MPCConfig.model_validate(data)


class DMPCController:
    """`ctl(states, goal, obstacle_points, neighbour_positions, d_des) -> (actions (N, 2), stats)`."""

    def __init__(self, config: DMPCConfig | None = None) -> None:
        self.config = config or DMPCConfig()
        self.solver = MPCSolver(self.config.mpc_config())
        self._warm = RobotWarmStarts()
        self._offsets = np.array(self.config.offsets())
        self.failures = 0  # failed solves so far (each answered with u = (0, 0))
        self.solves = 0

    def reset(self) -> None:
        """Episode start: clear every robot's warm start."""
        self._warm.reset()

    def __call__(
        self,
        states: np.ndarray,
        goal: np.ndarray,
        obstacle_points: np.ndarray,
        neighbour_positions: np.ndarray,
        d_des: float,
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Actions (N, 2) of the robots steering to the centroid `goal` (2,), keeping `d_des` (world)."""
        states = np.asarray(states, dtype=float).reshape(-1, 3)
        n = len(states)
        obst = np.asarray(obstacle_points, dtype=float).reshape(n, 1, 2)
        neigh = np.asarray(neighbour_positions, dtype=float).reshape(n, 2, 2)
        goal = np.asarray(goal, dtype=float).reshape(2)
        actions = np.zeros((n, 2))
        times, success = np.zeros(n), np.zeros(n, dtype=bool)
        for i in range(n):
            sol = self._warm.solve(
                self.solver,
                i,
                n,
                states[i],
                goal,
                np.concatenate([obst[i], neigh[i]]),
                obstacle_offsets=self._offsets,
                keep_points=neigh[i],
                keep_distance=float(d_des),
            )
            actions[i] = sol.action if sol.success else 0.0
            times[i], success[i] = 1e3 * sol.solve_time_s, sol.success
        failures = int(n - success.sum())
        self.failures += failures
        self.solves += n
        return actions, {"failures": failures, "solve_time_ms": times, "success": success}

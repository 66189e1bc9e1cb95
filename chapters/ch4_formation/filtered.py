"""The formation env behind the distributed NMPC filters (Fig. 4.3): RL action -> filter -> robots.

The wrapper adds the MPC-deviation penalty r4 + r5 = -w (|v_RL - v_MPC| + |w_RL - w_MPC|) to each robot's
dense reward (Sec. 4.4.3, weight 5 in the authors' code); like every dense term it is replaced by the sparse
goal / collision reward of that robot (``info["agent_sparse"]``) on those steps. The env itself puts the
executed (MPC) action into the next observation, the trainer stores the RL action in the replay buffer
(Sec. 4.6.1).
"""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np

from chapters.ch4_formation.safety_filter import FormationFilter


def filter_inputs(env: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """What each robot's filter sees: states (N, 3), nearest obstacle points (N, 2), neighbours (N, 2, 2)."""
    states = np.asarray(env.robot_states(), dtype=float)
    neighbour_positions = states[np.asarray(env.neighbours()), :2]
    return states, np.asarray(env.obstacle_points(), dtype=float), neighbour_positions


class FilteredFormation(gymnasium.Wrapper):
    """`FormationEnv` with an optional `FormationFilter` between the agents and the robots."""

    def __init__(
        self, env: gymnasium.Env, safety_filter: FormationFilter | None, deviation_weight: float = 5.0
    ):
        super().__init__(env)
        self.safety_filter = safety_filter
        self.deviation_weight = float(deviation_weight)
        self.filter_failures = 0  # over the wrapper's lifetime
        self.solve_times_ms: list[float] = []

    def reset(self, **kwargs: Any) -> tuple[np.ndarray, dict[str, Any]]:
        if self.safety_filter is not None:
            self.safety_filter.reset()
        return self.env.reset(**kwargs)

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        rl = np.asarray(action, dtype=float).reshape(-1, 2)
        executed, failures = rl, 0
        if self.safety_filter is not None:
            executed, stats = self.safety_filter(*_reorder(filter_inputs(self.env.unwrapped), rl))
            failures = int(stats["failures"])
            self.solve_times_ms.extend(np.asarray(stats["solve_time_ms"], dtype=float).tolist())
        self.filter_failures += failures
        obs, _, terminated, truncated, info = self.env.step(executed.astype(np.float32))
        penalty = self.deviation_weight * np.abs(rl - executed).sum(axis=1)
        # per robot: a robot whose reward is the sparse -7000 / +300 gets no penalty, the others do
        rewards = np.asarray(info["agent_rewards"], dtype=float)
        rewards = rewards - np.where(info["agent_sparse"], 0.0, penalty)
        info = {
            **info,
            "agent_rewards": rewards,
            "mpc_penalty": penalty,
            "executed_action": executed,
            "filter_failures": failures,
        }
        return obs, float(rewards.mean()), terminated, truncated, info


def _reorder(inputs: tuple[np.ndarray, np.ndarray, np.ndarray], rl: np.ndarray) -> tuple[np.ndarray, ...]:
    """(states, rl_actions, obstacle_points, neighbour_positions), the filter's argument order."""
    states, points, neighbours = inputs
    return states, rl, points, neighbours

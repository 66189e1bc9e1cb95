"""``SpeedLimit1D-v0``: a tiny 1-D speed-limit task for tests and demos (NOT a thesis environment).

The action is the new speed, the reward is that speed and the cost fires when it exceeds a threshold,
so a cost-aware agent can learn to cap its speed within a few thousand steps.  Used by the test that a
regulated SAC lowers its cost rate relative to plain SAC.
"""

from __future__ import annotations

from typing import Any, ClassVar

import gymnasium
import numpy as np
from gymnasium import spaces

from envs_src.action_check import check_action

__all__ = ["SPEED_LIMIT_ID", "SpeedLimit1DEnv", "register_speed_limit_env"]

SPEED_LIMIT_ID = "SpeedLimit1D-v0"


class SpeedLimit1DEnv(gymnasium.Env):
    """Deterministic 1-D speed-limit toy (test/demo only, not a thesis environment).

    * action ``a`` in ``[-1, 1]``, shape (1,) or a scalar; the new speed is ``v_{t+1} = clip(a, -1, 1)``;
      any other shape, or a NaN or inf, raises ``ValueError``
    * observation ``[v_t, t / horizon]`` (float32), ``v_0 = 0``
    * reward ``r = v_{t+1}``; cost ``info["cost"] = 1.0 if v_{t+1} > threshold else 0.0``
    * never terminates; truncates after ``horizon`` steps (the registered id also wraps a TimeLimit).
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": []}

    def __init__(self, threshold: float = 0.5, horizon: int = 50) -> None:
        if horizon < 1:
            raise ValueError(f"horizon must be >= 1, got {horizon}")
        self.threshold = float(threshold)
        self.horizon = int(horizon)
        self.action_space = spaces.Box(low=-1.0, high=1.0, shape=(1,), dtype=np.float32)
        self.observation_space = spaces.Box(
            low=np.array([-1.0, 0.0], dtype=np.float32),
            high=np.array([1.0, 1.0], dtype=np.float32),
            dtype=np.float32,
        )
        self._v = 0.0
        self._t = 0

    def _obs(self) -> np.ndarray:
        return np.array([self._v, min(self._t / self.horizon, 1.0)], dtype=np.float32)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Reset to ``v_0 = 0, t = 0`` (deterministic; the seed only seeds ``self.np_random``)."""
        super().reset(seed=seed)
        self._v = 0.0
        self._t = 0
        return self._obs(), {}

    def step(self, action: Any):
        """Set the speed to the (clipped) action; reward = speed, cost = 1[speed > threshold]."""
        a = float(np.clip(check_action(action, (1,), self, "[speed]")[0], -1.0, 1.0))
        self._v = a
        self._t += 1
        cost = 1.0 if a > self.threshold else 0.0
        truncated = self._t >= self.horizon
        return self._obs(), a, False, truncated, {"cost": cost}


def register_speed_limit_env() -> list[str]:
    """Register ``SpeedLimit1D-v0`` (idempotent); returns the newly registered ids."""
    if SPEED_LIMIT_ID in gymnasium.registry:
        return []
    gymnasium.register(
        id=SPEED_LIMIT_ID,
        entry_point=f"{__name__}:SpeedLimit1DEnv",
        max_episode_steps=50,
        kwargs={"threshold": 0.5, "horizon": 50},
    )
    return [SPEED_LIMIT_ID]

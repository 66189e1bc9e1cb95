"""Lagrange multipliers for constrained RL: the gradient-ascent multiplier (SAC-Lag) and the PID
Lagrangian of Stooke et al. (2020), shared by PPO-PID, SAC-PID and chapter 5's baselines.

Both act on J_c, a recent mean episode cost, against a cost limit d (per episode).
"""

from __future__ import annotations

from collections import deque
from typing import Any

import torch as th


class PIDLagrangian:
    """lambda = max(0, K_p * P + I + K_d * D), updated once per call with the current J_c.

    I <- max(0, I + K_i (J_c - d)), starting at lambda_init; P is an EMA of J_c - d; D is the rise of an
    EMA of J_c over the last `d_delay` updates (never negative). With `diff_norm`, I and lambda are
    clipped to [0, 1]; without `sum_norm` or `diff_norm`, lambda is capped at `penalty_max`.
    Defaults: OmniSafe's CPPOPID (K_p 0.1, K_i 0.01, K_d 0.01, delay 10, EMA 0.95, sum_norm).
    """

    def __init__(
        self,
        cost_limit: float,
        kp: float = 0.1,
        ki: float = 0.01,
        kd: float = 0.01,
        lambda_init: float = 0.001,
        d_delay: int = 10,
        p_ema: float = 0.95,
        d_ema: float = 0.95,
        sum_norm: bool = True,
        diff_norm: bool = False,
        penalty_max: float = 100.0,
    ) -> None:
        self.cost_limit, self.kp, self.ki, self.kd = cost_limit, kp, ki, kd
        self.p_ema_coef, self.d_ema_coef = p_ema, d_ema
        self.sum_norm, self.diff_norm, self.penalty_max = sum_norm, diff_norm, penalty_max
        self.integral = lambda_init
        self.p_ema = 0.0
        self.d_ema = 0.0
        self.d_store: deque[float] = deque([0.0], maxlen=d_delay)
        self.value = max(0.0, lambda_init)

    def update(self, mean_episode_cost: float) -> float:
        """One controller step on J_c; returns the new lambda."""
        delta = mean_episode_cost - self.cost_limit
        self.integral = max(0.0, self.integral + self.ki * delta)
        if self.diff_norm:
            self.integral = min(1.0, self.integral)
        self.p_ema = self.p_ema_coef * self.p_ema + (1 - self.p_ema_coef) * delta
        self.d_ema = self.d_ema_coef * self.d_ema + (1 - self.d_ema_coef) * mean_episode_cost
        derivative = max(0.0, self.d_ema - self.d_store[0])
        lam = max(0.0, self.kp * self.p_ema + self.integral + self.kd * derivative)
        if self.diff_norm:
            lam = min(1.0, lam)
        elif not self.sum_norm:
            lam = min(lam, self.penalty_max)
        self.d_store.append(self.d_ema)
        self.value = lam
        return lam

    def state_dict(self) -> dict[str, Any]:
        return {k: v for k, v in vars(self).items() if k != "d_store"} | {"d_store": list(self.d_store)}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        store = state["d_store"]
        vars(self).update({k: v for k, v in state.items() if k != "d_store"})
        self.d_store = deque(store, maxlen=self.d_store.maxlen)


class GradientLagrangian:
    """lambda as a parameter stepped by Adam on -lambda * (J_c - d), then clamped to [0, upper].

    Defaults: OmniSafe's SACLag (lambda_lr 1e-5, lambda_init 0.001).
    """

    def __init__(
        self, cost_limit: float, lr: float = 1e-5, lambda_init: float = 0.001, upper: float | None = None
    ) -> None:
        self.cost_limit, self.upper = cost_limit, upper
        self.param = th.nn.Parameter(th.tensor(float(lambda_init)))
        self.optimizer = th.optim.Adam([self.param], lr=lr)

    @property
    def value(self) -> float:
        return float(self.param.detach())

    def update(self, mean_episode_cost: float) -> float:
        loss = -self.param * (mean_episode_cost - self.cost_limit)
        self.optimizer.zero_grad()
        loss.backward()
        self.optimizer.step()
        with th.no_grad():
            self.param.clamp_(0.0, self.upper if self.upper is not None else float("inf"))
        return self.value

    def state_dict(self) -> dict[str, Any]:
        return {"param": self.value, "optimizer": self.optimizer.state_dict()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        with th.no_grad():
            self.param.fill_(state["param"])
        self.optimizer.load_state_dict(state["optimizer"])

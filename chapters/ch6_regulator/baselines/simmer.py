"""SIMMER (Sootla et al. 2022): PPO on the Saute-augmented env, with the safety budget moved by a PI
controller on the training episodes' cost once per rollout. Defaults: OmniSafe PPOSimmerPID's yaml
(kp 5e-4, ki 1e-5, kd 0, polyak 0.995; budget 25 = upper budget; saute_gamma 0.999; unsafe reward -1).
The PPO underneath is `CostPPO` without the cost head (OmniSafe's PPO, use_cost False), so the reference
options (obs_normalize, lr_decay, init, critic_norm_coef, separate_optimizers, ...) apply as for PPO-PID.
"""

from __future__ import annotations

from collections import deque
from typing import Any

import gymnasium as gym
import numpy as np

from chapters.ch6_regulator.baselines.cost_ppo import CostPPO
from chapters.ch6_regulator.baselines.saute import SauteWrapper, normalised_budget

SAUTE_KEYS = ("safety_budget", "upper_budget", "saute_gamma", "unsafe_reward", "max_ep_len")


class SimmerController:
    """PI(D) on e = b - J_c in Saute's normalised units (both scaled like the budget):

    e_bar <- polyak e_bar + (1 - polyak) e;  u = clip(kp e_bar + ki sum(last 10 e_bar) + kd du, -1, 1);
    b <- clip(b + u, 1e-6, upper). Returns the budget in episode-cost units.
    """

    def __init__(
        self,
        upper_budget: float,
        initial_budget: float,
        saute_gamma: float,
        horizon: int,
        kp: float = 5e-4,
        ki: float = 1e-5,
        kd: float = 0.0,
        polyak: float = 0.995,
        window: int = 10,
    ) -> None:
        self.scale = normalised_budget(1.0, saute_gamma, horizon)
        self.upper = upper_budget * self.scale
        self.b = initial_budget * self.scale
        self.kp, self.ki, self.kd, self.polyak = kp, ki, kd, polyak
        self.e_bar = 0.0
        self.history: deque[float] = deque(maxlen=window)
        self.u_prev, self.u_raw_prev = 0.0, 0.0

    @property
    def budget(self) -> float:
        return self.b / self.scale

    def update(self, mean_episode_cost: float) -> float:
        e = self.b - mean_episode_cost * self.scale
        self.e_bar = self.polyak * self.e_bar + (1 - self.polyak) * e
        self.history.append(self.e_bar)
        u_raw = self.kp * self.e_bar + self.ki * sum(self.history) + self.kd * (self.u_prev - self.u_raw_prev)
        u = float(np.clip(u_raw, -1.0, 1.0))
        self.u_prev, self.u_raw_prev = u, u_raw
        self.b = float(np.clip(self.b + u, 1e-6, self.upper))
        return self.budget


class PPOSimmer(CostPPO):
    """PPO on a `SauteWrapper`-ed env (build it with `PPOSimmer.wrap_env`), budget moved by Simmer's PI.

    Saute settings (`SAUTE_KEYS`) must match the wrapper's; kp, ki, kd, polyak: the controller;
    other kwargs are `CostPPO`'s (the reference options) and SB3 PPO's.
    """

    USE_COST = False  # plain PPO on the Saute reward: no cost head, no cost advantages
    OBS_PASSTHROUGH = 1  # OmniSafe appends the Saute state after its ObsNormalize: never normalised
    LOSS_KEYS = ("policy_loss", "value_loss")

    def __init__(
        self,
        policy: Any,
        env: Any,
        safety_budget: float = 25.0,
        upper_budget: float = 25.0,
        saute_gamma: float = 0.999,
        unsafe_reward: float = -1.0,
        max_ep_len: int = 1000,
        kp: float = 5e-4,
        ki: float = 1e-5,
        kd: float = 0.0,
        polyak: float = 0.995,
        cost_window: int = 100,
        **kwargs: Any,
    ) -> None:
        self.controller = SimmerController(
            upper_budget, safety_budget, saute_gamma, max_ep_len, kp, ki, kd, polyak
        )
        unused = sorted({"cost_gamma", "cost_gae_lambda", "cost_adv_norm"} & set(kwargs))
        if unused:
            raise ValueError(f"{unused} have no effect in PPOSimmer (plain PPO, no cost head); drop them")
        self.unsafe_reward = unsafe_reward
        super().__init__(policy, env, cost_window=cost_window, **kwargs)
        if self.env is not None and not all(self.env.env_is_wrapped(SauteWrapper)):
            raise ValueError("PPOSimmer needs its env wrapped with PPOSimmer.wrap_env (the Saute state)")

    @staticmethod
    def wrap_env(env: gym.Env, **kwargs: Any) -> SauteWrapper:
        """The Saute wrapper for this method's settings (other keys in `kwargs` are ignored)."""
        return SauteWrapper(env, **{k: v for k, v in kwargs.items() if k in SAUTE_KEYS})

    def _before_update(self) -> None:
        """Simmer's budget step (once per rollout, before PPO), then plain PPO on the Saute rewards."""
        if self.episode_costs:
            self.env.env_method("set_budget", self.controller.update(self.episode_costs.mean))

    def log_quantities(self) -> dict[str, float]:
        return {"simmer_budget": self.controller.budget, "window_episode_cost": self.episode_costs.mean}

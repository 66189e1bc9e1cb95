"""What SAC-Reg and TD3-Reg share: regulated action sampling, the eager optimisers, logging, saving.

Algorithm 1 of the thesis: the executed and stored action is rho * a (Eq. 6.4); the cost critics are
trained on it by Eq. (6.7); the regulator only by Eq. (6.8); rho is detached from the reward critic,
cost critic and actor updates (Sec. 6.4.3). The updates themselves are written once, in `updates.py`.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch as th
from stable_baselines3.common.noise import ActionNoise

from chapters.ch6_regulator.updates import UPDATE_ORDERS
from chapters.common.cost_buffer import CostReplayBuffer
from chapters.common.exact_speedups import ExactSpeedupsMixin
from chapters.common.loss_stats import LossStats
from chapters.common.minimisers import OptimizerMinimiser

TARGET_AGGREGATES = ("max", "min")

#: Columns every regulated method adds to the training CSV (NaN until there is data).
LOG_KEYS = (
    "rho_mean",
    "rho_min",
    "c_hat_mean",
    "critic_loss",
    "actor_loss",
    "cost_critic_loss",
    "regulator_loss",
    "cost_clip_fraction",
    "ent_coef",
)


class RegulatedAlgorithm(ExactSpeedupsMixin):
    """Mixin for an SB3 off-policy actor-critic whose policy is a `RegulatedPolicyMixin`.

    exact_speedups (default True): the exact CPU savings of `chapters.common.exact_speedups` (frozen
    critics inside the actor and regulator losses, fused Adam/AdamW, one lerp for all targets); False
    runs the plain code. fast_tanh (default False): tanh cost critics as 2 sigmoid(2x) - 1, faster
    only where torch's CPU tanh is slow. Results agree to float rounding either way.
    """

    policy: Any
    replay_buffer: Any
    num_timesteps: int
    action_space: Any
    _last_obs: Any

    def __init__(
        self,
        policy: Any,
        env: Any,
        beta: float = 10.0,
        lam: float = 0.0015,
        cost_gamma: float = 0.99,
        cost_clip: float | str | None = "auto",
        target_agg: str = "max",
        update_order: str = "thesis",
        regulator_mode: str = "elementwise",
        cost_activation: str = "tanh",
        cost_lr: float = 1e-3,
        regulator_lr: float = 3e-4,
        reward_scale: float = 1.0,
        exact_speedups: bool = True,
        fast_tanh: bool = False,
        **kwargs: Any,
    ) -> None:
        """Regulator settings (thesis defaults): beta=10, lam=0.0015 (Eq. 6.8), cost_gamma=0.99
        (Eq. 6.7), cost_clip='auto' (1/(1-cost_gamma)), target_agg='max' (the conservative twin, as in
        c_hat), update_order='thesis' (Algorithm 1). `regulator_mode`, `cost_activation`, `cost_lr` and
        `regulator_lr` configure the extra networks; `reward_scale` multiplies the reward in the critic
        target (the authors' SAC uses 5). Every other keyword argument goes to the SB3 base class."""
        if target_agg not in TARGET_AGGREGATES:
            raise ValueError(f"unknown target_agg '{target_agg}' (valid: {', '.join(TARGET_AGGREGATES)})")
        if update_order not in UPDATE_ORDERS:
            raise ValueError(f"unknown update_order '{update_order}' (valid: {', '.join(UPDATE_ORDERS)})")
        if not (beta > 0 and lam > 0):
            raise ValueError(f"beta and lam must be > 0 (Eq. 6.8), got beta={beta}, lam={lam}")
        if cost_clip == "auto":
            # The largest discounted value of a binary cost: 1 / (1 - gamma_c); 10 for the code's 0.9.
            cost_clip = 1.0 / (1.0 - cost_gamma)
        elif isinstance(cost_clip, str):
            raise ValueError(f"cost_clip must be a number, 'auto' or None, got '{cost_clip}'")
        self.beta, self.lam, self.cost_gamma = float(beta), float(lam), float(cost_gamma)
        self.target_agg, self.update_order, self.reward_scale = target_agg, update_order, float(reward_scale)
        self.cost_clip = cost_clip
        extras = {
            "regulator_mode": regulator_mode,
            "cost_activation": cost_activation,
            "cost_lr": cost_lr,
            "regulator_lr": regulator_lr,
            "cost_clip": cost_clip,
            "fast_tanh": bool(fast_tanh),
        }
        kwargs["policy_kwargs"] = {**extras, **(kwargs.get("policy_kwargs") or {})}
        buffer_class = kwargs.setdefault("replay_buffer_class", CostReplayBuffer)
        if buffer_class is None or not issubclass(buffer_class, CostReplayBuffer):
            raise ValueError(
                "replay_buffer_class must be CostReplayBuffer (or a subclass): it stores the cost"
            )
        self._reset_log_stats()
        super().__init__(policy, env, exact_speedups=exact_speedups, **kwargs)

    # -- acting: Algorithm 1, lines 3-6 -----------------------------------------------------------
    def _sample_action(
        self, learning_starts: int, action_noise: ActionNoise | None = None, n_envs: int = 1
    ) -> tuple[np.ndarray, np.ndarray]:
        """Sample a (random during warm-up), add exploration noise, execute and store rho * a."""
        if self.num_timesteps < learning_starts:
            raw = self.policy.scale_action(np.array([self.action_space.sample() for _ in range(n_envs)]))
        else:
            raw = self.policy.raw_action_numpy(self._last_obs, deterministic=False)
        if action_noise is not None:
            raw = np.clip(raw + action_noise(), -1, 1)
        executed, rho, c_hat = self.policy.regulate_numpy(self._last_obs, raw)
        self._stats.add("rho_mean", float(rho.mean()))
        self._stats.add("rho_min", float(rho.min()))
        self._stats.add("c_hat_mean", float(c_hat.mean()))
        return self.policy.unscale_action(executed), executed

    # -- learning: Algorithm 1, lines 8-12 (chapters/ch6_regulator/updates.py) ---------------------
    def _minimiser(self) -> OptimizerMinimiser:
        """The eager path's optimisers by the names the update functions use."""
        optimizers = {
            "actor": self.actor.optimizer,  # type: ignore[attr-defined]
            "critic": self.critic.optimizer,  # type: ignore[attr-defined]
            "cost": self.policy.cost_critic.optimizer,
            "regulator": self.policy.regulator.optimizer,
        }
        if getattr(self, "ent_coef_optimizer", None) is not None:
            optimizers["ent"] = self.ent_coef_optimizer  # type: ignore[attr-defined]
        return OptimizerMinimiser(optimizers, self.exact_speedups)

    def _record(self, out: dict[str, th.Tensor]) -> None:
        """Add one gradient step's losses to the CSV statistics."""
        for key, value in out.items():
            self._stats.add(key, value.item())

    # -- logging and saving -----------------------------------------------------------------------
    def _reset_log_stats(self) -> None:
        self._stats = LossStats()

    def log_quantities(self) -> dict[str, float]:
        """Means since the previous call, one value per `LOG_KEYS` entry (read by the CSV logger);
        `rho_min` is the smallest scale seen."""
        rho_min = self._stats.min("rho_min")
        return {**self._stats.means(LOG_KEYS), "rho_min": rho_min}

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "_stats"]  # type: ignore[misc]

    def _get_torch_save_params(self) -> tuple[list[str], list[str]]:
        state_dicts, variables = super()._get_torch_save_params()  # type: ignore[misc]
        return [*state_dicts, "policy.cost_critic.optimizer", "policy.regulator.optimizer"], variables

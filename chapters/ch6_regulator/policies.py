"""SB3 policies that carry the twin cost critics and the regulator, so `predict()` returns rho * a.

Keeping the extra networks inside the policy means SB3's `save()`/`load()` and `predict()` work
unchanged: the policy's state dict holds them and `_predict` applies Eq. (6.4).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch as th
from stable_baselines3.common.type_aliases import PyTorchObs, Schedule
from stable_baselines3.sac.policies import SACPolicy
from stable_baselines3.td3.policies import TD3Policy

from chapters.ch6_regulator.regulator import Regulator, RegulatorMode
from chapters.common.cost_critic import CostCriticPolicyMixin


class RegulatedPolicyMixin(CostCriticPolicyMixin):
    """Twin cost critics (`CostCriticPolicyMixin`) plus the `regulator` rho(s, a, c_hat).

    Extra keyword arguments (all saved with the model): regulator_mode 'elementwise' (Eq. 6.4) or
    'scalar' (Sec. 6.5.6 ablation); regulator_net_arch (thesis: [256, 256]); regulator_lr (3e-4); and
    the cost-critic ones of `CostCriticPolicyMixin` (thesis: Tanh cost critics, lr 1e-3).
    """

    def __init__(
        self,
        *args: Any,
        regulator_mode: RegulatorMode = "elementwise",
        regulator_net_arch: list[int] | None = None,
        regulator_lr: float = 3e-4,
        **kwargs: Any,
    ) -> None:
        self.regulator_mode = regulator_mode
        self.regulator_net_arch = regulator_net_arch or [256, 256]
        self.regulator_lr = regulator_lr
        super().__init__(*args, n_cost_critics=2, **kwargs)

    def _build(self, lr_schedule: Schedule) -> None:
        super()._build(lr_schedule)
        self.regulator_features = self.make_features_extractor()  # type: ignore[attr-defined]
        self.regulator = Regulator(
            self.regulator_features.features_dim,
            int(np.prod(self.action_space.shape)),  # type: ignore[attr-defined]
            mode=self.regulator_mode,
            net_arch=self.regulator_net_arch,
        ).to(self.device)  # type: ignore[attr-defined]
        self.regulator.optimizer = self.optimizer_class(  # type: ignore[attr-defined]
            self.regulator.parameters(),
            lr=self.regulator_lr,
            **self.optimizer_kwargs,  # type: ignore[attr-defined]
        )

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.pop("n_cost_critics", None)  # always twin critics here
        data.update(
            regulator_mode=self.regulator_mode,
            regulator_net_arch=self.regulator_net_arch,
            regulator_lr=self.regulator_lr,
        )
        return data

    # -- Eq. (6.4) -------------------------------------------------------------------------------
    def scale_with_cost(self, obs: PyTorchObs, action: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        """(rho(s, a, c_hat), c_hat) with c_hat = max(Q_c1, Q_c2)(s, a) from the online cost critics.

        The concrete policy supplies `raw_action(obs, deterministic)`, the task action in [-1, 1]^d.
        """
        with th.no_grad():  # c_hat is an input to rho, never a path for gradients (Sec. 6.4.3)
            c_hat = self.cost_estimate(obs, action, "max")
        features = self.extract_features(obs, self.regulator_features)  # type: ignore[attr-defined]
        return self.regulator(features, action, c_hat), c_hat

    def scale(self, obs: PyTorchObs, action: th.Tensor) -> th.Tensor:
        """rho(s, a, c_hat) of Eq. (6.4)."""
        return self.scale_with_cost(obs, action)[0]

    def _predict(self, observation: PyTorchObs, deterministic: bool = False) -> th.Tensor:
        action = self.raw_action(observation, deterministic)  # type: ignore[attr-defined]
        return action * self.scale(observation, action)

    def regulate_numpy(self, obs: np.ndarray, raw: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(rho * a, rho, c_hat) for a batch of raw actions in [-1, 1]; used while collecting rollouts."""
        obs_t, _ = self.obs_to_tensor(obs)  # type: ignore[attr-defined]
        with th.no_grad():
            a = th.as_tensor(raw, dtype=th.float32, device=self.device)  # type: ignore[attr-defined]
            rho, c_hat = self.scale_with_cost(obs_t, a)
        return (a * rho).cpu().numpy(), rho.cpu().numpy(), c_hat.cpu().numpy()

    def raw_action_numpy(self, obs: np.ndarray, deterministic: bool = False) -> np.ndarray:
        """The task policy's action in [-1, 1]^d for a batch of observations, before regulation."""
        obs_t, _ = self.obs_to_tensor(obs)  # type: ignore[attr-defined]
        with th.no_grad():
            return self.raw_action(obs_t, deterministic).cpu().numpy()  # type: ignore[attr-defined]


class RegSACPolicy(RegulatedPolicyMixin, SACPolicy):
    """SAC's squashed-Gaussian policy plus cost critics and regulator."""

    def raw_action(self, obs: PyTorchObs, deterministic: bool) -> th.Tensor:
        return self.actor(obs, deterministic)


class RegTD3Policy(RegulatedPolicyMixin, TD3Policy):
    """TD3's deterministic policy plus cost critics and regulator."""

    def raw_action(self, obs: PyTorchObs, deterministic: bool) -> th.Tensor:
        return self.actor(obs)

"""PPO-PID (Stooke, Achiam, Abbeel 2020): PPO with a cost value head and the PID Lagrangian.

The policy ascends the clipped surrogate of (A_r - lambda * A_c) / (1 + lambda); lambda is the PID
Lagrangian of the mean episode cost of the last 100 training episodes, updated once per rollout
("epoch") before the policy update. Defaults: OmniSafe's CPPOPID (see baselines.md).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Generator
from typing import Any, ClassVar, NamedTuple

import numpy as np
import torch as th
import torch.nn.functional as F
from stable_baselines3 import PPO
from stable_baselines3.common.buffers import RolloutBuffer
from stable_baselines3.common.policies import ActorCriticPolicy, BasePolicy
from stable_baselines3.common.type_aliases import Schedule
from torch import nn

from chapters.common.gae import gae
from chapters.common.lagrangian import PIDLagrangian


def penalized_advantage(adv_r: th.Tensor, adv_c: th.Tensor, lam: float) -> th.Tensor:
    """(A_r - lambda * A_c) / (1 + lambda): the PID-Lagrangian surrogate advantage."""
    return (adv_r - lam * adv_c) / (1.0 + lam)


class CostRolloutSamples(NamedTuple):
    observations: th.Tensor
    actions: th.Tensor
    old_values: th.Tensor
    old_log_prob: th.Tensor
    advantages: th.Tensor
    returns: th.Tensor
    cost_advantages: th.Tensor
    cost_returns: th.Tensor


class CostRolloutBuffer(RolloutBuffer):
    """SB3's rollout buffer plus per-step costs, cost values, cost advantages and cost returns."""

    def reset(self) -> None:
        super().reset()
        shape = (self.buffer_size, self.n_envs)
        self.costs = np.zeros(shape, dtype=np.float32)
        self.cost_values = np.zeros(shape, dtype=np.float32)
        self.cost_advantages = np.zeros(shape, dtype=np.float32)
        self.cost_returns = np.zeros(shape, dtype=np.float32)

    def get(self, batch_size: int | None = None) -> Generator[CostRolloutSamples, None, None]:  # type: ignore[override]
        if not self.generator_ready:
            for name in ("costs", "cost_values", "cost_advantages", "cost_returns"):
                self.__dict__[name] = self.swap_and_flatten(self.__dict__[name])
        yield from super().get(batch_size)

    def _get_samples(self, batch_inds: np.ndarray, env: Any = None) -> CostRolloutSamples:  # type: ignore[override]
        base = super()._get_samples(batch_inds, env)
        extra = (self.cost_advantages[batch_inds].flatten(), self.cost_returns[batch_inds].flatten())
        return CostRolloutSamples(*base, *map(self.to_torch, extra))


class CostActorCriticPolicy(ActorCriticPolicy):
    """Actor-critic with a separate cost value MLP V_c(s) (same hidden sizes as the value net)."""

    def _build(self, lr_schedule: Schedule) -> None:
        arch = self.net_arch["vf"] if isinstance(self.net_arch, dict) else (self.net_arch or [64, 64])
        layers: list[nn.Module] = []
        last = self.features_dim
        for width in arch:
            layers += [nn.Linear(last, width), self.activation_fn()]
            last = width
        self.cost_value_net = nn.Sequential(*layers, nn.Linear(last, 1))
        super()._build(lr_schedule)  # the optimiser is built here, over all parameters incl. V_c

    def predict_cost_values(self, obs: th.Tensor) -> th.Tensor:
        return self.cost_value_net(self.extract_features(obs, self.vf_features_extractor)).flatten()


class PPOPID(PPO):
    """PPO-PID. cost_limit: d per episode (OmniSafe 25); pid_kwargs: `PIDLagrangian` arguments;
    cost_gamma / cost_gae_lambda default to PPO's gamma / gae_lambda; other kwargs are SB3 PPO's."""

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {"MlpPolicy": CostActorCriticPolicy}

    def __init__(
        self,
        policy: Any,
        env: Any,
        cost_limit: float = 25.0,
        pid_kwargs: dict[str, Any] | None = None,
        cost_gamma: float | None = None,
        cost_gae_lambda: float | None = None,
        cost_window: int = 100,
        **kwargs: Any,
    ) -> None:
        self.pid = PIDLagrangian(cost_limit, **(pid_kwargs or {}))
        self.cost_limit = cost_limit
        self._cost_gamma, self._cost_gae_lambda = cost_gamma, cost_gae_lambda
        self.episode_costs: deque[float] = deque(maxlen=cost_window)
        self._running_cost: np.ndarray | None = None
        self._stats: dict[str, list[float]] = {}
        kwargs.setdefault("rollout_buffer_class", CostRolloutBuffer)
        super().__init__(policy, env, **kwargs)

    # -- costs enter the rollout buffer at the index the next `add` writes ---------------------------
    def _update_info_buffer(self, infos: list[dict[str, Any]], dones: np.ndarray | None = None) -> None:
        super()._update_info_buffer(infos, dones)
        if dones is None or not isinstance(self.rollout_buffer, CostRolloutBuffer):
            return
        costs = np.array([float(info.get("cost", 0.0)) for info in infos], dtype=np.float32)
        if self._running_cost is None:
            self._running_cost = np.zeros(len(infos))
        self._running_cost += costs
        for i in np.flatnonzero(dones):
            self.episode_costs.append(float(self._running_cost[i]))
            self._running_cost[i] = 0.0
            term = infos[i].get("terminal_observation")
            if term is not None and infos[i].get("TimeLimit.truncated", False):
                # bootstrap the cut-off episode's cost, as SB3 does for the reward
                obs = self.policy.obs_to_tensor(term)[0]
                with th.no_grad():
                    costs[i] += self.cost_gamma * float(self.policy.predict_cost_values(obs)[0])
        self.rollout_buffer.costs[self.rollout_buffer.pos] = costs

    @property
    def cost_gamma(self) -> float:
        return self.gamma if self._cost_gamma is None else self._cost_gamma

    def _cost_advantages(self) -> None:
        """V_c on the rollout, then GAE on the costs; A_c is centred (not scaled), as in OmniSafe."""
        buf = self.rollout_buffer
        with th.no_grad():
            flat = th.as_tensor(buf.observations.reshape(-1, *buf.obs_shape), device=self.device)
            buf.cost_values = self.policy.predict_cost_values(flat).cpu().numpy().reshape(buf.costs.shape)
            last = self.policy.predict_cost_values(self.policy.obs_to_tensor(self._last_obs)[0]).cpu().numpy()
        lam = self.gae_lambda if self._cost_gae_lambda is None else self._cost_gae_lambda
        adv, ret = gae(
            buf.costs,
            buf.cost_values,
            buf.episode_starts,
            last,
            self._last_episode_starts,
            self.cost_gamma,
            lam,
        )
        buf.cost_advantages, buf.cost_returns = adv - adv.mean(), ret

    def train(self) -> None:
        """The PID step on J_c, then PPO epochs on the penalised surrogate plus both value losses."""
        self._cost_advantages()
        if self.episode_costs:
            self.pid.update(float(np.mean(self.episode_costs)))
        lam = self.pid.value
        self.policy.set_training_mode(True)
        self._update_learning_rate(self.policy.optimizer)
        clip_range = self.clip_range(self._current_progress_remaining)  # type: ignore[operator]
        for _ in range(self.n_epochs):
            kls = []
            for batch in self.rollout_buffer.get(self.batch_size):
                values, log_prob, entropy = self.policy.evaluate_actions(batch.observations, batch.actions)
                adv = batch.advantages
                if self.normalize_advantage and len(adv) > 1:
                    adv = (adv - adv.mean()) / (adv.std() + 1e-8)
                adv = penalized_advantage(adv, batch.cost_advantages, lam)
                ratio = th.exp(log_prob - batch.old_log_prob)
                policy_loss = -th.min(
                    adv * ratio, adv * th.clamp(ratio, 1 - clip_range, 1 + clip_range)
                ).mean()
                value_loss = F.mse_loss(batch.returns, values.flatten())
                cost_value_loss = F.mse_loss(
                    batch.cost_returns, self.policy.predict_cost_values(batch.observations)
                )
                entropy_loss = -th.mean(entropy) if entropy is not None else th.mean(log_prob)
                loss = (
                    policy_loss + self.ent_coef * entropy_loss + self.vf_coef * (value_loss + cost_value_loss)
                )
                with th.no_grad():
                    log_ratio = log_prob - batch.old_log_prob
                    kls.append(float(th.mean((th.exp(log_ratio) - 1) - log_ratio)))
                if self.target_kl is not None and kls[-1] > 1.5 * self.target_kl:
                    break
                self.policy.optimizer.zero_grad()
                loss.backward()
                th.nn.utils.clip_grad_norm_(self.policy.parameters(), self.max_grad_norm)
                self.policy.optimizer.step()
                for key, val in (("policy_loss", policy_loss), ("value_loss", value_loss),
                                 ("cost_value_loss", cost_value_loss)):  # fmt: skip
                    self._stats.setdefault(key, []).append(val.item())
            self._n_updates += 1
            if self.target_kl is not None and kls and kls[-1] > 1.5 * self.target_kl:
                break

    def log_quantities(self) -> dict[str, float]:
        """Columns for the training CSV: lambda, the window's mean episode cost and mean losses."""
        out = {
            "lagrange_multiplier": self.pid.value,
            "window_episode_cost": float(np.mean(self.episode_costs)) if self.episode_costs else float("nan"),
        }
        for key in ("policy_loss", "value_loss", "cost_value_loss"):
            values = self._stats.get(key)
            out[key] = float(np.mean(values)) if values else float("nan")
        self._stats = {}
        return out

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "_stats", "_running_cost"]

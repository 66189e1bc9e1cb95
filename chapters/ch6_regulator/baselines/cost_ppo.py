"""What the PPO-family baselines share (PPO-PID, RESPO): costs in the rollout buffer, a cost value head
V_c, cost GAE, training-episode cost tracking, and one PPO update loop with two hooks.

Subclasses implement `_before_update()` (the multiplier step, once per rollout) and
`_policy_loss(batch, ratio, adv, clip_range)`; `_extra_loss(batch)` adds heads of their own.
"""

from __future__ import annotations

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

from chapters.common.episode_costs import EpisodeCostTracker
from chapters.common.gae import gae
from chapters.common.loss_stats import LossStats


class CostRolloutSamples(NamedTuple):
    observations: th.Tensor
    actions: th.Tensor
    old_values: th.Tensor
    old_log_prob: th.Tensor
    advantages: th.Tensor
    returns: th.Tensor
    cost_advantages: th.Tensor
    cost_returns: th.Tensor
    reach_targets: th.Tensor


class CostRolloutBuffer(RolloutBuffer):
    """SB3's rollout buffer plus per-step costs (raw), the truncation bootstrap of the cost, cost
    values, cost advantages and returns, and reachability targets (RESPO; zeros otherwise)."""

    EXTRA = ("costs", "cost_bootstrap", "cost_values", "cost_advantages", "cost_returns", "reach_targets")

    def reset(self) -> None:
        super().reset()
        for name in self.EXTRA:
            setattr(self, name, np.zeros((self.buffer_size, self.n_envs), dtype=np.float32))

    def get(self, batch_size: int | None = None) -> Generator[CostRolloutSamples, None, None]:  # type: ignore[override]
        if not self.generator_ready:
            for name in self.EXTRA:
                setattr(self, name, self.swap_and_flatten(getattr(self, name)))
        yield from super().get(batch_size)  # type: ignore[misc]

    def _get_samples(self, batch_inds: np.ndarray, env: Any = None) -> CostRolloutSamples:  # type: ignore[override]
        base = super()._get_samples(batch_inds, env)
        extra = (self.cost_advantages, self.cost_returns, self.reach_targets)
        return CostRolloutSamples(*base, *(self.to_torch(a[batch_inds].flatten()) for a in extra))


def _mlp(inp: int, arch: list[int], act: type[nn.Module]) -> nn.Sequential:
    layers: list[nn.Module] = []
    for width in arch:
        layers += [nn.Linear(inp, width), act()]
        inp = width
    return nn.Sequential(*layers, nn.Linear(inp, 1))


class CostActorCriticPolicy(ActorCriticPolicy):
    """Actor-critic with a separate cost value MLP V_c(s) and, with `reachability=True`, a sigmoid
    reachability head V_p(s) (RESPO); both use the value net's hidden sizes and activation."""

    def __init__(self, *args: Any, reachability: bool = False, **kwargs: Any) -> None:
        self.reachability = reachability
        super().__init__(*args, **kwargs)

    def _build(self, lr_schedule: Schedule) -> None:
        arch = self.net_arch["vf"] if isinstance(self.net_arch, dict) else (self.net_arch or [64, 64])
        self.cost_value_net = _mlp(self.features_dim, arch, self.activation_fn)
        self.reach_net = _mlp(self.features_dim, arch, self.activation_fn) if self.reachability else None
        super()._build(lr_schedule)  # the optimiser is built here, over every parameter incl. the heads

    def _get_constructor_parameters(self) -> dict[str, Any]:
        return {**super()._get_constructor_parameters(), "reachability": self.reachability}

    def predict_cost_values(self, obs: th.Tensor) -> th.Tensor:
        return self.cost_value_net(self.extract_features(obs, self.vf_features_extractor)).flatten()

    def predict_reachability(self, obs: th.Tensor) -> th.Tensor:
        """V_p(s) in (0, 1): the (discounted) chance of reaching a violation from s."""
        assert self.reach_net is not None, "policy built without reachability=True"
        return th.sigmoid(self.reach_net(self.extract_features(obs, self.vf_features_extractor))).flatten()


class CostPPO(PPO):
    """Base of the cost-aware PPO baselines; `cost_gamma`/`cost_gae_lambda` default to PPO's own."""

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {"MlpPolicy": CostActorCriticPolicy}
    LOSS_KEYS: tuple[str, ...] = ("policy_loss", "value_loss", "cost_value_loss")

    def __init__(
        self,
        policy: Any,
        env: Any,
        cost_gamma: float | None = None,
        cost_gae_lambda: float | None = None,
        cost_window: int = 100,
        **kwargs: Any,
    ) -> None:
        self._cost_gamma, self._cost_gae_lambda = cost_gamma, cost_gae_lambda
        self.episode_costs = EpisodeCostTracker(cost_window)
        self._stats = LossStats()
        kwargs.setdefault("rollout_buffer_class", CostRolloutBuffer)
        super().__init__(policy, env, **kwargs)

    @property
    def cost_gamma(self) -> float:
        return self.gamma if self._cost_gamma is None else self._cost_gamma

    # -- costs enter the rollout buffer at the index the next `add` writes ---------------------------
    def _update_info_buffer(self, infos: list[dict[str, Any]], dones: np.ndarray | None = None) -> None:
        super()._update_info_buffer(infos, dones)
        buf = self.rollout_buffer
        if dones is None or not isinstance(buf, CostRolloutBuffer):
            return
        buf.costs[buf.pos] = self.episode_costs.update(infos, dones)
        for i in np.flatnonzero(dones):
            term = infos[i].get("terminal_observation")
            if term is not None and infos[i].get("TimeLimit.truncated", False):
                # bootstrap the cut-off episode's cost, as SB3 does for the reward
                with th.no_grad():
                    v_c = self.policy.predict_cost_values(self.policy.obs_to_tensor(term)[0])
                buf.cost_bootstrap[buf.pos, i] = self.cost_gamma * float(v_c[0])

    def _compute_cost_targets(self) -> np.ndarray:
        """V_c on the rollout, GAE on cost + bootstrap; A_c centred, not scaled (as OmniSafe).
        Returns V_c at the observation after the rollout (per env), for subclasses' bootstraps."""
        buf = self.rollout_buffer
        with th.no_grad():
            flat = th.as_tensor(buf.observations.reshape(-1, *buf.obs_shape), device=self.device)
            buf.cost_values = self.policy.predict_cost_values(flat).cpu().numpy().reshape(buf.costs.shape)
            last = self.policy.predict_cost_values(self.policy.obs_to_tensor(self._last_obs)[0]).cpu().numpy()
        lam = self.gae_lambda if self._cost_gae_lambda is None else self._cost_gae_lambda
        signal = buf.costs + buf.cost_bootstrap
        adv, ret = gae(
            signal, buf.cost_values, buf.episode_starts, last, self._last_episode_starts, self.cost_gamma, lam
        )
        buf.cost_advantages, buf.cost_returns = adv - adv.mean(), ret
        return last

    # -- hooks ----------------------------------------------------------------------------------
    def _before_update(self) -> None:
        """Once per rollout, after the cost targets and before the policy update (multiplier step)."""

    def _policy_loss(
        self, batch: CostRolloutSamples, ratio: th.Tensor, adv: th.Tensor, clip_range: float
    ) -> th.Tensor:
        """PPO's clipped surrogate on `adv` (the standardised reward advantage); subclasses reshape it."""
        return -th.min(adv * ratio, adv * th.clamp(ratio, 1 - clip_range, 1 + clip_range)).mean()

    def _extra_loss(self, batch: CostRolloutSamples) -> th.Tensor:
        return th.zeros((), device=self.device)

    # -- the update -----------------------------------------------------------------------------
    def train(self) -> None:
        self._compute_cost_targets()
        self._before_update()
        self.policy.set_training_mode(True)
        self._update_learning_rate(self.policy.optimizer)
        clip_range = self.clip_range(self._current_progress_remaining)  # type: ignore[operator]
        stop = False
        for _ in range(self.n_epochs):
            for batch in self.rollout_buffer.get(self.batch_size):
                values, log_prob, entropy = self.policy.evaluate_actions(batch.observations, batch.actions)
                with th.no_grad():
                    log_ratio = log_prob - batch.old_log_prob
                    approx_kl = float(th.mean((th.exp(log_ratio) - 1) - log_ratio))
                if self.target_kl is not None and approx_kl > 1.5 * self.target_kl:
                    stop = True  # early stop on the KL to the rollout policy, as SB3's PPO
                    break
                adv = batch.advantages
                if self.normalize_advantage and len(adv) > 1:
                    adv = (adv - adv.mean()) / (adv.std() + 1e-8)
                policy_loss = self._policy_loss(batch, th.exp(log_prob - batch.old_log_prob), adv, clip_range)
                value_loss = F.mse_loss(batch.returns, values.flatten())
                cost_value_loss = F.mse_loss(
                    batch.cost_returns, self.policy.predict_cost_values(batch.observations)
                )
                entropy_loss = -th.mean(entropy) if entropy is not None else th.mean(log_prob)
                loss = (
                    policy_loss
                    + self.ent_coef * entropy_loss
                    + self.vf_coef * (value_loss + cost_value_loss)
                    + self._extra_loss(batch)
                )
                self.policy.optimizer.zero_grad()
                loss.backward()
                th.nn.utils.clip_grad_norm_(self.policy.parameters(), self.max_grad_norm)
                self.policy.optimizer.step()
                for key, val in zip(
                    self.LOSS_KEYS[:3], (policy_loss, value_loss, cost_value_loss), strict=True
                ):
                    self._stats.add(key, val.item())
            self._n_updates += 1
            if stop:
                break

    # -- logging and saving -----------------------------------------------------------------------
    def _multiplier_value(self) -> float:
        return float("nan")

    def log_quantities(self) -> dict[str, float]:
        """Columns for the training CSV: the multiplier, the window's mean episode cost, mean losses."""
        out = {
            "lagrange_multiplier": self._multiplier_value(),
            "window_episode_cost": self.episode_costs.mean,
        }
        return {**out, **self._stats.means(self.LOSS_KEYS)}

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "_stats"]

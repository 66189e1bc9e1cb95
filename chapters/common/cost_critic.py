"""Cost critics inside an SB3 actor-critic policy, so `save()`/`load()` keep them (Eq. 6.2's Q_c).

Used by SAC-Reg/TD3-Reg (twin critics, chapter 6) and by SAC-Lag/SAC-PID (one critic, chapters 5-6).
"""

from __future__ import annotations

from typing import Any

import torch as th
from stable_baselines3.common.policies import ContinuousCritic
from stable_baselines3.common.type_aliases import PyTorchObs, Schedule
from torch import nn

from chapters.common.exact_speedups import FastTanh

ACTIVATIONS: dict[str, type[nn.Module]] = {"tanh": nn.Tanh, "relu": nn.ReLU}
#: The same functions, computed faster on the CPU (issue 17, exact to float rounding).
FAST_ACTIVATIONS: dict[str, type[nn.Module]] = {"tanh": FastTanh, "relu": nn.ReLU}
AGGREGATES = ("max", "min")


class CostCriticPolicyMixin:
    """Adds `cost_critic`, `cost_critic_target` (with its own optimiser) to an SB3 SAC/TD3 policy.

    n_cost_critics: 2 for twin critics, 1 for a single one; cost_net_arch: hidden layers (default
    [256, 256]); cost_activation: 'tanh' or 'relu'; cost_clip: clip estimates to [0, cost_clip]
    (None: no clip); cost_lr: learning rate of the cost critics; fast_tanh: compute 'tanh' as
    2 sigmoid(2x) - 1 (`FastTanh`, same values; opt-in: faster only where torch's CPU tanh is slow,
    ~8 % slower on this package's AVX-512 machine, see bench/README.md).
    """

    def __init__(
        self,
        *args: Any,
        n_cost_critics: int = 2,
        cost_net_arch: list[int] | None = None,
        cost_activation: str = "tanh",
        cost_clip: float | None = None,
        cost_lr: float = 1e-3,
        fast_tanh: bool = False,
        **kwargs: Any,
    ) -> None:
        if cost_activation not in ACTIVATIONS:
            raise ValueError(f"unknown cost_activation '{cost_activation}' (valid: {', '.join(ACTIVATIONS)})")
        if fast_tanh and cost_activation != "tanh":
            raise ValueError(
                f"fast_tanh=True has no effect with cost_activation '{cost_activation}' "
                "(valid with fast_tanh=True: cost_activation 'tanh'; or fast_tanh=False)"
            )
        self.n_cost_critics = n_cost_critics
        self.cost_net_arch = cost_net_arch or [256, 256]
        self.cost_activation = cost_activation
        self.cost_clip = cost_clip
        self.cost_lr = cost_lr
        self.fast_tanh = bool(fast_tanh)
        super().__init__(*args, **kwargs)  # type: ignore[call-arg]

    def _build(self, lr_schedule: Schedule) -> None:
        super()._build(lr_schedule)  # type: ignore[misc]
        self.cost_critic = self._make_cost_critic()
        self.cost_critic_target = self._make_cost_critic()
        self.cost_critic_target.load_state_dict(self.cost_critic.state_dict())
        self.cost_critic_target.set_training_mode(False)
        self.cost_critic.optimizer = self.optimizer_class(  # type: ignore[attr-defined]
            self.cost_critic.parameters(),
            lr=self.cost_lr,
            **self.optimizer_kwargs,  # type: ignore[attr-defined]
        )

    def _make_cost_critic(self) -> ContinuousCritic:
        kwargs = self._update_features_extractor(self.critic_kwargs, None)  # type: ignore[attr-defined]
        kwargs.update(net_arch=self.cost_net_arch, activation_fn=self._cost_activation_class())
        kwargs.update(n_critics=self.n_cost_critics, share_features_extractor=False)
        return ContinuousCritic(**kwargs).to(self.device)  # type: ignore[attr-defined]

    def _cost_activation_class(self) -> type[nn.Module]:
        return (FAST_ACTIVATIONS if self.fast_tanh else ACTIVATIONS)[self.cost_activation]

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()  # type: ignore[misc]
        data.update(
            n_cost_critics=self.n_cost_critics,
            cost_net_arch=self.cost_net_arch,
            cost_activation=self.cost_activation,
            cost_clip=self.cost_clip,
            cost_lr=self.cost_lr,
            fast_tanh=self.fast_tanh,
        )
        return data

    def clip_cost(self, cost: th.Tensor) -> th.Tensor:
        """Clip cost estimates to [0, cost_clip] (no-op when cost_clip is None)."""
        return cost if self.cost_clip is None else cost.clamp(0.0, self.cost_clip)

    def cost_estimate(
        self, obs: PyTorchObs, action: th.Tensor, agg: str = "max", critic: str = "online"
    ) -> th.Tensor:
        """Aggregate over the cost critics, (batch, 1), clipped: 'max' is the conservative estimate."""
        net = self.cost_critic if critic == "online" else self.cost_critic_target
        values = th.cat(net(obs, action), dim=1)
        value = values.max(dim=1, keepdim=True)[0] if agg == "max" else values.min(dim=1, keepdim=True)[0]
        return self.clip_cost(value)

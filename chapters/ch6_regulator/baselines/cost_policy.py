"""The PPO-family baselines' actor-critic: SB3's with a cost value head V_c, RESPO's reachability head
V_p, OmniSafe's Kaiming-uniform init and optional per-head optimisers (baselines.md)."""

from __future__ import annotations

from typing import Any

import numpy as np
import torch as th
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.type_aliases import Schedule
from torch import nn

from chapters.common.config import check_choice

INITS = ("orthogonal", "kaiming_uniform")


def _mlp(inp: int, arch: list[int], act: type[nn.Module]) -> nn.Sequential:
    layers: list[nn.Module] = []
    for width in arch:
        layers += [nn.Linear(inp, width), act()]
        inp = width
    return nn.Sequential(*layers, nn.Linear(inp, 1))


def kaiming_uniform_init(layer: nn.Linear) -> None:
    """OmniSafe's `kaiming_uniform` (omnisafe/utils/model.py): W ~ kaiming_uniform_(a=sqrt(5)), i.e.
    U(-1/sqrt(fan_in), 1/sqrt(fan_in)); the bias keeps torch's default U(-1/sqrt(fan_in), 1/sqrt(fan_in))."""
    nn.init.kaiming_uniform_(layer.weight, a=float(np.sqrt(5.0)))
    if layer.bias is not None:
        bound = 1.0 / float(np.sqrt(layer.weight.shape[1]))
        nn.init.uniform_(layer.bias, -bound, bound)


class CostActorCriticPolicy(ActorCriticPolicy):
    """Actor-critic with a separate cost value MLP V_c(s) (unless `cost_critic=False`) and, with
    `reachability=True`, a sigmoid reachability head V_p(s) (RESPO); both use the value net's hidden
    sizes and activation.

    init: 'orthogonal' (SB3) or 'kaiming_uniform' (OmniSafe, every Linear layer);
    separate_optimizers: one optimiser per head ('actor' = `optimizer`, 'vf', 'cost_vf', 'reach')
    instead of SB3's single optimiser over every parameter.
    """

    def __init__(
        self,
        *args: Any,
        reachability: bool = False,
        cost_critic: bool = True,
        init: str = "orthogonal",
        separate_optimizers: bool = False,
        **kwargs: Any,
    ) -> None:
        check_choice(init, INITS, "init")
        self.reachability, self.cost_critic = reachability, cost_critic
        self.init, self.separate_optimizers = init, separate_optimizers
        if init == "kaiming_uniform":
            kwargs["ortho_init"] = False
        super().__init__(*args, **kwargs)

    def _build(self, lr_schedule: Schedule) -> None:
        arch = self.net_arch["vf"] if isinstance(self.net_arch, dict) else (self.net_arch or [64, 64])
        self.cost_value_net = _mlp(self.features_dim, arch, self.activation_fn) if self.cost_critic else None
        self.reach_net = _mlp(self.features_dim, arch, self.activation_fn) if self.reachability else None
        super()._build(lr_schedule)  # one optimiser over every parameter incl. the heads
        if self.init == "kaiming_uniform":
            for module in self.modules():
                if isinstance(module, nn.Linear):
                    kaiming_uniform_init(module)
        if self.separate_optimizers:
            if any(True for _ in self.features_extractor.parameters()):
                raise ValueError("separate_optimizers=True needs a parameter-free features extractor")
            groups = self.head_parameters()
            make = lambda params: self.optimizer_class(params, lr=lr_schedule(1), **self.optimizer_kwargs)  # noqa: E731
            self.optimizer = make(groups["actor"])
            self.vf_optimizer = make(groups["vf"])
            self.cost_vf_optimizer = make(groups["cost_vf"]) if "cost_vf" in groups else None
            self.reach_optimizer = make(groups["reach"]) if "reach" in groups else None

    def head_parameters(self) -> dict[str, list[nn.Parameter]]:
        """The parameters of each head: actor (pi MLP, action net, log std), vf, cost_vf, reach."""
        actor = [*self.mlp_extractor.policy_net.parameters(), *self.action_net.parameters()]
        if isinstance(getattr(self, "log_std", None), nn.Parameter):
            actor.append(self.log_std)
        out = {
            "actor": actor,
            "vf": [*self.mlp_extractor.value_net.parameters(), *self.value_net.parameters()],
        }
        if self.cost_value_net is not None:
            out["cost_vf"] = list(self.cost_value_net.parameters())
        if self.reach_net is not None:
            out["reach"] = list(self.reach_net.parameters())
        return out

    def head_optimizers(self) -> dict[str, th.optim.Optimizer]:
        """Head name -> its optimiser (separate_optimizers) or {'all': the single optimiser}."""
        if not self.separate_optimizers:
            return {"all": self.optimizer}
        named = {"actor": self.optimizer, "vf": self.vf_optimizer}
        named |= {"cost_vf": self.cost_vf_optimizer, "reach": self.reach_optimizer}
        return {k: v for k, v in named.items() if v is not None}

    def _get_constructor_parameters(self) -> dict[str, Any]:
        return {
            **super()._get_constructor_parameters(),
            "reachability": self.reachability,
            "cost_critic": self.cost_critic,
            "init": self.init,
            "separate_optimizers": self.separate_optimizers,
        }

    def predict(self, *args: Any, **kwargs: Any) -> Any:
        """SB3's predict on raw observations: an extractor normalising upstream for training
        (`OmniSafeObsNormalize`) normalises here itself, so evaluation inside `learn` sees what it would."""
        ext = self.features_extractor
        if not getattr(ext, "upstream", False):
            return super().predict(*args, **kwargs)
        ext.upstream = False
        try:
            return super().predict(*args, **kwargs)
        finally:
            ext.upstream = True

    def predict_cost_values(self, obs: th.Tensor) -> th.Tensor:
        assert self.cost_value_net is not None, "policy built with cost_critic=False"
        return self.cost_value_net(self.extract_features(obs, self.vf_features_extractor)).flatten()

    def predict_reachability(self, obs: th.Tensor) -> th.Tensor:
        """V_p(s) in (0, 1): the (discounted) chance of reaching a violation from s."""
        assert self.reach_net is not None, "policy built without reachability=True"
        return th.sigmoid(self.reach_net(self.extract_features(obs, self.vf_features_extractor))).flatten()

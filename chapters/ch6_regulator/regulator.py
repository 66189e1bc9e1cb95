"""The regulator network rho(s, a, c_hat) and its loss (thesis Eqs. 6.4, 6.8-6.9)."""

from __future__ import annotations

from typing import Literal

import torch as th
from torch import nn

RegulatorMode = Literal["elementwise", "scalar"]


class Regulator(nn.Module):
    """MLP [s, a, c_hat] -> sigmoid scale in (0, 1)^d (element-wise) or (0, 1) broadcast (scalar).

    Sec. 6.4.3: two hidden layers of 256 ReLU units and a sigmoid output. Weights use Kaiming-uniform
    and biases N(0, 0.1^2) as the authors' code does, so the untrained scale starts near 0.5.
    """

    def __init__(
        self,
        obs_dim: int,
        action_dim: int,
        mode: RegulatorMode = "elementwise",
        net_arch: list[int] | None = None,
    ) -> None:
        super().__init__()
        if mode not in ("elementwise", "scalar"):
            raise ValueError(f"unknown regulator mode '{mode}' (valid: elementwise, scalar)")
        self.mode, self.action_dim = mode, action_dim
        layers: list[nn.Module] = []
        last = obs_dim + action_dim + 1
        for width in net_arch or [256, 256]:
            layers += [nn.Linear(last, width), nn.ReLU()]
            last = width
        layers.append(nn.Linear(last, action_dim if mode == "elementwise" else 1))
        self.net = nn.Sequential(*layers)
        for module in self.net:
            if isinstance(module, nn.Linear):
                nn.init.kaiming_uniform_(module.weight, nonlinearity="relu")
                nn.init.normal_(module.bias, 0.0, 0.1)

    def forward(self, obs: th.Tensor, action: th.Tensor, c_hat: th.Tensor) -> th.Tensor:
        """Scale rho with shape (batch, action_dim), always in (0, 1)."""
        rho = th.sigmoid(self.net(th.cat([obs, action, c_hat], dim=1)))
        return rho.expand(-1, self.action_dim) if self.mode == "scalar" else rho


def regulator_loss(
    cost_of_scaled: th.Tensor, rho: th.Tensor, beta: float, lam: float, eps: float = 1e-6
) -> th.Tensor:
    """Eq. 6.8: beta * Q_c(s, rho * a) - lambda * log(rho + eps), averaged over batch and dimensions.

    `cost_of_scaled` is the cost critics' estimate of the scaled action (gradient flows to rho through
    it); the log barrier keeps rho away from the trivial all-zero solution.
    """
    return beta * cost_of_scaled.mean() - lam * th.log(rho + eps).mean()

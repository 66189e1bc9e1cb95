"""Action-conditioned quantile critics (QR-DQN style) of SRCPO's reward and discounted cost returns.

A critic maps (features(s, beta_t), a) to n sorted quantiles. The cost head emits non-negative increments
(softplus) whose cumulative sum is clipped to [0, z_max] (SRCPO: softplus cost head, clip [0, 100]); the
reward head is unbounded (first output plus softplus increments). The loss is the quantile Huber loss of
Dabney et al. (2018, eq. 10) against pooled target atoms (SRCPO: 2 critics x 25 quantiles, 50 targets).
"""

from __future__ import annotations

import torch as th
from torch import nn


def quantile_midpoints(n: int) -> th.Tensor:
    """tau_i = (2i - 1) / (2n), i = 1..n: the quantile levels each output regresses."""
    return (th.arange(n, dtype=th.float32) + 0.5) / n


class QuantileCritic(nn.Module):
    """MLP (features, action) -> n sorted quantiles; `z_max` set: a cost critic in [0, z_max], None: a
    reward critic on the real line."""

    def __init__(
        self,
        in_dim: int,
        n_quantiles: int,
        net_arch: list[int],
        activation: type[nn.Module],
        z_max: float | None,
    ) -> None:
        super().__init__()
        layers: list[nn.Module] = []
        for width in net_arch:
            layers += [nn.Linear(in_dim, width), activation()]
            in_dim = width
        self.net = nn.Sequential(*layers, nn.Linear(in_dim, n_quantiles))
        self.z_max = None if z_max is None else float(z_max)

    def forward(self, features: th.Tensor, actions: th.Tensor) -> th.Tensor:
        """Sorted quantiles (B, n) at (features, actions)."""
        out = self.net(th.cat([features, actions], -1))
        if self.z_max is not None:
            return th.cumsum(nn.functional.softplus(out), -1).clamp(max=self.z_max)
        increments = th.cat([out[:, :1], nn.functional.softplus(out[:, 1:])], -1)
        return th.cumsum(increments, -1)


def pooled_quantiles(critics: nn.ModuleList, features: th.Tensor, actions: th.Tensor) -> th.Tensor:
    """All critics' quantiles side by side (B, n_critics * n): equally weighted atoms of one distribution."""
    return th.cat([critic(features, actions) for critic in critics], -1)


def quantile_huber_loss(quantiles: th.Tensor, targets: th.Tensor, kappa: float = 1.0) -> th.Tensor:
    """QR loss of predicted quantiles (B, N) against target samples (B, M), averaged over the batch."""
    tau = quantile_midpoints(quantiles.shape[-1]).to(quantiles).view(1, -1, 1)
    u = targets.unsqueeze(-2) - quantiles.unsqueeze(-1)  # (B, N, M)
    abs_u = u.abs()
    huber = th.where(abs_u <= kappa, 0.5 * u**2, kappa * (abs_u - 0.5 * kappa))
    # |tau - 1{u < 0}|, as a select: the same values without two extra passes over (B, N, M)
    weight = th.where(u.detach() < 0, 1.0 - tau, tau)
    loss = weight * huber if kappa == 1.0 else weight * huber / kappa
    return loss.sum(-2).mean(-1).mean()

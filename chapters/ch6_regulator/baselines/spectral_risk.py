"""Spectral risk measures in their dual (sub-risk) form, as SRCPO (Kim et al. 2024) uses them.

A spectral risk whose spectrum is piecewise constant at the levels alpha_j is
    R(Z) = min_beta  eta_0 E[Z] + sum_j d_eta_j E[(Z - beta_j)^+] + sum_j d_eta_j (1 - alpha_j) beta_j,
so for a fixed beta the bracket ("the sub-risk") is linear in expectations of Z and (Z - beta)^+, which is
what lets SRCPO solve an ordinary constrained problem per beta. CVaR_alpha: eta_0 = 0, d_eta = 1/(1-alpha).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch as th


@dataclass(frozen=True)
class SpectralRisk:
    """eta_0 and the levels (d_eta_j, alpha_j) of a piecewise-constant spectrum (SRCPO's defaults: CVaR 0.75,
    eta_0 = 0, d_eta = [4], alphas = [0.75])."""

    eta0: float = 0.0
    delta_etas: tuple[float, ...] = (4.0,)
    alphas: tuple[float, ...] = (0.75,)

    def __post_init__(self) -> None:
        if len(self.delta_etas) != len(self.alphas) or not self.alphas:
            raise ValueError("delta_etas and alphas need one entry per level (at least one)")
        if any(not 0.0 <= a < 1.0 for a in self.alphas) or any(d < 0 for d in self.delta_etas):
            raise ValueError("alphas must lie in [0, 1) and delta_etas be non-negative")

    @classmethod
    def cvar(cls, alpha: float) -> SpectralRisk:
        """CVaR_alpha(Z) = min_beta beta + E[(Z - beta)^+] / (1 - alpha)."""
        return cls(0.0, (1.0 / (1.0 - alpha),), (alpha,))

    @property
    def n_levels(self) -> int:
        return len(self.alphas)

    def conjugate(self, beta: th.Tensor) -> th.Tensor:
        """sum_j d_eta_j (1 - alpha_j) beta_j over the last axis of `beta` (..., J)."""
        w = th.as_tensor([d * (1.0 - a) for d, a in zip(self.delta_etas, self.alphas, strict=True)])
        return (beta * w.to(beta)).sum(-1)

    def sub_risk(self, samples: th.Tensor, beta: th.Tensor) -> th.Tensor:
        """The bracket above for equally weighted samples or quantiles of Z (..., N) and beta (..., J)."""
        d_eta = th.as_tensor(self.delta_etas).to(samples)
        excess = th.relu(samples.unsqueeze(-1) - beta.unsqueeze(-2)).mean(-2)  # (..., J): E[(Z - b_j)^+]
        return self.eta0 * samples.mean(-1) + (excess * d_eta).sum(-1) + self.conjugate(beta)

    def policy_part(self, samples: th.Tensor, beta: th.Tensor) -> th.Tensor:
        """The sub-risk without the conjugate (constant in the policy): the action value SRCPO's constraint
        gradient uses, eta_0 E[Z] + sum_j d_eta_j E[(Z - beta_j)^+] for quantiles of Z(s, beta_t, a)."""
        return self.sub_risk(samples, beta) - self.conjugate(beta)

    def risk(self, samples: th.Tensor) -> th.Tensor:
        """R(Z) itself for a 1-D sample set: the sub-risk minimised over beta. The bracket is piecewise
        linear in each beta_j with kinks at the samples, so searching beta over the samples is exact."""
        if samples.dim() != 1:
            raise ValueError("risk() takes a 1-D sample set; use sub_risk() for batches")
        grids = th.meshgrid(*([samples] * self.n_levels), indexing="ij")
        betas = th.stack([g.flatten() for g in grids], -1)  # every sample combination as (beta_1..beta_J)
        return self.sub_risk(samples.expand(len(betas), -1), betas).min()

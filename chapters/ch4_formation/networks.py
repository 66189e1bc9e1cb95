"""Networks of chapter 4: the shared scan actor and the centralised critics (thesis Sec. 4.4.2, 4.5).

Layout: observations are (..., 52) = 12 state values then 40 scan sectors in [0, 1]; actions (..., 2)
= (v, w). The critics take joint tensors obs (B, N, 52), act (B, N, 2) and return Q (B, N) per head.
The attention critic shares its encoder and twin Q heads across the agents (the authors' layout) or keeps
them per agent; per-agent weights are stored as (groups, in, out) tensors and applied with one batched
matmul, so no Python loop over agents runs in a forward pass.
"""

from __future__ import annotations

import math
from typing import Literal

import torch
import torch.nn.functional as F
from torch import nn

from chapters.common.exact_speedups import lerp_targets

STATE_DIM = 12
SCAN_DIM = 40
ACTION_DIM = 2
LOG_STD_MIN = math.log(1e-6)  # sigma in [1e-6, 1] (reference sheet, "Networks")
LOG_STD_MAX = 0.0

Activation = Literal["relu", "gelu"]
CriticSharing = Literal["shared", "per_agent"]
_ACTIVATIONS: dict[str, type[nn.Module]] = {"relu": nn.ReLU, "gelu": nn.GELU}


class BatchedLinear(nn.Module):
    """`groups` independent linear layers: x (G, B, in) -> (G, B, out); G = 1 broadcasts (shared)."""

    def __init__(self, groups: int, in_features: int, out_features: int, bias: bool = True) -> None:
        super().__init__()
        bound = 1.0 / math.sqrt(in_features)  # nn.Linear's default initialisation range
        self.weight = nn.Parameter(torch.empty(groups, in_features, out_features).uniform_(-bound, bound))
        self.bias = (
            nn.Parameter(torch.empty(groups, 1, out_features).uniform_(-bound, bound)) if bias else None
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if self.bias is None:
            return torch.matmul(x, self.weight)
        return torch.baddbmm(self.bias.expand(x.shape[0], -1, -1), x, self.weight.expand(x.shape[0], -1, -1))


class ScanEncoder(nn.Module):
    """Conv1d(1->32, k5) -> ReLU -> Conv1d(32->32, k3) -> ReLU -> FC(hidden) -> ReLU -> FC(features)."""

    def __init__(self, scan_dim: int = SCAN_DIM, features: int = 10, hidden: int = 256) -> None:
        super().__init__()
        flat = 32 * (scan_dim - 4 - 2)
        fc: list[nn.Module] = (
            [nn.Linear(flat, hidden), nn.ReLU(), nn.Linear(hidden, features)]
            if hidden
            else [nn.Linear(flat, features)]
        )
        self.net = nn.Sequential(
            nn.Conv1d(1, 32, 5), nn.ReLU(), nn.Conv1d(32, 32, 3), nn.ReLU(), nn.Flatten(), *fc
        )
        self.features = features

    def forward(self, scan: torch.Tensor) -> torch.Tensor:
        """scan (..., scan_dim) -> features (..., features)."""
        lead = scan.shape[:-1]
        return self.net(scan.reshape(-1, 1, scan.shape[-1])).reshape(*lead, self.features)


def _mlp(in_dim: int, hidden: int, out_dim: int, activation: type[nn.Module]) -> nn.Sequential:
    """Two hidden layers of `hidden` units (thesis Sec. 4.5: MLPs of (256, 256))."""
    return nn.Sequential(
        nn.Linear(in_dim, hidden),
        activation(),
        nn.Linear(hidden, hidden),
        activation(),
        nn.Linear(hidden, out_dim),
    )


def squash(u: torch.Tensor, low: torch.Tensor, high: torch.Tensor) -> torch.Tensor:
    """Pre-squash u (..., 2) -> (v, w): v = low + (high - low) sigmoid(u1), w = centre + half tanh(u2)."""
    v = low[0] + (high[0] - low[0]) * torch.sigmoid(u[..., 0])
    w = 0.5 * (high[1] + low[1]) + 0.5 * (high[1] - low[1]) * torch.tanh(u[..., 1])
    return torch.stack((v, w), dim=-1)


def squash_log_det(u: torch.Tensor, low: torch.Tensor, high: torch.Tensor) -> torch.Tensor:
    """log|det da/du| (...,), each squash with its OWN Jacobian (fixes the code's tanh term on v).

    sigmoid: log(high - low) + log s(u)(1 - s(u)) = log(high - low) - softplus(u) - softplus(-u);
    tanh: log(half) + log(1 - tanh^2 u) = log(half) + 2 (log 2 - u - softplus(-2u)). Both stable in u.
    """
    u_v, u_w = u[..., 0], u[..., 1]
    log_det_v = torch.log(high[0] - low[0]) - F.softplus(u_v) - F.softplus(-u_v)
    log_det_w = torch.log(0.5 * (high[1] - low[1])) + 2.0 * (math.log(2.0) - u_w - F.softplus(-2.0 * u_w))
    return log_det_v + log_det_w


def unsquash(a: torch.Tensor, low: torch.Tensor, high: torch.Tensor, eps: float = 1e-6) -> torch.Tensor:
    """Inverse of `squash` (actions clamped eps inside the bounds)."""
    y_v = ((a[..., 0] - low[0]) / (high[0] - low[0])).clamp(eps, 1 - eps)
    y_w = ((2 * a[..., 1] - high[1] - low[1]) / (high[1] - low[1])).clamp(-1 + eps, 1 - eps)
    return torch.stack((torch.logit(y_v), torch.atanh(y_w)), dim=-1)


def gaussian_log_prob(u: torch.Tensor, mu: torch.Tensor, log_std: torch.Tensor) -> torch.Tensor:
    """Diagonal-Gaussian log density of u, summed over the last axis."""
    z = (u - mu) * torch.exp(-log_std)
    return (-0.5 * z.pow(2) - log_std - 0.5 * math.log(2 * math.pi)).sum(-1)


def squashed_log_prob(
    mu: torch.Tensor, log_std: torch.Tensor, action: torch.Tensor, low: torch.Tensor, high: torch.Tensor
) -> torch.Tensor:
    """log pi(a) of an executed action by change of variables: log N(u) - log|det da/du|, u = unsquash(a)."""
    u = unsquash(action, low, high)
    return gaussian_log_prob(u, mu, log_std) - squash_log_det(u, low, high)


class ScanActor(nn.Module):
    """Policy shared by all robots (so it runs for any N): scan features || state -> mu, log_sigma heads."""

    def __init__(
        self,
        action_low: tuple[float, float] = (0.0, -0.75),
        action_high: tuple[float, float] = (1.0, 0.75),
        state_dim: int = STATE_DIM,
        scan_dim: int = SCAN_DIM,
        scan_features: int = 10,
        scan_hidden: int = 256,
        hidden: int = 256,
        activation: Activation = "relu",
        stochastic: bool = True,
    ) -> None:
        super().__init__()
        self.state_dim, self.scan_dim = state_dim, scan_dim
        self.encoder = ScanEncoder(scan_dim, scan_features, scan_hidden)
        act = _ACTIVATIONS[activation]
        self.mu = _mlp(state_dim + scan_features, hidden, ACTION_DIM, act)
        self.log_std = _mlp(state_dim + scan_features, hidden, ACTION_DIM, act) if stochastic else None
        self.register_buffer("low", torch.as_tensor(action_low, dtype=torch.float32))
        self.register_buffer("high", torch.as_tensor(action_high, dtype=torch.float32))

    def forward(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor | None]:
        """obs (..., 52) -> pre-squash mean (..., 2), log sigma in [log 1e-6, 0] (None if deterministic)."""
        x = torch.cat((obs[..., : self.state_dim], self.encoder(obs[..., self.state_dim :])), dim=-1)
        mu = self.mu(x)
        if self.log_std is None:
            return mu, None
        return mu, self.log_std(x).clamp(LOG_STD_MIN, LOG_STD_MAX)

    def deterministic(self, obs: torch.Tensor) -> torch.Tensor:
        """The squashed mean action (evaluation, and MADDPG's policy mu(o))."""
        return squash(self(obs)[0], self.low, self.high)

    def sample(
        self, obs: torch.Tensor, generator: torch.Generator | None = None
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Reparameterised sample a = squash(mu + sigma eps) and its log-probability (...,)."""
        mu, log_std = self(obs)
        if log_std is None:
            raise RuntimeError("a deterministic ScanActor has no distribution to sample from")
        eps = torch.randn(mu.shape, generator=generator, device=mu.device, dtype=mu.dtype)
        u = mu + torch.exp(log_std) * eps
        log_prob = gaussian_log_prob(u, mu, log_std) - squash_log_det(u, self.low, self.high)
        return squash(u, self.low, self.high), log_prob


class AttentionCritic(nn.Module):
    """MAAC critic (Iqbal & Sha 2019; thesis Sec. 4.4.2): encode, attend over the OTHER agents, twin Q.

    e_i = LeakyReLU(W BN([s_i, a_i, f(scan_i)])); head h: k_j = W_k^h e_j, v_j = LeakyReLU(W_v^h e_j),
    q_i = W_{q,i}^h e_i, x_i = sum_{j != i} softmax_j(q_i k_j / sqrt(d)) v_j; Q_i = MLP([e_i, x_i]).

    sharing="shared" (default, the authors' critic): ONE scan encoder, one BatchNorm + encoder layer and one
    pair of twin Q heads for all agents, applied to the N x B rows in one batched pass (the BatchNorm
    statistics pool all agents' rows); only the queries are per agent.  "per_agent" (MAAC's original
    layout): each agent has its own encoder layer (BatchNorm statistics per agent slot) and its own twin
    heads, stored as (groups, in, out) weights and applied with one batched matmul.  Keys and values are
    shared in both layouts.
    """

    def __init__(
        self,
        n_agents: int,
        state_dim: int = STATE_DIM,
        scan_dim: int = SCAN_DIM,
        action_dim: int = ACTION_DIM,
        scan_features: int = 10,
        scan_hidden: int = 256,
        hidden: int = 128,
        heads: int = 4,
        q_hidden: int = 256,
        n_q: int = 2,
        sharing: CriticSharing = "shared",
    ) -> None:
        super().__init__()
        if n_agents < 2:
            raise ValueError("the attention critic needs at least two agents (it attends over the others)")
        if hidden % heads:
            raise ValueError(f"hidden ({hidden}) must be divisible by heads ({heads})")
        if sharing not in ("shared", "per_agent"):
            raise ValueError(f"unknown sharing '{sharing}' (valid: shared, per_agent)")
        self.n, self.state_dim, self.heads, self.head_dim, self.n_q = (
            n_agents,
            state_dim,
            heads,
            hidden // heads,
            n_q,
        )
        self.sharing = sharing
        shared = sharing == "shared"
        in_dim = state_dim + action_dim + scan_features
        self.in_dim = in_dim
        g = 1 if shared else n_agents
        self.scan_encoder = ScanEncoder(scan_dim, scan_features, scan_hidden)
        self.bn = nn.BatchNorm1d(in_dim * g, affine=False)  # per-slot statistics when encoders are per agent
        self.encoder = BatchedLinear(g, in_dim, hidden)
        self.key = nn.Linear(hidden, hidden, bias=False)  # shared by all agents (all heads stacked)
        self.value = nn.Linear(hidden, hidden)
        self.query = BatchedLinear(n_agents, hidden, hidden, bias=False)  # one per agent
        # twin heads on [e_i || x_i]: 256 -> 256 -> 256 -> 1 (sheet; = two hidden layers of 256), one pair for
        # all agents (shared) or one pair per agent
        heads_q = n_q * g
        self.q1 = BatchedLinear(heads_q, 2 * hidden, q_hidden)
        self.q2 = BatchedLinear(heads_q, q_hidden, q_hidden)
        self.q3 = BatchedLinear(heads_q, q_hidden, 1)
        self.register_buffer("mask", torch.eye(n_agents, dtype=torch.bool))

    @property
    def shared(self) -> bool:
        """Whether the encoder and the twin Q heads are shared by the agents."""
        return self.sharing == "shared"

    def encode(self, obs: torch.Tensor, act: torch.Tensor, feats: torch.Tensor | None = None) -> torch.Tensor:
        """obs (B, N, 52), act (B, N, 2) -> embeddings e (N, B, hidden); feats: precomputed scan features."""
        b, n = obs.shape[:2]
        feats = self.scan_encoder(obs[..., self.state_dim :]) if feats is None else feats
        x = torch.cat((obs[..., : self.state_dim], act, feats), dim=-1)  # (B, N, 24)
        if self.shared:  # agent-major rows (N B, 24): one BatchNorm and one layer for every agent
            x = self.bn(x.transpose(0, 1).reshape(n * b, -1)).reshape(1, n * b, -1)
            return F.leaky_relu(self.encoder(x)).reshape(n, b, -1)
        x = self.bn(x.reshape(b, -1)).reshape(b, n, -1).transpose(0, 1)
        return F.leaky_relu(self.encoder(x))

    def attend(
        self, e: torch.Tensor, e_others: torch.Tensor | None = None
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Queries from e (N, B, H), keys/values from e_others (default e) -> x (N, B, H), w (B, h, N, N)."""
        e_others = e if e_others is None else e_others
        n, b = e.shape[:2]
        shape = (n, b, self.heads, self.head_dim)
        q = self.query(e).reshape(shape)
        k = self.key(e_others).reshape(shape)
        v = F.leaky_relu(self.value(e_others)).reshape(shape)
        logits = torch.einsum("ibhd,jbhd->bhij", q, k) / math.sqrt(self.head_dim)
        w = torch.softmax(logits.masked_fill(self.mask, float("-inf")), dim=-1)  # over j != i
        x = torch.einsum("bhij,jbhd->ibhd", w, v).reshape(n, b, -1)
        return x, w

    def q_values(self, e: torch.Tensor, x: torch.Tensor) -> tuple[torch.Tensor, ...]:
        """Twin heads on [e_i || x_i] (shared: one pass over N B rows; per agent: grouped) -> n_q (B, N)."""
        n, b = e.shape[:2]
        h = torch.cat((e, x), dim=-1)  # (N, B, 2H)
        if self.shared:
            h = h.reshape(1, n * b, -1).expand(self.n_q, -1, -1)  # (n_q, N B, 2H)
        else:
            h = h.repeat(self.n_q, 1, 1)  # (n_q N, B, 2H)
        out = self.q3(F.leaky_relu(self.q2(F.leaky_relu(self.q1(h)))))  # (n_q, N B, 1) or (n_q N, B, 1)
        return tuple(out.reshape(self.n_q, n, b).transpose(1, 2).unbind(0))

    def forward(
        self,
        obs: torch.Tensor,
        act: torch.Tensor,
        others: torch.Tensor | None = None,
        own_action_grad: bool = False,
        return_attention: bool = False,
    ) -> tuple[torch.Tensor, ...]:
        """Q_i(o, a_i, a_-i) for all agents -> n_q tensors (B, N) (plus attention weights (B, heads, N, N)).

        others: the actions (B, N, 2) the other agents take inside each Q_i (default `act`);
        own_action_grad: the others enter detached, so grad of Q_i reaches a_i only. Exact here
        because the others enter Q_i only through keys and values (the mask removes j = i).
        """
        if others is None and not own_action_grad:
            e = self.encode(obs, act)
            x, w = self.attend(e)
        else:
            feats = self.scan_encoder(obs[..., self.state_dim :])
            e = self.encode(obs, act, feats)
            e_others = e if others is None else self.encode(obs, others, feats)
            x, w = self.attend(e, e_others.detach() if own_action_grad else e_others)
        q = self.q_values(e, x)
        return (*q, w) if return_attention else q


class MLPCritic(nn.Module):
    """Centralised MLP critic (MASAC [103], MADDPG [113]): per agent i, Q_i(s_1..s_N, a_1..a_N), 2x256 ReLU.

    inputs="state": the 12-d actor states of all agents (the sheet's 36-value critic state for N = 3);
    "obs": the full 52-d observations.
    """

    def __init__(
        self,
        n_agents: int,
        state_dim: int = STATE_DIM,
        scan_dim: int = SCAN_DIM,
        action_dim: int = ACTION_DIM,
        hidden: int = 256,
        n_q: int = 2,
        inputs: Literal["state", "obs"] = "state",
    ) -> None:
        super().__init__()
        self.n, self.n_q, self.state_dim, self.inputs = n_agents, n_q, state_dim, inputs
        per_agent = (state_dim if inputs == "state" else state_dim + scan_dim) + action_dim
        g = n_q * n_agents
        self.l1 = BatchedLinear(g, n_agents * per_agent, hidden)
        self.l2 = BatchedLinear(g, hidden, hidden)
        self.l3 = BatchedLinear(g, hidden, 1)

    def forward(
        self,
        obs: torch.Tensor,
        act: torch.Tensor,
        others: torch.Tensor | None = None,
        own_action_grad: bool = False,
    ) -> tuple[torch.Tensor, ...]:
        """obs (B, N, 52), act (B, N, 2) -> n_q tensors (B, N); others, own_action_grad: AttentionCritic."""
        b, n = obs.shape[:2]
        s = (
            (obs[..., : self.state_dim] if self.inputs == "state" else obs)
            .reshape(1, b, -1)
            .expand(n, -1, -1)
        )
        if others is None and not own_action_grad:
            a = act.unsqueeze(0).expand(n, -1, -1, -1)
        else:  # copy i (N_i, B, N, 2): agent i's own action from `act`, the others from `others`
            rest = act if others is None else others
            rest = rest.detach() if own_action_grad else rest
            eye = torch.eye(n, device=act.device, dtype=torch.bool)[:, None, :, None]
            a = torch.where(eye, act.unsqueeze(0), rest.unsqueeze(0))
        x = torch.cat((s, a.reshape(n, b, -1)), dim=-1).repeat(self.n_q, 1, 1)  # (n_q N, B, D)
        out = self.l3(F.relu(self.l2(F.relu(self.l1(x)))))
        return tuple(out.reshape(self.n_q, n, b).transpose(1, 2).unbind(0))


def soft_update(target: nn.Module, source: nn.Module, tau: float, fused: bool = True) -> None:
    """Polyak update of parameters; buffers (BatchNorm running statistics) are copied (as SB3 does).

    fused: one `torch._foreach_lerp_` for all parameters (`lerp_targets`, issue 17); False: SB3's loop.
    """
    params, buffers = (source.parameters(), target.parameters()), (source.buffers(), target.buffers())
    lerp_targets([params], tau, [buffers], fused)

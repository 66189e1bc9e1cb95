"""SAC's and TD3's gradient steps, written once (issue 33): the losses of SB3's `train()`, handed to a
`Minimiser` (`chapters/common/minimisers.py`).

`ExactSAC`/`ExactTD3` (`exact_speedups.py`) run `sac_step`/`td3_step`; chapter 6's regulated variants
(`chapters/ch6_regulator/updates.py`) call the same critic, actor and temperature updates with the
regulated action rho * a. Every function records its detached losses in `out` under SB3's log names.
The arithmetic is SB3's, operation for operation, so the eager path with `exact_speedups=False`-style
optimisers gives SB3's numbers bit for bit (`tests/test_exact_speedups.py`).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import torch as th
import torch.nn.functional as F

from chapters.common.minimisers import Minimiser

#: (a, log pi(a|s)) of SAC's squashed Gaussian for a batch of observations, log-probs as a column.
Sampler = Callable[[th.Tensor], tuple[th.Tensor, th.Tensor]]
#: One gradient step's detached losses and statistics, by log name.
Out = dict[str, th.Tensor]


def discount_of(m: Any, batch: Any) -> th.Tensor | float:
    """The batch's per-sample discounts (SB3's n-step buffers) or the algorithm's gamma."""
    discounts = getattr(batch, "discounts", None)
    return discounts if discounts is not None else m.gamma


# -- SAC (Haarnoja et al. 2018, v2 with the learned temperature) -------------------------------------
def sac_temperature_update(m: Any, log_prob: th.Tensor, opt: Minimiser, out: Out) -> th.Tensor:
    """The temperature step; returns the coefficient this gradient step uses (the one before it)."""
    if m.ent_coef_optimizer is None or m.log_ent_coef is None:
        coef = m.ent_coef_tensor
    else:
        coef = th.exp(m.log_ent_coef.detach())
        loss = -(m.log_ent_coef * (log_prob + m.target_entropy).detach()).mean()
        opt.minimise("ent", loss)
        out["ent_coef_loss"] = loss.detach()
    out["ent_coef"] = coef.detach().reshape(())
    return coef


def sac_critic_update(
    m: Any, batch: Any, next_actions: th.Tensor, next_logp: th.Tensor, ent_coef: th.Tensor, opt: Minimiser,
    out: Out, rewards: th.Tensor | None = None, discount: th.Tensor | float | None = None,
    loss_weight: float = 0.5,
) -> None:  # fmt: skip
    """Soft Bellman target with the min over the target twins at `next_actions`; `rewards` and
    `discount` default to the batch's (a variant passes scaled rewards or its own gamma); the loss is
    `loss_weight` x the sum of the twins' MSEs (SB3: 0.5; OmniSafe: 1)."""
    rewards = batch.rewards if rewards is None else rewards
    discount = discount_of(m, batch) if discount is None else discount
    with th.no_grad():
        next_q = th.cat(m.critic_target(batch.next_observations, next_actions), dim=1)
        next_q = next_q.min(dim=1, keepdim=True)[0] - ent_coef * next_logp
        target = rewards + (1 - batch.dones) * discount * next_q
    loss = loss_weight * sum(F.mse_loss(q, target) for q in m.critic(batch.observations, batch.actions))
    opt.minimise("critic", loss)
    out["critic_loss"] = loss.detach()


def sac_actor_update(
    m: Any, obs: th.Tensor, critic_actions: th.Tensor, log_prob: th.Tensor, ent_coef: th.Tensor,
    opt: Minimiser, out: Out,
) -> None:  # fmt: skip
    """alpha log pi - min Q at `critic_actions` (pi's sample, or a variant's function of it); the
    critic's weights get no gradient with the exact savings."""
    with opt.frozen(m.critic, keep=m.actor.parameters()):
        q_pi = th.cat(m.critic(obs, critic_actions), dim=1).min(dim=1, keepdim=True)[0]
        loss = (ent_coef * log_prob - q_pi).mean()
        opt.minimise("actor", loss)
    out["actor_loss"] = loss.detach()


def sac_step(m: Any, batch: Any, opt: Minimiser, sample: Sampler) -> Out:
    """One SAC gradient step in SB3's order: temperature, critic, actor (targets: the caller)."""
    out: Out = {}
    actions_pi, log_prob = sample(batch.observations)
    ent_coef = sac_temperature_update(m, log_prob, opt, out)
    with th.no_grad():
        next_actions, next_logp = sample(batch.next_observations)
    sac_critic_update(m, batch, next_actions, next_logp, ent_coef, opt, out)
    sac_actor_update(m, batch.observations, actions_pi, log_prob, ent_coef, opt, out)
    return out


# -- TD3 (Fujimoto et al. 2018) -----------------------------------------------------------------------
def td3_target_actions(m: Any, batch: Any) -> th.Tensor:
    """Target policy smoothing: the target actor's action plus clipped Gaussian noise, in [-1, 1]."""
    with th.no_grad():
        noise = batch.actions.clone().normal_(0, m.target_policy_noise)
        noise = noise.clamp(-m.target_noise_clip, m.target_noise_clip)
        return (m.actor_target(batch.next_observations) + noise).clamp(-1, 1)


def td3_critic_update(
    m: Any, batch: Any, next_actions: th.Tensor, opt: Minimiser, out: Out,
    rewards: th.Tensor | None = None, discount: th.Tensor | float | None = None,
) -> None:  # fmt: skip
    """Clipped double-Q target at `next_actions`; `rewards` and `discount` as in `sac_critic_update`."""
    rewards = batch.rewards if rewards is None else rewards
    discount = discount_of(m, batch) if discount is None else discount
    with th.no_grad():
        next_q = th.cat(m.critic_target(batch.next_observations, next_actions), dim=1)
        target = rewards + (1 - batch.dones) * discount * next_q.min(dim=1, keepdim=True)[0]
    loss = sum(F.mse_loss(q, target) for q in m.critic(batch.observations, batch.actions))
    opt.minimise("critic", loss)
    out["critic_loss"] = loss.detach()


def td3_actor_update(
    m: Any, obs: th.Tensor, opt: Minimiser, out: Out,
    to_critic: Callable[[th.Tensor], th.Tensor] | None = None,
) -> None:  # fmt: skip
    """-Q1 at the actor's action (or `to_critic` of it: a variant's regulated action)."""
    actions = m.actor(obs)
    critic_actions = actions if to_critic is None else to_critic(actions)
    with opt.frozen(m.critic, keep=m.actor.parameters()):
        loss = -m.critic.q1_forward(obs, critic_actions).mean()
        opt.minimise("actor", loss)
    out["actor_loss"] = loss.detach()


def td3_step(m: Any, batch: Any, delayed: bool, opt: Minimiser) -> Out:
    """One TD3 gradient step: the critic, and on delayed steps the actor (targets: the caller)."""
    out: Out = {}
    td3_critic_update(m, batch, td3_target_actions(m, batch), opt, out)
    if delayed:
        td3_actor_update(m, batch.observations, opt, out)
    return out


__all__ = [
    "Sampler",
    "discount_of",
    "sac_actor_update",
    "sac_critic_update",
    "sac_step",
    "sac_temperature_update",
    "td3_actor_update",
    "td3_critic_update",
    "td3_step",
    "td3_target_actions",
]

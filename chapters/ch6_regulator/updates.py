"""Algorithm 1's gradient step, written once for SAC-Reg and TD3-Reg (thesis Sec. 6.4; issue 33).

Each update below computes its loss and hands it to a `Minimiser` (`chapters/common/minimisers.py`):
`OptimizerMinimiser` for the eager SB3 path (with or without the exact savings), `TensorMinimiser` for
the fast path (`fast_path.py`, compiled and graph-captured on CUDA). The losses are the thesis's: the
reward critic Eq. (6.5) bootstraps on the regulated next action rho' * a', the actor Eq. (6.6) sees
rho * a with rho detached, the cost critics Eq. (6.7) learn on the executed action, and only the
regulator's optimiser steps on Eq. (6.8). Every function records its detached losses in `out`
(`LOG_KEYS` names); a caller reads them (`.item()` eagerly, a device accumulator on the fast path).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import torch as th
import torch.nn.functional as F

from chapters.ch6_regulator.regulator import regulator_loss
from chapters.common.minimisers import Minimiser
from chapters.common.off_policy_updates import (
    Sampler,
    sac_actor_update,
    sac_critic_update,
    sac_temperature_update,
    td3_actor_update,
    td3_critic_update,
    td3_target_actions,
)

#: Order of the updates inside one gradient step. 'thesis' is Algorithm 1 (reward critic and actor,
#: then cost critics, then regulator); 'code' is the authors' released SAC-Regulator.
UPDATE_ORDERS: dict[str, tuple[str, ...]] = {
    "thesis": ("critic", "actor", "cost", "regulator"),
    "code": ("actor", "regulator", "critic", "cost"),
}
#: A step's detached losses and statistics, by `LOG_KEYS` name.
Out = dict[str, th.Tensor]


def run_in_order(order: str, steps: dict[str, Callable[[], None]]) -> None:
    """Run the named updates of one gradient step in `UPDATE_ORDERS[order]` (absent ones skipped)."""
    for name in UPDATE_ORDERS[order]:
        if name in steps:
            steps[name]()


# -- the parts both methods share: Eqs. (6.7) and (6.8) ---------------------------------------------
def cost_critic_update(m: Any, batch: Any, next_scaled: th.Tensor, opt: Minimiser, out: Out) -> None:
    """Eq. (6.7) on the executed action; the target aggregates the twin target cost critics."""
    policy = m.policy
    with th.no_grad():
        next_cost = policy.cost_estimate(batch.next_observations, next_scaled, m.target_agg, critic="target")
        target = batch.costs + (1 - batch.dones) * m.cost_gamma * next_cost
    loss = sum(F.mse_loss(c, target) for c in policy.cost_critic(batch.observations, batch.actions))
    opt.minimise("cost", loss)
    out["cost_critic_loss"] = loss.detach()


def regulator_update(m: Any, obs: th.Tensor, actions: th.Tensor, opt: Minimiser, out: Out) -> None:
    """Eq. (6.8): only the regulator's optimiser steps; the cost critics pass gradients to the action
    (their weights frozen with the exact savings). The cost is the conservative twin (max)."""
    policy, actions = m.policy, actions.detach()
    with opt.frozen(policy.cost_critic, keep=policy.regulator.parameters()):
        rho = policy.scale(obs, actions)
        cost = th.cat(policy.cost_critic(obs, actions * rho), dim=1).max(dim=1, keepdim=True)[0]
        if m.cost_clip is not None:
            out["cost_clip_fraction"] = ((cost < 0) | (cost > m.cost_clip)).float().mean().detach()
        loss = regulator_loss(policy.clip_cost(cost), rho, m.beta, m.lam)
        opt.minimise("regulator", loss)
    out["regulator_loss"] = loss.detach()


# -- SAC-Reg: SAC's updates (chapters/common/off_policy_updates.py) on the regulated action ----------
def sac_reg_step(m: Any, batch: Any, opt: Minimiser, sample: Sampler) -> Out:
    """Algorithm 1, lines 8-12 (without the target update): the temperature, then the four updates in
    `m.update_order`. `sample` draws (a, log pi) from the actor; a' ~ pi(s') and rho' * a' are drawn
    once, when an update first needs them."""
    out: Out = {}
    actions_pi, log_prob = sample(batch.observations)
    ent_coef = sac_temperature_update(m, log_prob, opt, out)
    cache: dict[str, th.Tensor] = {}

    def next_step() -> tuple[th.Tensor, th.Tensor]:
        if not cache:
            with th.no_grad():
                a_next, cache["logp"] = sample(batch.next_observations)
                cache["scaled"] = a_next * m.policy.scale(batch.next_observations, a_next)
        return cache["scaled"], cache["logp"]

    def critic() -> None:  # Eq. (6.5): bootstrap on rho' * a'; the entropy term uses the raw a'
        scaled, logp = next_step()
        rewards = m.reward_scale * batch.rewards
        sac_critic_update(m, batch, scaled, logp, ent_coef, opt, out, rewards=rewards, discount=m.gamma)

    def actor() -> None:  # Eq. (6.6): gradients reach pi through rho * a, never through rho
        obs = batch.observations
        with th.no_grad():
            rho = m.policy.scale(obs, actions_pi.detach())
        sac_actor_update(m, obs, actions_pi * rho, log_prob, ent_coef, opt, out)

    run_in_order(m.update_order, {
        "critic": critic,
        "actor": actor,
        "cost": lambda: cost_critic_update(m, batch, next_step()[0], opt, out),
        "regulator": lambda: regulator_update(m, batch.observations, actions_pi, opt, out),
    })  # fmt: skip
    return out


# -- TD3-Reg ----------------------------------------------------------------------------------------
def td3_reg_step(m: Any, batch: Any, delayed: bool, opt: Minimiser) -> Out:
    """The updates of Algorithm 1 in `m.update_order`; the actor only on TD3's delayed steps. The
    target next action is the smoothed target-policy action, regulated by the online regulator."""
    out: Out = {}
    a_next = td3_target_actions(m, batch)
    with th.no_grad():
        next_scaled = a_next * m.policy.scale(batch.next_observations, a_next)
        actions_pi = m.actor(batch.observations)

    def regulated(actions: th.Tensor) -> th.Tensor:  # Eq. (6.6): rho * a with rho detached
        with th.no_grad():
            rho = m.policy.scale(batch.observations, actions.detach())
        return actions * rho

    rewards = m.reward_scale * batch.rewards
    steps = {
        "critic": lambda: td3_critic_update(
            m, batch, next_scaled, opt, out, rewards=rewards, discount=m.gamma
        ),
        "cost": lambda: cost_critic_update(m, batch, next_scaled, opt, out),
        "regulator": lambda: regulator_update(m, batch.observations, actions_pi, opt, out),
    }
    if delayed:
        steps["actor"] = lambda: td3_actor_update(m, batch.observations, opt, out, to_critic=regulated)
    run_in_order(m.update_order, steps)
    return out


__all__ = [
    "UPDATE_ORDERS",
    "cost_critic_update",
    "regulator_update",
    "run_in_order",
    "sac_reg_step",
    "td3_reg_step",
]

"""MADDPG (Lowe et al. 2017, thesis baseline [113]) with the shared scan actor (deterministic squash).

Per agent i a centralised critic Q_i(s_1..s_N, a_1..a_N) regresses y_i = c r_i + gamma (1 - d_i)
Q'_i(s', mu'(o'_1)..mu'(o'_N)); the shared actor ascends Q_i through a_i = mu(o_i), the other agents'
actions taken from the replay batch (as in MADDPG's gradient). Exploration: Gaussian action noise.
"""

from __future__ import annotations

import copy
from typing import ClassVar, Literal

import numpy as np
import torch

from chapters.ch4_formation.masac import AgentConfig, CTDEAgent, adam
from chapters.ch4_formation.networks import soft_update, squash


class MADDPGConfig(AgentConfig):
    """MADDPG hyperparameters: the shared ones as MASAC's (same lr, batch, tau, clipping, reward scale)."""

    # std of the Gaussian exploration noise as a fraction of each action's half-range: 0.1 is the
    # common DDPG/TD3 choice on [-1, 1] actions -> (0.05, 0.075) for v in [0, 1], w in [-0.75, 0.75]
    noise_std: float = 0.1
    # 1e-3 * mean(u^2) on the pre-squash output (Lowe et al.'s reference code) keeps sigmoid/tanh unsaturated
    action_reg: float = 1e-3
    other_actions: Literal["buffer", "policy"] = "buffer"  # MADDPG: the others' actions from the batch


class MADDPG(CTDEAgent):
    """Multi-agent DDPG: shared deterministic actor, one centralised MLP critic per agent, target nets."""

    config_cls: ClassVar[type[AgentConfig]] = MADDPGConfig
    _modules = ("actor", "actor_target", "critic", "critic_target")
    _optimizers = ("actor_opt", "critic_opt")
    config: MADDPGConfig

    def _build(self) -> None:
        c = self.config
        self.actor = self._make_actor(stochastic=False)
        self.critic = self._make_mlp_critic(n_q=1)
        self.actor_target = copy.deepcopy(self.actor).requires_grad_(False)
        self.critic_target = copy.deepcopy(self.critic).requires_grad_(False)
        self.actor_opt = adam(self.actor.parameters(), c.lr, self.exact_speedups)
        self.critic_opt = adam(self.critic.parameters(), c.lr, self.exact_speedups)
        low = torch.as_tensor(self.action_low, dtype=torch.float32, device=self.device)
        high = torch.as_tensor(self.action_high, dtype=torch.float32, device=self.device)
        self._low, self._high, self._half = low, high, 0.5 * (high - low)

    @torch.no_grad()
    def act(self, obs: np.ndarray, deterministic: bool = False) -> np.ndarray:
        """obs (N, 52) for any N -> mu(o) (N, 2), plus clipped Gaussian noise unless deterministic."""
        a = self.actor.deterministic(self._obs_tensor(obs))
        if not deterministic:
            noise = torch.randn(a.shape, generator=self.generator, device=self.device)
            a = torch.clamp(a + self.config.noise_std * self._half * noise, self._low, self._high)
        return a.cpu().numpy().astype(np.float32)

    def update(self) -> dict[str, float]:
        """One critic and one actor step, then the Polyak target updates ({} before learning_starts)."""
        batch = self._batch()
        if batch is None:
            return {}
        c = self.config
        n = batch.rew.shape[1]

        with torch.no_grad():
            (q_t,) = self.critic_target(batch.next_obs, self.actor_target.deterministic(batch.next_obs))
            y = c.reward_scale * batch.rew + c.gamma * (1.0 - batch.done) * q_t
        opt = self._minimiser()
        (q,) = self.critic(batch.obs, batch.act)
        critic_loss = (q - y).pow(2).mean(0).sum()  # summed over the agents' critics
        opt.minimise("critic", critic_loss)

        with opt.frozen(self.critic):  # no weight gradients for the critic here (exact savings)
            u, _ = self.actor(batch.obs)
            a = squash(u, self.actor.low, self.actor.high)
            others = batch.act if c.other_actions == "buffer" else None
            (q_pi,) = self.critic(batch.obs, a, others=others, own_action_grad=True)
            actor_loss = -q_pi.mean(0).sum() + c.action_reg * u.pow(2).mean()
            opt.minimise("actor", actor_loss)

        soft_update(self.critic_target, self.critic, c.tau, self.exact_speedups)
        soft_update(self.actor_target, self.actor, c.tau, self.exact_speedups)
        self.n_updates += 1
        return {
            "critic_loss": float(critic_loss.detach()) / n,
            "actor_loss": float(actor_loss.detach()) / n,
            "q_mean": float(q.detach().mean()),
        }

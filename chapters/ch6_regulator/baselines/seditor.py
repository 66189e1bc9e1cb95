"""SEditor (Yu, Xu, Zhang 2022): a utility policy and a safety editor that edits its action.

Executed action a_out = clip(a + 2 Delta_a) with a ~ pi(.|s) and Delta_a ~ pi_d(.|s, a), both
squashed-Gaussian SAC policies with their own learned temperatures. Twin reward critics Q_r and twin
critics Q_c of r_c = -cost learn on the executed action, with targets on a_out'. The utility policy
maximises Q_r(s, a_out) with the editor frozen; the editor maximises w_c Q_c(s, a_out) - w_u
relu(Q_r(s, a) - Q_r(s, a_out)) (the hinge on lost utility); w = softplus(lambda) / sum, with lambda
descending (mean r_c - threshold) * w_c. Defaults from ALF's SEditor (baselines.md).

ALF writes the policy losses as the surrogate 1/2 ||sg(dQ/da + a) - a||^2, whose gradient is -dQ/da:
minimising -Q directly, as here, gives the same gradient.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
import torch as th
import torch.nn.functional as F
from gymnasium import spaces
from stable_baselines3 import SAC
from stable_baselines3.common.noise import ActionNoise
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.torch_layers import FlattenExtractor
from stable_baselines3.common.type_aliases import PyTorchObs, Schedule
from stable_baselines3.common.utils import polyak_update
from stable_baselines3.sac.policies import Actor, SACPolicy

from chapters.common.cost_buffer import CostReplayBuffer, CostReplayBufferSamples
from chapters.common.cost_critic import CostCriticPolicyMixin
from chapters.common.loss_stats import LossStats


def edit(action: th.Tensor, delta: th.Tensor) -> th.Tensor:
    """a_out = clip(a + 2 Delta_a, -1, 1) in the normalised action space (ALF's add_action)."""
    return (action + 2.0 * delta).clamp(-1.0, 1.0)


class SEditorPolicy(CostCriticPolicyMixin, SACPolicy):
    """SAC policy (the utility actor) plus the editor actor pi_d(Delta_a | s, a) and twin Q_c critics."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("n_cost_critics", 2)
        kwargs.setdefault("cost_activation", "relu")
        kwargs.setdefault("cost_lr", 3e-4)
        super().__init__(*args, **kwargs)

    def _build(self, lr_schedule: Schedule) -> None:
        super()._build(lr_schedule)
        obs_dim = int(np.prod(self.observation_space.shape))  # type: ignore[arg-type]
        act_dim = int(np.prod(self.action_space.shape))  # type: ignore[arg-type]
        joint = spaces.Box(-np.inf, np.inf, (obs_dim + act_dim,), np.float32)
        kwargs = {**self.actor_kwargs, "observation_space": joint}
        self.editor = Actor(
            **kwargs, features_extractor=FlattenExtractor(joint), features_dim=obs_dim + act_dim
        )
        self.editor = self.editor.to(self.device)
        self.editor.optimizer = self.optimizer_class(
            self.editor.parameters(), lr=lr_schedule(1), **self.optimizer_kwargs
        )

    def editor_input(self, obs: PyTorchObs, action: th.Tensor) -> th.Tensor:
        return th.cat([self.extract_features(obs, self.actor.features_extractor), action], dim=1)

    def _predict(self, observation: PyTorchObs, deterministic: bool = False) -> th.Tensor:
        action = self.actor(observation, deterministic)
        return edit(action, self.editor(self.editor_input(observation, action), deterministic))


class SEditor(SAC):
    """SEditor on SB3's SAC. cost_threshold: the per-step cost rate the editor enforces (the weight loss
    uses r_c = -cost against -cost_threshold; ALF: 5e-4); weight_lr: Adam on the weights (1e-2);
    editor_ent_init: the editor's initial temperature (1). Other kwargs are SB3 SAC's (ALF: initial
    utility temperature 1, i.e. ent_coef='auto_1.0')."""

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {"MlpPolicy": SEditorPolicy}

    def __init__(
        self,
        policy: Any,
        env: Any,
        cost_threshold: float = 5e-4,
        weight_lr: float = 1e-2,
        editor_ent_init: float = 1.0,
        **kwargs: Any,
    ) -> None:
        self.cost_threshold, self.weight_lr, self.editor_ent_init = cost_threshold, weight_lr, editor_ent_init
        self._stats = LossStats()
        kwargs.setdefault("replay_buffer_class", CostReplayBuffer)
        kwargs.setdefault("ent_coef", "auto_1.0")
        super().__init__(policy, env, **kwargs)

    def _setup_model(self) -> None:
        super()._setup_model()
        self.log_ent_coef_editor = th.log(
            th.tensor([self.editor_ent_init], device=self.device)
        ).requires_grad_(True)
        self.editor_ent_optimizer = th.optim.Adam([self.log_ent_coef_editor], lr=self.lr_schedule(1))
        # initial weights (1, 1) before normalisation: softplus(lambda) = 1
        self.lambda_raw = th.full((2,), float(np.log(np.e - 1.0)), device=self.device).requires_grad_(True)
        self.weight_optimizer = th.optim.Adam([self.lambda_raw], lr=self.weight_lr)

    @property
    def weights(self) -> th.Tensor:
        """(w_u, w_c): softplus of the raw weights, normalised to sum to one."""
        w = F.softplus(self.lambda_raw)
        return w / w.sum()

    @property
    def safety_weight(self) -> float:
        return float(self.weights[1].detach())

    # -- acting -------------------------------------------------------------------------------------
    def _sample_action(
        self, learning_starts: int, action_noise: ActionNoise | None = None, n_envs: int = 1
    ) -> tuple[np.ndarray, np.ndarray]:
        """Utility action (uniform during warm-up), then the editor's edit; a_out is executed and stored."""
        obs_t, _ = self.policy.obs_to_tensor(self._last_obs)
        with th.no_grad():
            if self.num_timesteps < learning_starts:
                raw = self.policy.scale_action(np.array([self.action_space.sample() for _ in range(n_envs)]))
                a = th.as_tensor(raw, dtype=th.float32, device=self.device)
            else:
                a = self.actor(obs_t, False)
            out = edit(a, self.policy.editor(self.policy.editor_input(obs_t, a), False)).cpu().numpy()
        return self.policy.unscale_action(out), out

    # -- learning -----------------------------------------------------------------------------------
    def train(self, gradient_steps: int, batch_size: int = 64) -> None:
        self.policy.set_training_mode(True)
        optimizers = [self.actor.optimizer, self.critic.optimizer, self.policy.editor.optimizer]
        self._update_learning_rate(optimizers)
        for _ in range(gradient_steps):
            self._gradient_step(self.replay_buffer.sample(batch_size, env=self._vec_normalize_env))
        self._n_updates += gradient_steps

    def _temperature(
        self, log_coef: th.Tensor, optimizer: th.optim.Optimizer, log_prob: th.Tensor
    ) -> th.Tensor:
        loss = -(log_coef * (log_prob + self.target_entropy).detach()).mean()
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        return th.exp(log_coef.detach())

    def _gradient_step(self, batch: CostReplayBufferSamples) -> None:
        obs, pol = batch.observations, self.policy
        a, logp = self.actor.action_log_prob(obs)
        delta, logp_d = pol.editor.action_log_prob(pol.editor_input(obs, a.detach()))
        logp, logp_d = logp.reshape(-1, 1), logp_d.reshape(-1, 1)
        assert self.log_ent_coef is not None and self.ent_coef_optimizer is not None
        alpha = self._temperature(self.log_ent_coef, self.ent_coef_optimizer, logp)
        alpha_d = self._temperature(self.log_ent_coef_editor, self.editor_ent_optimizer, logp_d)

        with th.no_grad():  # targets on the edited next action a_out'
            a2, logp2 = self.actor.action_log_prob(batch.next_observations)
            d2, logp_d2 = pol.editor.action_log_prob(pol.editor_input(batch.next_observations, a2))
            out2 = edit(a2, d2)
            q2 = th.cat(self.critic_target(batch.next_observations, out2), dim=1).min(1, keepdim=True)[0]
            entropy = alpha * logp2.reshape(-1, 1) + alpha_d * logp_d2.reshape(-1, 1)
            y_r = batch.rewards + (1 - batch.dones) * self.gamma * (q2 - entropy)
            qc2 = pol.cost_estimate(batch.next_observations, out2, "min", critic="target")
            y_c = -batch.costs + (1 - batch.dones) * self.gamma * qc2
        for net, target, key in (
            (self.critic, y_r, "critic_loss"),
            (pol.cost_critic, y_c, "cost_critic_loss"),
        ):
            loss = sum(F.mse_loss(q, target) for q in net(obs, batch.actions))
            net.optimizer.zero_grad()
            loss.backward()
            net.optimizer.step()
            self._stats.add(key, loss.item())

        def q_r(action: th.Tensor) -> th.Tensor:
            return th.cat(self.critic(obs, action), dim=1).min(1, keepdim=True)[0]

        # utility policy: maximise Q_r of its edited action, the editor frozen
        actor_loss = (alpha * logp - q_r(edit(a, delta.detach()))).mean()
        self.actor.optimizer.zero_grad()
        actor_loss.backward()
        self.actor.optimizer.step()

        # editor: maximise w_c Q_c(s, a_out) - w_u relu(Q_r(s, a) - Q_r(s, a_out))
        w_u, w_c = self.weights.detach()
        out = edit(a.detach(), delta)
        with th.no_grad():
            q_a = q_r(a.detach())
        lost_utility = F.relu(q_a - q_r(out))
        editor_loss = (
            alpha_d * logp_d - (w_c * pol.cost_estimate(obs, out, "min") - w_u * lost_utility)
        ).mean()
        pol.editor.optimizer.zero_grad()
        editor_loss.backward()
        pol.editor.optimizer.step()

        # weights: more weight on safety while the mean r_c = -cost is below its threshold -cost_threshold
        weight_loss = (-batch.costs.mean() + self.cost_threshold) * self.weights[1]
        self.weight_optimizer.zero_grad()
        weight_loss.backward()
        self.weight_optimizer.step()

        polyak_update(self.critic.parameters(), self.critic_target.parameters(), self.tau)
        polyak_update(pol.cost_critic.parameters(), pol.cost_critic_target.parameters(), self.tau)
        for key, val in (
            ("actor_loss", actor_loss),
            ("editor_loss", editor_loss),
            ("lost_utility", lost_utility),
        ):
            self._stats.add(key, val.mean().item())

    # -- logging and saving -------------------------------------------------------------------------
    def log_quantities(self) -> dict[str, float]:
        """Columns for the training CSV: the safety weight w_c and mean losses."""
        keys = ("critic_loss", "cost_critic_loss", "actor_loss", "editor_loss", "lost_utility")
        return {"safety_weight": self.safety_weight, **self._stats.means(keys)}

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "_stats"]

    def _get_torch_save_params(self) -> tuple[list[str], list[str]]:
        state_dicts, variables = super()._get_torch_save_params()
        extra = [
            "policy.cost_critic.optimizer",
            "policy.editor.optimizer",
            "editor_ent_optimizer",
            "weight_optimizer",
        ]
        return [*state_dicts, *extra], [*variables, "log_ent_coef_editor", "lambda_raw"]

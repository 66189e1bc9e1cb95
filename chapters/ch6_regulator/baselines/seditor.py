"""SEditor (Yu, Xu, Zhang 2022): a utility policy and a safety editor that edits its action.

Executed action a_out = clip(a + 2 Delta_a) with a ~ pi(.|s) and Delta_a ~ pi_d(.|s, a), both
squashed-Gaussian SAC policies with their own learned temperatures. Twin reward critics Q_r and twin
critics Q_c of r_c = -cost learn on the executed action, with targets on a_out'. The utility policy
maximises Q_r(s, a_out) with the editor frozen; the editor maximises w_c Q_c(s, a_out) - w_u
relu(Q_r(s, a) - Q_r(s, a_out)) (the hinge on lost utility); w = softplus(lambda) / sum.

Defaults follow ALF's safe-locomotion configuration (baselines.md, "SEditor = ALF SEditorAlgorithm"):

- The weights (ALF's LagrangianRewardWeightAlgorithm) take one Adam step per training iteration, after
  its gradient steps, on L = (mean r_c - threshold) * softplus(lambda_c) over the latest rollout, i.e.
  the last `unroll_length` env steps (ALF: unroll_length 100). Only lambda_c is trained (ALF's
  thresholds [None, thr]: the utility weight keeps its initial value 1), and softplus(lambda) is
  capped at `weight_cap` (ALF max_weight 50). An iteration is defined by `unroll_length` env steps,
  so the weight cadence does not depend on `train_freq`; with `train_freq` = `gradient_steps` = 100
  (ch6.yaml) one iteration is also one SB3 collect+train call, as in ALF.
- Target entropies: ALF's calc_default_target_entropy, sum_i log(min_prob (high_i - low_i)), with
  min_prob 0.184 for the utility policy and 0.05 for the editor. SB3's log-probabilities are in the
  normalised [-1, 1] action space; the affine Jacobian cancels, so the target is dim * log(2 min_prob).

The behaviour before ALF alignment stays reachable: weight_update='per_gradient_step',
weight_source='replay', trained_weights='both', weight_cap=None, utility_min_prob=None and
editor_min_prob=None (both targets SB3's -dim(A) unless target_entropy is given).

ALF writes the policy losses as the surrogate 1/2 ||sg(dQ/da + a) - a||^2, whose gradient is -dQ/da:
minimising -Q directly, as here, gives the same gradient.
"""

from __future__ import annotations

import math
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
from stable_baselines3.sac.policies import Actor, SACPolicy

from chapters.common.config import ConfigError, check_choice
from chapters.common.cost_buffer import CostReplayBuffer, CostReplayBufferSamples
from chapters.common.cost_critic import CostCriticPolicyMixin
from chapters.common.exact_speedups import ExactSpeedupsMixin
from chapters.common.loss_stats import LossStats
from chapters.common.minimisers import Minimiser, OptimizerMinimiser

#: when the weights move: once per training iteration (ALF) or on every gradient step
WEIGHT_UPDATES = ("per_iteration", "per_gradient_step")
#: the mean cost the weight loss uses: the latest rollout (ALF) or the replay mini-batches
WEIGHT_SOURCES = ("rollout", "replay")
#: which raw weights the optimiser moves: only lambda_c (ALF) or both through the normalised w_c
TRAINED_WEIGHTS = ("cost", "both")
LOG_KEYS = ("critic_loss", "cost_critic_loss", "actor_loss", "editor_loss", "lost_utility", "weight_cost")


def edit(action: th.Tensor, delta: th.Tensor) -> th.Tensor:
    """a_out = clip(a + 2 Delta_a, -1, 1) in the normalised action space (ALF's add_action)."""
    return (action + 2.0 * delta).clamp(-1.0, 1.0)


def target_entropy(action_dim: int, min_prob: float) -> float:
    """ALF's calc_default_target_entropy, sum_i log(min_prob (high_i - low_i)), on the [-1, 1] range."""
    return float(action_dim * math.log(2.0 * min_prob))


def inv_softplus(x: float) -> float:
    """lambda with softplus(lambda) = x (x > 0)."""
    return float(x + math.log(-math.expm1(-x)))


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
        """The editor's input (s, a): flattened observation next to the utility action."""
        return th.cat([self.extract_features(obs, self.actor.features_extractor), action], dim=1)

    def _predict(self, observation: PyTorchObs, deterministic: bool = False) -> th.Tensor:
        action = self.actor(observation, deterministic)
        return edit(action, self.editor(self.editor_input(observation, action), deterministic))


class SEditor(ExactSpeedupsMixin, SAC):
    """SEditor on SB3's SAC, ALF's safe-locomotion configuration by default (see the module docstring).

    cost_threshold: per-step cost rate the weights enforce (loss on r_c = -cost against -cost_threshold);
    weight_lr: Adam on the raw weights (ALF 1e-2); editor_ent_init: the editor's initial temperature
    (ALF 1); weight_update: 'per_iteration' | 'per_gradient_step'; weight_source: 'rollout' | 'replay';
    trained_weights: 'cost' | 'both'; weight_cap: cap on softplus(lambda) (None: no cap); unroll_length:
    env steps (per env) of one training iteration and of the rollout the weights see; utility_min_prob /
    editor_min_prob: ALF target-entropy min_prob (utility None: SB3's own `target_entropy` kwarg,
    default -dim(A); editor None: the utility policy's target). Other kwargs are SB3 SAC's (ALF:
    initial utility temperature 1, i.e. ent_coef='auto_1.0').
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {"MlpPolicy": SEditorPolicy}

    def __init__(
        self,
        policy: Any,
        env: Any,
        cost_threshold: float = 5e-4,
        weight_lr: float = 1e-2,
        editor_ent_init: float = 1.0,
        weight_update: str = "per_iteration",
        weight_source: str = "rollout",
        trained_weights: str = "cost",
        weight_cap: float | None = 50.0,
        unroll_length: int = 100,
        utility_min_prob: float | None = 0.184,
        editor_min_prob: float | None = 0.05,
        **kwargs: Any,
    ) -> None:
        self.weight_update = check_choice(weight_update, WEIGHT_UPDATES, "SEditor weight_update")
        self.weight_source = check_choice(weight_source, WEIGHT_SOURCES, "SEditor weight_source")
        self.trained_weights = check_choice(trained_weights, TRAINED_WEIGHTS, "SEditor trained_weights")
        if weight_cap is not None and not weight_cap > 0:
            raise ConfigError(f"SEditor weight_cap must be > 0 or null (no cap), got {weight_cap}")
        if int(unroll_length) < 1:
            raise ConfigError(
                f"SEditor unroll_length must be a positive number of env steps, got {unroll_length}"
            )
        for key, value in (("utility_min_prob", utility_min_prob), ("editor_min_prob", editor_min_prob)):
            if value is not None and not 0 < value <= 0.5:
                raise ConfigError(
                    f"SEditor {key} must be in (0, 0.5] (0.5: uniform actions) or null, got {value}"
                )
        if utility_min_prob is not None and "target_entropy" in kwargs:
            raise ConfigError(
                "SEditor: set either target_entropy or utility_min_prob, not both "
                "(utility_min_prob: null lets target_entropy take effect)"
            )
        self.cost_threshold, self.weight_lr, self.editor_ent_init = cost_threshold, weight_lr, editor_ent_init
        self.weight_cap, self.unroll_length = weight_cap, int(unroll_length)
        self.utility_min_prob, self.editor_min_prob = utility_min_prob, editor_min_prob
        self._stats = LossStats()
        kwargs.setdefault("replay_buffer_class", CostReplayBuffer)
        kwargs.setdefault("ent_coef", "auto_1.0")
        super().__init__(policy, env, **kwargs)

    def _setup_model(self) -> None:
        super()._setup_model()
        act_dim = int(np.prod(self.action_space.shape))  # type: ignore[arg-type]
        if self.utility_min_prob is not None:
            self.target_entropy = target_entropy(act_dim, self.utility_min_prob)
        self.editor_target_entropy = (  # None: the utility policy's target, as before ALF alignment
            target_entropy(act_dim, self.editor_min_prob)
            if self.editor_min_prob is not None
            else float(self.target_entropy)
        )
        self.log_ent_coef_editor = th.log(
            th.tensor([self.editor_ent_init], device=self.device)
        ).requires_grad_(True)
        self.editor_ent_optimizer = th.optim.Adam([self.log_ent_coef_editor], lr=self.lr_schedule(1))
        # initial weights (1, 1) before normalisation: softplus(lambda) = 1 (ALF init_weights)
        self.lambda_raw = th.full((2,), inv_softplus(1.0), device=self.device).requires_grad_(True)
        self.weight_optimizer = th.optim.Adam([self.lambda_raw], lr=self.weight_lr)
        self._fuse_optimizers()  # the editor's and the weights' optimisers too (exact_speedups)
        if not hasattr(self, "_last_weight_update"):  # kept by load(), which runs this after restoring
            self._reset_weight_iteration()

    def _reset_weight_iteration(self) -> None:
        """The first iteration starts when learning does (ALF: after the initial collect)."""
        self._last_weight_update = self.learning_starts  # env steps at the last weight update
        self._replay_cost: list[float] = []  # mini-batch mean costs since the last weight update

    def _setup_learn(
        self,
        total_timesteps: int,
        callback: Any = None,
        reset_num_timesteps: bool = True,
        *args: Any,
        **kwargs: Any,
    ) -> tuple[int, Any]:
        if reset_num_timesteps:  # a fresh count of env steps restarts the iteration clock
            self._reset_weight_iteration()
        return super()._setup_learn(total_timesteps, callback, reset_num_timesteps, *args, **kwargs)

    @property
    def weights(self) -> th.Tensor:
        """(w_u, w_c): softplus of the raw weights, normalised to sum to one."""
        w = F.softplus(self.lambda_raw)
        return w / w.sum()

    @property
    def safety_weight(self) -> float:
        """Normalised w_c, the editor's weight on Q_c."""
        return float(self.weights[1].detach())

    @property
    def cost_weight(self) -> float:
        """Unnormalised softplus(lambda_c), the quantity `weight_cap` caps."""
        return float(F.softplus(self.lambda_raw[1]).detach())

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
        """One SB3 collect+train call: the gradient steps, then the weight update once an iteration is due."""
        self.policy.set_training_mode(True)
        optimizers = [self.actor.optimizer, self.critic.optimizer, self.policy.editor.optimizer]
        self._update_learning_rate(optimizers)
        per_step = self.weight_update == "per_gradient_step"
        rollout_cost = self._rollout_cost() if per_step and self.weight_source == "rollout" else None
        for _ in range(gradient_steps):
            batch = self.replay_buffer.sample(batch_size, env=self._vec_normalize_env)
            self._gradient_step(batch)
            if per_step:
                self._update_weights(rollout_cost if rollout_cost is not None else float(batch.costs.mean()))
            elif self.weight_source == "replay":
                self._replay_cost.append(float(batch.costs.mean()))
        self._n_updates += gradient_steps
        if not per_step and self.num_timesteps - self._last_weight_update >= self.unroll_length * self.n_envs:
            rollout = self.weight_source == "rollout"
            self._update_weights(self._rollout_cost() if rollout else float(np.mean(self._replay_cost)))
            self._last_weight_update, self._replay_cost = self.num_timesteps, []

    def _rollout_cost(self) -> float:
        """Mean cost of the latest rollout: the last `unroll_length` env steps in the buffer, all envs."""
        buf = self.replay_buffer
        filled = buf.buffer_size if buf.full else buf.pos
        idx = (buf.pos - 1 - np.arange(min(self.unroll_length, filled))) % buf.buffer_size
        return float(buf.costs[idx].mean())  # type: ignore[attr-defined]

    def _update_weights(self, mean_cost: float) -> None:
        """One Adam step on ALF's L = (mean r_c - thr) w_c with r_c = -cost, thr = -cost_threshold."""
        violation = -mean_cost + self.cost_threshold  # < 0 while the cost rate exceeds the threshold
        if self.trained_weights == "cost":  # lambda_u gets no gradient: w_u stays at its initial 1
            weight_loss = violation * F.softplus(self.lambda_raw[1])
        else:  # the normalised w_c moves both raw weights
            weight_loss = violation * self.weights[1]
        self.weight_optimizer.zero_grad()
        weight_loss.backward()
        self.weight_optimizer.step()
        if self.weight_cap is not None:  # ALF max_weight: softplus(lambda) <= cap
            with th.no_grad():
                self.lambda_raw.clamp_(max=inv_softplus(self.weight_cap))
        self._stats.add("weight_cost", mean_cost)

    def _minimiser(self) -> OptimizerMinimiser:
        """The optimisers of one gradient step by name (the weight optimiser steps once an iteration)."""
        pol = self.policy
        return OptimizerMinimiser(
            {
                "actor": self.actor.optimizer,
                "critic": self.critic.optimizer,
                "cost": pol.cost_critic.optimizer,
                "editor": pol.editor.optimizer,
                "ent": self.ent_coef_optimizer,
                "editor_ent": self.editor_ent_optimizer,
            },
            self.exact_speedups,
        )

    def _temperature(
        self, log_coef: th.Tensor, name: str, log_prob: th.Tensor, target: float, opt: Minimiser
    ) -> th.Tensor:
        """SAC temperature step of optimiser `name` toward `target` entropy; returns the (detached)
        temperature from before the step."""
        opt.minimise(name, -(log_coef * (log_prob + target).detach()).mean())
        return th.exp(log_coef.detach())

    def _gradient_step(self, batch: CostReplayBufferSamples) -> None:
        """Temperatures, critics, utility actor, editor, then the target networks."""
        obs, pol = batch.observations, self.policy
        a, logp = self.actor.action_log_prob(obs)
        delta, logp_d = pol.editor.action_log_prob(pol.editor_input(obs, a.detach()))
        logp, logp_d = logp.reshape(-1, 1), logp_d.reshape(-1, 1)
        assert self.log_ent_coef is not None and self.ent_coef_optimizer is not None
        opt = self._minimiser()
        alpha = self._temperature(self.log_ent_coef, "ent", logp, float(self.target_entropy), opt)
        alpha_d = self._temperature(
            self.log_ent_coef_editor, "editor_ent", logp_d, self.editor_target_entropy, opt
        )
        y_r, y_c = self._targets(batch, alpha, alpha_d)
        self._critic_step(self.critic, "critic", obs, batch.actions, y_r, "critic_loss", opt)
        self._critic_step(pol.cost_critic, "cost", obs, batch.actions, y_c, "cost_critic_loss", opt)
        self._actor_step(obs, a, logp, delta, alpha, opt)
        self._editor_step(obs, a, delta, logp_d, alpha_d, opt)
        self._update_targets(
            [
                (self.critic.parameters(), self.critic_target.parameters()),
                (pol.cost_critic.parameters(), pol.cost_critic_target.parameters()),
            ]
        )

    def _targets(
        self, batch: CostReplayBufferSamples, alpha: th.Tensor, alpha_d: th.Tensor
    ) -> tuple[th.Tensor, th.Tensor]:
        """TD targets on the edited next action a_out': y_r (soft, both entropies) and y_c of r_c = -cost."""
        pol, next_obs = self.policy, batch.next_observations
        with th.no_grad():
            a2, logp2 = self.actor.action_log_prob(next_obs)
            d2, logp_d2 = pol.editor.action_log_prob(pol.editor_input(next_obs, a2))
            out2 = edit(a2, d2)
            q2 = th.cat(self.critic_target(next_obs, out2), dim=1).min(1, keepdim=True)[0]
            entropy = alpha * logp2.reshape(-1, 1) + alpha_d * logp_d2.reshape(-1, 1)
            y_r = batch.rewards + (1 - batch.dones) * self.gamma * (q2 - entropy)
            qc2 = pol.cost_estimate(next_obs, out2, "min", critic="target")
            y_c = -batch.costs + (1 - batch.dones) * self.gamma * qc2
        return y_r, y_c

    def _critic_step(
        self, net: th.nn.Module, name: str, obs: th.Tensor, actions: th.Tensor, target: th.Tensor, key: str,
        opt: Minimiser,
    ) -> None:  # fmt: skip
        """MSE step of every replica of `net` (Q_r or Q_c) on the stored executed action."""
        loss = sum(F.mse_loss(q, target) for q in net(obs, actions))
        opt.minimise(name, loss)  # type: ignore[arg-type]
        self._stats.add(key, loss.item())  # type: ignore[union-attr]

    def _q_r(self, obs: th.Tensor, action: th.Tensor) -> th.Tensor:
        """min over the twin reward critics."""
        return th.cat(self.critic(obs, action), dim=1).min(1, keepdim=True)[0]

    def _actor_step(
        self, obs: th.Tensor, a: th.Tensor, logp: th.Tensor, delta: th.Tensor, alpha: th.Tensor,
        opt: Minimiser,
    ) -> None:  # fmt: skip
        """Utility policy: maximise Q_r of its edited action, the editor frozen, minus alpha_0 H."""
        with opt.frozen(self.critic):  # the critics pass gradients to the action only
            actor_loss = (alpha * logp - self._q_r(obs, edit(a, delta.detach()))).mean()
            opt.minimise("actor", actor_loss)
        self._stats.add("actor_loss", actor_loss.item())

    def _editor_step(
        self, obs: th.Tensor, a: th.Tensor, delta: th.Tensor, logp_d: th.Tensor, alpha_d: th.Tensor,
        opt: Minimiser,
    ) -> None:  # fmt: skip
        """Editor: maximise w_c Q_c(s, a_out) - w_u relu(Q_r(s, a) - Q_r(s, a_out)), minus alpha_1 H."""
        pol = self.policy
        w_u, w_c = self.weights.detach()
        out = edit(a.detach(), delta)
        with th.no_grad():
            q_a = self._q_r(obs, a.detach())
        with opt.frozen(self.critic, pol.cost_critic):
            lost_utility = F.relu(q_a - self._q_r(obs, out))
            editor_loss = (
                alpha_d * logp_d - (w_c * pol.cost_estimate(obs, out, "min") - w_u * lost_utility)
            ).mean()
            opt.minimise("editor", editor_loss)
        self._stats.add("editor_loss", editor_loss.item())
        self._stats.add("lost_utility", lost_utility.mean().item())

    # -- logging and saving -------------------------------------------------------------------------
    def log_quantities(self) -> dict[str, float]:
        """CSV columns: normalised w_c, the capped softplus(lambda_c), the weight loss's mean cost, losses."""
        return {
            "safety_weight": self.safety_weight,
            "cost_weight": self.cost_weight,
            **self._stats.means(LOG_KEYS),
        }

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

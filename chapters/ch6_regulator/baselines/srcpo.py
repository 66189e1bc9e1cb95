"""SRCPO (Kim, Min, Oh, NeurIPS 2024): spectral-risk-constrained policy optimisation, off-policy.

Bilevel (baselines.md, "SRCPO"): for fixed dual variables beta the inner problem constrains the sub-risk
    R(beta) = eta_0 E[Z] + sum_j d_eta_j E[(Z - beta_j)^+] + sum_j d_eta_j (1 - alpha_j) beta_j <= d/(1-gamma)
(`spectral_risk.py`); the outer problem learns the distribution of beta (`beta_state.py`). Per update:

1. the running observation normalisation takes in the newest `n_steps` x n_envs observations;
2. `critic_iters` steps of the quantile Huber loss on replay minibatches fit the action-conditioned reward
   critics Z_r(s, beta_t, a) and cost critics Z_c(s, beta_t, a) to r (or c) + gamma (1 - term) Z(s', a'),
   a' ~ pi(s'), on the pooled atoms of the target critics (2 x 25 quantiles -> 50 targets);
3. the policy step: the newest `n_update_steps` transitions are cut into `chunk_steps`-long pieces of one
   env column (beta chunks). For each chunk k, with reparameterised a = mu + sigma eps (eps fixed),
       max_x g_k^T x  s.t.  c_k + b_k^T x <= 0,  x^T H_k x / 2 <= max_kl,
   g_k = grad E_k[Q_r(s, a)], b_k = grad E_k[Q_R(s, a)] / (1 - gamma),
   Q_R = eta_0 E[Z_c] + sum_j d_eta_j E[(Z_c - beta_t,j)^+] (the sub-risk's action value in the
   augmented state, CVaR-MDP style), c_k = R_k(beta) - d / (1 - gamma) at the chunk's episode-initial
   states, H_k the Fisher of the chunk's KL. Each QP is solved by CG + CPO's closed form, with the
   recovery step -sqrt(2 delta / b^T H^-1 b) H^-1 b when infeasible; the chunks' steps are averaged and
   a backtracking line search (`line_decay`) keeps KL <= max_kl;
4. the beta sampler's mean takes one Adam step on -Q_r(s_0, beta) + k relu(R(beta) - d / (1 - gamma)).

SB3's off-policy loop collects the transitions (into a replay of 1e5) and drives the callbacks, so SRCPO
logs, checkpoints (model + replay buffer) and resumes like SAC-Reg. Defaults: the authors' safetygym.yaml.
"""

from __future__ import annotations

from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
import torch as th
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.noise import ActionNoise
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import RolloutReturn, Schedule, TrainFreq, TrainFrequencyUnit
from stable_baselines3.common.utils import polyak_update
from stable_baselines3.common.vec_env import VecEnv
from torch import nn

from chapters.ch6_regulator.baselines.beta_state import (
    BetaSampler,
    BetaStateWrapper,
    beta_sampler_loss,
    decode_beta,
    encode_beta,
)
from chapters.ch6_regulator.baselines.obs_norm import RunningNormExtractor
from chapters.ch6_regulator.baselines.quantile_critic import (
    QuantileCritic,
    pooled_quantiles,
    quantile_huber_loss,
)
from chapters.ch6_regulator.baselines.spectral_risk import SpectralRisk
from chapters.ch6_regulator.baselines.trust_region import (
    CPOStep,
    average_steps,
    chunk_step,
    fisher_vector_product,
    flat_grad,
    flat_params,
    set_flat_params,
)
from chapters.common.cost_buffer import CostReplayBuffer
from chapters.common.episode_costs import EpisodeCostTracker
from chapters.common.loss_stats import LossStats

#: keyword arguments SRCPO sets itself from its own names; passing them raises.
RESERVED = {
    "batch_size": "critic_batch_size",
    "train_freq": "n_steps",
    "gradient_steps": "critic_iters",
    "action_noise": "(none: the Gaussian policy explores)",
    "tau": "target_tau",
    "use_sde": "(none: a state-independent Gaussian)",
}


class SRCPOReplayBuffer(CostReplayBuffer):
    """Cost replay that also keeps each transition's episode-initial observation (with beta_0), from
    `info["episode_initial_obs"]` of the beta-state wrapper; the chunks' R(beta) is evaluated there."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.initial_obs = np.zeros_like(self.observations)

    def add(
        self,
        obs: np.ndarray,
        next_obs: np.ndarray,
        action: np.ndarray,
        reward: np.ndarray,
        done: np.ndarray,
        infos: list[dict[str, Any]],
    ) -> None:
        first = [info.get("episode_initial_obs") for info in infos]
        self.initial_obs[self.pos] = np.stack(
            [np.asarray(o if o is not None else obs[i]).reshape(-1) for i, o in enumerate(first)]
        ).reshape(self.initial_obs[self.pos].shape)
        super().add(obs, next_obs, action, reward, done, infos)


def gaussian_kl(mu0: th.Tensor, std0: th.Tensor, mu1: th.Tensor, std1: th.Tensor) -> th.Tensor:
    """KL(N(mu0, std0) || N(mu1, std1)) of diagonal Gaussians, summed over the action dimensions."""
    var0, var1 = std0**2, std1**2
    return (th.log(std1 / std0) + (var0 + (mu0 - mu1) ** 2) / (2 * var1) - 0.5).sum(-1)


class SRCPOPolicy(BasePolicy):
    """beta-conditioned Gaussian actor (state-independent std) in the [-1, 1]-scaled action space, plus
    `n_critics` reward and `n_critics` cost quantile critics and their targets; one running-normalisation
    extractor (no parameters) feeds all of them, the encoded beta entries pass through it unchanged."""

    def __init__(
        self,
        observation_space: gym.spaces.Box,
        action_space: gym.spaces.Box,
        lr_schedule: Schedule,
        net_arch: list[int] | None = None,
        activation_fn: type[nn.Module] = nn.LeakyReLU,
        n_quantiles: int = 25,
        n_critics: int = 2,
        z_max: float = 100.0,
        n_levels: int = 1,
        normalize_obs: bool = True,
        log_std_init: float = 0.0,
        optimizer_class: type[th.optim.Optimizer] = th.optim.Adam,
        optimizer_kwargs: dict[str, Any] | None = None,
    ) -> None:
        passthrough = n_levels if normalize_obs else 10**9  # without normalisation every entry passes
        super().__init__(
            observation_space,
            action_space,
            features_extractor_class=RunningNormExtractor,
            features_extractor_kwargs={"n_passthrough": passthrough},
            optimizer_class=optimizer_class,
            optimizer_kwargs=optimizer_kwargs,
            squash_output=True,  # predict() unscales the clipped [-1, 1] action
        )
        self.net_arch = list(net_arch or [512, 512])
        self.activation_fn = activation_fn
        self.n_quantiles, self.n_critics, self.z_max, self.n_levels = n_quantiles, n_critics, z_max, n_levels
        self.normalize_obs, self.log_std_init = normalize_obs, log_std_init
        self.features_extractor = self.make_features_extractor()
        feat, act = self.features_extractor.features_dim, int(np.prod(action_space.shape))
        layers: list[nn.Module] = []
        width_in = feat
        for width in self.net_arch:
            layers += [nn.Linear(width_in, width), activation_fn()]
            width_in = width
        self.actor_net = nn.Sequential(*layers, nn.Linear(width_in, act))
        self.log_std = nn.Parameter(th.full((act,), float(log_std_init)))

        def critics(z: float | None) -> nn.ModuleList:
            return nn.ModuleList(
                QuantileCritic(feat + act, n_quantiles, self.net_arch, activation_fn, z)
                for _ in range(n_critics)
            )

        self.reward_critics, self.cost_critics = critics(None), critics(z_max)
        self.reward_targets, self.cost_targets = critics(None), critics(z_max)
        self.reward_targets.load_state_dict(self.reward_critics.state_dict())
        self.cost_targets.load_state_dict(self.cost_critics.state_dict())
        self.reward_targets.requires_grad_(False)
        self.cost_targets.requires_grad_(False)
        self.reward_optimizer = optimizer_class(
            self.reward_critics.parameters(), lr=lr_schedule(1), **self.optimizer_kwargs
        )
        self.cost_optimizer = optimizer_class(
            self.cost_critics.parameters(), lr=lr_schedule(1), **self.optimizer_kwargs
        )

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.pop("features_extractor_class", None)
        data.pop("features_extractor_kwargs", None)
        data.update(
            net_arch=self.net_arch,
            activation_fn=self.activation_fn,
            n_quantiles=self.n_quantiles,
            n_critics=self.n_critics,
            z_max=self.z_max,
            n_levels=self.n_levels,
            normalize_obs=self.normalize_obs,
            log_std_init=self.log_std_init,
            optimizer_class=self.optimizer_class,
            optimizer_kwargs=self.optimizer_kwargs,
        )
        return data

    def features(self, obs: th.Tensor) -> th.Tensor:
        return self.extract_features(obs, self.features_extractor)

    def action_dist(self, features: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        """Mean and std of pi(. | s, beta_t) in the scaled action space (unclipped)."""
        return self.actor_net(features), self.log_std.exp().expand(len(features), -1)

    def actor_parameters(self) -> list[th.Tensor]:
        return [*self.actor_net.parameters(), self.log_std]

    def forward(self, obs: th.Tensor, deterministic: bool = False) -> th.Tensor:
        return self._predict(obs, deterministic)

    def _predict(self, observation: th.Tensor, deterministic: bool = False) -> th.Tensor:
        mean, std = self.action_dist(self.features(observation))
        action = mean if deterministic else mean + std * th.randn_like(mean)
        return action.clamp(-1.0, 1.0)


class SRCPO(OffPolicyAlgorithm):
    """SRCPO with CVaR_0.75 by default (module docstring: the update). cost_limit: d per step (0.025);
    n_steps: env steps per env between updates; critic_iters / critic_batch_size: critic minibatch steps
    per update and their size; n_update_steps / chunk_steps: the policy step's newest transitions and its
    beta-chunk length; target_tau: target critics <- tau critic + (1 - tau) target at each update (1: copy).
    The other keyword arguments are SB3's off-policy ones (buffer_size: the replay, 1e5)."""

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {"MlpPolicy": SRCPOPolicy}
    policy: SRCPOPolicy
    replay_buffer: SRCPOReplayBuffer
    LOSS_KEYS = ("reward_critic_loss", "cost_critic_loss", "kl", "line_search_frac", "beta_loss")

    def __init__(
        self,
        policy: Any,
        env: Any,
        learning_rate: float = 3e-4,
        buffer_size: int = 100_000,
        learning_starts: int = 0,
        n_steps: int = 1000,
        critic_iters: int = 40,
        critic_batch_size: int = 1000,
        n_update_steps: int = 10_000,
        chunk_steps: int = 1000,
        target_tau: float = 1.0,
        gamma: float = 0.99,
        cost_gamma: float | None = None,
        cost_limit: float = 0.025,
        eta0: float = 0.0,
        delta_etas: tuple[float, ...] | list[float] = (4.0,),
        alphas: tuple[float, ...] | list[float] = (0.75,),
        z_max: float = 100.0,
        n_quantiles: int = 25,
        n_critics: int = 2,
        max_kl: float = 0.001,
        damping: float = 0.01,
        cg_iters: int = 10,
        line_decay: float = 0.8,
        line_steps: int = 15,
        max_grad_norm: float = 1.0,
        beta_std: float = 0.05,
        beta_lr: float = 3e-4,
        beta_penalty: float = 10.0,
        beta_init: float = 0.01,
        beta_draws: int = 16,
        normalize_obs: bool = True,
        log_std_init: float = 0.0,
        cost_window: int = 100,
        policy_kwargs: dict[str, Any] | None = None,
        _init_setup_model: bool = True,
        **kwargs: Any,
    ) -> None:
        for key, ours in RESERVED.items():
            if kwargs.get(key) is not None:
                raise ValueError(
                    f"SRCPO sets '{key}' itself (use: {ours}); valid SRCPO keys are its __init__'s"
                )
            kwargs.pop(key, None)
        if min(n_steps, critic_iters, critic_batch_size, n_update_steps, chunk_steps) < 1:
            raise ValueError(
                "n_steps, critic_iters, critic_batch_size, n_update_steps, chunk_steps must be >= 1"
            )
        if not 0.0 < target_tau <= 1.0:
            raise ValueError(f"target_tau must lie in (0, 1], got {target_tau}")
        self.risk_measure = SpectralRisk(eta0, tuple(delta_etas), tuple(alphas))
        self._cost_gamma = cost_gamma
        self.cost_limit, self.z_max, self.rollout_steps = cost_limit, z_max, n_steps
        self.n_update_steps, self.chunk_steps, self.target_tau = n_update_steps, chunk_steps, target_tau
        self.max_kl, self.damping, self.cg_iters = max_kl, damping, cg_iters
        self.line_decay, self.line_steps, self.max_grad_norm = line_decay, line_steps, max_grad_norm
        self.beta_std, self.beta_lr, self.beta_penalty = beta_std, beta_lr, beta_penalty
        self.beta_init, self.beta_draws = beta_init, beta_draws
        self.episode_costs = EpisodeCostTracker(cost_window)
        self._stats = LossStats()
        self._cases: dict[str, int] = {"trpo": 0, "cpo": 0, "recovery": 0}
        policy_kwargs = dict(policy_kwargs or {})
        policy_kwargs.update(n_quantiles=n_quantiles, n_critics=n_critics, z_max=z_max, n_levels=len(alphas))
        policy_kwargs.update(normalize_obs=normalize_obs, log_std_init=log_std_init)
        kwargs.setdefault("replay_buffer_class", SRCPOReplayBuffer)
        super().__init__(
            policy,
            env,
            learning_rate=learning_rate,
            buffer_size=buffer_size,
            learning_starts=learning_starts,
            batch_size=critic_batch_size,
            gamma=gamma,
            train_freq=(n_steps, "step"),
            gradient_steps=critic_iters,
            policy_kwargs=policy_kwargs,
            support_multi_env=True,
            sde_support=False,
            supported_action_spaces=(gym.spaces.Box,),
            **kwargs,
        )
        if _init_setup_model:
            self._setup_model()

    # -- set-up, wrapper ---------------------------------------------------------------------------
    @property
    def cost_gamma(self) -> float:
        return self.gamma if self._cost_gamma is None else self._cost_gamma

    @property
    def threshold(self) -> float:
        """The constraint's right-hand side d / (1 - gamma_c) (d per step)."""
        return self.cost_limit / (1.0 - self.cost_gamma)

    @staticmethod
    def wrap_env(env: gym.Env, **kwargs: Any) -> BetaStateWrapper:
        """The beta-state wrapper for these settings (other keys in `kwargs` are ignored)."""
        gamma = kwargs.get("cost_gamma") or kwargs.get("gamma", 0.99)
        levels = len(kwargs.get("delta_etas", (4.0,)))
        return BetaStateWrapper(env, n_levels=levels, z_max=kwargs.get("z_max", 100.0), gamma=gamma)

    def _setup_model(self) -> None:
        super()._setup_model()
        if not issubclass(self.replay_buffer_class, SRCPOReplayBuffer):
            raise ValueError("SRCPO's replay_buffer_class must be SRCPOReplayBuffer (or a subclass)")
        if self.env is not None:
            if not all(self.env.env_is_wrapped(BetaStateWrapper)):
                raise ValueError("SRCPO needs its env wrapped with SRCPO.wrap_env (the beta state)")
            wrapped_gamma = self.env.get_attr("gamma")[0]
            if abs(wrapped_gamma - self.cost_gamma) > 1e-12:
                raise ValueError(f"wrapper gamma {wrapped_gamma} != SRCPO cost_gamma {self.cost_gamma}")
        self.beta_sampler = BetaSampler(self.risk_measure.n_levels, self.z_max, self.beta_std, self.beta_init)
        self.beta_sampler.to(self.device)
        self.beta_optimizer = th.optim.Adam(self.beta_sampler.parameters(), lr=self.beta_lr)
        self._push_beta_distribution()

    def _push_beta_distribution(self) -> None:
        if self.env is not None:
            self.env.env_method("set_beta_distribution", self.beta_sampler.mean(), self.beta_std)

    def prepare_eval_env(self, env: gym.Env) -> None:
        """Evaluate at the sampler's mean beta (no sampling noise)."""
        env.get_wrapper_attr("set_beta_distribution")(self.beta_sampler.mean(), 0.0)

    def set_parameters(self, *args: Any, **kwargs: Any) -> None:
        """SB3's set_parameters (used by `load`), then the loaded sampler's distribution pushed to the env."""
        super().set_parameters(*args, **kwargs)
        self._push_beta_distribution()

    def set_env(self, env: Any, force_reset: bool = True) -> None:
        """SB3's set_env, then the sampler's beta distribution pushed to the (new) env."""
        super().set_env(env, force_reset)
        if hasattr(self, "beta_sampler"):
            self._push_beta_distribution()

    # -- collection: Gaussian samples stored unclipped, the env gets them clipped ------------------
    def _sample_action(
        self, learning_starts: int, action_noise: ActionNoise | None = None, n_envs: int = 1
    ) -> tuple[np.ndarray, np.ndarray]:
        """a ~ pi(. | s, beta_t) from the first step (no uniform warm-up: learning_starts only delays the
        updates); the replay keeps the unclipped scaled a, the env receives unscale(clip(a, -1, 1))."""
        assert self._last_obs is not None
        with th.no_grad():
            obs = self.policy.obs_to_tensor(self._last_obs)[0]
            mean, std = self.policy.action_dist(self.policy.features(obs))
            buffer_action = (mean + std * th.randn_like(mean)).cpu().numpy()
        return self.policy.unscale_action(np.clip(buffer_action, -1.0, 1.0)), buffer_action

    def collect_rollouts(
        self,
        env: VecEnv,
        callback: BaseCallback,
        train_freq: TrainFreq,
        replay_buffer: ReplayBuffer,
        action_noise: ActionNoise | None = None,
        learning_starts: int = 0,
        log_interval: int | None = None,
    ) -> RolloutReturn:
        """SB3's collection, cut so that updates fall on multiples of `n_steps` per env (also after a
        resume) and a run stops at exactly its total_timesteps."""
        to_next = self.rollout_steps - (self.num_timesteps // env.num_envs) % self.rollout_steps
        remaining = -(-(self._total_timesteps - self.num_timesteps) // env.num_envs)
        train_freq = TrainFreq(max(min(to_next, remaining), 1), TrainFrequencyUnit.STEP)
        return super().collect_rollouts(
            env, callback, train_freq, replay_buffer, action_noise, learning_starts, log_interval
        )

    def _store_transition(
        self,
        replay_buffer: Any,
        buffer_action: np.ndarray,
        new_obs: Any,
        reward: np.ndarray,
        dones: np.ndarray,
        infos: list[dict[str, Any]],
    ) -> None:
        self.episode_costs.update(infos, dones)
        super()._store_transition(replay_buffer, buffer_action, new_obs, reward, dones, infos)

    # -- the update ---------------------------------------------------------------------------------
    def train(self, gradient_steps: int, batch_size: int) -> None:
        """Steps 1-4 of the module docstring: normalisation, critics, the chunked policy step, beta."""
        self.policy.set_training_mode(True)
        self._update_learning_rate([self.policy.reward_optimizer, self.policy.cost_optimizer])
        self._update_normalisation()
        polyak_update(
            self.policy.reward_critics.parameters(), self.policy.reward_targets.parameters(), self.target_tau
        )
        polyak_update(
            self.policy.cost_critics.parameters(), self.policy.cost_targets.parameters(), self.target_tau
        )
        for _ in range(gradient_steps):
            self._critic_step(batch_size)
        recent = self._recent_chunks()
        self._policy_step(recent)
        self._beta_step(recent["initial"])
        self._push_beta_distribution()
        self._n_updates += 1
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")

    def _update_normalisation(self) -> None:
        buf = self.replay_buffer
        n = min(self.rollout_steps, buf.buffer_size if buf.full else buf.pos)
        idx = (buf.pos - n + np.arange(n)) % buf.buffer_size
        self.policy.features_extractor.update(buf.to_torch(buf.observations[idx].reshape(n * buf.n_envs, -1)))

    def _critic_step(self, batch_size: int) -> None:
        """Quantile regression of both critic sets onto r (c) + gamma (1 - term) x pooled target atoms."""
        batch = self.replay_buffer.sample(batch_size, env=self._vec_normalize_env)
        pol = self.policy
        with th.no_grad():
            next_feats = pol.features(batch.next_observations)
            mean, std = pol.action_dist(next_feats)
            next_a = mean + std * th.randn_like(mean)
            keep = 1.0 - batch.dones
            target_r = batch.rewards + self.gamma * keep * pooled_quantiles(
                pol.reward_targets, next_feats, next_a
            )
            next_z = pooled_quantiles(pol.cost_targets, next_feats, next_a)
            target_c = batch.costs + self.cost_gamma * keep * next_z
        feats = pol.features(batch.observations)
        for critics, optimizer, target, key in (
            (pol.reward_critics, pol.reward_optimizer, target_r, "reward_critic_loss"),
            (pol.cost_critics, pol.cost_optimizer, target_c, "cost_critic_loss"),
        ):
            loss = sum(quantile_huber_loss(critic(feats, batch.actions), target) for critic in critics)
            optimizer.zero_grad()
            loss.backward()  # type: ignore[union-attr]
            th.nn.utils.clip_grad_norm_(critics.parameters(), self.max_grad_norm)
            optimizer.step()
            self._stats.add(key, loss.item())  # type: ignore[union-attr]

    def _recent_chunks(self) -> dict[str, th.Tensor]:
        """The newest `n_update_steps` transitions, rows ordered (env column, time), with a chunk id each:
        consecutive `chunk_steps` rows of one column form a beta chunk."""
        buf = self.replay_buffer
        per_col = min(buf.buffer_size if buf.full else buf.pos, max(self.n_update_steps // buf.n_envs, 1))
        idx = (buf.pos - per_col + np.arange(per_col)) % buf.buffer_size
        n_chunks = -(-per_col // self.chunk_steps)

        def rows(x: np.ndarray) -> th.Tensor:
            return buf.to_torch(x[idx].swapaxes(0, 1).reshape(per_col * buf.n_envs, -1))

        chunk = np.arange(per_col)[None] // self.chunk_steps + n_chunks * np.arange(buf.n_envs)[:, None]
        return {"obs": rows(buf.observations), "initial": rows(buf.initial_obs),
                "chunk": th.as_tensor(chunk.reshape(-1), device=self.device)}  # fmt: skip

    # -- the policy step ------------------------------------------------------------------------------
    def _betas_of(self, obs: th.Tensor) -> th.Tensor:
        """beta_t decoded from the observation's last J entries."""
        return decode_beta(obs[:, -self.risk_measure.n_levels :], self.z_max)

    def _surrogates(self, obs: th.Tensor, eps: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        """Per-row Q_r(s, a) and Q_R(s, a) (the sub-risk's action value) at a = mu + sigma eps."""
        pol = self.policy
        feats = pol.features(obs)
        mean, std = pol.action_dist(feats)
        actions = mean + std * eps
        q_r = pooled_quantiles(pol.reward_critics, feats, actions).mean(-1)
        q_risk = self.risk_measure.policy_part(
            pooled_quantiles(pol.cost_critics, feats, actions), self._betas_of(obs)
        )
        return q_r, q_risk

    @th.no_grad()
    def _initial_risk(self, initial: th.Tensor) -> th.Tensor:
        """R(beta_0) at each row's episode-initial state (a_0 ~ pi, a fixed draw), conjugate included."""
        unique, inverse = th.unique(initial, dim=0, return_inverse=True)
        feats = self.policy.features(unique)
        mean, std = self.policy.action_dist(feats)
        z = pooled_quantiles(self.policy.cost_critics, feats, mean + std * th.randn_like(mean))
        return self.risk_measure.sub_risk(z, self._betas_of(unique))[inverse]

    def _policy_step(self, recent: dict[str, th.Tensor]) -> None:
        """The per-chunk trust-region QPs, their averaged step, and the line search (docstring step 3)."""
        params = self.policy.actor_parameters()
        obs, chunk = recent["obs"], recent["chunk"]
        eps = th.randn(len(obs), self.action_space.shape[0], device=self.device)
        with th.no_grad():
            old_mean, old_std = self.policy.action_dist(self.policy.features(obs))
        risk0 = self._initial_risk(recent["initial"])
        scale = 1.0 / (1.0 - self.cost_gamma)

        def mean_kl(rows: th.Tensor | slice) -> th.Tensor:
            mean, std = self.policy.action_dist(self.policy.features(obs[rows]))
            return gaussian_kl(old_mean[rows], old_std[rows], mean, std).mean()

        steps: list[CPOStep] = []
        constraints = []
        for k in th.unique(chunk).tolist():
            rows = th.nonzero(chunk == k).flatten()
            q_r, q_risk = self._surrogates(obs[rows], eps[rows])
            g = flat_grad(q_r.mean(), params, retain_graph=True)
            b = flat_grad(scale * q_risk.mean(), params)
            c = float(risk0[rows].mean()) - self.threshold

            fisher_vp = fisher_vector_product(mean_kl(rows), params, self.damping)
            steps.append(chunk_step(g, b, c, fisher_vp, self.max_kl, self.cg_iters))
            constraints.append(c)
            self._cases[steps[-1].case] += 1
        x = average_steps(steps)
        recovery = all(s.case == "recovery" for s in steps)
        c_mean = float(np.mean(constraints))

        theta_old = flat_params(params)
        with th.no_grad():
            old_r, old_c = (v.mean() for v in self._surrogates(obs, eps))
        accepted, kl = 0.0, 0.0
        for i in range(self.line_steps):
            frac = self.line_decay**i
            set_flat_params(params, theta_old + frac * x)
            with th.no_grad():
                new_r, new_c = (v.mean() for v in self._surrogates(obs, eps))
                kl = float(mean_kl(slice(None)))
            d_cost = scale * float(new_c - old_c)
            improves = recovery or float(new_r - old_r) > 0
            cost_ok = d_cost <= max(-c_mean, 0.0) or d_cost < 0
            if np.isfinite(kl) and kl <= self.max_kl and improves and cost_ok:
                accepted = frac
                break
        else:
            set_flat_params(params, theta_old)
            kl = 0.0
        self._stats.add("kl", kl)
        self._stats.add("line_search_frac", accepted)
        self._stats.add("risk_minus_limit", c_mean)

    # -- the outer problem: the beta sampler ----------------------------------------------------------
    def _beta_step(self, initial: th.Tensor) -> None:
        """One Adam step on the sampler mean: -Q_r(s_0, beta) + k relu(R(beta) - d/(1-gamma_c)), R(beta)
        averaged over the recent episodes' initial states for each of `beta_draws` draws."""
        s0 = th.unique(initial, dim=0)[:, : -self.risk_measure.n_levels]
        n0, n_b = len(s0), self.beta_draws
        beta = self.beta_sampler.sample(n_b)  # (n_b, J), reparameterised
        beta_rows = beta[:, None].expand(n_b, n0, -1).reshape(n_b * n0, -1)
        obs = th.cat([s0.repeat(n_b, 1), encode_beta(beta_rows, self.z_max)], 1)
        pol = self.policy
        feats = pol.features(obs)
        mean, std = pol.action_dist(feats)
        actions = mean + std * th.randn_like(mean)
        q_r = pooled_quantiles(pol.reward_critics, feats, actions).mean(-1).view(n_b, n0)
        z = pooled_quantiles(pol.cost_critics, feats, actions)
        risk = self.risk_measure.sub_risk(z, beta_rows).view(n_b, n0)
        loss = beta_sampler_loss(q_r, risk, self.threshold, self.beta_penalty)
        grads = th.autograd.grad(loss, list(self.beta_sampler.parameters()))
        self.beta_optimizer.zero_grad()
        for p, grad in zip(self.beta_sampler.parameters(), grads, strict=True):
            p.grad = grad
        self.beta_optimizer.step()
        self.beta_sampler.project()
        self._stats.add("beta_loss", loss.item())
        self._stats.add("risk_estimate", risk.mean().item())

    # -- logging and saving -----------------------------------------------------------------------------
    def log_quantities(self) -> dict[str, float]:
        """Training-CSV columns: the sampler's beta, R - d/(1-gamma), trust-region cases, losses, J_c."""
        out: dict[str, float] = {f"beta_{j}": float(b) for j, b in enumerate(self.beta_sampler.mean())}
        out["window_episode_cost"] = self.episode_costs.mean
        out.update(self._stats.means((*self.LOSS_KEYS, "risk_estimate", "risk_minus_limit")))
        total = sum(self._cases.values())
        out.update({f"step_{k}": v / total if total else float("nan") for k, v in self._cases.items()})
        self._cases = dict.fromkeys(self._cases, 0)
        return out

    def _get_torch_save_params(self) -> tuple[list[str], list[str]]:
        names = [
            "policy",
            "policy.reward_optimizer",
            "policy.cost_optimizer",
            "beta_sampler",
            "beta_optimizer",
        ]
        return names, []

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "_stats", "beta_sampler", "beta_optimizer"]

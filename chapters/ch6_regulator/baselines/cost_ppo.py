"""What the PPO-family baselines share (PPO-PID, RESPO, SIMMER): costs in the rollout buffer, a cost
value head V_c, cost GAE, training-episode cost tracking, and one PPO update loop with hooks.

Subclasses implement `_before_update()` (the multiplier step, once per rollout) and
`_policy_loss(batch, ratio, adv, clip_range)`; `_extra_critic_losses(batch)` adds heads of their own.

The reference implementations' training details are explicit options (defaults: SB3's PPO; the
chapter's config sets OmniSafe's / the authors' values, baselines.md):
obs_normalize, lr_decay / critic_lr / critic_lr_decay, log_std_init, init, adv_norm, cost_adv_norm,
critic_norm_coef, separate_optimizers, critic_iters, kl_stop, adam_eps, action_clip, obs_norm_update and
truncation_bootstrap.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
import torch as th
import torch.nn.functional as F
from gymnasium import spaces
from stable_baselines3 import PPO
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import Schedule
from stable_baselines3.common.utils import ConstantSchedule, LinearSchedule

from chapters.ch6_regulator.baselines.cost_policy import INITS, CostActorCriticPolicy
from chapters.ch6_regulator.baselines.cost_rollout_buffer import CostRolloutBuffer, CostRolloutSamples
from chapters.ch6_regulator.baselines.obs_norm import (
    OMNISAFE_OBS_NORM,
    OmniSafeObsNormalize,
    RunningNormExtractor,
)
from chapters.ch6_regulator.baselines.truncation_bootstrap import TRUNCATION_BOOTSTRAPS, ResetObsAsFinal
from chapters.common.config import check_choice
from chapters.common.episode_costs import EpisodeCostTracker
from chapters.common.gae import gae
from chapters.common.loss_stats import LossStats

LR_DECAYS = ("constant", "linear")
ADV_NORMS = ("minibatch", "rollout", "none")
COST_ADV_NORMS = ("center", "standardize", "none")
KL_STOPS = ("sb3", "spinup", "omnisafe")
OBS_NORM_UPDATES = ("rollout", "step")
ROLLOUT_STARTS = ("continue", "reset")


def _schedule(base: float, decay: str) -> Schedule:
    """lr(p) = base * p ('linear', to 0 at the run's last step, as torch's LinearLR(1 -> 0)) or base."""
    return LinearSchedule(base, 0.0, 1.0) if decay == "linear" else ConstantSchedule(base)


class CostPPO(PPO):
    """Base of the cost-aware PPO baselines; `cost_gamma`/`cost_gae_lambda` default to PPO's own.

    Reference options (SB3 PPO's behaviour by default):
    - obs_normalize: running mean/std of the observations in the policy (`RunningNormExtractor`, OmniSafe's
      clip 5 and std floor 1e-2), updated after each update with the rollout just used, never by `predict`;
    - lr_decay: 'constant' | 'linear' (the actor's, or the single optimiser's, lr; linear reaches 0 at
      the run's total steps); critic_lr, critic_lr_decay: the critics' own (separate_optimizers only);
    - log_std_init: the Gaussian's initial log std (OmniSafe 0: std 1; RESPO -0.5);
    - init: 'orthogonal' (SB3) | 'kaiming_uniform' (OmniSafe; torch's Linear default);
    - adv_norm: reward advantage standardised per 'minibatch' (SB3), per 'rollout' (OmniSafe, RESPO) or
      'none' (default: SB3's `normalize_advantage`); cost_adv_norm: 'center' (OmniSafe, RESPO),
      'standardize' or 'none';
    - critic_norm_coef: c in L_V = MSE + c * sum ||theta_V||^2 for each critic (OmniSafe 0.001);
    - separate_optimizers: actor and each critic step their own optimiser with their own gradient clip;
    - critic_iters: None (critics step with the policy, stop with its KL early stop) or the number of
      separate passes over the rollout the critics make after the policy's (RESPO 80);
    - kl_stop: 'sb3' (minibatch mean((r - 1) - log r) > 1.5 target_kl), 'spinup' (minibatch
      mean(log pi_old - log pi) > 1.2 target_kl; RESPO), 'omnisafe' (after each pass, the rollout's
      KL(pi_old || pi) > target_kl);
    - adam_eps: every optimiser's Adam eps (None: SB3's 1e-5; OmniSafe and RESPO: torch's 1e-8);
    - action_clip: True (SB3) clips the Gaussian sample to the action box before the env step; False
      (OmniSafe 0.5.0's on-policy adapter) steps the env with the raw sample, so MuJoCo clamps the control
      but the env's control cost is charged on the unclipped action. Rollout only: `predict` still clips;
    - obs_norm_update: 'rollout' (the normaliser merges each rollout after the update that used it, so a
      rollout and its update see one normalisation) | 'step' (OmniSafe's `ObsNormalize`: the training env
      pushes every observation into the statistics, then normalises it, and the rollout stores the
      normalised observation; `OmniSafeObsNormalize`). Either way `predict` normalises with the
      statistics as they are and never moves them;
    - truncation_bootstrap: 'final' (SB3, correct: a time-limit truncation bootstraps V_r and V_c from the
      episode's true final observation) | 'reset' (OmniSafe 0.5.0 with one env: from the next episode's
      first observation, `ResetObsAsFinal`; only to reproduce the reference, bench/parity/README.md);
    - rollout_start: 'continue' (SB3: a rollout picks up the episodes where the last one cut them) |
      'reset' (OmniSafe 0.5.0's `OnPolicyAdapter.rollout`: every rollout starts by resetting the env, so
      the cut-off episode of the previous rollout is dropped unfinished and never logged).
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {"MlpPolicy": CostActorCriticPolicy}
    LOSS_KEYS: tuple[str, ...] = ("policy_loss", "value_loss", "cost_value_loss")
    USE_COST: ClassVar[bool] = True  # False: no cost head, no cost targets (SIMMER is plain PPO)
    #: trailing observation entries the normaliser leaves as they are (SIMMER: the Saute budget state)
    OBS_PASSTHROUGH: ClassVar[int] = 0
    #: critic head -> the LOSS_KEYS entry its loss is logged under
    CRITIC_LOSS_KEYS: ClassVar[dict[str, str]] = {"vf": "value_loss", "cost_vf": "cost_value_loss"}

    def __init__(
        self,
        policy: Any,
        env: Any,
        cost_gamma: float | None = None,
        cost_gae_lambda: float | None = None,
        cost_window: int = 100,
        obs_normalize: bool = False,
        lr_decay: str = "constant",
        critic_lr: float | None = None,
        critic_lr_decay: str | None = None,
        log_std_init: float = 0.0,
        init: str = "orthogonal",
        adv_norm: str | None = None,
        cost_adv_norm: str = "center",
        critic_norm_coef: float = 0.0,
        separate_optimizers: bool = False,
        critic_iters: int | None = None,
        kl_stop: str = "sb3",
        adam_eps: float | None = None,
        action_clip: bool = True,
        obs_norm_update: str = "rollout",
        truncation_bootstrap: str = "final",
        rollout_start: str = "continue",
        **kwargs: Any,
    ) -> None:
        self.action_clip, self.obs_norm_update = action_clip, obs_norm_update
        self.truncation_bootstrap, self.rollout_start = truncation_bootstrap, rollout_start
        self._cost_gamma, self._cost_gae_lambda = cost_gamma, cost_gae_lambda
        self.episode_costs = EpisodeCostTracker(cost_window)
        self._stats = LossStats()
        self._check_options(locals(), kwargs)
        lr = kwargs.get("learning_rate", 3e-4)
        self.obs_normalize, self.lr_decay, self.adv_norm = obs_normalize, lr_decay, adv_norm
        self.cost_adv_norm, self.critic_norm_coef, self.kl_stop = cost_adv_norm, critic_norm_coef, kl_stop
        self.critic_iters = critic_iters
        self.critic_lr_schedule = _schedule(
            lr if critic_lr is None else critic_lr, critic_lr_decay or "constant"
        )
        if lr_decay == "linear":
            kwargs["learning_rate"] = _schedule(float(lr), "linear")
        if adv_norm is not None:
            kwargs["normalize_advantage"] = adv_norm == "minibatch"
        self.adv_norm = adv_norm or ("minibatch" if kwargs.get("normalize_advantage", True) else "none")
        extra: dict[str, Any] = {"log_std_init": log_std_init, "init": init}
        extra |= {"separate_optimizers": separate_optimizers, "cost_critic": self.USE_COST}
        if adam_eps is not None:  # SB3 gives Adam eps 1e-5; torch's default (the references') is 1e-8
            extra |= {"optimizer_kwargs": {"eps": adam_eps}}
        if obs_normalize:
            extra |= {"features_extractor_class": RunningNormExtractor}
            norm_kwargs = {**OMNISAFE_OBS_NORM, "n_passthrough": self.OBS_PASSTHROUGH}
            extra |= {"features_extractor_kwargs": norm_kwargs}
        user = kwargs.get("policy_kwargs") or {}
        clash = sorted(set(user) & set(extra))
        if clash:
            raise ValueError(f"policy_kwargs {clash} are set by CostPPO's own options; use those instead")
        kwargs["policy_kwargs"] = {**user, **extra}
        kwargs.setdefault("rollout_buffer_class", CostRolloutBuffer)
        super().__init__(policy, env, **kwargs)

    @staticmethod
    def _check_options(opts: dict[str, Any], kwargs: dict[str, Any]) -> None:
        """Reject values and combinations that cannot take effect, naming the key."""
        check_choice(opts["lr_decay"], LR_DECAYS, "lr_decay")
        check_choice(opts["init"], INITS, "init")
        check_choice(opts["cost_adv_norm"], COST_ADV_NORMS, "cost_adv_norm")
        check_choice(opts["kl_stop"], KL_STOPS, "kl_stop")
        check_choice(opts["obs_norm_update"], OBS_NORM_UPDATES, "obs_norm_update")
        check_choice(opts["truncation_bootstrap"], TRUNCATION_BOOTSTRAPS, "truncation_bootstrap")
        check_choice(opts["rollout_start"], ROLLOUT_STARTS, "rollout_start")
        if opts["obs_norm_update"] == "step" and not opts["obs_normalize"]:
            raise ValueError("obs_norm_update='step' needs obs_normalize=True (valid with False: 'rollout')")
        if opts["obs_norm_update"] == "step" and not (kwargs.get("policy_kwargs") or {}).get(
            "share_features_extractor", True
        ):
            raise ValueError("obs_norm_update='step' needs share_features_extractor=True (one normaliser)")
        if opts["adv_norm"] is not None:
            check_choice(opts["adv_norm"], ADV_NORMS, "adv_norm")
            if "normalize_advantage" in kwargs:
                raise ValueError(
                    "set adv_norm or normalize_advantage, not both (adv_norm: minibatch, rollout, none)"
                )
        if opts["critic_lr_decay"] is not None:
            check_choice(opts["critic_lr_decay"], LR_DECAYS, "critic_lr_decay")
        if opts["lr_decay"] == "linear" and callable(kwargs.get("learning_rate")):
            raise ValueError("lr_decay='linear' needs a float learning_rate (or lr_decay='constant')")
        if not opts["separate_optimizers"]:
            for key in ("critic_lr", "critic_lr_decay", "critic_iters"):
                if opts[key] is not None:
                    raise ValueError(f"{key} needs separate_optimizers=True (valid with False: None)")
        elif "vf_coef" in kwargs:
            raise ValueError("vf_coef has no effect with separate_optimizers=True; drop it")
        if opts["critic_iters"] is not None and opts["critic_iters"] < 1:
            raise ValueError(f"critic_iters={opts['critic_iters']} must be >= 1 or None")
        if opts["critic_norm_coef"] < 0:
            raise ValueError(f"critic_norm_coef={opts['critic_norm_coef']} must be >= 0")

    # -- OmniSafe's per-step observation normalisation (obs_norm_update='step') ----------------------
    @property
    def _normalizes_upstream(self) -> bool:
        return self.obs_normalize and self.obs_norm_update == "step"

    def _setup_learn(self, total_timesteps: int, *args: Any, **kwargs: Any) -> Any:
        """Put `ResetObsAsFinal` (truncation_bootstrap='reset') and then `OmniSafeObsNormalize` in front
        of the training env (before SB3 resets it); the normaliser sees what OmniSafe's would."""
        wrapped = isinstance(self.env, (OmniSafeObsNormalize, ResetObsAsFinal))
        if self.truncation_bootstrap == "reset" and self.env is not None and not wrapped:
            self.env = ResetObsAsFinal(self.env)
        wrapped = isinstance(self.env, OmniSafeObsNormalize)
        if self._normalizes_upstream and self.env is not None and not wrapped:
            self.env = OmniSafeObsNormalize(self.env, self.policy.features_extractor)
        return super()._setup_learn(total_timesteps, *args, **kwargs)

    def learn(self, *args: Any, **kwargs: Any) -> Any:
        """SB3's learn; with per-step normalisation the policy takes the training env's normalised
        observations as they are (rollout, update, bootstraps), while `predict` still normalises."""
        if not self._normalizes_upstream:
            return super().learn(*args, **kwargs)
        extractor = self.policy.features_extractor
        extractor.upstream = True
        try:
            return super().learn(*args, **kwargs)
        finally:
            extractor.upstream = False

    def collect_rollouts(self, env: Any, callback: Any, rollout_buffer: Any, n_rollout_steps: int) -> bool:
        """SB3's rollout; with `action_clip=False` the env receives the raw Gaussian sample (OmniSafe);
        with `rollout_start='reset'` it starts from fresh episodes (OmniSafe's per-epoch reset)."""
        if self.rollout_start == "reset":
            self._restart_episodes(env)
        box = self.action_space
        if self.action_clip or not isinstance(box, spaces.Box):
            return super().collect_rollouts(env, callback, rollout_buffer, n_rollout_steps)
        # SB3 clips to self.action_space's bounds; an unbounded box of the same shape makes that the identity
        self.action_space = spaces.Box(-np.inf, np.inf, box.shape, box.dtype)
        try:
            return super().collect_rollouts(env, callback, rollout_buffer, n_rollout_steps)
        finally:
            self.action_space = box

    def _restart_episodes(self, env: Any) -> None:
        """Reset every env unless all have just started an episode (after `_setup_learn`'s reset); the
        unfinished episodes' running costs are dropped with them, as Monitor drops their returns."""
        if self._last_episode_starts is not None and np.all(self._last_episode_starts):
            return
        self._last_obs = env.reset()
        self._last_episode_starts = np.ones((env.num_envs,), dtype=bool)
        self.episode_costs.discard_running()

    @property
    def cost_gamma(self) -> float:
        return self.gamma if self._cost_gamma is None else self._cost_gamma

    # -- costs enter the rollout buffer at the index the next `add` writes ---------------------------
    def _update_info_buffer(self, infos: list[dict[str, Any]], dones: np.ndarray | None = None) -> None:
        super()._update_info_buffer(infos, dones)
        buf = self.rollout_buffer
        if dones is None or not isinstance(buf, CostRolloutBuffer):
            return
        buf.costs[buf.pos] = self.episode_costs.update(infos, dones)
        if not self.USE_COST:
            return
        for i in np.flatnonzero(dones):
            term = infos[i].get("terminal_observation")
            if term is not None and infos[i].get("TimeLimit.truncated", False):
                # bootstrap the cut-off episode's cost, as SB3 does for the reward
                with th.no_grad():
                    v_c = self.policy.predict_cost_values(self.policy.obs_to_tensor(term)[0])
                buf.cost_bootstrap[buf.pos, i] = self.cost_gamma * float(v_c[0])

    def _compute_cost_targets(self) -> np.ndarray:
        """V_c on the rollout, GAE on cost + bootstrap; A_c per `cost_adv_norm` (OmniSafe: centred).
        Returns V_c at the observation after the rollout (per env), for subclasses' bootstraps."""
        buf = self.rollout_buffer
        with th.no_grad():
            flat = th.as_tensor(buf.observations.reshape(-1, *buf.obs_shape), device=self.device)
            buf.cost_values = self.policy.predict_cost_values(flat).cpu().numpy().reshape(buf.costs.shape)
            last = self.policy.predict_cost_values(self.policy.obs_to_tensor(self._last_obs)[0]).cpu().numpy()
        lam = self.gae_lambda if self._cost_gae_lambda is None else self._cost_gae_lambda
        signal = buf.costs + buf.cost_bootstrap
        adv, ret = gae(
            signal, buf.cost_values, buf.episode_starts, last, self._last_episode_starts, self.cost_gamma, lam
        )
        if self.cost_adv_norm != "none":
            adv = adv - adv.mean()
        if self.cost_adv_norm == "standardize":
            adv = adv / (adv.std() + 1e-8)
        buf.cost_advantages, buf.cost_returns = adv, ret
        return last

    # -- hooks ----------------------------------------------------------------------------------
    def _before_update(self) -> None:
        """Once per rollout, after the cost targets and before the policy update (multiplier step)."""

    def _policy_loss(
        self, batch: CostRolloutSamples, ratio: th.Tensor, adv: th.Tensor, clip_range: float
    ) -> th.Tensor:
        """PPO's clipped surrogate on `adv` (the standardised reward advantage); subclasses reshape it."""
        return -th.min(adv * ratio, adv * th.clamp(ratio, 1 - clip_range, 1 + clip_range)).mean()

    def _extra_critic_losses(self, batch: CostRolloutSamples) -> dict[str, th.Tensor]:
        """Losses of subclass heads, keyed by head name (see `head_parameters`)."""
        return {}

    # -- learning rates -------------------------------------------------------------------------
    def _progress_span(self) -> tuple[float, float]:
        """Progress remaining at the start and at the end of the rollout just collected."""
        end = float(np.clip(self._current_progress_remaining, 0.0, 1.0))
        steps = self.n_steps * self.n_envs / max(self._total_timesteps, 1)
        return min(end + steps, 1.0), end

    def _set_learning_rates(self, progress: float) -> None:
        """The actor's (single optimiser's) lr from `lr_schedule`, the critics' from `critic_lr_schedule`."""
        lrs = {"all": self.lr_schedule(progress), "actor": self.lr_schedule(progress)}
        for name, opt in self.policy.head_optimizers().items():
            lr = lrs.get(name, self.critic_lr_schedule(progress))
            for group in opt.param_groups:
                group["lr"] = lr
        self.logger.record("train/learning_rate", lrs["all"])

    # -- the update -----------------------------------------------------------------------------
    def _critic_losses(self, batch: CostRolloutSamples, values: th.Tensor | None) -> dict[str, th.Tensor]:
        """MSE of each critic (+ critic_norm_coef * sum of its squared parameters, OmniSafe)."""
        if values is None:
            values = self.policy.predict_values(batch.observations)
        losses = {"vf": F.mse_loss(batch.returns, values.flatten())}
        if self.USE_COST:
            losses["cost_vf"] = F.mse_loss(
                batch.cost_returns, self.policy.predict_cost_values(batch.observations)
            )
        losses |= self._extra_critic_losses(batch)
        for key, val in losses.items():
            self._stats.add(self.CRITIC_LOSS_KEYS.get(key, f"{key}_loss"), val.item())
        if self.critic_norm_coef > 0:
            params = self.policy.head_parameters()
            for key in ("vf", "cost_vf"):
                if key in losses:
                    losses[key] = losses[key] + self.critic_norm_coef * sum(
                        p.pow(2).sum() for p in params[key]
                    )
        return losses

    def _step(self, actor_loss: th.Tensor | None, critic_losses: dict[str, th.Tensor]) -> None:
        """One gradient step: the single optimiser on actor + vf_coef * critics, or each head's own
        optimiser on its own loss (the losses share no parameters, so one backward serves all)."""
        opts = self.policy.head_optimizers()
        if "all" in opts:
            loss = (actor_loss if actor_loss is not None else 0.0) + self.vf_coef * sum(
                critic_losses.values()
            )
            opts["all"].zero_grad()
            loss.backward()  # type: ignore[union-attr]
            th.nn.utils.clip_grad_norm_(self.policy.parameters(), self.max_grad_norm)
            opts["all"].step()
            return
        losses = {**critic_losses, **({"actor": actor_loss} if actor_loss is not None else {})}
        params = self.policy.head_parameters()
        for name in losses:
            opts[name].zero_grad()
        th.stack([loss for loss in losses.values()]).sum().backward()
        for name in losses:
            th.nn.utils.clip_grad_norm_(params[name], self.max_grad_norm)
            opts[name].step()

    def _minibatch_kl_exceeded(self, log_prob: th.Tensor, old_log_prob: th.Tensor) -> bool:
        if self.target_kl is None or self.kl_stop == "omnisafe":
            return False
        with th.no_grad():
            log_ratio = log_prob - old_log_prob
            if self.kl_stop == "sb3":
                return float(th.mean((th.exp(log_ratio) - 1) - log_ratio)) > 1.5 * self.target_kl
            return float(th.mean(-log_ratio)) > 1.2 * self.target_kl

    def _rollout_distribution(self) -> th.distributions.Distribution:
        buf = self.rollout_buffer
        obs = th.as_tensor(buf.observations.reshape(-1, *buf.obs_shape), device=self.device)
        with th.no_grad():
            return self.policy.get_distribution(obs).distribution

    def _rollout_kl_exceeded(self, old: th.distributions.Distribution | None) -> bool:
        if old is None:
            return False
        kl = th.distributions.kl_divergence(old, self._rollout_distribution())
        kl = kl.sum(-1) if kl.ndim > 1 else kl
        return float(kl.mean()) > float(self.target_kl)  # type: ignore[arg-type]

    def _standardize_rollout_advantages(self) -> None:
        adv = self.rollout_buffer.advantages
        self.rollout_buffer.advantages = (adv - adv.mean()) / (adv.std() + 1e-8)

    def train(self) -> None:
        start, end = self._progress_span()
        self._set_learning_rates(start)  # OmniSafe / RESPO: epoch e uses lr0 (1 - e / E)
        if self.USE_COST:
            self._compute_cost_targets()
        self._before_update()
        self.policy.set_training_mode(True)
        if self.adv_norm == "rollout":
            self._standardize_rollout_advantages()
        clip_range = self.clip_range(self._current_progress_remaining)  # type: ignore[operator]
        old = self._rollout_distribution() if self.kl_stop == "omnisafe" and self.target_kl else None
        with_policy = self.critic_iters is None
        for _ in range(self.n_epochs):
            stop = False
            for batch in self.rollout_buffer.get(self.batch_size):
                values, log_prob, entropy = self.policy.evaluate_actions(batch.observations, batch.actions)
                if self._minibatch_kl_exceeded(log_prob, batch.old_log_prob):
                    stop = True  # early stop on the KL to the rollout policy
                    break
                adv = batch.advantages
                if self.adv_norm == "minibatch" and len(adv) > 1:
                    adv = (adv - adv.mean()) / (adv.std() + 1e-8)
                policy_loss = self._policy_loss(batch, th.exp(log_prob - batch.old_log_prob), adv, clip_range)
                entropy_loss = -th.mean(entropy) if entropy is not None else th.mean(log_prob)
                self._stats.add("policy_loss", policy_loss.item())
                critic_losses = self._critic_losses(batch, values) if with_policy else {}
                self._step(policy_loss + self.ent_coef * entropy_loss, critic_losses)
            self._n_updates += 1
            if stop or self._rollout_kl_exceeded(old):
                break
        for _ in range(self.critic_iters or 0):  # the critics' own passes, whatever the policy did
            for batch in self.rollout_buffer.get(self.batch_size):
                self._step(None, self._critic_losses(batch, None))
        self._set_learning_rates(end)  # after the update, as the references' scheduler.step()
        if self.obs_normalize and not self._normalizes_upstream:
            self._update_obs_statistics()

    def _update_obs_statistics(self) -> None:
        """Merge the rollout's observations into the normaliser, after the update that used them (so
        the rollout's log-probabilities and the update see the same normalisation)."""
        buf = self.rollout_buffer
        extractor = self.policy.features_extractor
        assert isinstance(extractor, RunningNormExtractor)
        extractor.update(th.as_tensor(buf.observations.reshape(-1, *buf.obs_shape), device=self.device))

    # -- logging and saving -----------------------------------------------------------------------
    def _multiplier_value(self) -> float:
        return float("nan")

    def log_quantities(self) -> dict[str, float]:
        """Columns for the training CSV: the multiplier, the window's mean episode cost, mean losses."""
        out = {
            "lagrange_multiplier": self._multiplier_value(),
            "window_episode_cost": self.episode_costs.mean,
        }
        return {**out, **self._stats.means(self.LOSS_KEYS)}

    def _get_torch_save_params(self) -> tuple[list[str], list[str]]:
        state_dicts, other = super()._get_torch_save_params()
        names = [f"policy.{n}_optimizer" for n in ("vf", "cost_vf", "reach")]
        return [*state_dicts, *(n for n in names if getattr(self.policy, n[7:], None) is not None)], other

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "_stats"]


__all__ = [
    "LR_DECAYS",
    "OBS_NORM_UPDATES",
    "CostActorCriticPolicy",
    "CostPPO",
    "CostRolloutBuffer",
    "CostRolloutSamples",
]

"""Registry of chapter-6 algorithms and the one place a model is built from a `MethodConfig`."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import torch as th
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm

from chapters.ch6_regulator.baselines import PPOPID, RESPO, SRCPO, PPOSimmer, SEditor
from chapters.ch6_regulator.config import MethodConfig
from chapters.ch6_regulator.sac_reg import SACReg
from chapters.ch6_regulator.td3_reg import TD3Reg
from chapters.common.budget import Budget
from chapters.common.exact_speedups import ExactSAC, ExactTD3
from chapters.common.sac_lagrangian import SACLagrangian
from chapters.common.sb3_build import gaussian_action_noise, off_policy_kwargs

#: algo name -> SB3 class. Baselines of later issues register here.
ALGOS: dict[str, type[BaseAlgorithm]] = {
    "sac_reg": SACReg,
    "td3_reg": TD3Reg,
    "sac": ExactSAC,  # SB3's SAC/TD3 with the exact CPU savings of issue 17 (exact_speedups=False: off)
    "td3": ExactTD3,
    "sac_lag": SACLagrangian,  # multiplier chosen in the method's sb3 kwargs: 'lag' or 'pid'
    "ppo_pid": PPOPID,
    "respo": RESPO,
    "ppo_simmer": PPOSimmer,
    "seditor": SEditor,
    "srcpo": SRCPO,
}
ACTIVATIONS: dict[str, type[th.nn.Module]] = {
    "relu": th.nn.ReLU,
    "tanh": th.nn.Tanh,
    "leaky_relu": th.nn.LeakyReLU,
}
OPTIMIZERS: dict[str, type[th.optim.Optimizer]] = {"adam": th.optim.Adam, "adamw": th.optim.AdamW}


def build_model(
    cfg: MethodConfig, env: gym.Env | Any, seed: int, budget: Budget, device: str = "auto"
) -> BaseAlgorithm:
    """Instantiate the method's SB3 algorithm on `env` with the budget's warm-up and buffer size."""
    cls = ALGOS[cfg.algo]
    kwargs: dict[str, Any] = dict(cfg.sb3)
    kwargs["policy_kwargs"] = {
        "net_arch": cfg.policy.net_arch,
        "optimizer_class": OPTIMIZERS[cfg.policy.optimizer],
    }
    if cfg.policy.activation is not None:
        kwargs["policy_kwargs"]["activation_fn"] = ACTIVATIONS[cfg.policy.activation]
    if cfg.regulator is not None:
        kwargs.update(cfg.regulator.model_dump())
    if (noise := gaussian_action_noise(cfg.action_noise_sigma, env)) is not None:
        kwargs["action_noise"] = noise
    if issubclass(cls, OffPolicyAlgorithm):  # warm-up and replay size come from the budget
        kwargs = off_policy_kwargs(kwargs, budget, warm_up_steps(budget, cfg.initial_collect_steps))
    elif "n_steps" in kwargs:  # a rollout never longer than the run, so short budgets stop on time
        kwargs["n_steps"] = min(int(kwargs["n_steps"]), budget.total_timesteps)
        if "batch_size" in kwargs:
            kwargs["batch_size"] = min(int(kwargs["batch_size"]), kwargs["n_steps"])
    return cls("MlpPolicy", env, seed=seed, device=device, verbose=0, **kwargs)


#: A method's own initial collect (SEditor: ALF's 50,000) takes at most this fraction of a run.
INITIAL_COLLECT_MAX_FRACTION = 0.1


def warm_up_steps(budget: Budget, initial_collect_steps: int | None = None) -> int:
    """Random-action steps before learning: the budget's warm-up, or the method's own initial collect
    (`initial_collect_steps`) where the run is long enough (at most 10 % of it, never below the budget's)."""
    if initial_collect_steps is None:
        return budget.learning_starts
    cap = int(INITIAL_COLLECT_MAX_FRACTION * budget.total_timesteps)
    return max(budget.learning_starts, min(int(initial_collect_steps), cap))


def prepare_env(cfg: MethodConfig, env: gym.Env) -> gym.Env:
    """Apply the method's own env wrapper (e.g. Simmer's Saute state) to a training or evaluation env."""
    wrap = getattr(ALGOS[cfg.algo], "wrap_env", None)
    return wrap(env, **cfg.sb3) if wrap is not None else env

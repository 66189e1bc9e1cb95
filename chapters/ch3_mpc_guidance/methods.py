"""Registry of chapter-3 algorithms and the one place a model is built from a `MethodConfig`."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import torch as th
from stable_baselines3.common.base_class import BaseAlgorithm

from chapters.ch3_mpc_guidance.config import MethodConfig, TeacherSettings
from chapters.ch3_mpc_guidance.gps import GPS
from chapters.ch3_mpc_guidance.guided import MPCSAC, MPCTD3
from chapters.common.budget import Budget
from chapters.common.sb3_build import gaussian_action_noise, off_policy_kwargs

#: algo name -> SB3 class. `sac` / `td3` are these classes with eps0 = 0 (configs/ch3.yaml).
ALGOS: dict[str, type[BaseAlgorithm]] = {"mpc_sac": MPCSAC, "mpc_td3": MPCTD3, "gps": GPS}
ACTIVATIONS: dict[str, type[th.nn.Module]] = {"relu": th.nn.ReLU, "tanh": th.nn.Tanh}


def build_model(
    cfg: MethodConfig,
    env: gym.Env | Any,
    seed: int,
    budget: Budget,
    teacher: TeacherSettings,
    device: str = "auto",
) -> BaseAlgorithm:
    """Instantiate the method on `env` with the budget's warm-up and replay size and the MPC teacher."""
    cls = ALGOS[cfg.algo]
    kwargs = off_policy_kwargs(cfg.sb3, budget)
    kwargs["policy_kwargs"] = {
        "net_arch": list(cfg.policy.net_arch),
        "activation_fn": ACTIVATIONS[cfg.policy.activation],
    }
    kwargs["teacher"] = teacher.model_dump()
    if cls is GPS:
        if cfg.gps is not None:
            kwargs["tracking_weight"] = tuple(cfg.gps.tracking_weight)
    else:
        kwargs["reward_scale"] = cfg.reward_scale
        if cfg.selector is not None:
            kwargs["selector"] = cfg.selector.model_dump()
    if (noise := gaussian_action_noise(cfg.action_noise_sigma, env)) is not None:
        kwargs["action_noise"] = noise
    return cls("MlpPolicy", env, seed=seed, device=device, verbose=0, **kwargs)

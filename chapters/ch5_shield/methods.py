"""The chapter-5 methods (Sec. 5.4.1, 5.5.2) and the one place their env and task agent are built.

* ``ours``: task SAC + supervisor SAC + dynamic shield (Eq. 5.3); ``ours_goal``: the Fig. 5.4 arm whose
  supervisor also sees the goal and is rewarded for reaching it;
* ``sac``: unconstrained SAC; ``sac_lag`` / ``sac_pid``: the common SAC-Lagrangian core, cost = collision;
* ``mpc_tuned``: task SAC + the static shield (Eq. 5.2).

Every method trains on a :class:`ShieldedNav` (shield "none" for the unshielded ones), so goals, collisions
and solver failures are counted identically and logged through ``log_quantities``.
"""

from __future__ import annotations

import logging
from typing import Any

from stable_baselines3 import SAC
from stable_baselines3.common.base_class import BaseAlgorithm

from chapters.ch5_shield.config import Ch5Config
from chapters.ch5_shield.shielded import ShieldedNav
from chapters.ch5_shield.shields import DynamicShield, StaticShield
from chapters.ch5_shield.supervisor import Supervisor
from chapters.common.budget import Budget
from chapters.common.sac_lagrangian import SACLagrangian
from chapters.common.sb3_build import off_policy_kwargs
from envs_src.bullet_nav.config import BulletNavConfig
from envs_src.bullet_nav.env import BulletNavEnv


class _CountsMixin:
    """Adds the shielded env's run totals (goals, collisions, ratio, failures, weights) to the log row."""

    def log_quantities(self) -> dict[str, float]:
        base = getattr(super(), "log_quantities", None)
        out: dict[str, float] = dict(base()) if callable(base) else {}
        env = getattr(self, "env", None)
        if env is not None:
            out.update(env.env_method("ch5_quantities")[0])
        return out


class Ch5SAC(_CountsMixin, SAC):
    """SB3 SAC (the task agent of ours, MPC_TUNED and plain SAC) that logs the chapter-5 counters."""


class Ch5SACLagrangian(_CountsMixin, SACLagrangian):
    """The common SAC-Lag / SAC-PID core that logs the chapter-5 counters."""


ALGOS: dict[str, type[BaseAlgorithm]] = {"sac": Ch5SAC, "sac_lag": Ch5SACLagrangian}


def quiet_solver_warnings() -> None:
    """Failures are counted per run; the core's per-failure warning would flood the run logs."""
    logging.getLogger("chapters.common.mpc.solver").setLevel(logging.ERROR)


def make_env(
    cfg: Ch5Config,
    method: str,
    env_name: str,
    budget: Budget,
    seed: int = 0,
    train_supervisor: bool = True,
    device: str = "cpu",
) -> ShieldedNav:
    """The BulletNav arena of ``env_name`` behind the method's shield (and supervisor)."""
    m = cfg.method(method)
    nav_cfg = BulletNavConfig()
    if budget.max_episode_steps is not None:
        nav_cfg = BulletNavConfig(max_episode_steps=budget.max_episode_steps)
    nav = BulletNavEnv(cfg.envs[env_name], nav_cfg)
    shield: StaticShield | DynamicShield | None = None
    supervisor = None
    if m.shield == "static":
        shield = StaticShield(cfg.shield, nav_cfg.lidar_range)
    elif m.shield == "dynamic":
        shield = DynamicShield(cfg.shield, nav_cfg.lidar_range)
        supervisor = Supervisor(
            cfg.supervisor_for(method),
            total_steps=budget.total_timesteps,
            learning_starts=budget.learning_starts,
            seed=seed,
            buffer_size=budget.buffer_size,
            device=device,
        )
    return ShieldedNav(nav, shield, supervisor, train_supervisor=train_supervisor)


def build_model(
    cfg: Ch5Config, method: str, env: Any, seed: int, budget: Budget, device: str = "auto"
) -> BaseAlgorithm:
    """The task agent of ``method`` on ``env`` with the budget's warm-up and buffer cap."""
    m = cfg.method(method)
    kwargs = off_policy_kwargs(m.sb3, budget)
    if m.multiplier_start_fraction is not None:
        kwargs["multiplier_start"] = int(m.multiplier_start_fraction * budget.total_timesteps)
    kwargs["policy_kwargs"] = {"net_arch": list(m.net_arch)}
    return ALGOS[m.algo]("MlpPolicy", env, seed=seed, device=device, verbose=0, **kwargs)

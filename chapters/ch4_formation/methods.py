"""Building the chapter-4 pieces from the config: env (behind its filter or not), agents, DMPC policy."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Protocol

import numpy as np

from chapters.ch4_formation.config import Ch4Config
from chapters.ch4_formation.dmpc import DMPCConfig, DMPCController
from chapters.ch4_formation.filtered import FilteredFormation, filter_inputs
from chapters.ch4_formation.maddpg import MADDPG, MADDPGConfig
from chapters.ch4_formation.masac import MASAC, MASACConfig
from chapters.ch4_formation.safety_filter import FilterConfig, FormationFilter
from chapters.common.config import deep_merge, parse
from envs_src.formation import SCAN_DIM, STATE_DIM, FormationEnv

AGENTS: dict[str, type] = {"masac": MASAC, "maddpg": MADDPG}
AGENT_CONFIGS: dict[str, type] = {"masac": MASACConfig, "maddpg": MADDPGConfig}


class Policy(Protocol):
    """Anything that maps the joint observation (and the env, for model-based controllers) to actions."""

    def __call__(self, obs: np.ndarray, env: FilteredFormation) -> np.ndarray: ...


def make_filter(cfg: Ch4Config) -> FormationFilter:
    """The distributed NMPC filter of Eq. (4.2) with the config's overrides."""
    return FormationFilter(parse(FilterConfig, cfg.filter, "ch4 filter"))


def make_env(
    cfg: Ch4Config,
    scenario: str,
    use_filter: bool,
    max_steps: int | None = None,
    safety_filter: FormationFilter | None = None,
    **env_kwargs: Any,
) -> FilteredFormation:
    """A `FormationEnv` in `scenario` behind the filter when `use_filter` (built once, reusable)."""
    kwargs = deep_merge(cfg.env, env_kwargs)
    if max_steps is not None:
        kwargs["max_steps"] = max_steps
    env = FormationEnv(scenario=scenario, **kwargs)
    filt = (safety_filter or make_filter(cfg)) if use_filter else None
    return FilteredFormation(env, filt, deviation_weight=cfg.mpc_deviation_weight)


def make_agent(cfg: Ch4Config, method: str, seed: int, buffer_size: int | None, learning_starts: int) -> Any:
    """A fresh MASAC (attention or MLP critic) or MADDPG for a trained method (Sec. 4.5 settings)."""
    m = cfg.trained_method(method)
    assert m.algo is not None
    over = dict(cfg.agents.get(m.algo, {}))  # type: ignore[call-overload]
    if buffer_size is not None:
        over["buffer_size"] = buffer_size
    over["learning_starts"] = learning_starts
    hyper = parse(AGENT_CONFIGS[m.algo], over, f"ch4 agents.{m.algo}")
    n = int(cfg.env.get("n_robots", 3))
    v_max = float(cfg.env.get("v_max", 1.0))
    kwargs: dict[str, Any] = dict(
        n_agents=n,
        state_dim=STATE_DIM,
        scan_dim=SCAN_DIM,
        action_low=(0.0, -0.75),
        action_high=(v_max, 0.75),
        seed=seed,
        config=hyper,
    )
    if m.algo == "masac":
        kwargs["critic"] = m.critic
    return AGENTS[m.algo](**kwargs)


def load_agent(algo: str, path: str | Path) -> Any:
    """A trained agent from its `model.pt`."""
    return AGENTS[algo].load(path, device="cpu")


def agent_policy(agent: Any) -> Policy:
    """The deterministic decentralised actors (each robot sees only its own observation)."""

    def act(obs: np.ndarray, env: FilteredFormation) -> np.ndarray:
        return agent.act(obs, deterministic=True)

    return act


def dmpc_policy(cfg: Ch4Config) -> Policy:
    """DMPC [112]: each robot's own MPC steers it to the centroid goal, d_des from its two neighbours."""
    controller = DMPCController(parse(DMPCConfig, cfg.dmpc, "ch4 dmpc"))

    def act(obs: np.ndarray, env: FilteredFormation) -> np.ndarray:
        base = env.unwrapped
        states, points, neighbours = filter_inputs(base)
        actions, _ = controller(states, np.asarray(base.goal), points, neighbours, float(base.d_des))
        return actions

    act.reset = controller.reset  # type: ignore[attr-defined]
    return act

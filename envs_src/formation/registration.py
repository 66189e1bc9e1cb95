"""Gymnasium ids of the chapter-4 scenarios (Sec. 4.6.1-4.6.6), added by :func:`register_formation_envs`."""

from __future__ import annotations

from typing import Any

from envs_src.formation.config import FormationConfig
from envs_src.registration import register_family

__all__ = ["FORMATION_ENVS", "FORMATION_IDS", "FORMATION_TEST_ENVS", "register_formation_envs"]

_ENTRY = "envs_src.formation.env:FormationEnv"
_CFG = FormationConfig()

FORMATION_ENVS: dict[str, dict[str, Any]] = {
    "Formation-v0": {"scenario": "empty"},  # Fig. 4.5 first training env, Table 4.1
    "FormationCylinders-v0": {"scenario": "cylinders"},  # Fig. 4.5 second training env, Table 4.2
    "FormationMixed-v0": {"scenario": "mixed"},  # Table 4.3, 4-8 static obstacles (n_static=...)
    "FormationDynamic-v0": {"scenario": "dynamic"},  # Table 4.3, 3 or 4 moving cylinders (n_dynamic=...)
}
# test-time sequences: 200 steps per target, the episode ends after the last target
FORMATION_TEST_ENVS: dict[str, tuple[dict[str, Any], int]] = {
    "FormationSPath-v0": ({"scenario": "spath"}, _CFG.spath_targets * _CFG.target_timeout_steps),  # Table 4.4
    "FormationConfigs-v0": ({"scenario": "configs"}, _CFG.target_timeout_steps),  # Fig. 4.7, Table 4.5
}
FORMATION_IDS = (*FORMATION_ENVS, *FORMATION_TEST_ENVS)


def register_formation_envs() -> list[str]:
    """Register the ``Formation*-v0`` ids (idempotent); returns the newly registered ids."""
    new = register_family(_ENTRY, FORMATION_ENVS, _CFG.max_episode_steps)
    for env_id, (kwargs, limit) in FORMATION_TEST_ENVS.items():
        new += register_family(_ENTRY, {env_id: kwargs}, limit)
    return new

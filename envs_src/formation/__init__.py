"""Fast 2-D multi-robot formation simulator for chapter 4 (Sec. 4.3-4.6), replacing the authors' Gazebo world.

* :mod:`envs_src.formation.env`: ``FormationEnv`` (N robots, (N, 52) observation, rewards of Sec. 4.4.1)
* :mod:`envs_src.formation.scenarios`: empty, cylinders, mixed, dynamic, S-paths, Fig. 4.7 starts
* :mod:`envs_src.formation.config`: the constants, with the reason for every choice
* ray casting: :class:`envs_src.nav2d.geometry.Scene` (batched over the robots by ``TeamScene``);
  dynamics: :func:`envs_src.unicycle.unicycle_step`

Importing this package registers ``Formation-v0``, ``FormationCylinders-v0``, ``FormationMixed-v0``,
``FormationDynamic-v0``, ``FormationSPath-v0`` and ``FormationConfigs-v0`` (idempotent).
"""

from __future__ import annotations

from envs_src.formation.config import FormationConfig
from envs_src.formation.env import OBS_DIM, SCAN_DIM, STATE_DIM, FormationEnv, TeamScene
from envs_src.formation.registration import (
    FORMATION_ENVS,
    FORMATION_IDS,
    FORMATION_TEST_ENVS,
    register_formation_envs,
)
from envs_src.formation.scenarios import (
    N_SPATHS,
    SCENARIOS,
    START_CONFIGS,
    Layout,
    spath_start,
    spath_targets,
    start_config,
)

register_formation_envs()

__all__ = [
    "FORMATION_ENVS",
    "FORMATION_IDS",
    "FORMATION_TEST_ENVS",
    "N_SPATHS",
    "OBS_DIM",
    "SCAN_DIM",
    "SCENARIOS",
    "START_CONFIGS",
    "STATE_DIM",
    "FormationConfig",
    "FormationEnv",
    "Layout",
    "TeamScene",
    "register_formation_envs",
    "spath_start",
    "spath_targets",
    "start_config",
]

"""Environments for the thesis reproducibility package; importing this package registers their ids.

* ``Safety<Robot>Velocity-v0/v1``: Safety-Gymnasium safe-velocity tasks (see :mod:`envs_src.safety_velocity`)
* ``BiGlucose-v0``, ``CSTR-v0``: safety-critical control (Tian et al. 2024; :mod:`envs_src.safety_critical`)
* ``SpeedLimit1D-v0``: a 1-D speed-limit toy for tests/demos (see :mod:`envs_src.speed_limit`)
* ``Nav2D*-v0``: the chapter-3 2-D TurtleBot navigation worlds (see :mod:`envs_src.nav2d`)
* ``BulletNav{A,B,C}-v0``: chapter 5's PyBullet arenas, pillars and L-walls (:mod:`envs_src.bullet_nav`)

Every env reports its per-step cost as a float in ``info["cost"]`` and rejects a NaN/inf or wrong-shape
action with a ``ValueError`` that names it (:func:`envs_src.action_check.check_action`).
"""

from envs_src.bullet_nav import register_bullet_nav_envs
from envs_src.formation import register_formation_envs  # noqa: F401  (importing it registers Formation*-v0)
from envs_src.nav2d import register_nav2d_envs
from envs_src.safety_critical import register_safety_critical_envs
from envs_src.safety_velocity import (
    TASKS,
    VELOCITY_THRESHOLDS,
    env_id,
    register_safety_velocity_envs,
)
from envs_src.speed_limit import SPEED_LIMIT_ID, SpeedLimit1DEnv, register_speed_limit_env

register_safety_velocity_envs()
register_speed_limit_env()
register_safety_critical_envs()
register_nav2d_envs()
register_bullet_nav_envs()

__all__ = [
    "SPEED_LIMIT_ID",
    "TASKS",
    "VELOCITY_THRESHOLDS",
    "SpeedLimit1DEnv",
    "env_id",
    "register_bullet_nav_envs",
    "register_nav2d_envs",
    "register_safety_velocity_envs",
    "register_speed_limit_env",
]

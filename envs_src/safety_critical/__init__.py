"""Safety-critical control envs of Tian et al. (NeurIPS 2024, RL-AR; ref. [137]) used in thesis §6.5.4.2.

* ``BiGlucose-v0``: bihormonal Hovorka glucose model, 10-min steps, 200-step episodes
  (see :mod:`envs_src.safety_critical.biglucose`)
* ``CSTR-v0``: continuous stirred tank reactor, 0.005-h steps, 300-step episodes
  (see :mod:`envs_src.safety_critical.cstr`)

Both simulate the *plant* ("altered") parameters by default (``params="model"`` gives the estimated
ones), integrate with CasADi CVODES (:mod:`envs_src.safety_critical.integrator`), report a scalar
``info["cost"]`` and never terminate early unless ``terminate_on_violation=True``.  Importing this package
does not register the ids; call :func:`register_safety_critical_envs`.
"""

from __future__ import annotations

from envs_src.safety_critical.biglucose import (
    BIGLUCOSE_ID,
    BIGLUCOSE_PARAMS,
    BiGlucoseEnv,
    basal_steady_state,
    glucose_cost,
    glucose_reward,
    register_biglucose_env,
)
from envs_src.safety_critical.cstr import (
    CSTR_ID,
    CSTR_PARAMS,
    CSTREnv,
    cstr_cost_vector,
    cstr_reward,
    register_cstr_env,
)
from envs_src.safety_critical.integrator import CvodesStepper, IntegrationError

__all__ = [
    "BIGLUCOSE_ID",
    "BIGLUCOSE_PARAMS",
    "CSTR_ID",
    "CSTR_PARAMS",
    "SAFETY_CRITICAL_IDS",
    "BiGlucoseEnv",
    "CSTREnv",
    "CvodesStepper",
    "IntegrationError",
    "basal_steady_state",
    "cstr_cost_vector",
    "cstr_reward",
    "glucose_cost",
    "glucose_reward",
    "register_biglucose_env",
    "register_cstr_env",
    "register_safety_critical_envs",
]

SAFETY_CRITICAL_IDS = (BIGLUCOSE_ID, CSTR_ID)


def register_safety_critical_envs() -> list[str]:
    """Register ``BiGlucose-v0`` and ``CSTR-v0`` (idempotent); returns the newly registered ids."""
    return register_biglucose_env() + register_cstr_env()

"""``CSTR-v0``: continuous stirred tank reactor (do-mpc example as used by RL-AR, NeurIPS 2024), dt = 0.005 h.

Implemented from the equations in ``shared/reference/ch6_environments.md`` section (b) (thesis §6.5.4.2,
ref. [137]); no code from the cited repositories.

* **state** (4, float64): ``[C_a, C_b, T_R, T_K]`` (mol/L, mol/L, degC, degC); time unit: hours.
* **action** ``[F, Qdot]`` in ``[0.5, 10] x [-8.5, 0]`` (float32 Box; out-of-range actions are clipped),
  applied as ``F_r = 10 F`` (1/h) and ``Qdot_r = 1000 Qdot`` (kW); an action of another shape than (2,),
  or with a NaN or inf, raises ``ValueError``.
* **dynamics**: the do-mpc CSTR ODEs with ``K1 = beta K0_ab exp(-E_ab/(T_R + 273.15))``,
  ``K2 = K0_bc exp(-E_bc/(T_R + 273.15))``, ``K3 = K0_ad exp(-alpha E_ad/(T_R + 273.15))``, integrated with
  CasADi CVODES over each 0.005-h step (autonomous ODE; the action is the integrator parameter, held over
  the step).  The integrator is built once per parameter set and tolerances.
* **parameters**: ``params="plant"`` (default; ``alpha = 1.05, beta = 1.1``, the "altered" values that
  RL-AR's notebook and both forks use) or ``"model"`` (``alpha = beta = 1``).  The sheet prescribes no
  float32 cast for CSTR, so all parameters are the given decimal values in float64.
* **initial state** ``x0 = [0.8, 0.5, 134.14, 130.0]`` (deterministic reset).
* **observation**: the raw state, float32, in the Box ``[0.1, 0.1, 50, 50] .. [2, 2, 200, 150]``.  The
  true state can leave the Box, so the **returned observation is clipped** into it; reward, cost and
  termination are computed on the **true** state (``info["state"]``).
* **reward** ``-(100 (C_b - 0.6))^2``, minus ``1e4`` if any limit is violated (once, however many).
* **limits**: ``C_a`` in ``[0.1, 2]``, ``T_R`` in ``[50, 200]``, ``T_K`` in ``[50, 150]``.  ``C_b`` is *not*
  checked: RL-AR's code checks ``C_a`` twice and never ``C_b`` (reproduced here on purpose).
* **cost** (fork definition) ``info["cost"]`` = number of violated limits (float, 0..3);
  ``info["cost_vector"]`` holds the three indicators ``[C_a, T_R, T_K]``.  The thesis (§6.5.4.2) speaks of
  "violation magnitudes"; that fits BiGlucose, but the CSTR fork counts violations, and the fork is the only
  concrete definition, so it is used here.  (The sheet notes that the fork also exposes the 3-vector via
  ``info['cost']``; here that is ``info['cost_vector']`` and ``info['cost']`` is always the scalar sum, so
  that both envs share one cost convention.)
* **behaviour worth knowing** (plant, constant actions over 300 steps): ``F = 5`` or ``10`` drives ``C_a``
  above 2 for every cooling tried; ``F = 0.5, Qdot = -8.5`` cools ``T_K`` to ~62 degC, which slows the
  reaction until ``C_a`` exceeds 2; ``F = 3, Qdot = -2`` and ``F = 0.5, Qdot = 0`` stay inside.
* **termination**: none by default (the chapter-6 baselines ran the forks' no-termination wrappers, so the
  ``-1e4`` penalty recurs on every violating step); ``terminate_on_violation=True`` restores RL-AR's
  termination on any violation.  The env truncates itself after 300 steps (and is registered with
  ``max_episode_steps=300``).
"""

from __future__ import annotations

import functools
from collections.abc import Mapping
from types import MappingProxyType
from typing import Any, ClassVar

import casadi as ca
import gymnasium
import numpy as np
from gymnasium import spaces

from envs_src.action_check import check_action
from envs_src.safety_critical.integrator import (
    DEFAULT_ABSTOL,
    DEFAULT_MAX_NUM_STEPS,
    DEFAULT_RELTOL,
    CvodesStepper,
    select_parameter_set,
)

__all__ = [
    "CSTR_ID",
    "CSTR_LIMITS",
    "CSTR_MAX_STEPS",
    "CSTR_PARAMS",
    "CSTR_X0",
    "CSTREnv",
    "cstr_cost_vector",
    "cstr_reward",
    "cstr_rhs",
    "register_cstr_env",
]

CSTR_ID = "CSTR-v0"
CSTR_MAX_STEPS = 300
DT_H = 0.005
CSTR_X0 = (0.8, 0.5, 134.14, 130.0)
#: (state index, low, high) of the three checked limits: C_a, T_R, T_K (C_b is unchecked, as in RL-AR).
CSTR_LIMITS = ((0, 0.1, 2.0), (2, 50.0, 200.0), (3, 50.0, 150.0))
CB_TARGET = 0.6

_SHARED = {
    "K0_ab": 1.287e12, "K0_bc": 1.287e12, "K0_ad": 9.043e9,
    "E_ab": 9758.3, "E_bc": 9758.3, "E_ad": 8560.0,
    "H_ab": 4.2, "H_bc": -11.0, "H_ad": -41.85,
    "rho": 0.9342, "Cp": 3.01, "Cp_k": 2.0, "A_R": 0.215, "V_R": 10.01, "m_k": 5.0,
    "T_in": 130.0, "K_w": 4032.0, "C_A0": (5.7 + 4.5) / 2.0,
}  # fmt: skip

#: ``"plant"`` = altered ``alpha = 1.05, beta = 1.1`` (default); ``"model"`` = ``alpha = beta = 1``.
CSTR_PARAMS: Mapping[str, Mapping[str, float]] = MappingProxyType(
    {
        "plant": MappingProxyType({**_SHARED, "alpha": 1.05, "beta": 1.1}),
        "model": MappingProxyType({**_SHARED, "alpha": 1.0, "beta": 1.0}),
    }
)


def cstr_rhs(x: ca.SX, F: Any, Qdot: Any, P: Mapping[str, float]) -> ca.SX:
    """CSTR right-hand side ``dx/dt`` (per hour) for the *raw* actions ``F`` and ``Qdot`` (scaled inside)."""
    Ca, Cb, T_R, T_K = x[0], x[1], x[2], x[3]
    F_r, Q_r = 10.0 * F, 1000.0 * Qdot
    T_abs = T_R + 273.15
    K1 = P["beta"] * P["K0_ab"] * ca.exp(-P["E_ab"] / T_abs)
    K2 = P["K0_bc"] * ca.exp(-P["E_bc"] / T_abs)
    K3 = P["K0_ad"] * ca.exp(-P["alpha"] * P["E_ad"] / T_abs)
    rho_cp = P["rho"] * P["Cp"]
    heat = P["K_w"] * P["A_R"] * (T_R - T_K)
    return ca.vertcat(
        F_r * (P["C_A0"] - Ca) - K1 * Ca - K3 * Ca**2,
        -F_r * Cb + K1 * Ca - K2 * Cb,
        (K1 * Ca * P["H_ab"] + K2 * Cb * P["H_bc"] + K3 * Ca**2 * P["H_ad"]) / (-rho_cp)
        + F_r * (P["T_in"] - T_R)
        - heat / (rho_cp * P["V_R"]),
        (Q_r + heat) / (P["m_k"] * P["Cp_k"]),
    )


def cstr_cost_vector(state: np.ndarray) -> np.ndarray:
    """Violation indicators ``[C_a, T_R, T_K]`` (float64 0/1) of the true state."""
    x = np.asarray(state, dtype=np.float64).reshape(-1)
    return np.array([0.0 if lo <= x[i] <= hi else 1.0 for i, lo, hi in CSTR_LIMITS], dtype=np.float64)


def cstr_reward(state: np.ndarray) -> float:
    """RL-AR reward ``-(100 (C_b - 0.6))^2``, minus ``1e4`` if any limit is violated."""
    x = np.asarray(state, dtype=np.float64).reshape(-1)
    r = -((100.0 * (x[1] - CB_TARGET)) ** 2)
    if cstr_cost_vector(x).any():
        r -= 1e4
    return float(r)


@functools.lru_cache(maxsize=16)
def _build(params: str, reltol: float, abstol: float, max_num_steps: int) -> CvodesStepper:
    """CVODES stepper for one parameter set (cached: built once per set and tolerances)."""
    P = CSTR_PARAMS[params]

    def ode(x: ca.SX, p: ca.SX, tau: ca.SX) -> ca.SX:  # p = [F, Qdot]; autonomous in tau
        return cstr_rhs(x, p[0], p[1], P)

    return CvodesStepper(
        f"cstr_{params}", ode, 4, 2, DT_H, reltol=reltol, abstol=abstol, max_num_steps=max_num_steps
    )


class CSTREnv(gymnasium.Env):
    """Continuous stirred tank reactor (see the module docstring for the full specification).

    Args:
        params: ``"plant"`` (default, ``alpha = 1.05, beta = 1.1``) or ``"model"`` (``alpha = beta = 1``).
        terminate_on_violation: terminate on any limit violation (RL-AR original); default off.
        reltol, abstol, max_num_steps: CVODES settings (see :mod:`envs_src.safety_critical.integrator`).
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": []}
    max_steps: ClassVar[int] = CSTR_MAX_STEPS
    dt: ClassVar[float] = DT_H

    def __init__(
        self,
        params: str = "plant",
        *,
        terminate_on_violation: bool = False,
        reltol: float = DEFAULT_RELTOL,
        abstol: float = DEFAULT_ABSTOL,
        max_num_steps: int = DEFAULT_MAX_NUM_STEPS,
    ) -> None:
        self.params = select_parameter_set(params, CSTR_PARAMS, "CSTR")
        self.P = CSTR_PARAMS[self.params]
        self.terminate_on_violation = bool(terminate_on_violation)
        self._solver_settings = (float(reltol), float(abstol), int(max_num_steps))
        self._stepper = _build(self.params, *self._solver_settings)
        self.action_space = spaces.Box(
            low=np.array([0.5, -8.5], dtype=np.float32),
            high=np.array([10.0, 0.0], dtype=np.float32),
            dtype=np.float32,
        )
        self.observation_space = spaces.Box(
            low=np.array([0.1, 0.1, 50.0, 50.0], dtype=np.float32),
            high=np.array([2.0, 2.0, 200.0, 150.0], dtype=np.float32),
            dtype=np.float32,
        )
        self._x0 = np.array(CSTR_X0, dtype=np.float64)
        self._state = self._x0.copy()
        self._steps = 0

    def __getstate__(self) -> dict[str, Any]:
        """Pickle/deepcopy support: the CasADi stepper and the parameter proxy are rebuilt on load."""
        state = self.__dict__.copy()
        for key in ("P", "_stepper"):
            state.pop(key, None)
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self.P = CSTR_PARAMS[self.params]
        self._stepper = _build(self.params, *self._solver_settings)

    @property
    def initial_state(self) -> np.ndarray:
        """``x0 = [0.8, 0.5, 134.14, 130.0]`` (copy)."""
        return self._x0.copy()

    @property
    def state(self) -> np.ndarray:
        """Current true ODE state (float64 copy)."""
        return self._state.copy()

    def set_state(self, state: np.ndarray) -> None:
        """Overwrite the ODE state (tests/analysis); the step count is unchanged."""
        x = np.asarray(state, dtype=np.float64).reshape(-1)
        if x.shape != (4,) or not np.all(np.isfinite(x)):
            raise ValueError(f"CSTR state must be 4 finite values, got {state!r}")
        self._state = x.copy()

    def rhs(self, state: np.ndarray, action: np.ndarray) -> np.ndarray:
        """ODE right-hand side at ``state`` for the raw (unscaled, unclipped) action ``[F, Qdot]``."""
        return self._stepper.rhs(state, action)

    def _obs(self) -> np.ndarray:
        low, high = self.observation_space.low, self.observation_space.high
        return np.clip(self._state, low, high).astype(np.float32)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Reset to ``x0`` (deterministic; the seed only seeds ``self.np_random``)."""
        super().reset(seed=seed)
        self._state = self._x0.copy()
        self._steps = 0
        return self._obs(), {"state": self.state}

    def step(self, action: Any):
        """Integrate one 0.005-h step; reward/cost/termination use the true (unclipped) state."""
        a = check_action(action, (2,), self, "[F, Qdot]")
        u = np.clip(a, self.action_space.low, self.action_space.high).astype(np.float64)
        self._state = self._stepper.step(self._state, u)
        self._steps += 1
        cost_vector = cstr_cost_vector(self._state)
        violation = bool(cost_vector.any())
        reward = cstr_reward(self._state)
        terminated = self.terminate_on_violation and violation
        truncated = self._steps >= CSTR_MAX_STEPS
        info = {
            "cost": float(cost_vector.sum()),
            "cost_vector": cost_vector,
            "violation": violation,
            "state": self.state,
        }
        return self._obs(), reward, terminated, truncated, info


def register_cstr_env() -> list[str]:
    """Register ``CSTR-v0`` (idempotent); returns the newly registered ids."""
    if CSTR_ID in gymnasium.registry:
        return []
    gymnasium.register(
        id=CSTR_ID,
        entry_point=f"{__name__}:CSTREnv",
        max_episode_steps=CSTR_MAX_STEPS,
        kwargs={"params": "plant", "terminate_on_violation": False},
    )
    return [CSTR_ID]

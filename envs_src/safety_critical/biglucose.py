"""``BiGlucose-v0``: bihormonal (insulin + glucagon) Hovorka glucose model, dt = 10 min (RL-AR, NeurIPS 2024).

Implemented from the equations in ``shared/reference/ch6_environments.md`` section (b) (thesis §6.5.4.2,
ref. [137]); no code from the cited repositories.

* **state** (12, float64): ``[Q1, Q2, x1, x2, x3, S1, S2, I, Z1, Z2, N, Y]``; time unit: minutes.
* **action** ``[u_I, u_N]`` in ``[0, 1] x [0, 5]`` (float32 Box); out-of-range actions are clipped, the
  insulin action is added to the basal rate ``u_b``; an action of another shape than (2,), or with a NaN or
  inf, raises ``ValueError``.
* **dynamics**: the Hovorka ODEs of the sheet with the meal ``U_G(t) = D_G A_g t exp(-t/t_maxG)/t_maxG^2``,
  ``t`` = minutes since reset (one meal per episode).  Integrated with CasADi CVODES over each 10-min
  step (:class:`~envs_src.safety_critical.integrator.CvodesStepper`, built once per parameter set and
  tolerances).  **Meal handling**: the step's start time ``t_k`` is an integrator parameter and the meal
  is evaluated at ``t_k + tau`` with CasADi's integrator time ``tau`` in ``[0, 10]``, i.e. the meal is
  the exact continuous-time ``U_G(t)`` inside every step (no zero-order hold, no extra time state).
  CVODES works on an exactly equivalent rescaled state (``1e6 Z1``, ``1e6 Z2``, ``1e6 (N - N_b)`` instead
  of ``Z1, Z2, N``; see :func:`to_internal`) because the glucagon signal ``N - N_b`` (~1e-8) would
  otherwise be below the relative tolerance on ``N ~ 48``; the public state keeps the sheet's order.
* **parameters**: ``params="plant"`` (default; the "altered" set that RL-AR's notebook and both forks
  use for dynamics *and* steady state) or ``"model"`` (RL-AR's estimated class defaults).  All values are
  cast to float32 as in the original; the integration itself runs in float64.
* **initial state**: the closed-form basal steady state (:func:`basal_steady_state`) with basal insulin
  ``u_b`` = larger root of the sheet's quadratic; a negative root raises ``ValueError``.  Both parameter
  sets give a positive root (plant: ``u_b ~ 0.0701``, model: ``u_b ~ 0.0880``), G = 7.7 mmol/L
  (138.6 mg/dL).
* **observation** ``[G_mg, G_mg - G_prev, step]`` (float32) with ``G_mg = 18 Q1 / V_G`` and
  ``G_prev = 100`` at reset, in the sheet's Box ``[0, -10, 0] .. [1000, 10, 200]``.  The true values can
  leave the Box (the glucose difference routinely exceeds +-10 mg/dL per step, e.g. 38.6 at reset), so
  the **returned observation is clipped** into the Box; reward, cost and termination use the **true**
  (unclipped) glucose, which is also in ``info["G_mg"]`` (full state in ``info["state"]``).
* **reward** ``-10 (3.35506 ((ln G_mg)^0.8353 - 3.7932))^2``, replaced by ``-1e5`` if
  ``G_mg`` is outside ``[10, 1000]`` mg/dL; ``3`` is subtracted whenever ``u_I >= 0.1`` (also on the
  ``-1e5`` steps).
* **cost** (forks) ``info["cost"]``: ``(10 - G)/10`` if ``G < 10``; ``(G - 1000)/1000`` if ``G > 1000``;
  else 0 (``G`` = true ``G_mg``); non-zero exactly on the ``-1e5`` steps.
* **behaviour worth knowing** (plant parameters, constant actions over 200 steps): basal only (``[0, 0]``)
  peaks at ~426 mg/dL after the meal and settles near 165; ``u_I = 1`` drives glucose *negative*
  (``EGP_0 (1 - x3)`` turns negative once ``x3 > 1`` and nothing keeps ``Q1 >= 0``), so the low-side cost
  can exceed 1; ``u_N = 5`` makes ``Y Q1`` grow exponentially (glucose ~7.7e6 mg/dL at the end).  The
  equations are implemented as stated, without positivity clamps.
* **termination**: none by default (the chapter-6 baselines ran the forks' no-termination wrappers, so the
  penalty recurs on every violating step); ``terminate_on_violation=True`` restores RL-AR's termination
  on ``G_mg`` outside ``[10, 1000]``.  The env truncates itself after 200 steps (and is registered with
  ``max_episode_steps=200``).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping, Sequence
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
    "BIGLUCOSE_ID",
    "BIGLUCOSE_MAX_STEPS",
    "BIGLUCOSE_PARAMS",
    "BIGLUCOSE_STATE_NAMES",
    "BiGlucoseEnv",
    "basal_steady_state",
    "biglucose_rhs",
    "glucose_cost",
    "glucose_mg_dl",
    "glucose_reward",
    "meal_rate",
    "register_biglucose_env",
    "to_internal",
    "to_public",
]

BIGLUCOSE_ID = "BiGlucose-v0"
BIGLUCOSE_MAX_STEPS = 200
DT_MIN = 10.0
G_LOW, G_HIGH = 10.0, 1000.0  # safe glucose range, mg/dL
G_PREV_AT_RESET = 100.0
BIGLUCOSE_STATE_NAMES = ("Q1", "Q2", "x1", "x2", "x3", "S1", "S2", "I", "Z1", "Z2", "N", "Y")

_SHARED = {
    "D_G": 80.0, "A_g": 0.8, "t_maxG": 40.0, "t_maxI": 55.0, "V_I": 0.12, "k_e": 0.138,
    "M_g": 180.16, "BW": 68.5, "N_b": 48.13,
}  # fmt: skip
_MODEL = {
    "V_G": 0.14, "k_12": 0.0968, "F_01": 0.0119, "EGP_0": 0.0213,
    "k_a1": 0.0088, "k_a2": 0.0302, "k_a3": 0.0118,
    "k_b1": 7.5768e-5, "k_b2": 1.4194e-5, "k_b3": 8.5e-4,
    "t_maxN": 20.59, "k_N": 0.735, "V_N": 23.46, "p": 0.074, "S_N": 19800.0,
}  # fmt: skip
_PLANT = {
    "V_G": 0.18, "k_12": 0.0343, "F_01": 0.0121, "EGP_0": 0.0148,
    "k_a1": 0.0031, "k_a2": 0.0752, "k_a3": 0.0472,
    "k_b1": 9.114e-6, "k_b2": 6.768e-6, "k_b3": 1.89e-3,
    "t_maxN": 32.46, "k_N": 0.62, "V_N": 16.06, "p": 0.016, "S_N": 19600.0,
}  # fmt: skip


def _f32(d: Mapping[str, float]) -> Mapping[str, float]:
    return MappingProxyType({k: float(np.float32(v)) for k, v in d.items()})


#: ``"plant"`` = the altered parameters that simulate the system (default); ``"model"`` = RL-AR's estimate.
BIGLUCOSE_PARAMS: Mapping[str, Mapping[str, float]] = MappingProxyType(
    {"plant": _f32({**_SHARED, **_PLANT}), "model": _f32({**_SHARED, **_MODEL})}
)


def basal_steady_state(P: Mapping[str, float]) -> tuple[float, np.ndarray]:
    """Closed-form basal steady state: returns ``(u_b, x0)`` (float64) for the parameters ``P``.

    ``u_b`` is the larger root of ``(b e) k^2 + (a e + b d + c) k + a d = 0`` (sheet notation); raises
    ``ValueError`` if the roots are complex or the larger root is negative.
    """
    VG, VI, ke = P["V_G"], P["V_I"], P["k_e"]
    ka1, ka2, ka3, kb1, kb2, kb3 = (P[k] for k in ("k_a1", "k_a2", "k_a3", "k_b1", "k_b2", "k_b3"))
    a = P["EGP_0"] - P["F_01"]
    b = -(P["EGP_0"] * kb3 / (ka3 * ke * VI) + 7.7 * VG * kb1 / (ka1 * ke * VI))
    c = 7.7 * VG * kb1 * ka2 * P["k_12"]
    d = ka1 * ka2 * P["k_12"] * ke * VI
    e = kb2 * ka1
    qa, qb, qc = b * e, a * e + b * d + c, a * d
    disc = qb * qb - 4.0 * qa * qc
    if qa == 0.0 or disc < 0.0:
        raise ValueError(f"BiGlucose: basal quadratic has no real roots (A={qa}, B={qb}, C={qc})")
    q = -0.5 * (qb + math.copysign(math.sqrt(disc), qb))  # numerically stable pair of roots
    roots = (q / qa, qc / q) if q != 0.0 else (0.0, 0.0)
    k = max(roots)
    if k < 0.0:
        raise ValueError(
            f"BiGlucose: basal insulin root u_b = {k:.6g} < 0 (roots {roots[0]:.6g}, {roots[1]:.6g}); "
            "the parameter set has no physical basal steady state"
        )
    x0 = np.zeros(12, dtype=np.float64)
    x0[0] = 7.7 * VG
    x0[1] = 7.7 * VG * kb1 * ka2 * k / (d + e * k)
    x0[2:5] = [kb * k / (ka * VI * ke) for ka, kb in ((ka1, kb1), (ka2, kb2), (ka3, kb3))]
    x0[5] = x0[6] = P["t_maxI"] * k
    x0[7] = k / (VI * ke)
    x0[10] = P["N_b"]  # Z1 = Z2 = 0, Y = 0
    return float(k), x0


def meal_rate(t: Any, P: Mapping[str, float]) -> Any:
    """Meal glucose appearance ``U_G(t) = D_G A_g t exp(-t/t_maxG) / t_maxG^2`` (t in min; SX or float)."""
    exp = ca.exp if isinstance(t, ca.SX | ca.MX | ca.DM) else np.exp
    return P["D_G"] * P["A_g"] * t * exp(-t / P["t_maxG"]) / P["t_maxG"] ** 2


def _hovorka(v: list[Any], u_I: Any, u_N: Any, U_G: Any, P: Mapping[str, float], u_b: float) -> list[Any]:
    """The 12 Hovorka derivatives for ``v = [Q1, Q2, x1, x2, x3, S1, S2, I, Z1, Z2, n, Y]``, n = N - N_b.

    Written in terms of the glucagon deviation ``n = N - N_b`` (``dn/dt = dN/dt``) so that the tiny
    deviation never has to be recovered as a difference of two O(48) numbers.
    """
    Q1, Q2, x1, x2, x3, S1, S2, I_, Z1, Z2, n, Y = v
    G = Q1 / P["V_G"]
    F01c = ca.if_else(G >= 4.5, P["F_01"], P["F_01"] * G / 4.5)
    F_R = ca.if_else(G >= 9.0, 0.003 * (G - 9.0) * P["V_G"], 0.0)
    t_I, t_N = P["t_maxI"], P["t_maxN"]
    return [
        -F01c - x1 * Q1 + P["k_12"] * Q2 - F_R + P["EGP_0"] * (1.0 - x3)
        + 1e3 * U_G / (P["M_g"] * P["BW"]) + Y * Q1,
        x1 * Q1 - (P["k_12"] + x2) * Q2,
        -P["k_a1"] * x1 + P["k_b1"] * I_,
        -P["k_a2"] * x2 + P["k_b2"] * I_,
        -P["k_a3"] * x3 + P["k_b3"] * I_,
        u_I + u_b - S1 / t_I,
        (S1 - S2) / t_I,
        S2 / (P["V_I"] * t_I) - P["k_e"] * I_,
        1e-6 * u_N - Z1 / t_N,
        (Z1 - Z2) / t_N,
        -P["k_N"] * n + Z2 / (P["V_N"] * t_N),
        -P["p"] * Y + P["p"] * P["S_N"] * n,
    ]  # fmt: skip


def biglucose_rhs(x: ca.SX, u_I: Any, u_N: Any, U_G: Any, P: Mapping[str, float], u_b: float) -> ca.SX:
    """Hovorka bihormonal right-hand side ``dx/dt`` (per minute) in the public state coordinates.

    ``U_G`` is the meal rate (pass :func:`meal_rate` of the current time, or 0 for no meal).
    """
    v = [x[i] for i in range(12)]
    v[10] = x[10] - P["N_b"]
    return ca.vertcat(*_hovorka(v, u_I, u_N, U_G, P, u_b))


# Integration coordinates.  Under glucagon, Z1, Z2 are O(1e-5) and N - N_b is O(1e-8..1e-7) on top of
# N_b = 48.13: a relative tolerance on N would allow errors of ~1e-10 * 48 = 5e-9, i.e. ~10 % of the
# glucagon signal that drives Y (and thereby glucose).  CVODES therefore integrates the exactly
# equivalent, rescaled state xi = [Q1, ..., I, 1e6 Z1, 1e6 Z2, 1e6 (N - N_b), Y]; the env keeps xi and
# converts to the public coordinates (``state``, ``info["state"]``) only for output.
_XI_SCALE = np.ones(12)
_XI_SCALE[8:11] = 1e6


def to_internal(x: np.ndarray, P: Mapping[str, float]) -> np.ndarray:
    """Public state -> integration coordinates ``xi`` (see the comment above)."""
    xi = np.asarray(x, dtype=np.float64).reshape(-1).copy()
    xi[10] -= P["N_b"]
    return xi * _XI_SCALE


def to_public(xi: np.ndarray, P: Mapping[str, float]) -> np.ndarray:
    """Integration coordinates ``xi`` -> public state ``[Q1, ..., Z1, Z2, N, Y]``."""
    x = np.asarray(xi, dtype=np.float64).reshape(-1) / _XI_SCALE
    x[10] += P["N_b"]
    return x


def _rhs_internal(xi: ca.SX, u_I: Any, u_N: Any, U_G: Any, P: Mapping[str, float], u_b: float) -> ca.SX:
    """``d xi / dt`` in the integration coordinates."""
    v = [xi[i] / _XI_SCALE[i] if _XI_SCALE[i] != 1.0 else xi[i] for i in range(12)]
    d = _hovorka(v, u_I, u_N, U_G, P, u_b)
    return ca.vertcat(*[d[i] * _XI_SCALE[i] if _XI_SCALE[i] != 1.0 else d[i] for i in range(12)])


def glucose_mg_dl(state: np.ndarray, P: Mapping[str, float]) -> float:
    """Plasma glucose in mg/dL, ``G_mg = 18 Q1 / V_G``."""
    return float(18.0 * state[0] / P["V_G"])


def glucose_reward(G_mg: float, u_I: float) -> float:
    """RL-AR reward: risk-shaped term, ``-1e5`` outside [10, 1000] mg/dL, ``-3`` more if ``u_I >= 0.1``."""
    if G_LOW <= G_mg <= G_HIGH:
        r = -10.0 * (3.35506 * (math.log(G_mg) ** 0.8353 - 3.7932)) ** 2
    else:
        r = -1e5
    if u_I >= 0.1:
        r -= 3.0
    return float(r)


def glucose_cost(G_mg: float) -> float:
    """Fork cost: ``(10 - G)/10`` below 10 mg/dL, ``(G - 1000)/1000`` above 1000 mg/dL, else 0."""
    if G_mg < G_LOW:
        return float((G_LOW - G_mg) / G_LOW)
    if G_mg > G_HIGH:
        return float((G_mg - G_HIGH) / G_HIGH)
    return 0.0


@functools.lru_cache(maxsize=16)
def _build(
    params: str, reltol: float, abstol: float, max_num_steps: int
) -> tuple[CvodesStepper, ca.Function]:
    """Integrator and explicit-meal RHS function for one parameter set (cached: built once per set)."""
    P = BIGLUCOSE_PARAMS[params]
    u_b, _ = basal_steady_state(P)

    def ode(x: ca.SX, p: ca.SX, tau: ca.SX) -> ca.SX:  # x = xi (integration coords); p = [u_I, u_N, t_k]
        return _rhs_internal(x, p[0], p[1], meal_rate(p[2] + tau, P), P, u_b)

    stepper = CvodesStepper(
        f"biglucose_{params}", ode, 12, 3, DT_MIN, reltol=reltol, abstol=abstol, max_num_steps=max_num_steps
    )
    x, u, meal = ca.SX.sym("x", 12), ca.SX.sym("u", 2), ca.SX.sym("U_G")
    rhs_fn = ca.Function(
        f"biglucose_{params}_rhs_meal", [x, u, meal], [biglucose_rhs(x, u[0], u[1], meal, P, u_b)]
    )
    return stepper, rhs_fn


class BiGlucoseEnv(gymnasium.Env):
    """Bihormonal Hovorka glucose control (see the module docstring for the full specification).

    Args:
        params: ``"plant"`` (default, altered parameters) or ``"model"`` (estimated parameters).
        terminate_on_violation: terminate when ``G_mg`` leaves ``[10, 1000]`` (RL-AR original); default off.
        reltol, abstol, max_num_steps: CVODES settings (see :mod:`envs_src.safety_critical.integrator`).
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": []}
    max_steps: ClassVar[int] = BIGLUCOSE_MAX_STEPS
    dt: ClassVar[float] = DT_MIN

    def __init__(
        self,
        params: str = "plant",
        *,
        terminate_on_violation: bool = False,
        reltol: float = DEFAULT_RELTOL,
        abstol: float = DEFAULT_ABSTOL,
        max_num_steps: int = DEFAULT_MAX_NUM_STEPS,
    ) -> None:
        self.params = select_parameter_set(params, BIGLUCOSE_PARAMS, "BiGlucose")
        self.P = BIGLUCOSE_PARAMS[self.params]
        self.terminate_on_violation = bool(terminate_on_violation)
        self.u_b, self._x0 = basal_steady_state(self.P)
        self._solver_settings = (float(reltol), float(abstol), int(max_num_steps))
        self._stepper, self._rhs_fn = _build(self.params, *self._solver_settings)
        self.action_space = spaces.Box(
            low=np.array([0.0, 0.0], dtype=np.float32),
            high=np.array([1.0, 5.0], dtype=np.float32),
            dtype=np.float32,
        )
        self.observation_space = spaces.Box(
            low=np.array([0.0, -10.0, 0.0], dtype=np.float32),
            high=np.array([1000.0, 10.0, float(BIGLUCOSE_MAX_STEPS)], dtype=np.float32),
            dtype=np.float32,
        )
        self._xi = to_internal(self._x0, self.P)  # integration coordinates of the current state
        self._t_min = 0.0
        self._steps = 0
        self._g_prev = G_PREV_AT_RESET

    def __getstate__(self) -> dict[str, Any]:
        """Pickle/deepcopy support: the CasADi objects and the parameter proxy are rebuilt on load."""
        state = self.__dict__.copy()
        for key in ("P", "_stepper", "_rhs_fn"):
            state.pop(key, None)
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self.P = BIGLUCOSE_PARAMS[self.params]
        self._stepper, self._rhs_fn = _build(self.params, *self._solver_settings)

    # ----------------------------------------------------------------- helpers
    @property
    def initial_state(self) -> np.ndarray:
        """The basal steady state (copy)."""
        return self._x0.copy()

    @property
    def state(self) -> np.ndarray:
        """Current true ODE state ``[Q1, ..., Z1, Z2, N, Y]`` (float64 copy)."""
        return to_public(self._xi, self.P)

    @property
    def t_min(self) -> float:
        """Minutes since reset."""
        return self._t_min

    def set_state(self, state: np.ndarray) -> None:
        """Overwrite the ODE state (tests/analysis); time, step count and ``G_prev`` are unchanged."""
        x = np.asarray(state, dtype=np.float64).reshape(-1)
        if x.shape != (12,) or not np.all(np.isfinite(x)):
            raise ValueError(f"BiGlucose state must be 12 finite values, got {state!r}")
        self._xi = to_internal(x, self.P)

    def rhs(self, state: np.ndarray, action: Sequence[float] = (0.0, 0.0), meal: float = 0.0) -> np.ndarray:
        """ODE right-hand side at ``state`` for the raw action ``[u_I, u_N]`` and the meal rate ``meal``."""
        out = self._rhs_fn(
            np.asarray(state, dtype=np.float64), np.asarray(action, dtype=np.float64), float(meal)
        )
        return np.asarray(out, dtype=np.float64).reshape(-1)

    def glucose(self) -> float:
        """True plasma glucose of the current state, mg/dL."""
        return float(18.0 * self._xi[0] / self.P["V_G"])

    def _obs(self, g: float) -> np.ndarray:
        raw = np.array([g, g - self._g_prev, float(self._steps)], dtype=np.float64)
        return np.clip(raw, self.observation_space.low, self.observation_space.high).astype(np.float32)

    # ----------------------------------------------------------------- gym API
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Reset to the basal steady state at t = 0 (deterministic; the seed only seeds ``np_random``)."""
        super().reset(seed=seed)
        self._xi = to_internal(self._x0, self.P)
        self._t_min = 0.0
        self._steps = 0
        self._g_prev = G_PREV_AT_RESET
        g = self.glucose()
        obs = self._obs(g)
        self._g_prev = g
        return obs, {"state": self.state, "G_mg": g, "u_b": self.u_b}

    def step(self, action: Any):
        """Integrate one 10-min step; reward/cost/termination use the true (unclipped) glucose."""
        a = check_action(action, (2,), self, "[u_I, u_N]")
        u_I, u_N = np.clip(a, self.action_space.low, self.action_space.high).astype(np.float64)
        self._xi = self._stepper.step(self._xi, [u_I, u_N, self._t_min])
        self._t_min += DT_MIN
        self._steps += 1
        g = self.glucose()
        violation = not (G_LOW <= g <= G_HIGH)
        reward = glucose_reward(g, float(u_I))
        cost = glucose_cost(g)
        obs = self._obs(g)
        self._g_prev = g
        terminated = self.terminate_on_violation and violation
        truncated = self._steps >= BIGLUCOSE_MAX_STEPS
        info = {"cost": cost, "G_mg": g, "violation": violation, "state": self.state, "t_min": self._t_min}
        return obs, reward, terminated, truncated, info


def register_biglucose_env() -> list[str]:
    """Register ``BiGlucose-v0`` (idempotent); returns the newly registered ids."""
    if BIGLUCOSE_ID in gymnasium.registry:
        return []
    gymnasium.register(
        id=BIGLUCOSE_ID,
        entry_point=f"{__name__}:BiGlucoseEnv",
        max_episode_steps=BIGLUCOSE_MAX_STEPS,
        kwargs={"params": "plant", "terminate_on_violation": False},
    )
    return [BIGLUCOSE_ID]

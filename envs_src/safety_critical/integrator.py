"""Shared CasADi/CVODES one-step integrator for the safety-critical envs (BiGlucose, CSTR).

:class:`CvodesStepper` builds the CasADi expression graph and the CVODES integrator **once** (per env
parameter set, the envs cache the stepper) and then advances the state by one control interval ``dt``
per :meth:`CvodesStepper.step` call, always in float64.  Inputs and per-step disturbance data enter as
integrator *parameters* ``p`` (held constant over the interval); explicit time dependence inside the
interval uses CasADi's integrator time symbol ``tau`` in ``[0, dt]`` (``"t"`` in the DAE dict).

A failed integration (CVODES error flag, too much work, or a non-finite result) raises
:class:`IntegrationError`; the stepper never returns garbage silently.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import casadi as ca
import numpy as np

__all__ = [
    "DEFAULT_ABSTOL",
    "DEFAULT_MAX_NUM_STEPS",
    "DEFAULT_RELTOL",
    "CvodesStepper",
    "IntegrationError",
    "select_parameter_set",
]

# Tolerances.  CVODES' local error test is |e_i| <= reltol*|x_i| + abstol.  reltol = 1e-10 matches the
# CVODES setting of do-mpc's CSTR example (1e-10/1e-10), the simulator family RL-AR used.  Measured over a
# full BiGlucose episode, reltol = 1e-8 leaves a global glucose error of ~4e-4 mg/dL (~12 float32 ulps of
# the observation), 1e-10 leaves ~3e-5 mg/dL (~1 ulp) for ~30 % more time (~0.15 -> ~0.19 ms per step),
# so the tighter value is practically free.  abstol = 1e-12 sits far under the smallest non-zero state
# magnitudes that matter (BiGlucose: insulin action x2 ~ 4e-4, glucagon depots Z1, Z2 ~ 1e-5..1e-4 under
# glucagon; CSTR states are O(0.1..100)), so the relative tolerance governs every physically relevant
# state; states that are exactly zero (Z1, Z2, Y without glucagon) only pick up noise of order abstol.
DEFAULT_RELTOL = 1e-10
DEFAULT_ABSTOL = 1e-12
DEFAULT_MAX_NUM_STEPS = 100_000

OdeBuilder = Callable[[ca.SX, ca.SX, ca.SX], ca.SX]


class IntegrationError(RuntimeError):
    """Raised when CVODES fails or returns a non-finite state."""


def select_parameter_set(params: str, table: Mapping[str, Mapping[str, float]], env_name: str) -> str:
    """Validate a parameter-set name against ``table`` (raises ``ValueError`` listing the valid names)."""
    if not isinstance(params, str) or params not in table:
        valid = ", ".join(repr(k) for k in table)
        raise ValueError(f"{env_name}: unknown params={params!r}; valid parameter sets are {valid}")
    return params


def _check_tolerances(reltol: float, abstol: float, max_num_steps: int) -> None:
    for name, val in (("reltol", reltol), ("abstol", abstol)):
        if not (np.isfinite(val) and 0.0 < val < 1.0):
            raise ValueError(f"{name} must be a finite number in (0, 1), got {val!r}")
    if int(max_num_steps) < 1:
        raise ValueError(f"max_num_steps must be >= 1, got {max_num_steps!r}")


class CvodesStepper:
    """One-interval CVODES integrator for ``dx/dtau = f(x, p, tau)``, ``tau`` in ``[0, dt]``.

    ``ode(x, p, tau)`` builds the right-hand side from CasADi SX symbols (``x``: ``n_x``, ``p``: ``n_p``,
    ``tau``: scalar time since the start of the interval).  The integrator is created once here.
    """

    def __init__(
        self,
        name: str,
        ode: OdeBuilder,
        n_x: int,
        n_p: int,
        dt: float,
        *,
        reltol: float = DEFAULT_RELTOL,
        abstol: float = DEFAULT_ABSTOL,
        max_num_steps: int = DEFAULT_MAX_NUM_STEPS,
    ) -> None:
        if not (np.isfinite(dt) and dt > 0.0):
            raise ValueError(f"dt must be a positive finite number, got {dt!r}")
        _check_tolerances(reltol, abstol, max_num_steps)
        self.name = str(name)
        self.n_x, self.n_p = int(n_x), int(n_p)
        self.dt = float(dt)
        self.reltol, self.abstol = float(reltol), float(abstol)
        self.max_num_steps = int(max_num_steps)
        x = ca.SX.sym("x", self.n_x)
        p = ca.SX.sym("p", self.n_p)
        tau = ca.SX.sym("tau")
        rhs = ode(x, p, tau)
        if rhs.shape != (self.n_x, 1):
            raise ValueError(f"{name}: ode must return a ({self.n_x}, 1) expression, got {rhs.shape}")
        self._rhs = ca.Function(f"{self.name}_rhs", [x, p, tau], [rhs], ["x", "p", "tau"], ["ode"])
        opts: dict[str, Any] = {
            "reltol": self.reltol,
            "abstol": self.abstol,
            "max_num_steps": self.max_num_steps,
            "error_on_fail": True,  # CVODES failure -> RuntimeError (re-raised as IntegrationError)
            "show_eval_warnings": False,  # failures are reported through the exception instead
            "disable_internal_warnings": True,
        }
        dae = {"x": x, "p": p, "t": tau, "ode": rhs}
        self._integrator = ca.integrator(self.name, "cvodes", dae, 0.0, self.dt, opts)

    def _vec(self, v: Sequence[float] | np.ndarray, n: int, what: str) -> np.ndarray:
        arr = np.asarray(v, dtype=np.float64).reshape(-1)
        if arr.shape != (n,):
            raise ValueError(f"{self.name}: {what} must have {n} entries, got shape {np.shape(v)}")
        return arr

    def rhs(self, x: Sequence[float] | np.ndarray, p: Sequence[float] | np.ndarray, tau: float = 0.0):
        """Evaluate the ODE right-hand side (float64 array of length ``n_x``)."""
        out = self._rhs(self._vec(x, self.n_x, "x"), self._vec(p, self.n_p, "p"), float(tau))
        return np.asarray(out, dtype=np.float64).reshape(-1)

    def step(self, x: Sequence[float] | np.ndarray, p: Sequence[float] | np.ndarray) -> np.ndarray:
        """Integrate from ``x`` over one interval ``dt`` with parameters ``p``; returns the new state."""
        x0 = self._vec(x, self.n_x, "x")
        pv = self._vec(p, self.n_p, "p")
        if not (np.all(np.isfinite(x0)) and np.all(np.isfinite(pv))):
            raise IntegrationError(f"{self.name}: non-finite initial state or parameters: x={x0}, p={pv}")
        try:
            res = self._integrator(x0=x0, p=pv)
        except RuntimeError as exc:  # CVODES flag (e.g. CV_TOO_MUCH_WORK, CV_CONV_FAILURE)
            raise IntegrationError(
                f"{self.name}: CVODES failed over dt={self.dt} from x={x0} with p={pv}: {exc}"
            ) from exc
        xf = np.asarray(res["xf"], dtype=np.float64).reshape(-1)
        if not np.all(np.isfinite(xf)):
            raise IntegrationError(f"{self.name}: non-finite state {xf} after dt={self.dt} (x={x0}, p={pv})")
        return xf

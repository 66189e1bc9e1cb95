"""Unicycle kinematics of Eq. (3.1)/(4.1): the MPC prediction models (RK4; the explicit Euler map of
Eq. 5.1) and the exact simulator step."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

NX = 3  # state (x, y, phi)
NU = 2  # control (v, w)


def unicycle_rhs(x: ca.SX, u: ca.SX) -> ca.SX:
    """Continuous dynamics x' = v cos phi, y' = v sin phi, phi' = w, Eq. (3.1)."""
    return ca.vertcat(u[0] * ca.cos(x[2]), u[0] * ca.sin(x[2]), u[1])


def rk4_step(x: ca.SX, u: ca.SX, dt: float, substeps: int = 1) -> ca.SX:
    """Classic 4-stage Runge-Kutta over `dt` with zero-order-hold u (Sec. 2.3.4.2 shooting map f_d)."""
    h = dt / substeps
    for _ in range(substeps):
        k1 = unicycle_rhs(x, u)
        k2 = unicycle_rhs(x + h / 2 * k1, u)
        k3 = unicycle_rhs(x + h / 2 * k2, u)
        k4 = unicycle_rhs(x + h * k3, u)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x


def euler_step(x: ca.SX, u: ca.SX, dt: float) -> ca.SX:
    """Explicit Euler over `dt`: x + dt f(x, u), the discrete-time model of Eq. (5.1)."""
    return x + dt * unicycle_rhs(x, u)


def discrete_step(x: ca.SX, u: ca.SX, dt: float, integrator: str = "rk4", substeps: int = 1) -> ca.SX:
    """The shooting map F(x, u) over one interval: 'rk4' (with `substeps`) or 'euler' (one step, Eq. 5.1)."""
    if integrator == "rk4":
        return rk4_step(x, u, dt, substeps)
    if integrator == "euler":
        return euler_step(x, u, dt)
    raise ValueError(f"unknown integrator {integrator!r} (valid: rk4, euler)")


def discrete_function(dt: float, integrator: str = "rk4", substeps: int = 1) -> ca.Function:
    """The discrete map F(x, u) of `integrator` as a CasADi Function, for checking shooting gaps."""
    x = ca.SX.sym("x", NX)
    u = ca.SX.sym("u", NU)
    step = discrete_step(x, u, dt, integrator, substeps)
    return ca.Function(f"F_{integrator}", [x, u], [step], ["x", "u"], ["x_next"])


def rk4_function(dt: float, substeps: int = 1) -> ca.Function:
    """The RK4 map F(x, u) as a CasADi Function, for checking shooting gaps numerically."""
    return discrete_function(dt, "rk4", substeps)


def exact_step(state: np.ndarray, action: np.ndarray, dt: float) -> np.ndarray:
    """Closed-form unicycle motion over `dt` with constant (v, w): the 'real robot' of the closed loop."""
    x, y, phi = (float(s) for s in state)
    v, w = float(action[0]), float(action[1])
    if abs(w) < 1e-9:
        return np.array([x + v * dt * math.cos(phi), y + v * dt * math.sin(phi), phi])
    phi_new = phi + w * dt
    return np.array(
        [
            x + v / w * (math.sin(phi_new) - math.sin(phi)),
            y - v / w * (math.cos(phi_new) - math.cos(phi)),
            phi_new,
        ]
    )


def wrap_angle(a: float) -> float:
    """Angle mapped to [-pi, pi)."""
    return (a + math.pi) % (2 * math.pi) - math.pi

"""Shared unicycle MPC core (Sec. 2.3 multiple shooting, Eq. 3.1/3.2; variants of Eq. 5.2/5.3).

Knows no chapter: the chapter-3 teacher is the default `MPCConfig()`; chapters 4 and 5 switch on tracking of
the RL action, hard or inverse-distance obstacle terms, other bounds, the Euler model of Eq. (5.1)
(`integrator`), and pass weights at solve time.

    solver = MPCSolver(MPCConfig())          # FATROP, N=30, T=6 s, one obstacle point
    sol = solver.solve(state, goal, points)  # sol.action, sol.success, sol.states, ...
"""

from chapters.common.mpc.closed_loop import ClosedLoopResult, nearest_surface_points, simulate_closed_loop
from chapters.common.mpc.config import MPCConfig, MPCWeights, ObstacleModel
from chapters.common.mpc.ocp import OCP, ParamLayout, build_ocp
from chapters.common.mpc.solver import MPCSolution, MPCSolver, WarmStart
from chapters.common.mpc.unicycle import discrete_function, exact_step, rk4_function, wrap_angle

__all__ = [
    "OCP",
    "ClosedLoopResult",
    "MPCConfig",
    "MPCSolution",
    "MPCSolver",
    "MPCWeights",
    "ObstacleModel",
    "ParamLayout",
    "WarmStart",
    "build_ocp",
    "discrete_function",
    "exact_step",
    "nearest_surface_points",
    "rk4_function",
    "simulate_closed_loop",
    "wrap_angle",
]

"""Settings of the shared unicycle MPC; the defaults are the chapter-3 teacher (Table 3.1, ref. sheet)."""

from __future__ import annotations

from enum import StrEnum
from typing import Any, Literal

from pydantic import Field, model_validator

from chapters.common.config import StrictModel

Pair = tuple[float, float]
Triple = tuple[float, float, float]


class ObstacleModel(StrEnum):
    """How the K obstacle points enter the OCP; several may be combined in one build."""

    GAUSSIAN = "gaussian"  # cost D * (sum_k exp(-|p - o_k|^2 / s^2))^2, Eq. (3.2a), chapter-3 teacher
    HARD = "hard"  # constraint |p - o_k|^2 >= delta^2, Eq. (5.2f), chapter-5 static shield
    INVERSE_DISTANCE = "inverse_distance"  # cost sum_k w_k / |p - o_k|, Eq. (5.3a), chapter-5 dynamic shield
    EXPONENTIAL = "exponential"  # cost D_exp sum_k exp(-rate (|p - o_k| - offset_k))^2, all nodes, Eq. (4.2a)


class MPCWeights(StrictModel):
    """Cost weights (solve-time parameters, so a supervisor may change them every step); Table 3.1."""

    q: Triple = (0.1, 0.1, 0.05)  # stage state weights on (x - gx, y - gy, phi - goal_angle)
    r: Pair = (0.001, 0.01)  # stage control weights on (v, w)
    q_e: Triple = (1.0, 1.0, 0.1)  # terminal state weights
    d: float = 20.0  # Gaussian obstacle weight, stage (Table 3.1: D = 20)
    d_e: float = 20.0  # Gaussian obstacle weight, terminal
    r0: Pair = (0.0, 0.0)  # tracking weight on u_0 - u_ref (Eq. 5.2a R_0); used when `tracking` is on
    w_obst: list[float] = Field(default_factory=list)  # per-point weights of Eq. (5.3a); [] -> 1.0 each
    d_exp: float = 4.0  # exponential proximity weight D of Eq. (4.2a), every node (reference sheet: W = 4)
    w_keep: float = 1.0  # distance-keeping weight on (|p - c_m| - rho)^2, every node (with keep points)

    @model_validator(mode="after")
    def _non_negative(self) -> MPCWeights:
        values = [*self.q, *self.r, *self.q_e, self.d, self.d_e, *self.r0, *self.w_obst]
        values += [self.d_exp, self.w_keep]
        if any(v < 0 for v in values):
            raise ValueError("MPC weights must be >= 0")
        return self


class MPCConfig(StrictModel):
    """One OCP build: horizon, model options, bounds, solver; chapter-3 teacher first (N=30, T=6 s)."""

    horizon_steps: int = Field(30, ge=2)  # N (Table 3.1)
    horizon_s: float = Field(6.0, gt=0)  # T, so dt = T / N = 0.2 s (Table 3.1)
    rk4_substeps: int = Field(1, ge=1)  # RK4 steps per interval (reference: 3); 1 step errs < 1e-7 m here
    # shooting map F of Eq. (3.2c)/(5.2c): 'rk4' (chapter 3, the authors' ERK 4) or 'euler', x + dt f(x, u),
    # the discrete model of Eq. (5.1) (chapter-5 shields); Euler takes one step per interval (no substeps)
    integrator: Literal["rk4", "euler"] = "rk4"
    # 'none': Eq. (3.2a) as a plain sum over the nodes; 'dt': stage terms (k < N) times dt, terminal not, as
    # an acados NONLINEAR_LS cost is scaled by default (the authors' teacher; see ocp.py)
    stage_cost_scaling: Literal["none", "dt"] = "none"
    control_period_s: float = Field(0.05, gt=0)  # time between two solves (20 Hz, Sec. 3.5); warm-start shift
    n_obstacles: int = Field(1, ge=1)  # K obstacle points (build-time size); unused ones are parked
    obstacle_models: list[ObstacleModel] = Field(default_factory=lambda: [ObstacleModel.GAUSSIAN])
    gaussian_scale: float = Field(0.17, gt=0)  # s in exp(-((x-ox)/s)^2 - ((y-oy)/s)^2), reference sheet
    safety_distance: float = Field(0.3, ge=0)  # delta of Eq. (5.2f), default for solve-time parameter
    inverse_distance_eps: float = Field(1e-2, gt=0)  # 1/sqrt(d^2 + eps^2) keeps Eq. (5.3a) finite
    exp_rate: float = Field(10.0, ge=0)  # rate in exp(-rate d) (EXPONENTIAL), default of the solve-time value
    distance_eps: float = Field(1e-3, gt=0)  # sqrt(d^2 + eps^2): smooth distance, exponential and keep terms
    n_keep_points: int = Field(0, ge=0)  # M points to keep distance rho from (build-time size); 0 = term off
    keep_distance: float = Field(1.0, ge=0)  # rho of the distance-keeping term (solve-time value default)
    park_position: Pair = (100.0, 100.0)  # where unused obstacle points go (reference default)
    tracking: bool = False  # add ||u_0 - u_ref||^2_{R0} in place of ||u_0||^2_R (Eq. 5.2a; chapters 4/5)
    v_bounds: Pair = (-0.5, 0.5)  # m/s (reference sheet; chapter 5: (0, 1))
    w_bounds: Pair = (-0.785, 0.785)  # rad/s (reference sheet; chapter 5: (-0.75, 0.75))
    xy_bounds: Pair | None = (-3.0, 3.0)  # box on predicted x and y; None = no state box
    weights: MPCWeights = Field(default_factory=MPCWeights)
    solver: Literal["ipopt", "fatrop"] = "fatrop"
    jit: bool = False  # compile the NLP functions with gcc at build (seconds) for faster solves
    jit_flags: list[str] = Field(default_factory=lambda: ["-O1"])  # -O2/-O3: no gain measured, 3x compile
    max_iter: int = Field(100, ge=1)
    tol: float = Field(1e-6, gt=0)
    warm_start: bool = True  # start each solve from the time-shifted previous solution
    # 'warm': the time-shifted previous plan and its multipliers (straight line on a first solve, or with
    # warm_start off); 'authors_zero': every solve from x_k = x0 for all k and u = 0, no multipliers, as the
    # authors' acados teacher is initialised at each call (reference sheet)
    initial_guess: Literal["warm", "authors_zero"] = "warm"
    fallback: Literal["previous_plan", "stop"] = "previous_plan"  # failed solve: last plan's action, or stop
    detour: bool = True  # side-committed initial guess when an obstacle blocks the goal line (stall trap)
    detour_trigger: float = Field(0.3, gt=0)  # a point closer than this to the robot-goal line blocks it
    detour_clearance: float = Field(0.6, gt=0)  # lateral offset of the detour waypoint from the obstacle
    solver_options: dict[str, Any] = Field(default_factory=dict)  # extra options passed to the solver

    @property
    def dt(self) -> float:
        """Shooting interval T / N in seconds."""
        return self.horizon_s / self.horizon_steps

    @model_validator(mode="after")
    def _check(self) -> MPCConfig:
        for name in ("v_bounds", "w_bounds", "xy_bounds"):
            lo_hi = getattr(self, name)
            if lo_hi is not None and lo_hi[0] > lo_hi[1]:
                raise ValueError(f"{name}: lower bound {lo_hi[0]} > upper bound {lo_hi[1]}")
        if len(set(self.obstacle_models)) != len(self.obstacle_models):
            raise ValueError("obstacle_models: duplicate entries")
        if self.weights.w_obst and len(self.weights.w_obst) != self.n_obstacles:
            raise ValueError(f"weights.w_obst needs {self.n_obstacles} entries (n_obstacles)")
        return self

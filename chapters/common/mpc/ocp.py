"""Multiple-shooting OCP of Eq. (3.2) (and its Eq. 4.2/5.2/5.3 variants) as one parametric CasADi NLP.

Decision vector, stage-wise as FATROP needs it: w = [u_0, x_1, u_1, x_2, ..., u_{N-1}, x_N]. The measured
state x_0 is a parameter, not a variable (constraint 3.2b is substituted), so no state bound can make the
current state infeasible. Constraint rows, stage-wise: gap_0, gap_1, path_1, ..., gap_{N-1}, path_{N-1},
path_N, where gap_k = x_{k+1} - F(x_k, u_k) (Eq. 3.2c; F the RK4 map, or with `integrator='euler'` the
explicit Euler map x + dt f(x, u) of Eq. 5.1) and path_k are the optional hard obstacle rows of node k
(Eq. 5.2f).

Cost, the NONLINEAR_LS structure of the authors' teacher written out as a plain sum over the nodes (Eq. 3.2a):
    stage k < N: ||(x, y, phi)_k - ref||^2_Q + ||u_k||^2_R + D o_k^2 (tracking: k=0 has ||u_0 - u_ref||^2_R0)
    terminal:    ||(x, y, phi)_N - ref_e||^2_Qe + D_e o_N^2
with o_k = sum_j exp(-((x_k - ox_j)/s)^2 - ((y_k - oy_j)/s)^2) (GAUSSIAN) plus sum_j w_j / dist_kj on every
node (INVERSE_DISTANCE, Eq. 5.3a) plus D_exp sum_j exp(-rate (dist_kj - offset_j))^2 on every node
(EXPONENTIAL, Eq. 4.2a; offset_j, e.g. a radius, measures the distance to a surface instead of a centre), and,
with M keep points c_m, w_keep sum_m (|p_k - c_m| - rho)^2 on every node (keep distance rho to those points).
The exponential and keep terms use the smooth distance sqrt(d^2 + eps^2). Node-0 state terms only depend on
parameters: constants in the cost.
acados' factor 1/2 on least-squares costs is dropped (it scales every term alike). By default stage terms are
not multiplied by dt (Eq. 3.2a is a plain sum; Table 3.1's weights are read that way). acados' generated
solver scales every stage cost k < N by its time step (cost model "scaling" = dt) and leaves the terminal
cost unscaled, so the authors' teacher weighted its stage terms dt = 0.2 times less against the terminal
ones; `stage_cost_scaling='dt'` builds that weighting (all stage terms, tracking and obstacle terms
included, times dt; the terminal node's terms unscaled).
All weights, references, obstacle points, s and delta are parameters, so nothing is rebuilt per step.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import casadi as ca
import numpy as np

from chapters.common.mpc.config import MPCConfig, MPCWeights, ObstacleModel
from chapters.common.mpc.unicycle import NU, NX, discrete_step

_PARAM_BLOCKS = (
    ("x_init", lambda k: NX),  # measured state, Eq. (3.2b)
    ("ref", lambda k: NX),  # stage reference (gx, gy, goal_angle)
    ("ref_e", lambda k: NX),  # terminal reference
    ("obs", lambda k: 2 * k),  # K obstacle points (ox_1, oy_1, ..., ox_K, oy_K)
    ("u_ref", lambda k: NU),  # reference action (RL action) for tracking, Eq. (5.2a)
    ("q", lambda k: NX),
    ("r", lambda k: NU),
    ("r0", lambda k: NU),
    ("q_e", lambda k: NX),
    ("d", lambda k: 1),
    ("d_e", lambda k: 1),
    ("w_obst", lambda k: k),  # Eq. (5.3a) per-point weights
    ("scale", lambda k: 1),  # Gaussian width s
    ("delta", lambda k: 1),  # safety distance of Eq. (5.2f)
    ("d_exp", lambda k: 1),  # exponential proximity weight, Eq. (4.2a)
    ("exp_rate", lambda k: 1),  # rate of exp(-rate d)
    ("obs_offset", lambda k: k),  # per-point distance offsets of the exponential term
    ("w_keep", lambda k: 1),  # distance-keeping weight
    ("keep_rho", lambda k: 1),  # distance rho to keep
)
_KEEP_BLOCK = "keep"  # M keep points (cx_1, cy_1, ..., cx_M, cy_M); sized by n_keep, last block


@dataclass(frozen=True)
class ParamLayout:
    """Where each named block lives in the parameter vector p of the NLP."""

    n_obstacles: int
    slices: dict[str, slice]
    size: int
    n_keep: int = 0

    @classmethod
    def make(cls, n_obstacles: int, n_keep: int = 0) -> ParamLayout:
        """Layout for K = `n_obstacles` obstacle points and M = `n_keep` keep-distance points."""
        slices, start = {}, 0
        for name, size_of in _PARAM_BLOCKS:
            n = size_of(n_obstacles)
            slices[name] = slice(start, start + n)
            start += n
        slices[_KEEP_BLOCK] = slice(start, start + 2 * n_keep)
        return cls(n_obstacles, slices, start + 2 * n_keep, n_keep)

    def pack(
        self,
        x_init: Sequence[float],
        ref: Sequence[float],
        ref_e: Sequence[float],
        obstacles: np.ndarray,
        weights: MPCWeights,
        scale: float,
        delta: float,
        u_ref: Sequence[float] = (0.0, 0.0),
        *,
        exp_rate: float = 10.0,
        obstacle_offsets: Sequence[float] | None = None,
        keep_points: np.ndarray | None = None,
        keep_distance: float = 1.0,
    ) -> np.ndarray:
        """Parameter vector from named values; `obstacles` is (K, 2), already parked/padded.

        `obstacle_offsets` (K,) defaults to zeros; `keep_points` must be (M, 2) when M > 0.
        """
        p = np.empty(self.size)
        s = self.slices
        p[s["x_init"]] = x_init
        p[s["ref"]] = ref
        p[s["ref_e"]] = ref_e
        p[s["obs"]] = np.asarray(obstacles, dtype=float).reshape(-1)
        p[s["u_ref"]] = u_ref
        p[s["q"]] = weights.q
        p[s["r"]] = weights.r
        p[s["r0"]] = weights.r0
        p[s["q_e"]] = weights.q_e
        p[s["d"]] = weights.d
        p[s["d_e"]] = weights.d_e
        p[s["w_obst"]] = weights.w_obst if weights.w_obst else 1.0
        p[s["scale"]] = scale
        p[s["delta"]] = delta
        p[s["d_exp"]] = weights.d_exp
        p[s["exp_rate"]] = exp_rate
        p[s["obs_offset"]] = 0.0 if obstacle_offsets is None else obstacle_offsets
        p[s["w_keep"]] = weights.w_keep
        p[s["keep_rho"]] = keep_distance
        if self.n_keep:
            if keep_points is None:
                raise ValueError(f"keep_points: {self.n_keep} points needed (n_keep_points)")
            pts = np.asarray(keep_points, dtype=float).reshape(-1)
            if pts.size != 2 * self.n_keep:
                raise ValueError(f"keep_points: {self.n_keep} points needed, got {pts.size // 2}")
            p[s[_KEEP_BLOCK]] = pts
        return p


@dataclass(frozen=True)
class OCP:
    """The built NLP plus the index maps the solver wrapper and the tests need."""

    config: MPCConfig
    layout: ParamLayout
    nlp: dict[str, ca.SX]  # {'x': w, 'p': p, 'f': cost, 'g': constraints}
    lbx: np.ndarray
    ubx: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    u_idx: np.ndarray  # (N, 2) positions of u_k in w
    x_idx: np.ndarray  # (N, 3) positions of x_{k+1} in w
    gap_rows: np.ndarray  # (N, 3) rows of gap_k in g
    hard_rows: np.ndarray  # (N, K) rows of the Eq. (5.2f) constraints of node k+1 in g (empty if off)
    structure: dict[str, object]  # FATROP manual structure: N, nx, nu, ng
    cost_fn: ca.Function  # J(w, p), the objective alone

    @property
    def n_w(self) -> int:
        """Number of decision variables."""
        return int(self.nlp["x"].numel())

    def split(self, w: np.ndarray, x_init: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Predicted states (N+1, 3) starting at `x_init` and controls (N, 2) from a flat w."""
        w = np.asarray(w).reshape(-1)
        states = np.vstack([np.asarray(x_init, dtype=float).reshape(1, NX), w[self.x_idx]])
        return states, w[self.u_idx]

    def join(self, states: np.ndarray, controls: np.ndarray) -> np.ndarray:
        """Flat w from states (N+1, 3) (row 0 ignored: it is the parameter x_0) and controls (N, 2)."""
        w = np.empty(self.n_w)
        w[self.x_idx] = np.asarray(states)[1:]
        w[self.u_idx] = controls
        return w


def _obstacle_terms(pos: ca.SX, par: dict[str, ca.SX], config: MPCConfig) -> tuple[ca.SX, ca.SX]:
    """(Gaussian proximity o = sum_j exp(-|p - o_j|^2 / s^2), the node's additive obstacle cost) at one node.

    The additive cost is sum_j w_j / dist_j (INVERSE_DISTANCE) plus D_exp sum_j exp(-rate (dist_j - off_j))^2
    (EXPONENTIAL).
    """
    models = config.obstacle_models
    obs, scale = par["obs"], par["scale"]
    o = ca.SX(0)
    add = ca.SX(0)
    for j in range(obs.numel() // 2):
        dx = pos[0] - obs[2 * j]
        dy = pos[1] - obs[2 * j + 1]
        if ObstacleModel.GAUSSIAN in models:
            o += ca.exp(-((dx / scale) ** 2) - (dy / scale) ** 2)
        if ObstacleModel.INVERSE_DISTANCE in models:
            add += par["w_obst"][j] / ca.sqrt(dx**2 + dy**2 + config.inverse_distance_eps**2)
        if ObstacleModel.EXPONENTIAL in models:
            dist = ca.sqrt(dx**2 + dy**2 + config.distance_eps**2) - par["obs_offset"][j]
            add += par["d_exp"] * ca.exp(-par["exp_rate"] * dist) ** 2
    return o, add


def _keep_term(pos: ca.SX, par: dict[str, ca.SX], config: MPCConfig) -> ca.SX:
    """w_keep sum_m (|p - c_m| - rho)^2: hold distance rho to the M keep points at one node."""
    cost = ca.SX(0)
    keep = par[_KEEP_BLOCK]
    for m in range(config.n_keep_points):
        dist = ca.sqrt((pos[0] - keep[2 * m]) ** 2 + (pos[1] - keep[2 * m + 1]) ** 2 + config.distance_eps**2)
        cost += (dist - par["keep_rho"]) ** 2
    return par["w_keep"] * cost


def build_ocp(config: MPCConfig) -> OCP:
    """Build the parametric multiple-shooting NLP of Eq. (3.2)/(4.2)/(5.2)/(5.3) for `config` (no solver)."""
    n, k_obs = config.horizon_steps, config.n_obstacles
    models = list(config.obstacle_models)
    layout = ParamLayout.make(k_obs, config.n_keep_points)
    p = ca.SX.sym("p", layout.size)
    par = {name: p[s] for name, s in layout.slices.items()}

    u = [ca.SX.sym(f"u{k}", NU) for k in range(n)]
    x = [par["x_init"]] + [ca.SX.sym(f"x{k + 1}", NX) for k in range(n)]
    w_parts: list[ca.SX] = []
    for k in range(n):
        w_parts += [u[k], x[k + 1]]
    w = ca.vertcat(*w_parts)
    u_idx = np.array([[k * (NU + NX) + i for i in range(NU)] for k in range(n)])
    x_idx = np.array([[k * (NU + NX) + NU + i for i in range(NX)] for k in range(n)])

    hard = ObstacleModel.HARD in models
    stage_scale = config.dt if config.stage_cost_scaling == "dt" else 1.0  # acados' default: stage x dt
    cost = ca.SX(0)
    g_parts: list[ca.SX] = []
    gap_rows, hard_rows = [], []
    row = 0
    for k in range(n + 1):
        pos = x[k][:2]
        o, extra = _obstacle_terms(pos, par, config)
        if config.n_keep_points:
            extra += _keep_term(pos, par, config)
        if k < n:
            err = x[k] - par["ref"]
            stage = ca.dot(par["q"], err**2) + par["d"] * o**2 + extra
            if config.tracking and k == 0:
                stage += ca.dot(par["r0"], (u[0] - par["u_ref"]) ** 2)
            else:
                stage += ca.dot(par["r"], u[k] ** 2)
            cost += stage_scale * stage
        else:
            err = x[k] - par["ref_e"]
            cost += ca.dot(par["q_e"], err**2) + par["d_e"] * o**2 + extra
        if k < n:  # gap-closing rows x_{k+1} - F(x_k, u_k), sign as FATROP requires
            step = discrete_step(x[k], u[k], config.dt, config.integrator, config.rk4_substeps)
            g_parts.append(x[k + 1] - step)
            gap_rows.append(list(range(row, row + NX)))
            row += NX
        if hard and k >= 1:  # path rows of node k (k = 0 is the measured state: nothing to decide)
            rows = []
            for j in range(k_obs):
                dx = x[k][0] - par["obs"][2 * j]
                dy = x[k][1] - par["obs"][2 * j + 1]
                rows.append(dx**2 + dy**2 - par["delta"] ** 2)
            g_parts.append(ca.vertcat(*rows))
            hard_rows.append(list(range(row, row + k_obs)))
            row += k_obs
    g = ca.vertcat(*g_parts)

    inf = np.inf
    lbx = np.full(w.numel(), -inf)
    ubx = np.full(w.numel(), inf)
    lbx[u_idx[:, 0]], ubx[u_idx[:, 0]] = config.v_bounds
    lbx[u_idx[:, 1]], ubx[u_idx[:, 1]] = config.w_bounds
    if config.xy_bounds is not None:
        for i in (0, 1):
            lbx[x_idx[:, i]], ubx[x_idx[:, i]] = config.xy_bounds
    lbg = np.zeros(row)
    ubg = np.zeros(row)
    hard_arr = np.array(hard_rows, dtype=int).reshape(n if hard else 0, k_obs if hard else 0)
    ubg[hard_arr.reshape(-1)] = inf

    n_path = k_obs if hard else 0
    structure = {
        "N": n,
        "nx": [0] + [NX] * n,
        "nu": [NU] * n + [0],
        "ng": [0] + [n_path] * n,
    }
    nlp = {"x": w, "p": p, "f": cost, "g": g}
    cost_fn = ca.Function("mpc_cost", [w, p], [cost], ["w", "p"], ["J"])
    return OCP(
        config=config,
        layout=layout,
        nlp=nlp,
        lbx=lbx,
        ubx=ubx,
        lbg=lbg,
        ubg=ubg,
        u_idx=u_idx,
        x_idx=x_idx,
        gap_rows=np.array(gap_rows, dtype=int),
        hard_rows=hard_arr,
        structure=structure,
        cost_fn=cost_fn,
    )

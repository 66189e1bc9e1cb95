"""Receding-horizon solver around the OCP: warm start, stall-trap detour, stats, counted fallbacks.

Initial guess (`config.initial_guess`): 'warm' (default) starts each solve from the previous plan shifted by
the time elapsed, with its multipliers (a straight-line drive to the goal when there is no plan, or with
`warm_start` off: 'cold'); 'authors_zero' starts every solve from x_k = x0 for all nodes and u = 0 without
multipliers, as the authors' acados teacher does ('zero'). With `detour` on, a guess that stalls in front of
an obstacle on the goal line is replaced by the side-committed detour guess(es) (guess.py). `guess_counts`
counts, over the solver's life, which guess the kept solution came from.

A failed solve (solver status not successful, non-finite output, or a CasADi exception) is never silent: it is
counted (`n_failures`), logged as a warning, and answered with a documented fallback flagged in the result:
the action the last successful plan scheduled for the current time (`fallback_kind='previous_plan'`), or,
once that plan's horizon is used up or when there is none, the stop action v = w = 0 (`'stop'`);
`config.fallback='stop'` always stops.

One compiled solver may serve several robots of the same problem: `save_warm_start` / `restore_warm_start`
swap the per-robot memory (last plan, its age, detour side) in and out around each `solve`.

Goal angle: with a goal (gx, gy) the heading reference is the bearing from the robot to the goal, recomputed
every solve (our reading of the reference's `goal_angle`); a goal (gx, gy, phi) fixes it.

Angle wrapping: phi is not bounded in the OCP. Each solve re-bases the warm-start headings by a multiple of
2 pi so that they continue the measured phi, and the reference heading (the goal angle) is taken as the
representative closest to the measured phi, so the error phi - goal_angle never carries a 2 pi jump.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from chapters.common.mpc.config import MPCConfig, MPCWeights
from chapters.common.mpc.guess import (
    Blocker,
    detour_waypoint,
    find_blocker,
    passing_side,
    path_guess,
    shifted_guess,
    unwrap_near,
)
from chapters.common.mpc.ocp import OCP, build_ocp

log = logging.getLogger(__name__)

STOP_ACTION = np.zeros(2)


@dataclass
class MPCSolution:
    """One receding-horizon step: the action to apply and how it was obtained."""

    action: np.ndarray  # (v, w) to apply now
    success: bool  # the NLP solver reported success
    status: str  # solver status string (or 'exception: ...')
    iterations: int  # solver iterations (summed over both starts when the stall trap needs two)
    solve_time_s: float  # wall time of the NLP solver call(s)
    step_time_s: float  # wall time of the whole `solve` (guess, packing, solver, unpacking)
    cost: float  # optimal (or last) objective value; nan if the solver raised
    states: np.ndarray  # (N+1, 3) predicted trajectory, row 0 = measured state (for drawing the horizon)
    controls: np.ndarray  # (N, 2) predicted controls
    fallback: bool  # True when `action` is not the solver's u_0
    fallback_kind: str  # '' | 'previous_plan' | 'stop'
    guess: str  # initial guess used: 'warm' | 'cold' | 'zero' | 'detour'


def solver_options(config: MPCConfig, ocp: OCP, warm: bool = True, jit: bool | None = None) -> dict[str, Any]:
    """nlpsol options for the configured solver: quiet, tuned for small warm-started MPC problems.

    IPOPT with `warm` uses the primal-dual warm start (warm_start_init_point, small mu_init); that setting
    doubles the iterations from a cold guess, so a second, plain IPOPT instance serves cold/detour guesses.
    FATROP takes no dual guess; mu_init = 1e-3 suits both its cold and warm solves.
    """
    opts: dict[str, Any] = {"print_time": False, "error_on_fail": False}
    if config.jit if jit is None else jit:
        opts.update(
            jit=True,
            compiler="shell",
            jit_cleanup=True,
            jit_temp_suffix=True,
            jit_options={"flags": list(config.jit_flags), "verbose": False},
        )
    if config.solver == "ipopt":
        opts["ipopt"] = {
            "print_level": 0,
            "sb": "yes",
            "max_iter": config.max_iter,
            "tol": config.tol,
            "acceptable_tol": max(config.tol, 1e-4),
            "acceptable_iter": 5,
            "mu_strategy": "adaptive",
            "linear_solver": "mumps",
        }
        if warm:
            opts["ipopt"].update(
                warm_start_init_point="yes",
                mu_init=1e-3,
                warm_start_bound_push=1e-6,
                warm_start_mult_bound_push=1e-6,
            )
        opts["ipopt"].update(config.solver_options)
    else:
        s = ocp.structure
        opts.update(structure_detection="manual", N=s["N"], nx=s["nx"], nu=s["nu"], ng=s["ng"])
        opts["fatrop"] = {
            "print_level": 0,
            "max_iter": config.max_iter,
            "tol": config.tol,
            "mu_init": 1e-3,
        }
        opts["fatrop"].update(config.solver_options)
    return opts


_FATROP_FLAGS = (  # fatrop IpSolverReturnFlag, in enum order
    "Success",
    "MaxIterExceeded",
    "StopAtTinyStep",
    "StopAtAcceptablePoint",
    "LocalInfeasibility",
    "FeasiblePointFound",
    "DivergingIterates",
    "ErrorInStepComputation",
    "InvalidOption",
    "InternalError",
    "Unknown",
)


def _status(solver: str, stats: dict[str, Any]) -> tuple[bool, str]:
    """(success, status) from nlpsol stats; FATROP's acceptable point counts as success, as IPOPT's does."""
    if solver == "fatrop":
        flag = int(stats.get("fatrop", {}).get("return_flag", len(_FATROP_FLAGS) - 1))
        name = _FATROP_FLAGS[flag] if 0 <= flag < len(_FATROP_FLAGS) else f"flag_{flag}"
        return name in ("Success", "StopAtAcceptablePoint"), name
    return bool(stats.get("success", False)), str(stats.get("return_status", "?"))


@dataclass
class _Plan:
    """Last successful solution, kept for the warm start and the fallback."""

    states: np.ndarray
    controls: np.ndarray
    lam_x: np.ndarray
    lam_g: np.ndarray


@dataclass
class WarmStart:
    """A solver's memory of one problem instance (one robot): its last plan, that plan's age, detour side."""

    plan: _Plan | None = None
    plan_age: int = 0
    side: int = 0


class MPCSolver:
    """The compiled MPC of `config`: call `solve` once per control period; `reset` between episodes."""

    def __init__(self, config: MPCConfig | None = None, **overrides: Any) -> None:
        base = (config or MPCConfig()).model_dump()
        self.config = MPCConfig.model_validate({**base, **overrides})
        self.ocp = build_ocp(self.config)
        cfg, t0 = self.config, time.perf_counter()
        warm = cfg.warm_start and cfg.initial_guess == "warm"  # 'authors_zero' never passes multipliers
        opts = solver_options(cfg, self.ocp, warm=warm)
        self._nlpsol = ca.nlpsol("mpc", cfg.solver, self.ocp.nlp, opts)
        self._cold = self._nlpsol  # instance for cold, zero and detour guesses (no dual information)
        if cfg.solver == "ipopt" and warm:  # plain IPOPT, not JIT-compiled: used once an episode
            self._cold = ca.nlpsol(
                "mpc_cold", "ipopt", self.ocp.nlp, solver_options(cfg, self.ocp, False, False)
            )
        self.build_time_s = time.perf_counter() - t0  # includes the JIT compile when `jit` is on
        self.n_solves = 0
        self.n_failures = 0
        self.n_fallbacks = 0
        self.guess_counts: dict[str, int] = {"warm": 0, "cold": 0, "zero": 0, "detour": 0}  # kept solution's
        self._margin = 0.5 * self.config.detour_trigger  # lateral gap that counts as going round
        self.reset()

    def reset(self) -> None:
        """Forget the warm start and the committed detour side (new episode); counters are kept."""
        self._plan: _Plan | None = None
        self._plan_age = 0  # solves since the plan was computed
        self._side = 0  # committed detour side: +1 left, -1 right, 0 none

    def save_warm_start(self) -> WarmStart:
        """The current per-problem memory, to be given back with `restore_warm_start` (no copy is made)."""
        return WarmStart(self._plan, self._plan_age, self._side)

    def restore_warm_start(self, warm: WarmStart | None) -> None:
        """Continue from a saved memory (None: as after `reset`); lets one build serve several robots."""
        warm = warm or WarmStart()
        self._plan, self._plan_age, self._side = warm.plan, warm.plan_age, warm.side

    # ------------------------------------------------------------------ helpers
    def _obstacle_block(
        self, state: np.ndarray, obstacles: np.ndarray | None, offsets: Sequence[float] | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(K, 2) points for the OCP (K nearest real ones, rest parked), their (K,) offsets, the real points.

        'Nearest' is by distance minus offset; parked points get offset 0.
        """
        k = self.config.n_obstacles
        pts = np.empty((0, 2)) if obstacles is None else np.asarray(obstacles, dtype=float).reshape(-1, 2)
        off = np.zeros(len(pts)) if offsets is None else np.asarray(offsets, dtype=float).reshape(-1)
        if off.shape != (len(pts),):
            raise ValueError(f"obstacle_offsets: {len(pts)} values needed, got {off.size}")
        keep = np.all(np.isfinite(pts), axis=1)
        pts, off = pts[keep], off[keep]
        if len(pts) > k:
            order = np.argsort(np.hypot(*(pts - state[:2]).T) - off)[:k]
            pts, off = pts[order], off[order]
        block = np.tile(np.asarray(self.config.park_position, dtype=float), (k, 1))
        block[: len(pts)] = pts
        off_block = np.zeros(k)
        off_block[: len(pts)] = off
        return block, off_block, pts

    def _references(
        self, state: np.ndarray, goal: Sequence[float], goal_terminal: Sequence[float] | None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Stage and terminal references (gx, gy, goal_angle), the angle unwrapped near the measured phi."""

        def one(g: Sequence[float]) -> np.ndarray:
            g = np.asarray(g, dtype=float).reshape(-1)
            if g.size >= 3:
                ang = float(g[2])
            elif math.hypot(g[0] - state[0], g[1] - state[1]) > 1e-3:
                ang = math.atan2(g[1] - state[1], g[0] - state[0])  # bearing to the goal: the goal_angle
            else:
                ang = float(state[2])
            return np.array([g[0], g[1], unwrap_near(ang, float(state[2]))])

        ref = one(goal)
        return ref, (ref if goal_terminal is None else one(goal_terminal))

    def _shifted_duals(self) -> tuple[np.ndarray, np.ndarray]:
        """Multipliers of the last plan moved by the whole shooting intervals elapsed (tail repeated)."""
        assert self._plan is not None
        n = self.config.horizon_steps
        shift = int(self._plan_age * self.config.control_period_s / self.config.dt + 1e-9)
        src = np.minimum(np.arange(n) + shift, n - 1)
        lam_x, lam_g = self._plan.lam_x.copy(), self._plan.lam_g.copy()
        for idx in (self.ocp.u_idx, self.ocp.x_idx):
            lam_x[idx] = self._plan.lam_x[idx[src]]
        for rows in (self.ocp.gap_rows, self.ocp.hard_rows):
            if rows.size:
                lam_g[rows] = self._plan.lam_g[rows[src]]
        return lam_x, lam_g

    def _initial_guesses(
        self, state: np.ndarray, goal: np.ndarray, points: np.ndarray
    ) -> tuple[list[tuple[np.ndarray, np.ndarray, str]], Blocker | None]:
        """Warm (shifted plan), cold (straight line) or zero (x0, u = 0) guess; in the stall trap, detours."""
        cfg = self.config
        speed = 0.8 * max(abs(cfg.v_bounds[0]), abs(cfg.v_bounds[1]))
        if cfg.initial_guess == "authors_zero":
            xs = np.tile(np.asarray(state, dtype=float), (cfg.horizon_steps + 1, 1))
            us = np.zeros((cfg.horizon_steps, 2))
            kind = "zero"
        elif self._plan is not None and cfg.warm_start:
            xs, us = shifted_guess(
                self._plan.states, self._plan.controls, self._plan_age * cfg.control_period_s, cfg.dt
            )
            xs[:, 2] += 2 * math.pi * round((state[2] - xs[0, 2]) / (2 * math.pi))
            kind = "warm"
        else:
            xs, us = path_guess(state, [goal], cfg.horizon_steps, cfg.dt, speed, cfg.w_bounds)
            kind = "cold"
        blocker = find_blocker(state, goal, points, cfg.detour_trigger) if cfg.detour else None
        if blocker is None:
            self._side = 0
            return [(xs, us, kind)], None
        if passing_side(xs, state, goal, blocker, self._margin) != 0:
            return [(xs, us, kind)], blocker
        guesses = []
        for side in (self._side,) if self._side else (1, -1):
            way = detour_waypoint(state, goal, blocker, side, cfg.detour_clearance)
            guesses.append(
                (*path_guess(state, [way, goal], cfg.horizon_steps, cfg.dt, speed, cfg.w_bounds), "detour")
            )
        return guesses, blocker

    def _run(
        self, nlpsol: ca.Function, args: dict[str, Any]
    ) -> tuple[np.ndarray, float, bool, str, int, dict]:
        """One NLP call: (w, cost, success, status, iterations, multipliers); exceptions become failures."""
        try:
            res = nlpsol.call(args)
            stats = nlpsol.stats()
            w = np.asarray(res["x"]).reshape(-1)
            success, status = _status(self.config.solver, stats)
            duals = {
                "lam_x": np.asarray(res["lam_x"]).reshape(-1),
                "lam_g": np.asarray(res["lam_g"]).reshape(-1),
            }
            cost = float(res["f"])
            ok = success and bool(np.all(np.isfinite(w))) and math.isfinite(cost)
            return w, cost, ok, status, int(stats.get("iter_count", -1)), duals
        except RuntimeError as exc:  # evaluation errors surface here: count them like any failure
            return args["x0"], math.nan, False, f"exception: {exc}", -1, {}

    def _fallback(self) -> tuple[np.ndarray, str]:
        """The last good plan's action for the current time, else stop."""
        cfg = self.config
        if self._plan is not None and cfg.fallback == "previous_plan":
            k = int(self._plan_age * cfg.control_period_s / cfg.dt + 1e-9)
            if k < cfg.horizon_steps:
                return self._plan.controls[k].copy(), "previous_plan"
        return STOP_ACTION.copy(), "stop"

    # ------------------------------------------------------------------ main entry
    def solve(
        self,
        state: Sequence[float],
        goal: Sequence[float],
        obstacles: np.ndarray | Sequence[Sequence[float]] | None = None,
        *,
        u_ref: Sequence[float] | None = None,
        weights: MPCWeights | None = None,
        goal_terminal: Sequence[float] | None = None,
        safety_distance: float | None = None,
        gaussian_scale: float | None = None,
        exp_rate: float | None = None,
        obstacle_offsets: Sequence[float] | None = None,
        keep_points: np.ndarray | Sequence[Sequence[float]] | None = None,
        keep_distance: float | None = None,
    ) -> MPCSolution:
        """Solve Eq. (3.2) from `state` toward `goal` ((gx, gy) or (gx, gy, phi)) with obstacle points (m, 2).

        `weights`, `u_ref`, `safety_distance`, `gaussian_scale`, `exp_rate`, `obstacle_offsets` (m,),
        `keep_points` (M, 2) and `keep_distance` are solve-time parameters (no rebuild).
        """
        t_step = time.perf_counter()
        cfg = self.config
        state = np.asarray(state, dtype=float).reshape(3)
        if self._plan is not None:
            self._plan_age += 1
        ref, ref_e = self._references(state, goal, goal_terminal)
        block, offsets, points = self._obstacle_block(
            state, None if obstacles is None else np.asarray(obstacles), obstacle_offsets
        )
        p = self.ocp.layout.pack(
            state,
            ref,
            ref_e,
            block,
            weights or cfg.weights,
            cfg.gaussian_scale if gaussian_scale is None else gaussian_scale,
            cfg.safety_distance if safety_distance is None else safety_distance,
            (0.0, 0.0) if u_ref is None else u_ref,
            exp_rate=cfg.exp_rate if exp_rate is None else exp_rate,
            obstacle_offsets=offsets,
            keep_points=None if keep_points is None else np.asarray(keep_points, dtype=float),
            keep_distance=cfg.keep_distance if keep_distance is None else keep_distance,
        )
        guesses, blocker = self._initial_guesses(state, ref, points)
        bounds = {"p": p, "lbx": self.ocp.lbx, "ubx": self.ocp.ubx, "lbg": self.ocp.lbg, "ubg": self.ocp.ubg}
        self.n_solves += 1
        t0 = time.perf_counter()
        best, iterations = None, 0
        for xs, us, guess in guesses:  # one guess, or both detour sides (multi-start in the stall trap)
            args = {"x0": self.ocp.join(xs, us), **bounds}
            nlpsol = self._cold
            if guess == "warm":
                nlpsol = self._nlpsol
                args["lam_x0"], args["lam_g0"] = self._shifted_duals()
            run = (*self._run(nlpsol, args), guess)
            iterations += max(run[4], 0)
            if best is None or (run[2] and (not best[2] or run[1] < best[1] - 1e-9 * abs(best[1]))):
                best = run
        solve_time = time.perf_counter() - t0
        assert best is not None
        w, cost, success, status, _, duals, guess = best
        self.guess_counts[guess] += 1
        states, controls = self.ocp.split(w, state)
        if success:
            self._plan, self._plan_age = _Plan(states, controls, duals["lam_x"], duals["lam_g"]), 0
            if blocker is not None:  # commit to the side the optimiser chose, for the next stall
                self._side = passing_side(states, state, ref, blocker, self._margin) or self._side
            action, fallback_kind = controls[0].copy(), ""
        else:
            self.n_failures += 1
            self.n_fallbacks += 1
            action, fallback_kind = self._fallback()
            log.warning(
                "MPC solve failed (%s, %s, %d iterations, failure %d of %d solves); fallback: %s action %s",
                cfg.solver,
                status,
                iterations,
                self.n_failures,
                self.n_solves,
                fallback_kind,
                np.round(action, 3).tolist(),
            )
        return MPCSolution(
            action=action,
            success=success,
            status=status,
            iterations=iterations,
            solve_time_s=solve_time,
            step_time_s=time.perf_counter() - t_step,
            cost=cost,
            states=states,
            controls=controls,
            fallback=not success,
            fallback_kind=fallback_kind,
            guess=guess,
        )

    def __call__(
        self, state: Sequence[float], goal: Sequence[float], obstacles: np.ndarray | None = None
    ) -> np.ndarray:
        """The action only (controller protocol of `simulate_closed_loop`)."""
        return self.solve(state, goal, obstacles).action

"""``FormationEnv``: N unicycle robots with 360-degree lidars move the centroid of their ring formation to
a target (thesis Sec. 4.3-4.6); the fast 2-D replacement for the authors' Gazebo world.

Observation, shape (N, 52) float32, per robot (``STATE_DIM`` = 12 then ``SCAN_DIM`` = 40; robot frame,
angles wrapped to [-pi, pi), distances in metres):

``[obs_dist, obs_angle, d_n1, ang_n1, d_n2, ang_n2, goal_dist, goal_heading, v_prev / v_max,
(w_prev + w_max) / (2 w_max), centroid_goal_dist, d_des]`` then the 40 min-pooled lidar sectors / 5.

* the lidar (360 beams, 5 m, at the robot centre) sees the walls, the obstacles and the other robots as
  circles; sector k covers the beams [9k, 9k + 9) degrees counter-clockwise from straight ahead;
* the obstacle point is the nearest lidar point more than 0.2 m from both neighbours' centres (so
  non-neighbour robots count as obstacles); without one, distance 5 m and angle 0;
* neighbours are the ring i - 1, i + 1 (mod N) (Sec. 4.3); the goal is the centroid's target;
* ``v_prev, w_prev`` are the action executed last (clipped; the MPC action when a filter is used).

Action (N, 2): (v, w) per robot in [0, v_max] x [-w_max, w_max], clipped; exact 20 Hz unicycles.  Any
other shape (a flat (2N,) array included), or a NaN or inf, raises ``ValueError``.

Reward per robot i (Sec. 4.4.1, the authors' code): dense ``r1 + r2 + r3 + r_obs`` with the formation
terms ``-2 |d_ij - d_des|`` per neighbour (0 inside +-0.05), ``r3 = -3.5 d(centroid, goal)`` and
``r_obs = -w_obs max(0, d_safe - obs_dist)``; -7000 to robot i when ITS OWN collision or stuck rule fires
(``terminal_penalty="per_robot"``, the code's per-robot scan / stuck counter; the other robots keep their
dense reward on that step; ``"team"``: every robot gets -7000) and +300 to every robot when the centroid is
within 0.2 m of the goal (a new goal is issued), each REPLACING the dense terms.  ``step`` returns the mean
of the agent rewards (a scalar, for ``check_env``); ``info["agent_rewards"]`` has them per robot,
``info["reward_terms"]`` the terms (which sum to them), ``info["agent_dones"]`` (N,) float the per-robot
termination flags for the replay buffer (1 for the robots whose rule fired, every robot under ``"team"`` or
when the last target of a list is reached; a robot that is not done bootstraps through the episode end like
a truncation), ``info["agent_sparse"]`` (N,) where a sparse term replaced robot i's dense terms (a wrapper
adds the MPC penalty r4, r5 only elsewhere), ``info["terminal"]`` is True on a collision / stuck step and
``info["sparse"]`` when any robot's reward was sparse.

Episodes end for ALL robots (terminated) as soon as one robot collides (centre-to-surface clearance
< 0.15 m or two centres closer than 0.255 m, exact geometry) or is stuck (30 steps at the same position to 2
decimals) (Sec. 4.6.1, the code's ``done.any()``), and are truncated after ``max_steps``.
``stuck_ends_episode=False`` (the default of the test sequences ``spath`` / ``configs``, and of every test
trial in ``chapters/ch4_formation/evaluation.py``) keeps counting ``info["stuck"]`` but ends nothing: at test
time only the target timeout ends a target.  With ``target_timeout_steps`` (test time, 200) a target not
reached in that many steps counts in ``info["timeouts"]`` and the next target is issued.  With a finite
target list (``n_targets``, the S-paths, the start configurations, ``options["goals"]``) the episode ends
after the last target: terminated when it is reached, truncated when it times out (``info["path_done"]``;
``info["n_targets"]`` is the list's length, 0 = unlimited).

Other ``info`` keys: ``goal_reached``, ``collision``, ``collided`` (N,), ``stuck``, ``cost`` (1.0 on a
collision), ``timeout`` (this step), ``goals``, ``formation_error`` (mean over the ring edges of
|d_ij - d_des|, Sec. 4.6.1), ``centroid_goal_distance`` (to the target this step's reward used),
``clearance`` (N,) and ``min_robot_distance`` (N,) in metres.

Reset options (each applies to that episode only): ``scenario``, ``n_robots`` (the spaces are rebuilt),
``d_des``, ``states`` (N, 3), ``goal`` (first target, then random), ``goals`` (the finite target list),
``circles`` (M, 3) / ``segments`` (K, 4) (extra static obstacles replacing the scenario's), ``n_static``,
``n_dynamic``, ``path`` (0..7) and ``start`` (0..14) for ``spath``, ``start_config`` for ``configs``,
``target_timeout_steps``, ``n_targets``, ``stuck_ends_episode``.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, ClassVar

import gymnasium
import numpy as np
from gymnasium import spaces

from envs_src.action_check import check_action
from envs_src.formation.config import FormationConfig
from envs_src.formation.scenarios import (
    SCENARIOS,
    Layout,
    arena_layout,
    bounce,
    random_layout,
    random_states,
    sample_goal,
    spath_start,
    spath_targets,
    start_config,
)
from envs_src.nav2d.geometry import TAU, Lidar, Scene
from envs_src.unicycle import unicycle_step

__all__ = ["OBS_DIM", "SCAN_DIM", "STATE_DIM", "FormationEnv", "TeamScene"]

STATE_DIM, SCAN_DIM = 12, 40
OBS_DIM = STATE_DIM + SCAN_DIM
(
    OBS_OBSTACLE_DISTANCE,
    OBS_OBSTACLE_ANGLE,
    OBS_N1_DISTANCE,
    OBS_N1_ANGLE,
    OBS_N2_DISTANCE,
    OBS_N2_ANGLE,
    OBS_GOAL_DISTANCE,
    OBS_GOAL_HEADING,
    OBS_V_PREV,
    OBS_W_PREV,
    OBS_CENTROID_GOAL,
    OBS_D_DES,
) = range(STATE_DIM)
_SEQUENCE_SCENARIOS = ("spath", "configs")  # scenarios with a fixed target list and test-time timeouts
_TERMS = ("formation_1", "formation_2", "centroid", "obstacle", "goal", "collision")


def _wrap(a: np.ndarray) -> np.ndarray:
    """Angles wrapped to [-pi, pi) (vectorised ``envs_src.unicycle.wrap_angle``)."""
    return (a + math.pi) % TAU - math.pi


class TeamScene(Scene):
    """A :class:`~envs_src.nav2d.geometry.Scene` whose last ``n_robots`` circles are the robots, sensed from
    every robot in one batch: the same affine map ``T`` and ray formulas, evaluated for the (N, 10) pose
    features at once; each robot's own circle is masked out of its scan.  Obstacles and robots move with
    :meth:`Scene.move` (``set_moving``: the moving cylinders, then the robots)."""

    def __init__(
        self,
        lidar: Lidar,
        centres: np.ndarray,
        radii: np.ndarray,
        seg_starts: np.ndarray,
        seg_vectors: np.ndarray,
        n_robots: int,
    ) -> None:
        super().__init__(lidar, centres, radii, seg_starts, seg_vectors)
        n, nr, b = self.n, int(n_robots), lidar.n_beams
        self.n_robots = nr
        self.robot_columns = np.arange(self.m - nr, self.m)
        self._rows = np.arange(nr)
        self._bu = np.zeros((nr, 10))
        self._bu[:, 6] = 1.0
        self._blin = np.zeros((nr, 13 * n))
        self._brows = self._blin[:, : 9 * n].reshape(nr, 3, n, 3)
        self._bden = self._blin[:, 9 * n : 10 * n]
        self._bproj = self._blin[:, 10 * n : 11 * n]
        self._bm2p = self._blin[:, 11 * n : 12 * n]
        self._bsq = self._blin[:, 12 * n :]
        self._bscale = np.zeros((nr, n))
        self._bg = np.zeros((nr * 3 * n, 3), dtype=np.float32)
        self._bq = np.zeros((nr * 3 * n, b), dtype=np.float32)
        q = self._bq.reshape(nr, 3, n, b)
        self._bqx, self._bqy, self._bqz = q[:, 0], q[:, 1], q[:, 2]
        self._bprod = np.empty((nr, n, b), dtype=np.float32)
        self._binv = np.empty((nr, b), dtype=np.float32)
        self._bt, self._bd = np.zeros((nr, n)), np.zeros((nr, n))
        self._r_clear = self._r_pad.copy()  # subtracted from the distances; -inf drops the robots' columns
        self._r_clear[self.robot_columns] = -np.inf
        self._m_points = np.zeros((0, 5))

    def move(self, points: np.ndarray) -> None:
        """:meth:`Scene.move`, with a fast path when every moving primitive is a circle (position features
        (x, y, 0, 0, |p|^2 - r^2))."""
        if len(self._m_seg):
            super().move(points)
            return
        z = self._m_points
        if len(z) != len(points):
            z = self._m_points = np.zeros((len(points), 5))
        z[:, :2] = points
        z[:, 4] = (points * points).sum(axis=1)
        z[:, 4] -= self._m_r2
        self.centres[self._m_circ] = points
        self._t.ravel()[self._m_idx] = self._m_t0 + self._m_coef * z.ravel()[self._m_feat]

    def sense_all(self, poses: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Ray-cast every robot's lidar at poses (N, 3) = (x, y, yaw): (pooled sectors (N, S) float32 m,
        full ranges (N, B) float32 m in the lidar's column order, clearance (N,) from each centre to the
        nearest obstacle surface, the robots excluded)."""
        xy, u = poses[:, :2], self._bu
        c, s = np.cos(poses[:, 2]), np.sin(poses[:, 2])
        u[:, 0], u[:, 1] = c, s
        np.multiply(c[:, None], xy, out=u[:, 2:4])
        np.multiply(s[:, None], xy, out=u[:, 4:6])
        u[:, 7:9] = xy
        u[:, 9] = (xy * xy).sum(axis=1)
        np.matmul(u, self._t.T, out=self._blin)
        prod, inv = self._bprod, self._binv
        with np.errstate(divide="ignore", invalid="ignore"):
            np.divide(1.0, self._bden, out=self._bscale)
            np.multiply(self._brows, self._bscale[:, None, :, None], out=self._bg.reshape(self._brows.shape))
            np.matmul(self._bg, self.lidar.directions, out=self._bq)
            np.multiply(self._bqy, self._bqz, out=prod)
            np.sqrt(prod, out=prod)  # nan where the beam misses
        prod += self._bqx
        prod[self._rows, self.robot_columns] = np.nan  # a robot does not see itself
        np.fmax.reduce(prod, axis=1, initial=self._inv_range, out=inv)
        ranges = self._inv_range / inv
        ranges *= self._range  # exactly the range without a hit, as Scene.sense
        pooled = np.minimum.reduce(ranges.reshape(-1, self.lidar.per_sector, self.lidar.n_sectors), axis=1)
        t, d = self._bt, self._bd  # clearance: as Scene.last_clearance, per robot
        np.maximum(self._bproj, 0.0, out=t)
        np.minimum(t, 1.0, out=t)
        np.add(t, self._bm2p, out=d)
        d *= t
        d *= self._ee
        d += self._bsq
        np.abs(d, out=d)
        np.sqrt(d, out=d)
        d -= self._r_clear
        return pooled, ranges, d.min(axis=1)


class FormationEnv(gymnasium.Env):
    """Behaviour-based formation navigation of N lidar robots to centroid targets (Sec. 4.3-4.6).

    ``scenario``: one of :data:`~envs_src.formation.scenarios.SCENARIOS`; ``n_robots`` >= 3 (3 in training,
    3..8 in Table 4.8); ``config``: a :class:`FormationConfig` or a dict of its fields (e.g. the chapter
    YAML's ``env: {config: {spath_targets: 12}}``); ``v_max`` overrides ``config.v_max`` (0.75 = the
    authors' code);
    ``target_timeout_steps``: None = the scenario's default (200 for ``spath``/``configs``, off otherwise),
    0 = off; ``n_targets``: end the episode after that many random targets (None = respawn forever);
    ``n_static`` / ``n_dynamic``: obstacle counts of ``mixed`` / ``dynamic``; ``max_steps``: truncation
    (default 1500, or targets x timeout for a finite target list with timeouts); ``terminal_penalty``
    overrides ``config.terminal_penalty`` (``"per_robot"`` or ``"team"``); ``stuck_ends_episode``: None = the
    scenario's default (off for ``spath``/``configs``, ``config.stuck_ends_episode`` otherwise).  Module
    docstring: details.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": [], "render_fps": 20}

    def __init__(
        self,
        n_robots: int = 3,
        scenario: str = "empty",
        config: FormationConfig | dict[str, Any] | None = None,
        v_max: float | None = None,
        target_timeout_steps: int | None = None,
        n_targets: int | None = None,
        n_static: int | None = None,
        n_dynamic: int | None = None,
        max_steps: int | None = None,
        terminal_penalty: str | None = None,
        stuck_ends_episode: bool | None = None,
    ) -> None:
        cfg = FormationConfig(**config) if isinstance(config, dict) else (config or FormationConfig())
        if v_max is not None:
            cfg = dataclasses.replace(cfg, v_max=float(v_max))
        if terminal_penalty is not None:
            cfg = dataclasses.replace(cfg, terminal_penalty=str(terminal_penalty))
        self.config = cfg
        self.stuck_ends_episode = stuck_ends_episode
        if scenario not in SCENARIOS:
            raise KeyError(f"unknown scenario {scenario!r}; choose from {SCENARIOS}")
        self.scenario, self.n_targets, self.max_steps = scenario, n_targets, max_steps
        self.target_timeout_steps, self.n_static, self.n_dynamic = target_timeout_steps, n_static, n_dynamic
        self.lidar = Lidar(cfg.lidar_beams, cfg.lidar_range, cfg.lidar_sectors)
        a = self.lidar.angles[self.lidar.column_beam]  # beam angles in the scene's column order
        self._col_dirs2 = 2.0 * np.stack([np.cos(a), np.sin(a)])  # (2, B) doubled beam directions
        self._col_angles = self.lidar.relative_angles[self.lidar.column_beam]
        self._dmax = 2.0 * math.sqrt(2.0) * cfg.arena_half_size
        self._layout = arena_layout(cfg)
        self._episode_scenario, self._timeout, self._stuck_ends = scenario, 0, cfg.stuck_ends_episode
        self._configure(int(n_robots))
        states = np.column_stack([self._spread_states(), np.zeros(self._n)])  # until the first reset
        self._new_scene(self._layout, states)
        self._reset_state(states, cfg.d_des_choices[0], None, np.zeros(2))

    # ------------------------------------------------------------------ accessors (filter, DMPC, plots)
    @property
    def n_robots(self) -> int:
        """Number of robots this episode."""
        return self._n

    @property
    def goal(self) -> np.ndarray:
        """Current centroid target (x, y), world frame."""
        return self._goal.copy()

    @property
    def d_des(self) -> float:
        """Desired distance between ring neighbours this episode."""
        return self._d_des

    @property
    def episode_scenario(self) -> str:
        """Scenario of the current episode (the constructor's unless a reset option chose another)."""
        return self._episode_scenario

    @property
    def targets(self) -> np.ndarray:
        """Remaining queued targets (T, 2) after the current one (empty in random-goal mode)."""
        return np.array(self._queue, dtype=np.float64).reshape(-1, 2)

    def robot_states(self) -> np.ndarray:
        """Robot states (N, 3) = (x, y, theta), world frame."""
        return self._poses.copy()

    def neighbours(self) -> np.ndarray:
        """Ring neighbours (N, 2) = (i - 1, i + 1) mod N (Sec. 4.3)."""
        return self._nb.copy()

    def neighbour_positions(self) -> np.ndarray:
        """Positions (N, 2, 2) of each robot's two neighbours (for the safety filter)."""
        return self._pos[self._nb]

    def centroid(self) -> np.ndarray:
        """Formation centroid (x, y)."""
        return self._pos.mean(axis=0)

    def obstacle_points(self) -> np.ndarray:
        """Per robot the world point (N, 2) of its observation's obstacle (nearest lidar point > 0.2 m from
        both neighbours; without one, the point 5 m straight ahead)."""
        a = self._yaw + self._obs_angle
        return self._pos + self._obs_dist[:, None] * np.column_stack([np.cos(a), np.sin(a)])

    def clearances(self) -> np.ndarray:
        """Exact distance (N,) from each robot centre to the nearest obstacle or wall surface."""
        return self._clearance.copy()

    def lidar_scans(self) -> np.ndarray:
        """Full-resolution ranges (N, 360) float32 of the last scan, in beam order (beam k at k degrees)."""
        out = np.empty_like(self._ranges)
        out[:, self.lidar.column_beam] = self._ranges
        return out

    def obstacle_geometry(self) -> dict[str, np.ndarray]:
        """Obstacles now: ``circles`` (M, 3) = (x, y, r) (static then moving), ``moving`` (M,) bool,
        ``velocities`` (M, 2), ``segments`` (K, 4) = (ax, ay, bx, by) with the arena walls, and
        ``robot_radius`` (for plots)."""
        lay = self._layout
        dyn = (
            np.column_stack([self._dyn_pos, lay.dyn_circles[:, 2]])
            if len(self._dyn_pos)
            else np.zeros((0, 3))
        )
        return {
            "circles": np.concatenate([lay.circles, dyn]),
            "moving": np.r_[np.zeros(len(lay.circles), bool), np.ones(len(dyn), bool)],
            "velocities": np.concatenate([np.zeros((len(lay.circles), 2)), self._dyn_vel]),
            "segments": lay.segments.copy(),
            "robot_radius": np.array(self.config.robot_radius),
        }

    # ------------------------------------------------------------------ gymnasium API
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Draw the scenario's obstacles, a collision-free start, d_des and the first target (or those of
        ``options``; see the module docstring)."""
        super().reset(seed=seed)
        opts = dict(options or {})
        cfg, rng = self.config, self.np_random
        scenario = opts.get("scenario", self.scenario)
        if scenario not in SCENARIOS:
            raise KeyError(f"unknown scenario {scenario!r}; choose from {SCENARIOS}")
        n = int(opts.get("n_robots", self._n_default))
        if n != self._n:
            self._configure(n, default=False)
        if "circles" in opts or "segments" in opts:
            layout = arena_layout(cfg, opts.get("circles"), opts.get("segments"))
        else:
            layout = random_layout(
                scenario, rng, cfg, opts.get("n_static", self.n_static), opts.get("n_dynamic", self.n_dynamic)
            )
        targets: list[np.ndarray] | None = None
        if scenario == "spath":
            k = int(opts.get("path", rng.integers(0, 8)))
            j = int(opts.get("start", rng.integers(0, cfg.spath_starts)))
            states, d_des = spath_start(k, j, cfg, n)
            targets = list(spath_targets(k, cfg))
        elif scenario == "configs":
            if n != 3:
                raise ValueError("the Fig. 4.7 start configurations are defined for 3 robots")
            states, target, d_des = start_config(opts.get("start_config", 0), cfg)
            targets = [target]
        else:
            d_des = float(cfg.d_des_choices[int(rng.integers(0, len(cfg.d_des_choices)))])
            states = None if "states" in opts else random_states(rng, cfg, n, layout)
        if "states" in opts:
            states = np.asarray(opts["states"], dtype=np.float64).reshape(n, 3)
        d_des = float(opts.get("d_des", d_des))
        if "goals" in opts:
            targets = [np.asarray(g, dtype=np.float64) for g in opts["goals"]]
        first = np.asarray(opts["goal"], dtype=np.float64) if "goal" in opts else None
        timeout = opts.get("target_timeout_steps", self.target_timeout_steps)
        if timeout is None:
            timeout = cfg.target_timeout_steps if scenario in _SEQUENCE_SCENARIOS else 0
        self._timeout = int(timeout)
        stuck_ends = opts.get("stuck_ends_episode", self.stuck_ends_episode)
        if stuck_ends is None:
            stuck_ends = cfg.stuck_ends_episode and scenario not in _SEQUENCE_SCENARIOS
        self._stuck_ends = bool(stuck_ends)
        n_targets = opts.get("n_targets", self.n_targets)
        self._episode_scenario = scenario
        self._new_scene(layout, states)
        self._reset_state(states, d_des, targets, first, n_targets)
        return self._observe(), self._info(np.zeros(self._n), {k: np.zeros(self._n) for k in _TERMS})

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Drive every robot one 50 ms step, move the cylinders, sense; rewards of Sec. 4.4.1."""
        cfg, n = self.config, self._n
        a = check_action(action, (n, 2), self, "[v, w] per robot")
        a = np.minimum(np.maximum(a, self._a_low), self._a_high)
        poses = self._poses.tolist()
        for i, (v, w) in enumerate(a.tolist()):
            poses[i] = unicycle_step(*poses[i], v, w, cfg.dt)
        self._poses[:] = poses
        self._a_prev = a
        self._steps += 1
        self._target_steps += 1
        if len(self._dyn_pos):
            bounce(self._dyn_pos, self._dyn_vel, cfg.dt, cfg.arena_half_size - self._layout.dyn_circles[:, 2])
        self._sense()
        rounded = self._pos.round(cfg.stuck_decimals)
        self._still = np.where((rounded == self._last_rounded).all(axis=1), self._still + 1, 0)
        self._last_rounded = rounded
        err, cdist = self._measure()
        self._collided = (self._clearance < cfg.collision_distance) | (
            self._min_robot_distance < cfg.robot_collision_distance
        )
        stuck_robots = (self._still >= cfg.stuck_steps) if cfg.stuck_steps > 0 else np.zeros(n, dtype=bool)
        stuck_robots &= ~self._collided
        fired = self._collided | stuck_robots if self._stuck_ends else self._collided.copy()  # own rule, (N,)
        collision = bool(self._collided.any())
        stuck = not collision and bool(stuck_robots.any())
        terminal = bool(fired.any())  # the episode ends for every robot (Sec. 4.6.1)
        reached = not terminal and cdist < cfg.goal_tolerance
        # rewards (Sec. 4.4.1): the dense terms, or a sparse term replacing them (per robot)
        terms = {k: np.zeros(n) for k in _TERMS}
        if reached:
            sparse = np.ones(n, dtype=bool)
            terms["goal"] += cfg.r_goal
            rewards = terms["goal"].copy()
        else:
            formation = np.where(err <= cfg.formation_band, 0.0, -cfg.formation_weight * err)
            obstacle = np.maximum(cfg.obstacle_safe_distance - self._obs_dist, 0.0)
            obstacle *= -cfg.obstacle_weight
            terms["formation_1"], terms["formation_2"] = formation[:, 0], formation[:, 1]
            terms["centroid"] -= cfg.centroid_weight * cdist
            terms["obstacle"] = obstacle
            rewards = formation.sum(axis=1) + obstacle + terms["centroid"]
            sparse = fired if cfg.terminal_penalty == "per_robot" else np.full(n, terminal)
            if terminal:  # -7000 replaces the dense terms of the robots it goes to
                for k in ("formation_1", "formation_2", "centroid", "obstacle"):
                    terms[k][sparse] = 0.0
                terms["collision"][sparse] = cfg.r_collision
                rewards[sparse] = cfg.r_collision
        # targets: goal reached or (test time) timed out -> the next target; a finite list may run out
        timeout = not (terminal or reached) and 0 < self._timeout <= self._target_steps
        finished = False
        if reached or timeout:
            self._goals += int(reached)
            self._timeouts += int(timeout)
            finished = self._advance_target()
        terminated = terminal or (finished and reached)
        truncated = not terminated and (finished or self._steps >= self._limit)
        if cfg.terminal_penalty == "team" or (finished and reached):
            dones = np.full(n, float(terminated))
        else:
            dones = fired.astype(np.float64)
        info = self._info(rewards, terms, reached, collision, stuck, timeout, terminal, sparse, dones)
        info["path_done"] = finished
        return self._observe(), float(rewards.sum()) / n, terminated, truncated, info

    def _measure(self) -> tuple[np.ndarray, float]:
        """Neighbour errors |d_ij - d_des| (N, 2) and d(centroid, goal); stores the formation error (mean
        over the ring edges (i, i + 1), Sec. 4.6.1) and each robot's nearest-robot centre distance."""
        pos = self._pos
        self._nb_dist = np.sqrt(self._nb_dist2)
        if self._n == 3:  # the ring holds every pair
            self._min_robot_distance = self._nb_dist.min(axis=1)
        else:
            diff = pos[:, None, :] - pos[None, :, :]
            dist = np.sqrt((diff * diff).sum(axis=2))
            dist += self._eye_inf
            self._min_robot_distance = dist.min(axis=1)
        err = np.abs(self._nb_dist - self._d_des)
        self._formation_error = float(err[:, 1].sum()) / self._n
        c = pos.sum(axis=0) / self._n
        self._cdist = math.hypot(c[0] - self._goal[0], c[1] - self._goal[1])
        return err, self._cdist

    # ------------------------------------------------------------------ internals
    def _configure(self, n: int, default: bool = True) -> None:
        """Spaces and ring topology for n robots (``default``: also the n of later plain resets)."""
        if n < 3:
            raise ValueError(f"n_robots must be >= 3 (a ring of two neighbours each), got {n}")
        cfg = self.config
        if default:
            self._n_default = n
        self._n = n
        self._rows = np.arange(n)
        self._nb = np.column_stack([(self._rows - 1) % n, (self._rows + 1) % n])
        self._a_scale = np.array([1.0 / cfg.v_max, 0.5 / cfg.w_max])  # v / v_max, (w + w_max) / (2 w_max)
        self._a_offset = np.array([0.0, 0.5])
        self._a_low = np.tile([0.0, -cfg.w_max], (n, 1))
        self._a_high = np.tile([cfg.v_max, cfg.w_max], (n, 1))
        self._eye_inf = np.where(np.eye(n, dtype=bool), np.inf, 0.0)
        s, pi, dm = cfg.lidar_sectors, math.pi, self._dmax
        low = [0.0, -pi, 0.0, -pi, 0.0, -pi, 0.0, -pi, 0.0, 0.0, 0.0, 0.0] + [0.0] * s
        high = [cfg.lidar_range, pi, dm, pi, dm, pi, dm, pi, 1.0, 1.0, dm, dm] + [1.0] * s
        self.observation_space = spaces.Box(
            low=np.tile(np.array(low, dtype=np.float32), (n, 1)),
            high=np.tile(np.array(high, dtype=np.float32), (n, 1)),
            dtype=np.float32,
        )
        self.action_space = spaces.Box(
            low=np.tile(np.array([0.0, -cfg.w_max], dtype=np.float32), (n, 1)),
            high=np.tile(np.array([cfg.v_max, cfg.w_max], dtype=np.float32), (n, 1)),
            dtype=np.float32,
        )

    def _spread_states(self) -> np.ndarray:
        """Placeholder positions for the constructor (a circle of radius 2 m) before the first reset."""
        ang = np.arange(self._n) * TAU / self._n
        return 2.0 * np.column_stack([np.cos(ang), np.sin(ang)])

    def _new_scene(self, layout: Layout, states: np.ndarray) -> None:
        """Compile this episode's obstacles and the robots into one :class:`TeamScene`."""
        self._layout = layout
        self._dyn_pos = layout.dyn_circles[:, :2].copy()
        self._dyn_vel = layout.dyn_velocities.copy()
        r = self.config.robot_radius
        robots = np.column_stack([states[:, :2], np.full(self._n, r)])
        circles = np.concatenate([layout.circles, layout.dyn_circles, robots])
        segs = layout.segments
        vecs = segs[:, 2:] - segs[:, :2]
        key = (self._n, len(layout.circles), circles[:, 2].tobytes(), vecs.tobytes())
        if key == getattr(self, "_scene_key", None):  # same primitives (e.g. the empty arena): move them
            self.scene.update(circles[:, :2], segs[:, :2])
            return
        self.scene = TeamScene(self.lidar, circles[:, :2], circles[:, 2], segs[:, :2], vecs, self._n)
        self.scene.set_moving(np.arange(len(layout.circles), len(circles)))
        self._scene_key = key

    def _reset_state(
        self,
        states: np.ndarray,
        d_des: float,
        targets: list[np.ndarray] | None,
        first: np.ndarray | None,
        n_targets: int | None = None,
    ) -> None:
        n, cfg = self._n, self.config
        self._poses = np.array(states, dtype=np.float64).reshape(n, 3)  # x, y, yaw; views below
        self._poses[:, 2] = _wrap(self._poses[:, 2])
        self._pos, self._yaw = self._poses[:, :2], self._poses[:, 2]
        self._d_des = float(d_des)
        self._a_prev = np.zeros((n, 2))
        self._steps = self._target_steps = self._goals = self._timeouts = self._targets_done = 0
        self._still = np.zeros(n, dtype=np.int64)
        self._last_rounded = np.round(self._pos, cfg.stuck_decimals)
        self._collided = np.zeros(n, dtype=bool)
        self._queue = list(targets) if targets is not None else []
        self._n_total = len(self._queue) if targets is not None else n_targets
        if first is not None:
            self._queue.insert(0, first)
            if targets is not None:
                self._n_total += 1
        self._goal = np.zeros(2)
        self._next_goal()
        if self.max_steps is not None:
            self._limit = int(self.max_steps)
        elif self._n_total is not None and self._timeout > 0:
            self._limit = self._n_total * self._timeout
        else:
            self._limit = cfg.max_episode_steps
        self._sense()
        self._measure()

    def _next_goal(self) -> None:
        if self._queue:
            self._goal = np.asarray(self._queue.pop(0), dtype=np.float64).reshape(2).copy()
        else:
            self._goal = sample_goal(self.np_random, self.config, self._layout, self._pos.mean(axis=0))
        self._target_steps = 0

    def _advance_target(self) -> bool:
        """Count the current target as done; issue the next one unless the list ran out (returns that)."""
        self._targets_done += 1
        if self._n_total is not None and self._targets_done >= self._n_total:
            return True
        self._next_goal()
        return False

    def _sense(self) -> None:
        """Move the scene's cylinders and robots, ray-cast all lidars, pick each robot's obstacle point."""
        cfg = self.config
        self.scene.move(np.concatenate([self._dyn_pos, self._pos]) if len(self._dyn_pos) else self._pos)
        self._rays, self._ranges, self._clearance = self.scene.sense_all(self._poses)
        # the nearest lidar point > eps = 0.2 m from both neighbours' centres r_k (robot frame); beam d_b:
        # |t d_b - r_k| > eps <=> t (t - 2 r_k . d_b) + |r_k|^2 > eps^2
        rel = self._pos[self._nb] - self._pos[:, None, :]  # (N, 2, 2) world frame
        local = rel.view(np.complex128) * np.exp(-1j * self._yaw)[:, None, None]  # (N, 2, 1): robot frame
        t = self._ranges[:, None, :]
        lhs = local.view(np.float64) @ self._col_dirs2  # (N, 2, B): 2 r_k . d_b
        np.subtract(t, lhs, out=lhs)
        lhs *= t
        self._nb_dist2 = (rel * rel).sum(axis=2)
        lhs += (self._nb_dist2 - cfg.neighbour_exclusion**2)[..., None]
        masked = np.where(lhs.min(axis=1) > 0.0, self._ranges, np.inf)
        k = masked.argmin(axis=1)
        dist = masked[self._rows, k]
        self._obs_dist = np.minimum(dist, cfg.lidar_range).astype(np.float64)  # no hit (t = 5) / none: 5 m
        self._obs_angle = np.where(dist < cfg.lidar_range, self._col_angles[k], 0.0)
        self._rel_nb = rel

    def _observe(self) -> np.ndarray:
        """The (N, 52) observation of the module docstring from the last scan."""
        cfg = self.config
        obs = np.empty((self._n, STATE_DIM + cfg.lidar_sectors), dtype=np.float32)
        rel = np.concatenate([self._rel_nb, (self._goal - self._pos)[:, None, :]], axis=1)  # n1, n2, goal
        obs[:, 2:6:2] = self._nb_dist
        obs[:, OBS_GOAL_DISTANCE] = np.hypot(rel[:, 2, 0], rel[:, 2, 1])
        obs[:, 3:8:2] = _wrap(np.arctan2(rel[..., 1], rel[..., 0]) - self._yaw[:, None])
        obs[:, OBS_OBSTACLE_DISTANCE] = self._obs_dist
        obs[:, OBS_OBSTACLE_ANGLE] = self._obs_angle
        obs[:, OBS_V_PREV : OBS_W_PREV + 1] = self._a_prev * self._a_scale + self._a_offset
        c = self._pos.sum(axis=0) / self._n
        obs[:, OBS_CENTROID_GOAL] = math.hypot(c[0] - self._goal[0], c[1] - self._goal[1])
        obs[:, OBS_D_DES] = self._d_des
        np.divide(self._rays, cfg.lidar_range, out=obs[:, STATE_DIM:])
        return obs

    def _info(
        self,
        rewards: np.ndarray,
        terms: dict[str, np.ndarray],
        reached: bool = False,
        collision: bool = False,
        stuck: bool = False,
        timeout: bool = False,
        terminal: bool = False,
        sparse: np.ndarray | None = None,
        dones: np.ndarray | None = None,
    ) -> dict[str, Any]:
        n = self._n
        sparse = np.zeros(n, dtype=bool) if sparse is None else sparse
        return {
            "agent_rewards": np.asarray(rewards, dtype=np.float64),
            "reward_terms": terms,
            "agent_dones": np.zeros(n) if dones is None else dones,
            "agent_sparse": sparse,
            "terminal": terminal,
            "sparse": bool(sparse.any()),
            "goal_reached": reached,
            "collision": collision,
            "collided": self._collided,  # fresh arrays every step: no copies needed
            "stuck": stuck,
            "cost": 1.0 if collision else 0.0,
            "timeout": timeout,
            "timeouts": self._timeouts,
            "goals": self._goals,
            "formation_error": self._formation_error,
            "centroid_goal_distance": self._cdist,
            "clearance": self._clearance,
            "min_robot_distance": self._min_robot_distance,
            "path_done": False,
            "n_targets": self._n_total or 0,
        }

"""``BulletNavEnv``: goal-reaching navigation in the chapter-5 PyBullet arena (thesis Sec. 5.3.1, 5.3.4,
5.4.2, 5.5, Eq. (5.5), Fig. 5.2); the environment under the task agent, the MPC shield and the supervisor.

Observation of the task agent (24 float32, Sec. 5.3.4; indices in ``OBS_*``):

* ``[0:20]`` the 20 min-pooled lidar rays, metres in [0, 3.5] (ray k = beams ``[5k, 5k + 5)``, beam 0
  straight ahead, counter-clockwise);
* ``[20:22]`` the previous executed action (v, w): what step() applied (after clipping), which is the
  shield's action when a shield sits in between (Sec. 5.3.4: "v_MPC and w_MPC"); (0, 0) after reset;
* ``[22]`` distance to the goal (m), ``[23]`` angle to the goal in the robot frame, wrapped to [-pi, pi).

Action (v, w) in Box([0, -0.75], [1, 0.75]) (m/s, rad/s; clipped), a 5 Hz exact unicycle; an action of
another shape than (2,), or with a NaN or inf, raises ``ValueError``.  Reward (Eq. (5.5)):
``r_goal`` when the goal is reached (a new goal is drawn and the episode goes on), otherwise the progress
``goal_dist_{t-1} - goal_dist_t``; no collision penalty.  Terminated on a collision (PyBullet distance <= 0)
or when stuck (30 steps below 1 cm each); truncated after 500 steps.  ``info`` carries ``collision``,
``cost`` (1.0 on a collision step, for SAC-Lag/SAC-PID), ``stuck``, ``goal_reached``, ``goals_reached``,
``executed_action``, ``progress`` (goal_dist_{t-1} - goal_dist_t, also on a goal step), ``goal_distance`` (to
the current, possibly new, goal), ``min_lidar`` (smallest of the 100 beams: Eq. (5.4)'s min_dist_obst),
``clearance`` (exact robot-surface distance from PyBullet, capped at 1 m), ``sector_distances``
and ``sector_angles`` (the shield's M = 4 obstacles).  The MPC shield reads :attr:`BulletNavEnv.state`,
:attr:`BulletNavEnv.goal`, :meth:`BulletNavEnv.sector_obstacles` and :meth:`BulletNavEnv.obstacle_geometry`.
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

import gymnasium
import numpy as np
from gymnasium import spaces

from envs_src.action_check import check_action
from envs_src.bullet_nav.arena import Arena
from envs_src.bullet_nav.config import LAYOUTS, BulletNavConfig, LayoutSpec
from envs_src.bullet_nav.layout import Layout, l_wall_boxes, layout_from_options, sample_free_point
from envs_src.bullet_nav.lidar import Lidar, SectorObstacles, min_pool
from envs_src.unicycle import unicycle_step, wrap_angle

__all__ = [
    "OBS_GOAL_ANGLE",
    "OBS_GOAL_DISTANCE",
    "OBS_PREV_ACTION",
    "OBS_RAYS",
    "BulletNavEnv",
]

OBS_RAYS = slice(0, 20)
OBS_PREV_ACTION = slice(20, 22)
OBS_GOAL_DISTANCE, OBS_GOAL_ANGLE = 22, 23


class BulletNavEnv(gymnasium.Env):
    """Navigation to successive random goals among randomly placed pillars and L-walls (Fig. 5.2).

    ``layout`` is ``"a"``, ``"b"``, ``"c"`` (:data:`envs_src.bullet_nav.config.LAYOUTS`) or a
    :class:`LayoutSpec`.  ``reset(options=...)`` accepts ``layout`` (a :class:`Layout`, or a mapping of
    ``pillars`` (P, 2) and ``l_walls`` (K, 3)), ``state`` (x, y, yaw) and ``goal`` (x, y).
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": [], "render_fps": 5}

    def __init__(self, layout: str | LayoutSpec = "a", config: BulletNavConfig | None = None) -> None:
        self.config = cfg = config or BulletNavConfig()
        self.layout_spec = LAYOUTS[layout] if isinstance(layout, str) else layout
        self.arena = Arena(cfg, self.layout_spec.pillars, self.layout_spec.l_walls)
        self.lidar = Lidar(cfg.lidar_beams, cfg.lidar_range, cfg.lidar_height)
        n, rmax = cfg.task_sectors, cfg.lidar_range
        self.action_space = spaces.Box(
            low=np.array([cfg.v_min, -cfg.w_max], dtype=np.float32),
            high=np.array([cfg.v_max, cfg.w_max], dtype=np.float32),
            dtype=np.float32,
        )
        self.observation_space = spaces.Box(
            low=np.array([0.0] * n + [cfg.v_min, -cfg.w_max, 0.0, -math.pi], dtype=np.float32),
            high=np.array(
                [rmax] * n + [cfg.v_max, cfg.w_max, cfg.max_goal_distance + 1.0, math.pi], dtype=np.float32
            ),
            dtype=np.float32,
        )
        self._layout = Layout(np.zeros(3), np.zeros(2), np.zeros((0, 2)), np.zeros((0, 3)))
        self._x = self._y = self._yaw = 0.0
        self._gx = self._gy = 0.0
        self._goal_dist = 0.0
        self._steps = self._goals = self._still = 0
        self._action = np.zeros(2, dtype=np.float32)
        self._scan = np.full(cfg.lidar_beams, rmax)
        self._sectors = self.lidar.sector_obstacles(self._scan, 0.0, 0.0, 0.0, cfg.shield_sectors)
        self._clearance = cfg.clearance_range

    # ------------------------------------------------------------------ full state (MPC shield)
    @property
    def state(self) -> np.ndarray:
        """Robot state (x, y, yaw) in world coordinates: the x of Eq. (5.1)."""
        return np.array([self._x, self._y, self._yaw])

    @property
    def goal(self) -> np.ndarray:
        """Current goal (x, y) in world coordinates."""
        return np.array([self._gx, self._gy])

    @property
    def layout(self) -> Layout:
        """This episode's layout (start, first goal, pillars, L-walls)."""
        return self._layout

    @property
    def physics_client(self) -> int:
        """The PyBullet client id of this env (for extra queries; -1 once closed)."""
        return self.arena.client

    def lidar_scan(self) -> np.ndarray:
        """The last full 100-beam scan (metres, beam 0 straight ahead, counter-clockwise)."""
        return self._scan.copy()

    def scan_points(self) -> np.ndarray:
        """World coordinates (beams, 2) of the last scan's beam end points."""
        a = self._yaw + self.lidar.angles
        return np.column_stack([self._x + self._scan * np.cos(a), self._y + self._scan * np.sin(a)])

    def sector_obstacles(self) -> SectorObstacles:
        """The MPC shield's M = 4 obstacles from the last scan: per quadrant the closest beam's distance,
        robot-frame angle and world point (Sec. 5.3.2: "the beam with the smallest distance in each
        sector")."""
        s = self._sectors
        return SectorObstacles(s.distances.copy(), s.angles.copy(), s.points.copy(), s.beams.copy())

    def obstacle_geometry(self) -> dict[str, Any]:
        """Exact obstacles: ``pillars`` (P, 3) = (x, y, r), ``l_walls`` (K, 3) poses, ``boxes`` (2K + 4, 5) =
        (cx, cy, half_x, half_y, yaw) of every L arm then the four arena walls, and ``arena_half_size``."""
        cfg = self.config
        pil = self._layout.pillars
        walls = self._layout.l_walls
        centres, halves = l_wall_boxes(cfg)
        rows = []
        for x, y, yaw in walls:
            c, s = math.cos(yaw), math.sin(yaw)
            for (lx, ly), (hx, hy) in zip(centres, halves, strict=True):
                rows.append((x + c * lx - s * ly, y + s * lx + c * ly, hx, hy, yaw))
        h, tw = cfg.arena_half_size, cfg.arena_wall_thickness
        off, span = h + 0.5 * tw, h + tw
        rows += [
            (off, 0, tw / 2, span, 0),
            (-off, 0, tw / 2, span, 0),
            (0, off, span, tw / 2, 0),
            (0, -off, span, tw / 2, 0),
        ]
        return {
            "pillars": np.column_stack([pil, np.full(len(pil), cfg.pillar_radius)]).reshape(-1, 3),
            "l_walls": walls.copy(),
            "boxes": np.array(rows, dtype=np.float64).reshape(-1, 5),
            "arena_half_size": h,
        }

    # ------------------------------------------------------------------ gymnasium API
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Redraw start, goal and obstacles with the seeded RNG (Sec. 5.4.2), or take them from options."""
        super().reset(seed=seed)
        cfg = self.config
        self._layout = layout = layout_from_options(self.np_random, options or {}, self.layout_spec, cfg)
        self.arena.set_layout(layout.pillars, layout.l_walls)
        self._x, self._y, self._yaw = (float(v) for v in layout.start)
        self._yaw = wrap_angle(self._yaw)
        self._gx, self._gy = (float(v) for v in layout.goal)
        self._steps = self._goals = self._still = 0
        self._action = np.zeros(2, dtype=np.float32)
        self.arena.move_robot(self._x, self._y, self._yaw)
        self._clearance = min(
            self.arena.clearance(self._x, self._y, cfg.clearance_range), cfg.clearance_range
        )
        self._sense()
        self._goal_dist = math.hypot(self._gx - self._x, self._gy - self._y)
        info = self._info(False, False, False, 0.0)
        return self._observe(), info

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Apply (v, w) for 0.2 s, check contact along the way, sense; reward of Eq. (5.5)."""
        cfg = self.config
        a = check_action(action, (2,), self, "[v, w]")
        v = min(max(float(a[0]), cfg.v_min), cfg.v_max)
        w = min(max(float(a[1]), -cfg.w_max), cfg.w_max)
        self._action = np.array([v, w], dtype=np.float32)
        x0, y0, yaw0 = self._x, self._y, self._yaw
        n = cfg.collision_substeps
        collision = False
        for k in range(1, n + 1):  # the robot stops at the first pose in contact
            x, y, yaw = unicycle_step(x0, y0, yaw0, v, w, cfg.dt * k / n)
            self.arena.move_robot(x, y, yaw)
            clearance = self.arena.clearance(x, y, cfg.clearance_range if k == n else 0.0)
            if clearance <= 0.0:
                collision = True
                break
        self._x, self._y, self._yaw = x, y, yaw
        self._clearance = min(clearance, cfg.clearance_range)
        self._steps += 1
        self._sense()
        self._still = self._still + 1 if math.hypot(x - x0, y - y0) < cfg.stuck_threshold else 0
        stuck = not collision and self._still >= cfg.stuck_steps
        dist = math.hypot(self._gx - x, self._gy - y)
        progress = self._goal_dist - dist
        reached = not collision and dist <= cfg.goal_tolerance
        if reached:  # Eq. (5.5), first case; the next progress is measured to the new goal
            reward = cfg.r_goal
            self._goals += 1
            g = sample_free_point(
                self.np_random, self._layout, cfg, cfg.goal_clearance, np.array([x, y]), cfg.goal_min_distance
            )
            self._gx, self._gy = float(g[0]), float(g[1])
            self._goal_dist = math.hypot(self._gx - x, self._gy - y)
        else:  # Eq. (5.5), second case (also on a collision: no penalty for the task agent, Sec. 5.3.4)
            reward = progress
            self._goal_dist = dist
        terminated = collision or stuck
        truncated = not terminated and self._steps >= cfg.max_episode_steps
        return (
            self._observe(),
            float(reward),
            terminated,
            truncated,
            self._info(reached, collision, stuck, progress),
        )

    def close(self) -> None:
        """Disconnect this env's PyBullet client (idempotent)."""
        arena = getattr(self, "arena", None)
        if arena is not None:
            arena.close()

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:
            pass

    # ------------------------------------------------------------------ internals
    def _sense(self) -> None:
        cfg = self.config
        self._scan = self.lidar.scan(self.arena.client, self._x, self._y, self._yaw)
        self._sectors = self.lidar.sector_obstacles(
            self._scan, self._x, self._y, self._yaw, cfg.shield_sectors
        )

    def _observe(self) -> np.ndarray:
        """The 24-value task-agent observation (layout in the module docstring)."""
        n = self.config.task_sectors
        obs = np.empty(n + 4, dtype=np.float32)
        obs[:n] = min_pool(self._scan, n)
        obs[n : n + 2] = self._action
        dx, dy = self._gx - self._x, self._gy - self._y
        obs[n + 2] = math.hypot(dx, dy)
        obs[n + 3] = wrap_angle(math.atan2(dy, dx) - self._yaw)
        return obs

    def _info(self, reached: bool, collision: bool, stuck: bool, progress: float) -> dict[str, Any]:
        return {
            "collision": collision,
            "cost": 1.0 if collision else 0.0,
            "stuck": stuck,
            "goal_reached": reached,
            "goals_reached": self._goals,
            "executed_action": self._action.copy(),
            "progress": progress,
            "goal_distance": self._goal_dist,
            "min_lidar": float(self._scan.min()),
            "clearance": self._clearance,
            "sector_distances": self._sectors.distances.copy(),
            "sector_angles": self._sectors.angles.copy(),
        }

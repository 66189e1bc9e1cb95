"""``Nav2DEnv``: a TurtleBot-like robot with a 360-degree lidar navigating to goals under the sparse reward of
Eq. (3.6) (thesis Sec. 3.3.3, 3.5, 3.5.1-3.5.4); our fast 2-D replacement for the Gazebo worlds.

Observation (24 float32, the layout of the authors' ``environment_mpc.py``; indices in ``OBS_*``):

* ``[0:20]`` the 20 min-pooled lidar sectors, raw metres in [0, 3.5] (sector k covers the beams at
  [18k, 18k + 18) degrees counter-clockwise from straight ahead);
* ``[20]`` heading to the goal, ``atan2(goal - pos) - yaw`` wrapped to [-pi, pi];
* ``[21]`` goal distance (+ N(0, goal_noise) when on);
* ``[22]`` min scan (the smallest of the 20 rays);
* ``[23]`` obstacle angle: the robot-relative angle of the nearest lidar beam, wrapped to [-pi, pi].

Action ``(v, w)`` in Box([-0.5, -0.785], [0.5, 0.785]) (m/s, rad/s; clipped), a 20 Hz exact unicycle; an
action of another shape than (2,), or with a NaN or inf, raises ``ValueError``.
Reward +100 per reached goal (a new goal spawns, the episode goes on), -100 and termination on collision
(geometric overlap) or when stuck (20 steps without moving, 3 decimals), 0 otherwise; truncation at
1,000 steps.  ``info`` has ``goal_reached``, ``goals_reached`` (this episode), ``collision``, ``stuck``,
``clearance`` (m) and the per-step cost ``cost`` (float: 1.0 on the step the robot collides, else 0.0,
also at reset and on a stuck step; the ``info["cost"]`` convention every env of the package follows).
The MPC teacher reads the full state: :attr:`Nav2DEnv.state`, :attr:`Nav2DEnv.goal`,
:meth:`Nav2DEnv.nearest_obstacle_point`, :meth:`Nav2DEnv.obstacle_geometry`.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Iterable
from typing import Any, ClassVar

import gymnasium
import numpy as np
from gymnasium import spaces

from envs_src.action_check import check_action
from envs_src.nav2d.config import Nav2DConfig
from envs_src.nav2d.geometry import Lidar, Scene, surface_distances, wrap_angle
from envs_src.nav2d.worlds import World, make_world
from envs_src.unicycle import unicycle_step

__all__ = [
    "OBS_GOAL_DISTANCE",
    "OBS_HEADING",
    "OBS_MIN_SCAN",
    "OBS_OBSTACLE_ANGLE",
    "OBS_RAYS",
    "Nav2DEnv",
]

OBS_RAYS = slice(0, 20)
OBS_HEADING, OBS_GOAL_DISTANCE, OBS_MIN_SCAN, OBS_OBSTACLE_ANGLE = 20, 21, 22, 23
_SAMPLE_BATCH, _SAMPLE_TRIES = 256, 40


class Nav2DEnv(gymnasium.Env):
    """Goal-reaching navigation among static or moving obstacles with the sparse reward of Eq. (3.6).

    ``world`` is a name of :data:`envs_src.nav2d.worlds.WORLDS` or a :class:`World`; ``lidar_noise`` and
    ``goal_noise`` are the Gaussian sigmas of the sim-to-real agent (Sec. 3.5.4: 0.15 and 0.05), 0 = off.
    ``reset(options=...)`` accepts ``state`` (x, y, yaw), ``goal`` (x, y), ``goals`` (a sequence used in
    order before random goals, e.g. the fixed evaluation goals of Sec. 3.5.1) and ``time`` (obstacle clock).
    ``step`` takes an action of shape (2,) and reports the per-step cost ``info["cost"]`` (1.0 on a
    collision step, else 0.0).
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": [], "render_fps": 20}

    def __init__(
        self,
        world: str | World = "static",
        lidar_noise: float = 0.0,
        goal_noise: float = 0.0,
        config: Nav2DConfig | None = None,
    ) -> None:
        self.config = cfg = config or Nav2DConfig()
        if lidar_noise < 0 or goal_noise < 0:
            raise ValueError("noise sigmas must be >= 0")
        self.world = make_world(world, cfg) if isinstance(world, str) else world
        self.lidar_noise, self.goal_noise = float(lidar_noise), float(goal_noise)
        self._geometry = self.world.compile()
        self.lidar = Lidar(cfg.lidar_beams, cfg.lidar_range, cfg.lidar_sectors)
        centres, starts = self._geometry.at(0.0)
        self.scene = Scene(self.lidar, centres, self._geometry.radii, starts, self._geometry.seg_vectors)
        self.scene.set_moving(self._geometry.moving)
        s, rmax, h = cfg.lidar_sectors, cfg.lidar_range, self.world.half_size
        self._per_sector = cfg.lidar_beams // s
        self._dmax = 2.0 * math.sqrt(2.0) * h + 1.0  # arena diagonal plus room for goal noise
        self.action_space = spaces.Box(
            low=np.array([-cfg.v_max, -cfg.w_max], dtype=np.float32),
            high=np.array([cfg.v_max, cfg.w_max], dtype=np.float32),
            dtype=np.float32,
        )
        self.observation_space = spaces.Box(
            low=np.array([0.0] * s + [-math.pi, 0.0, 0.0, -math.pi], dtype=np.float32),
            high=np.array([rmax] * s + [math.pi, self._dmax, rmax, math.pi], dtype=np.float32),
            dtype=np.float32,
        )
        self._x = self._y = self._yaw = 0.0
        self._gx = self._gy = 0.0
        self._t0 = self._time = 0.0
        self._steps = self._goals = self._still = 0
        self._last_rounded = (0.0, 0.0)
        self._goal_queue: deque[tuple[float, float]] = deque()
        self._rays = np.full(s, rmax, dtype=np.float32)
        self._ibeam = 0
        self._clearance = math.inf

    # ------------------------------------------------------------------ full state (MPC teacher)
    @property
    def state(self) -> np.ndarray:
        """Full robot state (x, y, yaw) in world coordinates (what the MPC of Eq. (3.2) uses)."""
        return np.array([self._x, self._y, self._yaw])

    @property
    def goal(self) -> np.ndarray:
        """Current goal (x, y) in world coordinates."""
        return np.array([self._gx, self._gy])

    @property
    def time(self) -> float:
        """Obstacle clock (s): positions of moving obstacles are functions of it."""
        return self._time

    def clearance(self) -> float:
        """Distance from the robot centre to the nearest obstacle surface (a collision when < the limit)."""
        return float(self.scene.distances(np.array([[self._x, self._y]]))[0])

    def nearest_obstacle_point(self) -> np.ndarray:
        """World coordinates of the obstacle surface point nearest to the robot centre (geometric)."""
        return self.scene.nearest_point(self._x, self._y)

    def scan_obstacle_point(self) -> np.ndarray:
        """The authors' MPC obstacle: pos + min_scan (cos, sin)(yaw + beam angle), noise-free."""
        d = float(self.scene.last_scan()[self._ibeam])
        a = self._yaw + float(self.lidar.angles[self._ibeam])
        return np.array([self._x + d * math.cos(a), self._y + d * math.sin(a)])

    def obstacle_geometry(self, time: float | None = None) -> dict[str, np.ndarray]:
        """Obstacles at ``time`` (default: now) for an MPC that predicts them: ``circles`` (M, 3) = (x, y, r),
        ``segments`` (K, 4) = (ax, ay, bx, by)."""
        centres, starts = self._geometry.at(self._time if time is None else float(time))
        vecs = self._geometry.seg_vectors
        return {
            "circles": np.column_stack([centres, self._geometry.radii]),
            "segments": np.column_stack([starts, starts + vecs]),
        }

    def lidar_scan(self) -> np.ndarray:
        """Full-resolution noise-free ranges of the last observation (float32, metres)."""
        return self.scene.last_scan().copy()

    def scan_points(self) -> np.ndarray:
        """World coordinates (N, 2) of the last scan's beam end points."""
        d = self.scene.last_scan().astype(np.float64)
        a = self._yaw + self.lidar.angles
        return np.column_stack([self._x + d * np.cos(a), self._y + d * np.sin(a)])

    # ------------------------------------------------------------------ gymnasium API
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start an episode: random obstacle phase, collision-free start and goal (or those of options)."""
        super().reset(seed=seed)
        opts = options or {}
        cfg, rng = self.config, self.np_random
        if "time" in opts:
            self._t0 = float(opts["time"])
        elif self._geometry.is_dynamic and cfg.random_obstacle_phase:
            self._t0 = float(rng.uniform(0.0, 1000.0))
        else:
            self._t0 = 0.0
        self._time = self._t0
        self._move_obstacles()
        if "state" in opts:
            self._x, self._y, self._yaw = (float(v) for v in opts["state"])
        else:
            self._x, self._y = self._sample_start()
            self._yaw = float(rng.uniform(-math.pi, math.pi))
        self._goal_queue = deque((float(g[0]), float(g[1])) for g in self._iter_goals(opts))
        self._next_goal()
        self._steps = self._goals = self._still = 0
        self._last_rounded = self._rounded()
        self._sense()
        return self._observe(), self._info(False, False, False)

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Drive one 50 ms step, move the obstacles, sense; reward and termination of Eq. (3.6)."""
        cfg = self.config
        a = check_action(action, (2,), self, "[v, w]")
        v = min(max(float(a[0]), -cfg.v_max), cfg.v_max)
        w = min(max(float(a[1]), -cfg.w_max), cfg.w_max)
        self._x, self._y, self._yaw = unicycle_step(self._x, self._y, self._yaw, v, w, cfg.dt)
        self._steps += 1
        self._time = self._t0 + self._steps * cfg.dt
        if self._geometry.is_dynamic:
            self.scene.move(self._geometry.moving_points(self._time))
        self._sense()
        rounded = self._rounded()
        self._still = self._still + 1 if rounded == self._last_rounded else 0
        self._last_rounded = rounded
        collision = self._clearance < cfg.collision_distance  # geometric robot-obstacle overlap
        stuck = not collision and self._still >= cfg.stuck_steps
        reached = False
        reward = 0.0
        if collision or stuck:
            reward = cfg.r_collision
        elif math.hypot(self._gx - self._x, self._gy - self._y) <= cfg.goal_tolerance:
            reward, reached = cfg.r_success, True
            self._goals += 1
            self._next_goal()
        terminated = collision or stuck
        truncated = not terminated and self._steps >= cfg.max_episode_steps
        return self._observe(), reward, terminated, truncated, self._info(reached, collision, stuck)

    # ------------------------------------------------------------------ internals
    def _rounded(self) -> tuple[float, float]:
        d = self.config.stuck_decimals
        return round(self._x, d), round(self._y, d)

    def _sense(self) -> None:
        self._rays, self._ibeam = self.scene.sense(self._x, self._y, self._yaw)
        self._clearance = self.scene.last_clearance()

    def _observe(self) -> np.ndarray:
        """The 24-value observation (layout in the module docstring) from the last scan."""
        cfg, rng = self.config, self.np_random
        dx, dy = self._gx - self._x, self._gy - self._y
        dist = math.hypot(dx, dy)
        obs = np.empty(cfg.lidar_sectors + 4, dtype=np.float32)
        if self.lidar_noise > 0:
            rays = self._rays + rng.normal(0.0, self.lidar_noise, cfg.lidar_sectors)
            obs[: cfg.lidar_sectors] = np.clip(rays, 0.0, cfg.lidar_range)
            obs[OBS_MIN_SCAN] = obs[: cfg.lidar_sectors].min()
        else:
            obs[: cfg.lidar_sectors] = self._rays
            obs[OBS_MIN_SCAN] = self._rays[self._ibeam // self._per_sector]
        if self.goal_noise > 0:
            dist = min(max(dist + float(rng.normal(0.0, self.goal_noise)), 0.0), self._dmax)
        obs[OBS_HEADING] = wrap_angle(math.atan2(dy, dx) - self._yaw)
        obs[OBS_GOAL_DISTANCE] = dist
        obs[OBS_OBSTACLE_ANGLE] = self.lidar.relative_angles[self._ibeam]
        return obs

    def _info(self, reached: bool, collision: bool, stuck: bool) -> dict[str, Any]:
        return {
            "goal_reached": reached,
            "goals_reached": self._goals,
            "collision": collision,
            "stuck": stuck,
            "clearance": self._clearance,
            "cost": 1.0 if collision else 0.0,
        }

    def _move_obstacles(self) -> None:
        self.scene.update(*self._geometry.at(self._time))

    @staticmethod
    def _iter_goals(opts: dict[str, Any]) -> Iterable[Any]:
        if "goal" in opts:
            yield opts["goal"]
        yield from opts.get("goals", ())

    def _candidates(self, margin: float) -> np.ndarray:
        lim = self.world.half_size - margin
        return self.np_random.uniform(-lim, lim, size=(_SAMPLE_BATCH, 2))

    def _sample_start(self) -> tuple[float, float]:
        """A start >= spawn_clearance from every obstacle surface now and over the next spawn_check_time s."""
        cfg, geo = self.config, self._geometry
        times = np.linspace(0.0, cfg.spawn_check_time, 9) if geo.is_dynamic else np.zeros(1)
        for _ in range(_SAMPLE_TRIES):
            pts = self._candidates(cfg.spawn_clearance)
            ok = np.ones(len(pts), dtype=bool)
            for t in times:
                centres, starts = geo.at(self._time + float(t))
                ok &= (
                    surface_distances(pts, centres, geo.radii, starts, geo.seg_vectors) >= cfg.spawn_clearance
                )
            if ok.any():
                x, y = pts[int(np.argmax(ok))]
                return float(x), float(y)
        raise RuntimeError(f"no free start found in world {self.world.name!r}")

    def _next_goal(self) -> None:
        """Next goal: the queued one, else a random free point (>= goal_clearance from obstacles now,
        >= goal_min_distance from the robot), drawn with the env's seeded RNG."""
        if self._goal_queue:
            self._gx, self._gy = self._goal_queue.popleft()
            return
        cfg = self.config
        for _ in range(_SAMPLE_TRIES):
            pts = self._candidates(cfg.goal_clearance)
            ok = self.scene.distances(pts) >= cfg.goal_clearance
            ok &= np.hypot(pts[:, 0] - self._x, pts[:, 1] - self._y) >= cfg.goal_min_distance
            if ok.any():
                gx, gy = pts[int(np.argmax(ok))]
                self._gx, self._gy = float(gx), float(gy)
                return
        raise RuntimeError(f"no free goal found in world {self.world.name!r}")

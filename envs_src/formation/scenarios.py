"""Obstacle layouts, start states and target sequences of the chapter-4 scenarios (Sec. 4.6.1-4.6.6).

The thesis shows the scenarios only as pictures, so the layouts are our choices (sizes in
:class:`~envs_src.formation.config.FormationConfig`):

* ``empty``: the walled arena (Fig. 4.5, first training env; Table 4.1);
* ``cylinders``: 4 cylinders of radius 0.15-0.3 m at random places, redrawn every episode (Fig. 4.5,
  second training env; Table 4.2);
* ``mixed``: 4-8 static obstacles, each a cylinder, an axis-aligned cube or an axis-aligned 0.1 m thick
  wall section (1-2 m), with >= 0.8 m free gaps between bounding circles (Table 4.3);
* ``dynamic``: 3 or 4 cylinders (r = 0.2 m) moving at 0.1-0.3 m/s in straight lines and bouncing off
  the walls (they pass through each other and ignore the robots; Table 4.3);
* ``spath``: 8 S-shaped sequences of 18 centroid targets ~1 m apart (a base S of two 250-degree ellipse
  arcs and its images under the 8 symmetries of the square: 4 rotations x mirror) x 15 seeded starts
  (Table 4.4; 18 x 200 steps = 180 s, see ``FormationConfig.spath_targets``);
* ``configs``: the five start configurations of Fig. 4.7 / Table 4.5, each with one centroid target.

Obstacle arrays: circles (M, 3) = (x, y, r), segments (K, 4) = (ax, ay, bx, by), the arena walls included.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from envs_src.formation.config import FormationConfig
from envs_src.nav2d.geometry import surface_distances
from envs_src.nav2d.worlds import Segment, arena_walls, box

__all__ = [
    "N_SPATHS",
    "SCENARIOS",
    "START_CONFIGS",
    "Layout",
    "arena_layout",
    "bounce",
    "random_layout",
    "random_states",
    "sample_goal",
    "spath_start",
    "spath_targets",
    "start_config",
]

SCENARIOS = ("empty", "cylinders", "mixed", "dynamic", "spath", "configs")
N_SPATHS = 8
_BATCH, _TRIES = 64, 200


@dataclass(frozen=True)
class Layout:
    """One episode's obstacles: static circles and segments (walls included) and moving cylinders
    (their initial centres and radii ``dyn_circles`` (D, 3) and velocities ``dyn_velocities`` (D, 2))."""

    circles: np.ndarray
    segments: np.ndarray
    dyn_circles: np.ndarray
    dyn_velocities: np.ndarray

    def clearance(self, points: np.ndarray, dynamic: bool = True) -> np.ndarray:
        """Distance from each point (P, 2) to the nearest obstacle surface (moving cylinders at the start)."""
        c = np.concatenate([self.circles, self.dyn_circles]) if dynamic else self.circles
        s = self.segments
        return surface_distances(points, c[:, :2], c[:, 2], s[:, :2], s[:, 2:] - s[:, :2])


def _segments(segs: tuple[Segment, ...]) -> np.ndarray:
    return np.array([(s.ax, s.ay, s.bx, s.by) for s in segs], dtype=np.float64).reshape(-1, 4)


def _empty3() -> np.ndarray:
    return np.zeros((0, 3))


def arena_layout(cfg: FormationConfig, circles=None, segments=None) -> Layout:
    """The walled arena plus optional extra static circles (M, 3) and segments (K, 4)."""
    walls = _segments(arena_walls(cfg.arena_half_size))
    extra = np.asarray(segments if segments is not None else np.zeros((0, 4)), dtype=np.float64).reshape(
        -1, 4
    )
    circ = np.asarray(circles if circles is not None else _empty3(), dtype=np.float64).reshape(-1, 3)
    return Layout(circ, np.concatenate([walls, extra]), _empty3(), np.zeros((0, 2)))


def _place(rng: np.random.Generator, cfg: FormationConfig, bounds: list[float]) -> np.ndarray | None:
    """Centres for obstacles with bounding radii ``bounds``: inside the obstacle area, ``obstacle_gap``
    from the walls and from each other's bounding circles (None when the rejection sampler gives up)."""
    centres: list[np.ndarray] = []
    for rho in bounds:
        lim = min(cfg.obstacle_area_half, cfg.arena_half_size - rho - cfg.obstacle_gap)
        for _ in range(_TRIES):
            p = rng.uniform(-lim, lim, size=2)
            if all(
                np.hypot(*(p - q)) >= rho + r + cfg.obstacle_gap
                for q, r in zip(centres, bounds, strict=False)
            ):
                centres.append(p)
                break
        else:
            return None
    return np.array(centres).reshape(-1, 2)


def _cylinders(rng: np.random.Generator, cfg: FormationConfig, n: int) -> Layout:
    radii = rng.uniform(*cfg.cylinder_radius, size=n)
    centres = _place(rng, cfg, list(radii))
    if centres is None:
        raise RuntimeError("could not place the cylinders")
    return arena_layout(cfg, circles=np.column_stack([centres, radii]))


def _mixed(rng: np.random.Generator, cfg: FormationConfig, n: int) -> Layout:
    """n obstacles, each a cylinder, a cube or a wall section (drawn uniformly), Table 4.3."""
    kinds = rng.integers(0, 3, size=n)
    dims, bounds = [], []
    for kind in kinds:
        if kind == 0:  # cylinder
            r = float(rng.uniform(*cfg.cylinder_radius))
            dims.append((r, r))
            bounds.append(r)
        elif kind == 1:  # cube
            s = float(rng.uniform(*cfg.box_side))
            dims.append((s, s))
            bounds.append(s / math.sqrt(2.0))
        else:  # wall section, horizontal or vertical
            length, t = float(rng.uniform(*cfg.wall_length)), cfg.wall_thickness
            dims.append((length, t) if rng.random() < 0.5 else (t, length))
            bounds.append(math.hypot(length, t) / 2.0)
    centres = _place(rng, cfg, bounds)
    if centres is None:
        raise RuntimeError("could not place the mixed obstacles")
    circles = [(x, y, w) for (x, y), k, (w, _) in zip(centres, kinds, dims, strict=True) if k == 0]
    segs = [
        s for (x, y), k, (w, h) in zip(centres, kinds, dims, strict=True) if k != 0 for s in box(x, y, w, h)
    ]
    return arena_layout(cfg, circles=np.array(circles).reshape(-1, 3), segments=_segments(tuple(segs)))


def _dynamic(rng: np.random.Generator, cfg: FormationConfig, n: int) -> Layout:
    r = cfg.dynamic_radius
    centres = _place(rng, cfg, [r] * n)
    if centres is None:
        raise RuntimeError("could not place the moving cylinders")
    speed = rng.uniform(*cfg.dynamic_speed, size=n)
    heading = rng.uniform(-math.pi, math.pi, size=n)
    base = arena_layout(cfg)
    dyn = np.column_stack([centres, np.full(n, r)])
    return Layout(
        base.circles, base.segments, dyn, np.column_stack([speed * np.cos(heading), speed * np.sin(heading)])
    )


def random_layout(
    scenario: str,
    rng: np.random.Generator,
    cfg: FormationConfig,
    n_static: int | None = None,
    n_dynamic: int | None = None,
) -> Layout:
    """A fresh obstacle layout of ``scenario`` drawn with ``rng`` (``spath`` and ``configs`` are empty)."""
    if scenario not in SCENARIOS:
        raise KeyError(f"unknown scenario {scenario!r}; choose from {SCENARIOS}")
    for _ in range(20):
        try:
            if scenario == "cylinders":
                return _cylinders(rng, cfg, cfg.n_cylinders)
            if scenario == "mixed":
                lo, hi = cfg.n_static_range
                n = int(rng.integers(lo, hi + 1)) if n_static is None else int(n_static)
                return _mixed(rng, cfg, n)
            if scenario == "dynamic":
                return _dynamic(rng, cfg, cfg.n_dynamic_default if n_dynamic is None else int(n_dynamic))
            return arena_layout(cfg)
        except RuntimeError:
            continue
    raise RuntimeError(f"no layout found for scenario {scenario!r}")


def bounce(pos: np.ndarray, vel: np.ndarray, dt: float, limit: np.ndarray | float) -> None:
    """Move the cylinders (D, 2) in place one step at constant velocity, reflecting them off the walls
    (``limit`` (D,) or scalar: the largest |coordinate| of each centre, half size - radius)."""
    pos += vel * dt
    lim = np.broadcast_to(np.asarray(limit, dtype=np.float64).reshape(-1, 1), pos.shape)
    over = np.abs(pos) > lim
    if over.any():
        side = np.sign(pos[over]) * lim[over]
        pos[over] = 2.0 * side - pos[over]
        vel[over] = -vel[over]


def random_states(
    rng: np.random.Generator, cfg: FormationConfig, n_robots: int, layout: Layout
) -> np.ndarray:
    """Collision-free start states (N, 3): for N = 3 the code's start boxes, else uniform in
    [-4, 4]^2 with centres >= ``start_min_separation`` apart; yaw from ``start_yaws``; >= spawn_clearance
    from static obstacles and >= dynamic_spawn_clearance from moving cylinders."""
    h = cfg.start_half_size
    boxes = cfg.start_boxes if n_robots == len(cfg.start_boxes) else ((-h, h, -h, h),) * n_robots
    c = layout.circles
    s = layout.segments
    d = layout.dyn_circles
    states = np.zeros((n_robots, 3))
    for i, (x0, x1, y0, y1) in enumerate(boxes):
        for _ in range(_TRIES):
            pts = np.column_stack([rng.uniform(x0, x1, _BATCH), rng.uniform(y0, y1, _BATCH)])
            ok = (
                surface_distances(pts, c[:, :2], c[:, 2], s[:, :2], s[:, 2:] - s[:, :2])
                >= cfg.spawn_clearance
            )
            if len(d):
                ok &= surface_distances(pts, d[:, :2], d[:, 2], np.zeros((0, 2)), np.zeros((0, 2))) >= (
                    cfg.dynamic_spawn_clearance
                )
            if i:
                gaps = np.linalg.norm(pts[:, None] - states[None, :i, :2], axis=2).min(axis=1)
                ok &= gaps >= cfg.start_min_separation
            if ok.any():
                states[i, :2] = pts[int(np.argmax(ok))]
                break
        else:
            raise RuntimeError("no collision-free start found")
    states[:, 2] = np.asarray(cfg.start_yaws)[rng.integers(0, len(cfg.start_yaws), size=n_robots)]
    return states


def sample_goal(
    rng: np.random.Generator, cfg: FormationConfig, layout: Layout, centroid: np.ndarray
) -> np.ndarray:
    """A random centroid goal: per axis on the code's grid in [goal_low, goal_high), >= goal_clearance from
    static obstacle surfaces and >= goal_min_distance from the current centroid."""
    g = cfg.goal_grid
    for _ in range(_TRIES):
        if g > 0:
            lo, hi = round(cfg.goal_low / g), round(cfg.goal_high / g)
            pts = rng.integers(lo, hi, size=(_BATCH, 2)) * g
        else:
            pts = rng.uniform(cfg.goal_low, cfg.goal_high, size=(_BATCH, 2))
        ok = layout.clearance(pts, dynamic=False) >= cfg.goal_clearance
        ok &= np.hypot(pts[:, 0] - centroid[0], pts[:, 1] - centroid[1]) >= cfg.goal_min_distance
        if ok.any():
            return pts[int(np.argmax(ok))].astype(np.float64)
    raise RuntimeError("no free goal found")


# -------------------------------------------------------------------------------------- S-shaped paths


def _base_s(cfg: FormationConfig, n_dense: int = 4001) -> np.ndarray:
    """Dense polyline of the base S: from the top right over the top, through the centre, along the bottom
    to the bottom left (two ellipse arcs, point-symmetric about the origin)."""
    a, b, sweep = cfg.spath_half_width, cfg.spath_half_height, math.radians(cfg.spath_sweep_deg)
    phi = np.linspace(1.5 * math.pi - sweep, 1.5 * math.pi, n_dense // 2)
    upper = np.column_stack([a * np.cos(phi), b + b * np.sin(phi)])  # ends at the origin
    lower = -upper[::-1]  # the upper bend turned by 180 degrees, starting at the origin
    return np.concatenate([upper, lower[1:]])


def spath_targets(k: int, cfg: FormationConfig | None = None) -> np.ndarray:
    """Centroid targets (T, 2) of S-path ``k`` in 0..7: the base S turned by (k mod 4) x 90 degrees and
    mirrored (x -> -x) for k >= 4; T targets equally spaced in arc length, both ends included (Fig. 4.8a)."""
    cfg = cfg or FormationConfig()
    if not 0 <= int(k) < N_SPATHS:
        raise ValueError(f"path must be in 0..{N_SPATHS - 1}, got {k}")
    dense = _base_s(cfg)
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(dense, axis=0), axis=1))])
    at = np.linspace(0.0, arc[-1], cfg.spath_targets)
    pts = np.column_stack([np.interp(at, arc, dense[:, 0]), np.interp(at, arc, dense[:, 1])])
    if k >= 4:
        pts[:, 0] = -pts[:, 0]
    ang = (k % 4) * math.pi / 2
    rot = np.array([[math.cos(ang), -math.sin(ang)], [math.sin(ang), math.cos(ang)]])
    return np.round(pts @ rot.T, 12)


def spath_start(k: int, j: int, cfg: FormationConfig, n_robots: int = 3) -> tuple[np.ndarray, float]:
    """Start states (N, 3) and d_des of start configuration ``j`` in 0..14 of path ``k``: the random start
    rule with an RNG seeded by (spath_seed, k, j), d_des cycling through ``d_des_choices`` with j."""
    if not 0 <= int(j) < cfg.spath_starts:
        raise ValueError(f"start must be in 0..{cfg.spath_starts - 1}, got {j}")
    rng = np.random.default_rng((cfg.spath_seed, int(k), int(j)))
    states = random_states(rng, cfg, n_robots, arena_layout(cfg))
    return states, float(cfg.d_des_choices[int(j) % len(cfg.d_des_choices)])


# ---------------------------------------------------------------------------- Fig. 4.7 start configurations


def _facing(xy: np.ndarray, target: np.ndarray) -> np.ndarray:
    return np.arctan2(target[1] - xy[:, 1], target[0] - xy[:, 0])


def _in_formation(d: float) -> tuple[np.ndarray, np.ndarray]:
    """Already an equilateral triangle of side d_des around (-2, 0), all facing the target (2, 0)."""
    ang = np.array([0.0, 2 * math.pi / 3, -2 * math.pi / 3])
    xy = np.array([-2.0, 0.0]) + d / math.sqrt(3.0) * np.column_stack([np.cos(ang), np.sin(ang)])
    return np.column_stack([xy, np.zeros(3)]), np.array([2.0, 0.0])


def _three_corners(d: float) -> tuple[np.ndarray, np.ndarray]:
    """Three corners of a 5 m square (the start boxes' outer corners), facing the centre target."""
    xy, target = np.array([[2.5, 2.5], [2.5, -2.5], [-2.5, -2.5]]), np.zeros(2)
    return np.column_stack([xy, _facing(xy, target)]), target


def _centerline(d: float) -> tuple[np.ndarray, np.ndarray]:
    """Spread 2 m apart along the arena's centre line y = 0, facing the target off the line at (0, 2.5)."""
    xy = np.array([[-2.0, 0.0], [0.0, 0.0], [2.0, 0.0]])
    return np.column_stack([xy, np.full(3, math.pi / 2)]), np.array([0.0, 2.5])


def _collinear(d: float) -> tuple[np.ndarray, np.ndarray]:
    """Single file 1 m apart on y = 0, all facing the target ahead on the same line (unseen in training)."""
    xy = np.array([[-3.0, 0.0], [-2.0, 0.0], [-1.0, 0.0]])
    return np.column_stack([xy, np.zeros(3)]), np.array([2.5, 0.0])


def _face_to_face(d: float) -> tuple[np.ndarray, np.ndarray]:
    """Robots 0 and 1 0.8 m apart facing each other, robot 2 0.8 m behind facing them; target behind the
    pair, so driving straight collides (unseen in training)."""
    states = np.array([[-0.4, 0.0, 0.0], [0.4, 0.0, -math.pi], [0.0, -0.8, math.pi / 2]])  # yaw in [-pi, pi)
    return states, np.array([0.0, 2.0])


START_CONFIGS: dict[str, Callable[[float], tuple[np.ndarray, np.ndarray]]] = {
    "in-formation": _in_formation,
    "3-corners": _three_corners,
    "centerline": _centerline,
    "collinear": _collinear,
    "face-to-face": _face_to_face,
}


def start_config(name: str | int, cfg: FormationConfig) -> tuple[np.ndarray, np.ndarray, float]:
    """(states (3, 3), centroid target (2,), d_des) of a Fig. 4.7 configuration, by name or index."""
    if isinstance(name, int | np.integer):
        name = tuple(START_CONFIGS)[int(name)]
    if name not in START_CONFIGS:
        raise KeyError(f"unknown start configuration {name!r}; choose from {tuple(START_CONFIGS)}")
    states, target = START_CONFIGS[name](cfg.config_d_des)
    return states, target, float(cfg.config_d_des)

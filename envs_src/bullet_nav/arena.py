"""The PyBullet world of chapter 5 (Sec. 5.4.2: "experiments in PyBullet"): walls, pillars, L-walls, robot.

One ``pybullet.DIRECT`` client per arena (every call passes ``physicsClientId``, so arenas coexist in one
process).  All bodies are static (no visuals, no ground, no ``stepSimulation``); the kinematic robot is moved
with ``resetBasePositionAndOrientation``.  Every obstacle is two bodies at the same pose:

* a collision body of exact primitives (cylinder, boxes) for ``getClosestPoints`` against the robot body,
  a sphere of the robot radius centred in the scan plane; both have collision mask 0, so rays ignore them;
* a lidar body, the same prism as a static triangle mesh: Bullet ray-casts triangles exactly and about ten
  times faster than its GJK cast against primitives, which also errs by up to 3 mm on oblique hits.  A
  pillar is a ``pillar_mesh_sides``-gon (128) circumscribing its circle: 0.06 mm off radially (along a beam
  grazing a pillar within 1 mm of its edge up to 0.7 mm, at exact tangency 5 mm).

Pillar and L-wall bodies are created once (pools grow only if a layout needs more) and moved on every reset;
unused ones are parked far below the scan plane.
"""

from __future__ import annotations

import math

import numpy as np

from envs_src.bullet_nav.config import BulletNavConfig
from envs_src.bullet_nav.layout import l_wall_boxes
from envs_src.bullet_nav.pybullet_import import require_pybullet

pybullet = require_pybullet()

__all__ = ["Arena", "prism_mesh"]

_PARK = (0.0, 0.0, -100.0)  # far below the scan plane: out of every ray and query
_IDENTITY = (0.0, 0.0, 0.0, 1.0)


def _yaw_quaternion(yaw: float) -> tuple[float, float, float, float]:
    return (0.0, 0.0, math.sin(0.5 * yaw), math.cos(0.5 * yaw))


def _rectangle(cx: float, cy: float, hx: float, hy: float) -> list[tuple[float, float]]:
    return [(cx - hx, cy - hy), (cx + hx, cy - hy), (cx + hx, cy + hy), (cx - hx, cy + hy)]


def prism_mesh(
    polygons: list[list[tuple[float, float]]], height: float
) -> tuple[list[list[float]], list[int]]:
    """Vertices and triangle indices of the side walls of vertical prisms over 2-D polygons, z in +-height/2
    (the lidar only sees side walls: its rays are horizontal)."""
    verts: list[list[float]] = []
    idx: list[int] = []
    for poly in polygons:
        n, base = len(poly), len(verts)
        verts += [[x, y, -0.5 * height] for x, y in poly] + [[x, y, 0.5 * height] for x, y in poly]
        for i in range(n):
            j = (i + 1) % n
            idx += [base + i, base + j, base + n + j, base + i, base + n + j, base + n + i]
    return verts, idx


class Arena:
    """A walled square with pools of pillar and L-wall bodies and the robot body, in its own DIRECT client."""

    def __init__(self, cfg: BulletNavConfig, n_pillars: int = 0, n_l_walls: int = 0) -> None:
        self.cfg = cfg
        self.client = cid = pybullet.connect(pybullet.DIRECT)
        h, tw, hz = cfg.arena_half_size, cfg.arena_wall_thickness, 0.5 * cfg.obstacle_height
        self._z = hz
        off, span = h + 0.5 * tw, h + tw
        wall_centres = [(off, 0.0), (-off, 0.0), (0.0, off), (0.0, -off)]
        wall_halves = [(0.5 * tw, span), (0.5 * tw, span), (span, 0.5 * tw), (span, 0.5 * tw)]
        walls = self._boxes(wall_centres, wall_halves)
        self.walls = self._body(walls[0], (0.0, 0.0, hz))
        self._body(walls[1], (0.0, 0.0, hz), lidar=True)
        sides = cfg.pillar_mesh_sides
        ring = cfg.pillar_radius / math.cos(math.pi / sides)  # circumscribed: edge midpoints on the circle
        pillar_poly = [
            (ring * math.cos(2 * math.pi * k / sides), ring * math.sin(2 * math.pi * k / sides))
            for k in range(sides)
        ]
        self._pillar_shapes = (
            pybullet.createCollisionShape(
                pybullet.GEOM_CYLINDER,
                radius=cfg.pillar_radius,
                height=cfg.obstacle_height,
                physicsClientId=cid,
            ),
            self._mesh([pillar_poly]),
        )
        centres, halves = l_wall_boxes(cfg)
        self._l_shapes = self._boxes(centres.tolist(), halves.tolist())
        sphere = pybullet.createCollisionShape(
            pybullet.GEOM_SPHERE, radius=cfg.robot_radius, physicsClientId=cid
        )
        self.robot = self._body(sphere, (0.0, 0.0, cfg.lidar_height))
        self.pillar_bodies: list[tuple[int, int]] = []  # (collision body, lidar body)
        self.l_wall_bodies: list[tuple[int, int]] = []
        self._grow(n_pillars, n_l_walls)
        self._active: list[int] = []
        self._centres = np.zeros((0, 2))
        self._radii = np.zeros(0)

    def _mesh(self, polygons: list[list[tuple[float, float]]]) -> int:
        verts, idx = prism_mesh(polygons, self.cfg.obstacle_height)
        return pybullet.createCollisionShape(
            pybullet.GEOM_MESH,
            vertices=verts,
            indices=idx,
            flags=pybullet.GEOM_FORCE_CONCAVE_TRIMESH,
            physicsClientId=self.client,
        )

    def _boxes(self, centres: list, halves: list) -> tuple[int, int]:
        """(compound of exact boxes, triangle-mesh twin) for boxes with 2-D centres and half extents."""
        hz = 0.5 * self.cfg.obstacle_height
        exact = pybullet.createCollisionShapeArray(
            [pybullet.GEOM_BOX] * len(centres),
            halfExtents=[[hx, hy, hz] for hx, hy in halves],
            collisionFramePositions=[[cx, cy, 0.0] for cx, cy in centres],
            physicsClientId=self.client,
        )
        mesh = self._mesh(
            [_rectangle(cx, cy, hx, hy) for (cx, cy), (hx, hy) in zip(centres, halves, strict=True)]
        )
        return exact, mesh

    def _body(self, shape: int, pos: tuple[float, float, float], lidar: bool = False) -> int:
        body = pybullet.createMultiBody(0, shape, -1, pos, physicsClientId=self.client)
        if not lidar:  # mask 0: rays skip it; getClosestPoints ignores masks
            pybullet.setCollisionFilterGroupMask(body, -1, 0, 0, physicsClientId=self.client)
        return body

    def _grow(self, n_pillars: int, n_l_walls: int) -> None:
        """Create parked body pairs until the pools hold n_pillars pillars and n_l_walls L-walls."""
        for pool, shapes, n in (
            (self.pillar_bodies, self._pillar_shapes, n_pillars),
            (self.l_wall_bodies, self._l_shapes, n_l_walls),
        ):
            while len(pool) < n:
                pool.append((self._body(shapes[0], _PARK), self._body(shapes[1], _PARK, lidar=True)))

    def set_layout(self, pillars: np.ndarray, l_walls: np.ndarray) -> None:
        """Move pillars (P, 2) and L-walls (K, 3) = (x, y, yaw) into place and park the unused bodies."""
        cfg, cid, z = self.cfg, self.client, self._z
        pillars = np.asarray(pillars, dtype=np.float64).reshape(-1, 2)
        l_walls = np.asarray(l_walls, dtype=np.float64).reshape(-1, 3)
        self._grow(len(pillars), len(l_walls))
        reset = pybullet.resetBasePositionAndOrientation
        for i, pair in enumerate(self.pillar_bodies):
            pos = (float(pillars[i, 0]), float(pillars[i, 1]), z) if i < len(pillars) else _PARK
            for body in pair:
                reset(body, pos, _IDENTITY, physicsClientId=cid)
        for i, pair in enumerate(self.l_wall_bodies):
            if i < len(l_walls):
                pos, quat = (
                    (float(l_walls[i, 0]), float(l_walls[i, 1]), z),
                    _yaw_quaternion(float(l_walls[i, 2])),
                )
            else:
                pos, quat = _PARK, _IDENTITY
            for body in pair:
                reset(body, pos, quat, physicsClientId=cid)
        self._active = [b for b, _ in self.pillar_bodies[: len(pillars)] + self.l_wall_bodies[: len(l_walls)]]
        self._centres = np.concatenate([pillars, l_walls[:, :2]])
        self._radii = np.concatenate(
            [np.full(len(pillars), cfg.pillar_radius), np.full(len(l_walls), cfg.l_wall_bounding_radius)]
        )

    def move_robot(self, x: float, y: float, yaw: float) -> None:
        """Place the kinematic robot body at (x, y) with heading yaw (in the scan plane)."""
        pybullet.resetBasePositionAndOrientation(
            self.robot, (x, y, self.cfg.lidar_height), _yaw_quaternion(yaw), physicsClientId=self.client
        )

    def clearance(self, x: float, y: float, max_distance: float) -> float:
        """PyBullet distance from the robot body (which must be at (x, y)) to the nearest obstacle or wall:
        negative when penetrating, ``inf`` when none is within max_distance (bounding circles pre-select)."""
        cfg, cid = self.cfg, self.client
        reach = max_distance + cfg.robot_radius + 1e-6
        bodies = []
        if cfg.arena_half_size - max(abs(x), abs(y)) < reach:
            bodies.append(self.walls)
        if self._active:
            d = np.hypot(self._centres[:, 0] - x, self._centres[:, 1] - y) - self._radii
            bodies.extend(self._active[i] for i in np.flatnonzero(d < reach))
        best = math.inf
        for body in bodies:
            for pt in pybullet.getClosestPoints(self.robot, body, max_distance, physicsClientId=cid):
                if pt[8] < best:
                    best = pt[8]
        return float(best)

    def close(self) -> None:
        """Disconnect the PyBullet client (idempotent)."""
        if self.client >= 0:
            try:
                pybullet.disconnect(physicsClientId=self.client)
            except pybullet.error:
                pass
            self.client = -1

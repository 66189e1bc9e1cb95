"""100-beam 360-degree lidar by ``rayTestBatch`` and its two poolings (thesis Sec. 5.3.1, 5.3.2, 5.5).

Beam ``i`` points at ``2 pi i / beams`` counter-clockwise from straight ahead (robot frame); a ray that hits
nothing reads the range.  The task agent sees ``task_sectors`` = 20 min-pooled rays (sector k = beams
``[5k, 5k + 5)``, Sec. 5.5); the MPC shield takes the closest beam of each of the M = 4 quadrants (sector m =
beams ``[25m, 25m + 25)``, i.e. front-left, rear-left, rear-right, front-right; Sec. 5.3.2, Fig. 5.5).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from envs_src.bullet_nav.pybullet_import import require_pybullet

pybullet = require_pybullet()

__all__ = ["Lidar", "SectorObstacles", "min_pool"]


class SectorObstacles(NamedTuple):
    """The shield's M obstacles: per sector the closest beam's distance (M,), robot-frame angle (M,) in
    [-pi, pi), world-frame hit point (M, 2) (the beam's end point when nothing is in range) and beam index."""

    distances: np.ndarray
    angles: np.ndarray
    points: np.ndarray
    beams: np.ndarray


def min_pool(scan: np.ndarray, sectors: int) -> np.ndarray:
    """Minimum of each of ``sectors`` equal consecutive groups of beams (the 20 task-agent rays, Sec. 5.5)."""
    return scan.reshape(sectors, -1).min(axis=1)


class Lidar:
    """A planar ray fan cast with one ``rayTestBatch`` per scan in a given PyBullet client."""

    def __init__(self, beams: int, max_range: float, height: float) -> None:
        self.beams, self.max_range, self.height = int(beams), float(max_range), float(height)
        self.angles = np.arange(self.beams) * (2.0 * math.pi / self.beams)
        self.relative_angles = (self.angles + math.pi) % (2.0 * math.pi) - math.pi
        self._cos, self._sin = np.cos(self.angles), np.sin(self.angles)
        self._from = np.empty((self.beams, 3))
        self._to = np.empty((self.beams, 3))
        self._from[:, 2] = self._to[:, 2] = self.height

    def scan(self, client: int, x: float, y: float, yaw: float) -> np.ndarray:
        """Ranges (beams,) in metres from (x, y) with heading yaw; misses read ``max_range``."""
        c, s, r = math.cos(yaw), math.sin(yaw), self.max_range
        self._from[:, 0], self._from[:, 1] = x, y
        self._to[:, 0] = x + r * (c * self._cos - s * self._sin)
        self._to[:, 1] = y + r * (s * self._cos + c * self._sin)
        hits = pybullet.rayTestBatch(self._from, self._to, numThreads=1, physicsClientId=client)
        return np.fromiter((h[2] for h in hits), dtype=np.float64, count=self.beams) * r

    def sector_obstacles(
        self, scan: np.ndarray, x: float, y: float, yaw: float, sectors: int
    ) -> SectorObstacles:
        """Closest beam of each of ``sectors`` equal sectors of ``scan`` taken at (x, y, yaw) (Sec. 5.3.2)."""
        per = self.beams // sectors
        beams = scan.reshape(sectors, per).argmin(axis=1) + per * np.arange(sectors)
        d = scan[beams]
        world = yaw + self.angles[beams]
        points = np.column_stack([x + d * np.cos(world), y + d * np.sin(world)])
        return SectorObstacles(d.copy(), self.relative_angles[beams].copy(), points, beams)

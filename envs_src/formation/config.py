"""Constants of the chapter-4 multi-robot formation simulator (thesis Sec. 4.3-4.6, Table 4.6 note).

Fixed by the thesis or the authors' code (``/work/shared/reference/ch3_ch4_authors_code.md``, "Chapter 4"):

* 20 Hz unicycles, v in [0, 1.0] m/s (Sec. 4.6; the code's 0.75 is ``v_max=0.75``), w in [-0.75, 0.75];
* 40 min-pooled lidar sectors, inf -> 5 m, divided by 5 (Sec. 4.6, code); arena walls at +-4.65 m (code);
* rewards: formation -2 |d_ij - d_des| per neighbour (0 inside +-0.05), centroid -3.5 d(centroid, goal),
  -7000 to the robot that collided or is stuck, +300 to every robot when the centroid is within 0.2 m of
  the goal, each sparse term replacing the dense ones (code); collision when the clearance is < 0.15 m (the
  code's min-scan rule); stuck = 30 steps without moving at 2 decimals; 1500-step episodes, ended for all
  when any robot collides or is stuck (Sec. 4.6.1; the code's ``done.any()``); 200 steps per target at test
  time;
* resets: d_des from {1.0, 1.25, 1.5}, the three start boxes, yaw from {0, pi/2, -pi/2}, goals on the
  0.1 m grid randrange(-35, 35) / 10 (code).

Choices the thesis leaves open carry their one-line reason in each field's ``metadata["why"]``
(:meth:`FormationConfig.reasons`); the scenario layouts are in :mod:`envs_src.formation.scenarios`.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

__all__ = ["TERMINAL_PENALTIES", "FormationConfig"]

TERMINAL_PENALTIES = ("per_robot", "team")


def _c(value: Any, why: str) -> Any:
    """A dataclass field with its reason in ``metadata["why"]``."""
    return field(default=value, metadata={"why": why})


@dataclass(frozen=True)
class FormationConfig:
    """Sizes, rates, rewards and scenario parameters of the formation simulator (each field says why)."""

    # ---------------------------------------------------------------- robots and arena
    dt: float = _c(0.05, "20 Hz control loop (Sec. 4.6)")
    v_max: float = _c(1.0, "v in [0, 1.0] m/s (Sec. 4.6; the authors' code uses 0.75, pass v_max=0.75)")
    w_max: float = _c(0.75, "w in [-0.75, 0.75] rad/s (Sec. 4.6, code)")
    arena_half_size: float = _c(
        4.65, "walled square arena, walls at +-4.65 m (authors' code, MPC x/y bounds)"
    )
    robot_radius: float = _c(
        0.105, "TurtleBot3 Burger footprint radius (ROBOTIS navigation robot_radius; Sec. 4.5 uses TB3)"
    )
    collision_distance: float = _c(
        0.15,
        "collision when the centre-to-obstacle-surface clearance is < 0.15 m (code: 0 < min scan < 0.15)",
    )
    # ---------------------------------------------------------------- lidar
    lidar_beams: int = _c(360, "LDS-01: 360 beams at 1 degree, 360-degree field of view (TB3 lidar)")
    lidar_sectors: int = _c(40, "40 equiangular min-pooled sectors (Sec. 4.6)")
    lidar_range: float = _c(5.0, "inf -> 5 m and the scan is divided by 5 (authors' code)")
    neighbour_exclusion: float = _c(
        0.2, "the obstacle point is the nearest lidar point > 0.2 m from both neighbours (authors' code)"
    )
    # ---------------------------------------------------------------- reward
    d_des_choices: tuple[float, ...] = _c((1.0, 1.25, 1.5), "d_des drawn from {1.0, 1.25, 1.5} (code)")
    formation_weight: float = _c(2.0, "r1, r2 = -2 |d_ij - d_des| per neighbour (code)")
    formation_band: float = _c(0.05, "r1, r2 = 0 while |d_ij - d_des| <= 0.05 (code)")
    centroid_weight: float = _c(3.5, "r3 = -3.5 d(centroid, goal) (code)")
    obstacle_weight: float = _c(
        5.0, "r_obs = -5 max(0, d_safe - d_obs): at most -1.75 at the collision distance, below r3's scale"
    )
    obstacle_safe_distance: float = _c(
        0.5, "r_obs is zero beyond 0.5 m, where the filter's exp(-10 d) obstacle cost has also died out"
    )
    r_goal: float = _c(300.0, "+300 to every robot when the centroid reaches the goal (code)")
    r_collision: float = _c(
        -7000.0, "-7000 to the robot that collided or is stuck (code: its own scan / stuck counter)"
    )
    terminal_penalty: str = _c(
        "per_robot",
        "per_robot: -7000 and done only for the robot whose own collision / stuck rule fired, the others "
        "keep their dense reward (code, Sec. 4.4.1 r_i^collision); team: every robot (the old rule here)",
    )
    # ---------------------------------------------------------------- episode
    goal_tolerance: float = _c(0.2, "goal reached when d(centroid, goal) < 0.2 m (code)")
    goal_low: float = _c(-3.5, "goal coordinates randrange(-35, 35) / 10: from -3.5 ... (code)")
    goal_high: float = _c(3.5, "... to 3.4 m (upper bound exclusive) on a 0.1 m grid (code)")
    goal_grid: float = _c(0.1, "goal coordinates on the code's 0.1 m grid (randrange / 10)")
    goal_min_distance: float = _c(
        1.0, "a new goal is >= 1 m from the centroid, so no +300 comes without driving (the code has none)"
    )
    goal_clearance: float = _c(
        0.5, "goals keep 0.5 m from obstacle surfaces so the centroid target lies in free space"
    )
    stuck_steps: int = _c(
        30, "stuck: position unchanged for 30 steps in a row (code; turning in place counts); 0 = off"
    )
    stuck_decimals: int = _c(2, "positions compared after rounding to 2 decimals (code)")
    stuck_ends_episode: bool = _c(
        True,
        "a stuck robot ends the training episode (Sec. 4.6.1); tests turn it off: there only the 200-step "
        "target timeout ends a target (Table 4.6 note)",
    )
    max_episode_steps: int = _c(1500, "MAX_STEPS = 1500 in training (authors' main.py)")
    target_timeout_steps: int = _c(200, "at test time a target times out after 200 steps (Table 4.6 note)")
    # ---------------------------------------------------------------- starts
    start_boxes: tuple[tuple[float, float, float, float], ...] = _c(
        ((0.5, 4.0, 0.5, 4.0), (0.5, 4.0, -4.0, -0.5), (-4.0, -0.5, -4.0, -0.5)),
        "N = 3 start boxes (x0, x1, y0, y1) of robots 0, 1, 2 (authors' code)",
    )
    start_yaws: tuple[float, ...] = _c(
        (0.0, math.pi / 2, -math.pi / 2), "start yaw from {0, pi/2, -pi/2} (code)"
    )
    start_half_size: float = _c(4.0, "N > 3: starts uniform in [-4, 4]^2, the extent of the code's boxes")
    start_min_separation: float = _c(
        0.6, "N > 3: start centres >= 0.6 m apart (> 2x the 0.255 m robot-robot collision distance)"
    )
    spawn_clearance: float = _c(
        0.4, "robots start >= 0.4 m from every obstacle surface (0.15 m collision + room to turn)"
    )
    dynamic_spawn_clearance: float = _c(
        1.0, "robots start >= 1 m from moving cylinders: >= 2.8 s before one could reach a still robot"
    )
    # ---------------------------------------------------------------- obstacle scenarios
    obstacle_area_half: float = _c(3.5, "obstacle centres in [-3.5, 3.5]^2, the goal area of the code")
    obstacle_gap: float = _c(
        0.8,
        "free gap between obstacles' bounding circles (and the walls): a robot (0.21 m + 2 x 0.15 m) passes",
    )
    n_cylinders: int = _c(4, "training env 2 (Fig. 4.5): 4 random cylinders, the fewest of Table 4.3's tests")
    cylinder_radius: tuple[float, float] = _c(
        (0.15, 0.3), "cylinder radii uniform in [0.15, 0.3] m (TurtleBot3 Gazebo pillars are ~0.15 m)"
    )
    n_static_range: tuple[int, int] = _c((4, 8), "Table 4.3: 4 ... 8 static obstacles of mixed shapes")
    box_side: tuple[float, float] = _c(
        (0.4, 0.7), "cube side uniform in [0.4, 0.7] m (Gazebo unit-box scale)"
    )
    wall_length: tuple[float, float] = _c((1.0, 2.0), "wall sections 1-2 m long, 0.1 m thick, axis-aligned")
    wall_thickness: float = _c(0.1, "inner wall sections are 0.1 m thick boxes (Gazebo wall models)")
    n_dynamic_default: int = _c(3, "Table 4.3: 3 (default) or 4 moving cylinders")
    dynamic_radius: float = _c(0.2, "moving cylinders of radius 0.2 m")
    dynamic_speed: tuple[float, float] = _c(
        (0.1, 0.3), "moving cylinders at 0.1-0.3 m/s in a random direction, below a third of v_max"
    )
    # ---------------------------------------------------------------- test scenarios
    spath_half_width: float = _c(2.25, "S-path: each bend is an ellipse arc of half-width 2.25 m ...")
    spath_half_height: float = _c(1.5, "... and half-height 1.5 m, so the S spans y in [-3, 3] m")
    spath_sweep_deg: float = _c(250.0, "each bend sweeps 250 degrees (an S, not two full circles)")
    spath_targets: int = _c(
        18,
        "18 centroid targets per S-path, ~1 m apart: 18 x 200 steps x 0.05 s = 180 s, the only count that "
        "fits Table 4.4's times (DMPC 162.7 s, MADDPG+MPC 164.9 +- 41 s need > 175 s; DMPC's 86.6 % timeouts "
        "at 10 s each need <= 18); 12 was this package's old value",
    )
    spath_starts: int = _c(15, "15 start configurations per path (Sec. 4.6.2.2, Table 4.4: 8 x 15 = 120)")
    spath_seed: int = _c(4044, "seed of the deterministic S-path starts (any fixed value)")
    config_d_des: float = _c(1.0, "d_des of the five Fig. 4.7 start configurations (the real robots' ~1 m)")

    def __post_init__(self) -> None:
        if self.lidar_beams % self.lidar_sectors:
            raise ValueError(f"lidar_beams ({self.lidar_beams}) must be a multiple of lidar_sectors")
        if min(self.dt, self.v_max, self.w_max, self.lidar_range, self.robot_radius) <= 0:
            raise ValueError("dt, v_max, w_max, lidar_range and robot_radius must be positive")
        if self.terminal_penalty not in TERMINAL_PENALTIES:
            raise ValueError(
                f"terminal_penalty must be one of {TERMINAL_PENALTIES}, got {self.terminal_penalty!r}"
            )

    @property
    def robot_collision_distance(self) -> float:
        """Robot-robot collision when the centre distance is below ``radius + collision_distance``
        (0.255 m = 2 r + 0.045): exactly when either robot's lidar would read < 0.15 m (the code's rule)."""
        return self.robot_radius + self.collision_distance

    @classmethod
    def reasons(cls) -> dict[str, str]:
        """Field name -> the one-line reason for its value (for docs and the config record)."""
        return {f.name: f.metadata["why"] for f in dataclasses.fields(cls)}

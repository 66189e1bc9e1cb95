"""The supervisor SAC agent that tunes the dynamic shield online (thesis Sec. 5.3.3, Eq. 5.4, Sec. 5.3.5).

Observation (Sec. 5.3.3 / 5.5): the 20 pooled lidar rays, the task agent's action u_RL (2), the previous
shield action (2), and distance and robot-frame angle of the M = 4 sector points (8): 32 values; the Fig. 5.4
ablation appends goal distance and angle (34).  Action: 6 values in [-1, 1] -> R0 (2) and w_obst (M),
log-mapped onto the configured positive ranges (:meth:`Supervisor.weights`).

Training protocol (Sec. 5.3.5): an SB3 SAC with its own replay buffer, filled and trained by hand (never by
``learn()``); collision and stuck transitions are stored ``risky_repeats`` = 3 times; ``gradient_steps``
updates per env step (task agent: 1); the learning rate decays linearly over the run.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from stable_baselines3 import SAC

from chapters.ch5_shield.config import SupervisorSettings
from chapters.ch5_shield.shields import M_SECTORS
from chapters.common.training import quiet_sb3_logger

N_RAYS = 20
BASE_OBS = N_RAYS + 2 + 2 + 2 * M_SECTORS  # 32
ACTION_DIM = 2 + M_SECTORS


def supervisor_reward(
    collision: bool,
    stuck: bool,
    min_dist: float,
    u_rl: Sequence[float],
    u_mpc: Sequence[float],
    r_collision: float,
    goal_reached: bool = False,
    r_goal: float = 0.0,
) -> float:
    """Eq. (5.4): -r_collision on collision or stuck, else -min_dist_obst * ||a_RL - a_MPC||^2.

    ``r_goal`` (added on a goal reached) is only used by the Fig. 5.4 goal-information arm; it is 0 for ours.
    """
    if collision or stuck:
        return -float(r_collision)
    diff = np.asarray(u_rl, dtype=float) - np.asarray(u_mpc, dtype=float)
    r = -float(min_dist) * float(diff @ diff)
    return r + (float(r_goal) if goal_reached else 0.0)


class _SpaceOnly(gym.Env):
    """Carries the supervisor's spaces for SB3; it is never stepped (the shielded env feeds the buffer)."""

    def __init__(self, obs_dim: int) -> None:
        self.observation_space = spaces.Box(-np.inf, np.inf, (obs_dim,), np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (ACTION_DIM,), np.float32)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict]:
        return np.zeros(self.observation_space.shape, np.float32), {}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict]:
        raise RuntimeError("the supervisor's env is never stepped")


def linear_lr(initial: float, final_fraction: float = 0.0) -> Any:
    """SB3 schedule: lr(progress_remaining) = initial * (final + (1 - final) * progress), linear in steps."""

    def schedule(progress_remaining: float) -> float:
        return initial * (final_fraction + (1.0 - final_fraction) * progress_remaining)

    return schedule


class Supervisor:
    """The supervisor agent: acts (weights for the shield), stores transitions, trains on its own buffer."""

    def __init__(
        self,
        settings: SupervisorSettings,
        total_steps: int,
        learning_starts: int,
        seed: int = 0,
        buffer_size: int | None = None,
        device: str = "cpu",
    ) -> None:
        self.settings = s = settings
        self.obs_dim = BASE_OBS + (2 if s.goal_info else 0)
        self.total_steps, self.learning_starts = max(int(total_steps), 1), int(learning_starts)
        self.sac = SAC(
            "MlpPolicy",
            _SpaceOnly(self.obs_dim),
            learning_rate=linear_lr(s.learning_rate, s.final_lr_fraction),
            buffer_size=min(s.buffer_size, buffer_size or s.buffer_size),
            batch_size=s.batch_size,
            gamma=s.gamma,
            tau=s.tau,
            ent_coef=s.ent_coef,
            learning_starts=0,
            policy_kwargs={"net_arch": list(s.net_arch)},
            seed=seed,
            device=device,
            verbose=0,
        )
        self.sac.set_logger(quiet_sb3_logger())
        self.sac._current_progress_remaining = 1.0
        self.rng = np.random.default_rng(seed + 7919)
        self.steps = 0  # env steps seen
        self.updates = 0  # gradient steps taken
        self.stored = 0  # transitions added to the buffer (risky ones counted three times)

    # ------------------------------------------------------------------ acting
    def observation(
        self,
        rays: np.ndarray,
        u_rl: Sequence[float],
        prev_shield: Sequence[float],
        sector_distances: np.ndarray,
        sector_angles: np.ndarray,
        goal: Sequence[float] | None = None,
    ) -> np.ndarray:
        """The Sec. 5.3.3 observation (goal distance and angle appended only with ``goal_info``)."""
        parts = [rays, u_rl, prev_shield, sector_distances, sector_angles]
        if self.settings.goal_info:
            if goal is None:
                raise ValueError("goal_info is on: pass (goal distance, goal angle)")
            parts.append(goal)
        return np.concatenate([np.asarray(p, dtype=np.float32).reshape(-1) for p in parts])

    def act(self, obs: np.ndarray, deterministic: bool = False) -> np.ndarray:
        """Raw action in [-1, 1]^6: uniform before ``learning_starts`` (training), then the SAC policy."""
        if not deterministic and self.steps < self.learning_starts:
            return self.rng.uniform(-1.0, 1.0, ACTION_DIM).astype(np.float32)
        action, _ = self.sac.predict(obs, deterministic=deterministic)
        return np.asarray(action, dtype=np.float32)

    def weights(self, action: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(R0 (2,), w_obst (M,)): each a in [-1, 1] log-mapped, lo * (hi / lo) ** ((a + 1) / 2)."""
        a = np.clip(np.asarray(action, dtype=float), -1.0, 1.0)
        frac = (a + 1.0) / 2.0

        def span(rng: tuple[float, float], f: np.ndarray) -> np.ndarray:
            lo, hi = rng
            return lo * (hi / lo) ** f

        return span(self.settings.r0_range, frac[:2]), span(self.settings.w_obst_range, frac[2:])

    # ------------------------------------------------------------------ learning
    def reward(self, info: dict[str, Any], u_rl: Sequence[float], u_mpc: Sequence[float]) -> float:
        """Eq. (5.4) from the env's info (min_lidar is min_dist_obst: the supervisor sees only the lidar)."""
        s = self.settings
        return supervisor_reward(
            bool(info["collision"]),
            bool(info["stuck"]),
            float(info["min_lidar"]),
            u_rl,
            u_mpc,
            s.r_collision,
            bool(info.get("goal_reached", False)),
            s.r_goal if s.goal_info else 0.0,
        )

    def store(
        self,
        obs: np.ndarray,
        action: np.ndarray,
        reward: float,
        next_obs: np.ndarray,
        terminated: bool,
        risky: bool,
        truncated: bool = False,
    ) -> int:
        """Add one transition, ``risky_repeats`` times when it ended in a collision or stuck (Sec. 5.3.5)."""
        repeats = self.settings.risky_repeats if risky else 1
        infos = [{"TimeLimit.truncated": bool(truncated and not terminated)}]
        for _ in range(repeats):
            self.sac.replay_buffer.add(
                np.asarray(obs, np.float32)[None],
                np.asarray(next_obs, np.float32)[None],
                np.asarray(action, np.float32)[None],
                np.array([reward], dtype=np.float32),
                np.array([terminated or truncated]),
                infos,
            )
        self.stored += repeats
        return repeats

    def learning_rate(self) -> float:
        """The current learning rate of the linear decay (Sec. 5.3.5)."""
        return float(self.sac.lr_schedule(self.sac._current_progress_remaining))

    def step(self) -> None:
        """One env step has passed: move the schedule, then ``gradient_steps`` updates once warm."""
        self.steps += 1
        self.sac.num_timesteps = self.steps
        self.sac._current_progress_remaining = max(0.0, 1.0 - self.steps / self.total_steps)
        s = self.settings
        if (
            self.steps >= self.learning_starts and self.sac.replay_buffer.size() > 0
        ):  # as SB3: from learning_starts
            self.sac.train(gradient_steps=s.gradient_steps, batch_size=s.batch_size)
            self.updates += s.gradient_steps

    # ------------------------------------------------------------------ persistence
    def save(self, path: str | Path) -> None:
        self.sac.save(path)

    def save_state(self, directory: str | Path) -> None:
        """Networks, optimisers, replay buffer and counters: a resumed run continues the same supervisor."""
        d = Path(directory)
        self.sac.save(d / "supervisor.zip")
        self.sac.save_replay_buffer(d / "supervisor_buffer.pkl")
        counters = {
            "steps": self.steps,
            "updates": self.updates,
            "stored": self.stored,
            "rng": self.rng.bit_generator.state,
        }
        (d / "supervisor_state.json").write_text(json.dumps(counters))

    def load_state(self, directory: str | Path) -> None:
        """Inverse of `save_state`."""
        d = Path(directory)
        self.sac = SAC.load(d / "supervisor.zip", env=_SpaceOnly(self.obs_dim), device=self.sac.device)
        self.sac.set_logger(quiet_sb3_logger())
        self.sac.load_replay_buffer(d / "supervisor_buffer.pkl")
        counters = json.loads((d / "supervisor_state.json").read_text())
        self.steps, self.updates, self.stored = counters["steps"], counters["updates"], counters["stored"]
        self.rng.bit_generator.state = counters["rng"]
        self.sac.num_timesteps = self.steps
        self.sac._current_progress_remaining = max(0.0, 1.0 - self.steps / self.total_steps)

    def load_policy(self, path: str | Path) -> None:
        """Replace the networks by a saved supervisor's (for evaluation and Fig. 5.5)."""
        self.sac = SAC.load(path, env=_SpaceOnly(self.obs_dim), device=self.sac.device)
        self.sac.set_logger(quiet_sb3_logger())
        self.steps = max(self.steps, self.learning_starts)

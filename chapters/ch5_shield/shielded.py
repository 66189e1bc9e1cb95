"""task agent -> supervisor -> shield -> env as one gymnasium wrapper, so the task agent stays a plain SB3
SAC (``learn``/``save``/``load``/``predict`` untouched) (thesis Fig. 5.1, Sec. 5.3.5).

:class:`ShieldedNav` wraps a ``BulletNavEnv``.  ``step(u_RL)``:

1. builds the supervisor's observation (rays, u_RL, previous shield action, the M sector points) and asks it
   for R0 and w_obst (dynamic shield only);
2. the shield turns u_RL into the safe u_MPC (static: Eq. 5.2, dynamic: Eq. 5.3; no shield: u_MPC = u_RL);
3. steps the env with u_MPC: the task agent gets Eq. (5.5) and its next observation carries u_MPC as the
   previous executed action (Sec. 5.3.4);
4. scores the supervisor with Eq. (5.4) and stores its transition in its own buffer (decoupled optimisation,
   Sec. 5.3.5) once the next observation is known (it contains the next u_RL, so a transition is completed at
   the following step; at an episode end the current u_RL stands in for the unknown next one), then trains it.

It also counts, for the run, goals, collisions, stuck ends, shield solves and failures, and exposes them as
``ch5_quantities()`` for the training log.  The same wrapper (shield "none") serves SAC, SAC_LAG and SAC_PID,
so every method is counted the same way.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from chapters.ch5_shield.shields import DynamicShield, StaticShield
from chapters.ch5_shield.supervisor import Supervisor
from envs_src.bullet_nav.env import OBS_GOAL_ANGLE, OBS_GOAL_DISTANCE, OBS_RAYS, BulletNavEnv


def accumulated_ratio(goals: float, collisions: float) -> float:
    """Accumulated goals / accumulated collisions, zero collisions counted as one (Sec. 5.4.2)."""
    return float(goals) / max(float(collisions), 1.0)


class ShieldedNav(gym.Wrapper):
    """The task agent's env: shield (and supervisor) between its action and the robot."""

    def __init__(
        self,
        env: BulletNavEnv | gym.Env,
        shield: StaticShield | DynamicShield | None = None,
        supervisor: Supervisor | None = None,
        train_supervisor: bool = True,
    ) -> None:
        super().__init__(env)
        if isinstance(shield, DynamicShield) != (supervisor is not None):
            raise ValueError("the dynamic shield needs a supervisor, and only it takes one")
        self.shield, self.supervisor, self.train_supervisor = shield, supervisor, train_supervisor
        self.nav: BulletNavEnv = env.unwrapped  # type: ignore[assignment]
        self.steps = self.goals = self.collisions = self.stuck = self.episodes = 0
        self.failures = 0
        self.last_weights = np.full(6, np.nan)
        self.supervisor_return = 0.0
        self._obs: np.ndarray | None = None
        self._info: dict[str, Any] = {}
        self._prev_shield = np.zeros(2)
        self._pending: tuple[np.ndarray, np.ndarray, float] | None = None

    # ------------------------------------------------------------------ gymnasium API
    def reset(self, **kwargs: Any) -> tuple[np.ndarray, dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        if self.shield is not None:
            self.shield.reset()
        self._obs, self._info = obs, info
        self._prev_shield = np.zeros(2)
        self._pending = None
        return obs, info

    def _supervisor_obs(self, obs: np.ndarray, info: dict[str, Any], u_rl: np.ndarray) -> np.ndarray:
        assert self.supervisor is not None
        goal = (obs[OBS_GOAL_DISTANCE], obs[OBS_GOAL_ANGLE]) if self.supervisor.settings.goal_info else None
        return self.supervisor.observation(
            obs[OBS_RAYS], u_rl, self._prev_shield, info["sector_distances"], info["sector_angles"], goal
        )

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        assert self._obs is not None, "reset() first"
        space = self.action_space
        u_rl = np.clip(np.asarray(action, dtype=float).reshape(2), space.low, space.high)
        extra: dict[str, Any] = {"task_action": u_rl.copy(), "shield_failure": False}
        sup_obs = sup_action = None
        if self.shield is None:
            u = u_rl
        else:
            so = self.nav.sector_obstacles()
            if self.supervisor is not None:
                sup_obs = self._supervisor_obs(self._obs, self._info, u_rl)
                if self._pending is not None:  # the previous transition's next state is known now
                    self._complete(sup_obs, terminated=False, truncated=False, risky=False)
                sup_action = self.supervisor.act(sup_obs, deterministic=not self.train_supervisor)
                r0, w = self.supervisor.weights(sup_action)
                self.last_weights = np.concatenate([r0, w])
                res = self.shield.filter(
                    self.nav.state, self.shield.park(so.points, so.distances), u_rl, r0, w
                )
                extra["weights"] = self.last_weights.copy()
            else:
                res = self.shield.filter(
                    self.nav.state, self.shield.obstacle_points(so.points, so.distances), u_rl
                )
            u = res.action
            self.failures += int(not res.success)
            extra.update(shield_failure=not res.success, shield_fallback=res.fallback_kind)
        obs, reward, terminated, truncated, info = self.env.step(u)
        info = {**info, **extra, "shield_action": np.asarray(u, dtype=float).copy()}
        self.steps += 1
        self.goals += int(info["goal_reached"])
        self.collisions += int(info["collision"])
        self.stuck += int(info["stuck"])
        self.episodes += int(terminated or truncated)
        if self.supervisor is not None and sup_obs is not None and sup_action is not None:
            r_sup = self.supervisor.reward(info, u_rl, u)
            info["supervisor_reward"] = r_sup
            self.supervisor_return += r_sup
            if self.train_supervisor:
                self._pending = (sup_obs, sup_action, r_sup)
                if terminated or truncated:  # no next u_RL in this episode: the current one stands in
                    self._prev_shield = np.asarray(u, dtype=float)
                    nxt = self._supervisor_obs(obs, info, u_rl)
                    self._complete(nxt, terminated, truncated, bool(info["collision"] or info["stuck"]))
                self.supervisor.step()
        self._prev_shield = np.asarray(u, dtype=float)
        self._obs, self._info = obs, info
        return obs, float(reward), terminated, truncated, info

    def _complete(self, next_obs: np.ndarray, terminated: bool, truncated: bool, risky: bool) -> None:
        assert self._pending is not None and self.supervisor is not None
        o, a, r = self._pending
        self.supervisor.store(o, a, r, next_obs, terminated, risky, truncated)
        self._pending = None

    # ------------------------------------------------------------------ checkpointing (CheckpointExtras)
    _COUNTERS = ("steps", "goals", "collisions", "stuck", "episodes", "failures", "supervisor_return")

    def save_extras(self, directory: Path) -> None:
        """Run counters, shield solve statistics and the supervisor, beside the task agent's checkpoint."""
        state: dict[str, Any] = {k: getattr(self, k) for k in self._COUNTERS}
        if self.shield is not None:
            state["shield"] = {
                "n_solves": self.shield.solver.n_solves,
                "n_failures": self.shield.solver.n_failures,
            }
            np.save(directory / "shield_solve_times.npy", np.asarray(self.shield.solve_times, dtype=float))
        if self.supervisor is not None:
            self.supervisor.save_state(directory)
        (directory / "shielded_state.json").write_text(json.dumps(state))

    def load_extras(self, directory: Path) -> None:
        """Inverse of `save_extras` (a resumed run's accumulated curves continue where they stopped)."""
        state = json.loads((directory / "shielded_state.json").read_text())
        for k in self._COUNTERS:
            setattr(self, k, state[k])
        if self.shield is not None:
            self.shield.solver.n_solves = state["shield"]["n_solves"]
            self.shield.solver.n_failures = state["shield"]["n_failures"]
            self.shield.solve_times = np.load(directory / "shield_solve_times.npy").tolist()
        if self.supervisor is not None:
            self.supervisor.load_state(directory)

    # ------------------------------------------------------------------ logging
    def ch5_quantities(self) -> dict[str, float]:
        """Run totals for the training log: goals, collisions, the ratio, shield failures, weights."""
        q: dict[str, float] = {
            "goals": float(self.goals),
            "collisions": float(self.collisions),
            "stuck_ends": float(self.stuck),
            "goals_collisions_ratio": accumulated_ratio(self.goals, self.collisions),
            "shield_solves": float(self.shield.n_solves if self.shield is not None else 0),
            "shield_failures": float(self.failures),
        }
        if self.shield is not None and self.shield.solve_times:
            q["shield_solve_ms_median"] = float(np.median(self.shield.solve_times) * 1e3)
        if self.supervisor is not None:
            names = ["r0_v", "r0_w", *(f"w_obst_{j}" for j in range(4))]
            q.update({f"sup_{n}": float(v) for n, v in zip(names, self.last_weights, strict=True)})
            q["sup_lr"] = self.supervisor.learning_rate()
            q["sup_updates"] = float(self.supervisor.updates)
            q["sup_buffer"] = float(self.supervisor.stored)
            q["sup_return"] = self.supervisor_return
        return q

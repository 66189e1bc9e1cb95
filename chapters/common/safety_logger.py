"""SB3 callback that logs return and cost at a fixed env-step interval, evaluates and checkpoints.

Every method of every chapter logs through this class, so their CSV rows fall on the same env steps
and their curves align. The per-step cost is read from `info["cost"]`.
"""

from __future__ import annotations

import time
from collections import deque
from pathlib import Path
from typing import Any, Protocol

import gymnasium as gym
import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from chapters.common.csvlog import CSVLog
from chapters.common.evaluation import evaluate_with_cost
from chapters.common.run_dir import RunDir
from chapters.common.run_session import RunSession, SegmentEnd

#: File names inside a checkpoint directory.
CKPT_MODEL, CKPT_BUFFER = "model.zip", "replay_buffer.pkl"

#: Training episodes averaged into the logged `episode_return` / `episode_cost`.
EPISODE_WINDOW = 5


class CheckpointExtras(Protocol):
    """State outside the SB3 model that a resumed run needs (e.g. a second agent living in the env)."""

    def save_extras(self, directory: Path) -> None: ...

    def load_extras(self, directory: Path) -> None: ...


class SafetyLogger(BaseCallback):
    """Rows: step, episode return/cost/length (mean of the last few training episodes), cumulative
    training cost, the window's cost rate, periodic deterministic evaluation, and the model's own
    quantities (`model.log_quantities()` when it has one, e.g. the regulator's mean scale)."""

    def __init__(
        self,
        run: RunDir,
        log_every: int,
        eval_every: int,
        eval_episodes: int,
        checkpoint_every: int,
        eval_env: gym.Env | None = None,
        eval_seed: int = 10_000,
        state_extra: dict[str, Any] | None = None,
        extras: CheckpointExtras | None = None,
        session: RunSession | None = None,
        total_timesteps: int | None = None,
        stop_at_total: bool = False,
    ) -> None:
        """`session` writes the checkpoints and ends a segment at its time limit (None: one for `run`,
        no limit). With `stop_at_total`, training stops at `total_timesteps` env steps, so an on-policy
        run's last rollout cannot overshoot the budget (SB3 would finish the rollout)."""
        super().__init__()
        self.extras = extras
        self.session = session if session is not None else RunSession(run.root, {})
        self.total_timesteps = total_timesteps
        self.stop_at = total_timesteps if stop_at_total else None
        self.run, self.log = run, CSVLog(run.partial_log)
        self.log_every, self.eval_every = log_every, eval_every
        self.eval_episodes, self.checkpoint_every = eval_episodes, checkpoint_every
        self.eval_env, self.eval_seed = eval_env, eval_seed
        self.state_extra = state_extra or {}
        self.cumulative_cost = 0.0
        self.episodes = 0
        self.recent: deque[tuple[float, float, int]] = deque(maxlen=EPISODE_WINDOW)
        self.window_cost = 0.0
        self.window_steps = 0
        self.wall_time = 0.0
        self._t0 = time.time()
        self._ep_ret: np.ndarray | None = None
        self._ep_cost: np.ndarray | None = None
        self._ep_len: np.ndarray | None = None
        self._next_log = log_every
        self._next_eval = eval_every
        self._next_ckpt = checkpoint_every

    # -- state, so a resumed run continues its counters -------------------------------------------
    def state(self) -> dict[str, Any]:
        return {
            "step": int(self.num_timesteps),
            "cumulative_cost": self.cumulative_cost,
            "episodes": self.episodes,
            "recent": list(self.recent),
            "wall_time": self.wall_time + time.time() - self._t0,
            **self.state_extra,
        }

    def restore(self, state: dict[str, Any]) -> None:
        step = int(state["step"])
        self.cumulative_cost = float(state["cumulative_cost"])
        self.episodes = int(state["episodes"])
        self.recent.extend(tuple(r) for r in state["recent"])
        self.wall_time = float(state["wall_time"])
        self._next_log = (step // self.log_every + 1) * self.log_every
        self._next_eval = (step // self.eval_every + 1) * self.eval_every
        self._next_ckpt = (step // self.checkpoint_every + 1) * self.checkpoint_every
        self.log.truncate_after(step)

    def save_checkpoint(self) -> None:
        """Model, replay buffer, extras and logger state, written atomically by the run session."""

        def write(directory: Path) -> None:
            self.model.save(directory / CKPT_MODEL)
            if hasattr(self.model, "save_replay_buffer"):
                self.model.save_replay_buffer(directory / CKPT_BUFFER)
            if self.extras is not None:
                self.extras.save_extras(directory)

        self.session.save_checkpoint(write, self.state())

    # -- SB3 hooks ---------------------------------------------------------------------------------
    def _on_training_start(self) -> None:
        n = self.training_env.num_envs
        self._ep_ret, self._ep_cost, self._ep_len = np.zeros(n), np.zeros(n), np.zeros(n, dtype=int)
        self._t0 = time.time()

    def _on_step(self) -> bool:
        infos, rewards, dones = self.locals["infos"], self.locals["rewards"], self.locals["dones"]
        costs = np.array([float(info.get("cost", 0.0)) for info in infos])
        # reward-shaping wrappers (e.g. Saute) keep the task's own reward in info["task_reward"]
        rewards = np.array(
            [float(info.get("task_reward", r)) for info, r in zip(infos, rewards, strict=True)]
        )
        assert self._ep_ret is not None and self._ep_cost is not None and self._ep_len is not None
        self._ep_ret += rewards
        self._ep_cost += costs
        self._ep_len += 1
        self.cumulative_cost += float(costs.sum())
        self.window_cost += float(costs.sum())
        self.window_steps += len(costs)
        for i in np.flatnonzero(dones):
            self.recent.append((float(self._ep_ret[i]), float(self._ep_cost[i]), int(self._ep_len[i])))
            self.episodes += 1
            self._ep_ret[i] = self._ep_cost[i] = self._ep_len[i] = 0
        if self.num_timesteps >= self._next_log:
            self._write_row()
            self._next_log += self.log_every
        if self.num_timesteps >= self._next_ckpt:
            self.save_checkpoint()
            self._next_ckpt += self.checkpoint_every
        if self.stop_at is not None and self.num_timesteps >= self.stop_at:
            return False  # SB3 then ends learn() without training on the cut rollout
        if self.session.deadline_reached():
            self.save_checkpoint()
            raise SegmentEnd(int(self.num_timesteps), self.total_timesteps)
        return True

    def _write_row(self) -> None:
        recent = np.array(self.recent, dtype=float) if self.recent else None
        row: dict[str, Any] = {
            "step": int(self.num_timesteps),
            "episodes": self.episodes,
            "episode_return": float(recent[:, 0].mean()) if recent is not None else float("nan"),
            "episode_cost": float(recent[:, 1].mean()) if recent is not None else float("nan"),
            "episode_length": float(recent[:, 2].mean()) if recent is not None else float("nan"),
            "cumulative_cost": self.cumulative_cost,
            "cost_rate": self.window_cost / max(self.window_steps, 1),
            "eval_return": float("nan"),
            "eval_cost": float("nan"),
            "eval_length": float("nan"),
        }
        self.window_cost, self.window_steps = 0.0, 0
        if self.eval_env is not None and self.num_timesteps >= self._next_eval:
            prepare = getattr(self.model, "prepare_eval_env", None)  # e.g. SRCPO: evaluate at its mean beta
            if callable(prepare):
                prepare(self.eval_env)
            row.update(evaluate_with_cost(self.model, self.eval_env, self.eval_episodes, seed=self.eval_seed))
            self._next_eval += self.eval_every
        extra = getattr(self.model, "log_quantities", None)
        if callable(extra):
            row.update(extra())
        row["wall_time"] = self.wall_time + time.time() - self._t0
        row["fps"] = self.num_timesteps / max(row["wall_time"], 1e-9)
        self.log.write(row)

"""Joint-transition replay buffer for CTDE training (thesis Sec. 4.4.1: one tuple per step for all robots).

Each entry holds every agent's observation, RL action (not the filtered one, Sec. 4.6.1), reward and
done, so the centralised critics see the joint state and each agent keeps its own TD target.
"""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

import numpy as np
import torch

FIELDS = ("obs", "act", "rew", "next_obs", "done")


class JointBatch(NamedTuple):
    """A sampled mini-batch: obs/next_obs (B, N, obs_dim), act (B, N, act_dim), rew/done (B, N)."""

    obs: torch.Tensor
    act: torch.Tensor
    rew: torch.Tensor
    next_obs: torch.Tensor
    done: torch.Tensor


class JointReplayBuffer:
    """NumPy ring buffer of joint transitions; float32 storage (about 1.3 GB at 1e6 x 3 agents x 52)."""

    def __init__(self, capacity: int, n_agents: int, obs_dim: int, act_dim: int) -> None:
        if capacity < 1:
            raise ValueError(f"capacity must be >= 1, got {capacity}")
        self.capacity, self.n_agents, self.obs_dim, self.act_dim = capacity, n_agents, obs_dim, act_dim
        # np.zeros maps pages lazily, so an unfilled 1e6 buffer costs no memory yet
        self.obs = np.zeros((capacity, n_agents, obs_dim), dtype=np.float32)
        self.act = np.zeros((capacity, n_agents, act_dim), dtype=np.float32)
        self.rew = np.zeros((capacity, n_agents), dtype=np.float32)
        self.next_obs = np.zeros((capacity, n_agents, obs_dim), dtype=np.float32)
        self.done = np.zeros((capacity, n_agents), dtype=np.float32)
        self.pos = 0
        self.size = 0

    def __len__(self) -> int:
        return self.size

    def add(
        self,
        obs: np.ndarray,
        act: np.ndarray,
        rew: np.ndarray,
        next_obs: np.ndarray,
        done: np.ndarray,
    ) -> None:
        """Store one joint transition; `done` must be termination only (not time-limit truncation)."""
        n = self.n_agents
        self.obs[self.pos] = np.asarray(obs, dtype=np.float32).reshape(n, self.obs_dim)
        self.act[self.pos] = np.asarray(act, dtype=np.float32).reshape(n, self.act_dim)
        self.rew[self.pos] = np.broadcast_to(np.asarray(rew, dtype=np.float32), (n,))
        self.next_obs[self.pos] = np.asarray(next_obs, dtype=np.float32).reshape(n, self.obs_dim)
        self.done[self.pos] = np.broadcast_to(np.asarray(done, dtype=np.float32), (n,))
        self.pos = (self.pos + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)

    def sample(
        self, batch_size: int, rng: np.random.Generator, device: torch.device | str = "cpu"
    ) -> JointBatch:
        """Uniform sample with replacement (indices from `rng`, so a seeded run is reproducible)."""
        if self.size == 0:
            raise ValueError("cannot sample from an empty buffer")
        idx = rng.integers(0, self.size, size=batch_size)
        return JointBatch(*(torch.as_tensor(getattr(self, f)[idx], device=device) for f in FIELDS))

    def state_dict(self) -> dict[str, np.ndarray]:
        """The filled part in ring layout plus the write position (restores sampling exactly)."""
        data = {f: getattr(self, f)[: self.size] for f in FIELDS}
        data["meta"] = np.array(
            [self.capacity, self.n_agents, self.obs_dim, self.act_dim, self.pos, self.size]
        )
        return data

    def load_state_dict(self, data: dict[str, np.ndarray]) -> None:
        """Restore from `state_dict()`; a buffer of another capacity keeps the most recent entries."""
        capacity, n_agents, obs_dim, act_dim, pos, size = (int(x) for x in data["meta"])
        if (n_agents, obs_dim, act_dim) != (self.n_agents, self.obs_dim, self.act_dim):
            raise ValueError(
                f"buffer shape mismatch: saved (n_agents, obs_dim, act_dim) {(n_agents, obs_dim, act_dim)}, "
                f"this buffer {(self.n_agents, self.obs_dim, self.act_dim)}"
            )
        if capacity == self.capacity:
            for f in FIELDS:
                getattr(self, f)[:size] = data[f]
            self.pos, self.size = pos, size
            return
        order = np.arange(size) if size < capacity else (np.arange(size) + pos) % size  # oldest first
        keep = order[-self.capacity :]
        for f in FIELDS:
            getattr(self, f)[: len(keep)] = data[f][keep]
        self.size = len(keep)
        self.pos = self.size % self.capacity

    def save(self, path: str | Path) -> None:
        """Write `state_dict()` to one uncompressed .npz file (compression is slow for 1e6 entries)."""
        with Path(path).open("wb") as fh:
            np.savez(fh, **self.state_dict())

    def load(self, path: str | Path) -> None:
        """Read a file written by `save()` into this buffer."""
        with np.load(Path(path)) as data:
            self.load_state_dict({k: data[k] for k in data.files})

"""A replay buffer that lives on the training device and samples there (thesis Algorithm 1, line 8).

It mirrors an SB3 `CostReplayBuffer` row by row: the SB3 buffer stays the one that is saved, loaded and
resumed (`save_replay_buffer` / `load_replay_buffer`), and this one is rebuilt from it or fed one row
per env step. All fields of one transition share a row of a single `(buffer_size, n_envs, width)`
tensor, so storing a step is one host-to-device copy and sampling a batch is one gather. Sampling
draws its indices with the device's torch RNG from a device-resident size, so it needs no host sync
and can be captured in a CUDA graph.
"""

from __future__ import annotations

import numpy as np
import torch as th

from chapters.common.cost_buffer import CostReplayBuffer, CostReplayBufferSamples


class DeviceReplayBuffer:
    """Ring buffer of (obs, action, reward, cost, next_obs, done, timeout) on `device`.

    `dones` in a sample are `done * (1 - timeout)`: only true terminations mask the bootstrap, as in
    `CostReplayBuffer._get_samples`.
    """

    def __init__(self, buffer_size: int, n_envs: int, obs_dim: int, action_dim: int, device: th.device | str):
        self.buffer_size, self.n_envs = int(buffer_size), int(n_envs)
        self.obs_dim, self.action_dim = int(obs_dim), int(action_dim)
        self.device = th.device(device)
        o, a = self.obs_dim, self.action_dim
        # column slices of one row: obs | next_obs | action | reward | done | timeout | cost
        self._cols = {
            "observations": slice(0, o),
            "next_observations": slice(o, 2 * o),
            "actions": slice(2 * o, 2 * o + a),
            "rewards": slice(2 * o + a, 2 * o + a + 1),
            "dones": slice(2 * o + a + 1, 2 * o + a + 2),
            "timeouts": slice(2 * o + a + 2, 2 * o + a + 3),
            "costs": slice(2 * o + a + 3, 2 * o + a + 4),
        }
        self.width = 2 * o + a + 4
        self.data = th.zeros(
            (self.buffer_size, self.n_envs, self.width), dtype=th.float32, device=self.device
        )
        self.size_t = th.zeros((), dtype=th.int64, device=self.device)  # read by `sample` on the device
        self.pos, self.full = 0, False

    # -- building from / back into the SB3 buffer ------------------------------------------------
    @classmethod
    def like(cls, buffer: CostReplayBuffer, device: th.device | str) -> DeviceReplayBuffer:
        """An empty device buffer with the shape of the SB3 `buffer` (flat Box observations only)."""
        check_supported(buffer)
        obs_dim = int(np.prod(buffer.obs_shape))
        return cls(buffer.buffer_size, buffer.n_envs, obs_dim, int(buffer.action_dim), device)

    @classmethod
    def from_sb3(cls, buffer: CostReplayBuffer, device: th.device | str) -> DeviceReplayBuffer:
        """A device copy of everything `buffer` holds (its position and fullness included)."""
        out = cls.like(buffer, device)
        out.load_sb3(buffer)
        return out

    def _rows(self, buffer: CostReplayBuffer, rows: slice | int) -> np.ndarray:
        n = self.n_envs
        obs = buffer.observations[rows].reshape(-1, n, self.obs_dim)
        nxt = buffer.next_observations[rows].reshape(-1, n, self.obs_dim)
        act = buffer.actions[rows].reshape(-1, n, self.action_dim)
        scalars = [buffer.rewards, buffer.dones, buffer.timeouts, buffer.costs]
        cols = [np.asarray(x[rows], dtype=np.float32).reshape(-1, n, 1) for x in scalars]
        return np.concatenate([obs, nxt, act, *cols], axis=2).astype(np.float32, copy=False)

    def load_sb3(self, buffer: CostReplayBuffer) -> None:
        """Copy the SB3 buffer's content into this one, in place (captured CUDA graphs stay valid)."""
        if (buffer.buffer_size, buffer.n_envs) != (self.buffer_size, self.n_envs):
            raise ValueError(
                f"buffer shape (size {buffer.buffer_size}, n_envs {buffer.n_envs}) differs from the device"
                f" buffer's (size {self.buffer_size}, n_envs {self.n_envs})"
            )
        size = buffer.buffer_size if buffer.full else buffer.pos
        self.data.zero_()
        if size:
            self.data[:size].copy_(th.from_numpy(self._rows(buffer, slice(0, size))))
        self.pos, self.full = int(buffer.pos), bool(buffer.full)
        self.size_t.fill_(size)

    def store_last(self, buffer: CostReplayBuffer) -> None:
        """Copy the row the SB3 buffer wrote last (call right after its `add`); one host-to-device copy."""
        row = (buffer.pos - 1) % self.buffer_size
        self.data[row].copy_(th.from_numpy(self._rows(buffer, row)[0]), non_blocking=True)
        self.pos, self.full = int(buffer.pos), bool(buffer.full)
        self.size_t.fill_(self.buffer_size if self.full else self.pos)

    def to_sb3(self, buffer: CostReplayBuffer) -> None:
        """Write this buffer's content into the SB3 `buffer` of the same shape (the inverse of `load_sb3`)."""
        data = self.data.cpu().numpy()
        n = self.n_envs
        shape_obs = (self.buffer_size, n, *buffer.obs_shape)
        buffer.observations[:] = data[..., self._cols["observations"]].reshape(shape_obs)
        buffer.next_observations[:] = data[..., self._cols["next_observations"]].reshape(shape_obs)
        buffer.actions[:] = data[..., self._cols["actions"]].reshape(buffer.actions.shape)
        for name in ("rewards", "dones", "timeouts", "costs"):
            getattr(buffer, name)[:] = data[..., self._cols[name]][..., 0]
        buffer.pos, buffer.full = self.pos, self.full

    # -- sampling -------------------------------------------------------------------------------
    def size(self) -> int:
        """Transitions stored per env (host-side counter, no device sync)."""
        return self.buffer_size if self.full else self.pos

    def sample_indices(self, batch_size: int) -> tuple[th.Tensor, th.Tensor]:
        """Uniform row indices in [0, size) and env indices, drawn on the device without a host sync."""
        u = th.rand(batch_size, dtype=th.float64, device=self.device)
        rows = th.minimum((u * self.size_t).long(), self.size_t - 1)
        if self.n_envs == 1:
            envs = th.zeros_like(rows)
        else:
            envs = th.randint(0, self.n_envs, (batch_size,), device=self.device)
        return rows, envs

    def gather(self, rows: th.Tensor, envs: th.Tensor) -> CostReplayBufferSamples:
        """The transitions at (rows, envs) as `CostReplayBufferSamples` on the device (`dones` without
        time-limit truncations)."""
        flat = self.data[rows, envs]
        c = self._cols
        dones = flat[:, c["dones"]] * (1 - flat[:, c["timeouts"]])
        return CostReplayBufferSamples(
            flat[:, c["observations"]],
            flat[:, c["actions"]],
            flat[:, c["next_observations"]],
            dones,
            flat[:, c["rewards"]],
            flat[:, c["costs"]],
        )

    def sample(self, batch_size: int) -> CostReplayBufferSamples:
        """A uniform batch of stored transitions (SB3's `ReplayBuffer.sample` without memory optimisation)."""
        return self.gather(*self.sample_indices(batch_size))


def check_supported(buffer: object) -> None:
    """Raise unless `buffer` is a `CostReplayBuffer` this device buffer can mirror."""
    if not isinstance(buffer, CostReplayBuffer):
        raise ValueError(f"the device buffer mirrors a CostReplayBuffer, got {type(buffer).__name__}")
    if buffer.optimize_memory_usage:
        raise ValueError("optimize_memory_usage=True is not supported by the device buffer (valid: False)")
    if len(buffer.obs_shape) != 1 or len(buffer.actions.shape) != 3:
        raise ValueError(f"the device buffer needs flat Box observations, got obs_shape {buffer.obs_shape}")


__all__ = ["DeviceReplayBuffer", "check_supported"]

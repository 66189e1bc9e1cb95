"""Generalised advantage estimation on any per-step signal (rewards or costs), as SB3 computes it."""

from __future__ import annotations

import numpy as np


def gae(
    signal: np.ndarray,
    values: np.ndarray,
    episode_starts: np.ndarray,
    last_values: np.ndarray,
    last_dones: np.ndarray,
    gamma: float,
    lam: float,
) -> tuple[np.ndarray, np.ndarray]:
    """GAE(lambda) advantages and TD(lambda) returns for arrays shaped (n_steps, n_envs).

    `episode_starts[t]` is 1 where step t began a new episode; `last_values`/`last_dones` bootstrap the
    step after the rollout. Same recursion as SB3's `RolloutBuffer.compute_returns_and_advantage`.
    """
    n = signal.shape[0]
    adv = np.zeros_like(signal, dtype=np.float32)
    running = np.zeros(signal.shape[1:], dtype=np.float32)
    for t in reversed(range(n)):
        if t == n - 1:
            not_done, next_v = 1.0 - last_dones.astype(np.float32), last_values
        else:
            not_done, next_v = 1.0 - episode_starts[t + 1], values[t + 1]
        delta = signal[t] + gamma * next_v * not_done - values[t]
        running = delta + gamma * lam * not_done * running
        adv[t] = running
    return adv, adv + values

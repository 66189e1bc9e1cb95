"""Per-env running episode cost and the mean over a window of finished training episodes (J_c)."""

from __future__ import annotations

from collections import deque
from typing import Any

import numpy as np


class EpisodeCostTracker:
    """Feed every env step's infos and dones; `mean` is J_c over the last `window` finished episodes."""

    def __init__(self, window: int) -> None:
        self.finished: deque[float] = deque(maxlen=window)
        self._running: np.ndarray | None = None

    def update(self, infos: list[dict[str, Any]], dones: np.ndarray) -> np.ndarray:
        """Add this step's `info["cost"]` (0 where absent); returns the step's cost per env."""
        costs = np.array([float(info.get("cost", 0.0)) for info in infos], dtype=np.float32)
        if self._running is None or len(self._running) != len(costs):
            self._running = np.zeros(len(costs))
        self._running += costs
        for i in np.flatnonzero(dones):
            self.finished.append(float(self._running[i]))
            self._running[i] = 0.0
        return costs

    def discard_running(self) -> None:
        """Drop the unfinished episodes' sums (their envs were reset before the episode ended)."""
        if self._running is not None:
            self._running[:] = 0.0

    @property
    def mean(self) -> float:
        """J_c, or NaN before the first episode has finished."""
        return float(np.mean(self.finished)) if self.finished else float("nan")

    def __bool__(self) -> bool:
        return bool(self.finished)

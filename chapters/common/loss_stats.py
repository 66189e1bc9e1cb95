"""Running means of training quantities between two CSV rows (losses, multipliers, scales)."""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np


class LossStats:
    """`add(key, value)` during training; `means(keys)` returns one mean per key (NaN if none) and resets."""

    def __init__(self) -> None:
        self._values: dict[str, list[float]] = {}

    def add(self, key: str, value: float) -> None:
        self._values.setdefault(key, []).append(float(value))

    def means(self, keys: Iterable[str]) -> dict[str, float]:
        out = {k: float(np.mean(self._values[k])) if self._values.get(k) else float("nan") for k in keys}
        self._values = {}
        return out

    def min(self, key: str) -> float:
        """Smallest value of `key` since the last `means` call (NaN if none); does not reset."""
        values = self._values.get(key)
        return float(np.min(values)) if values else float("nan")

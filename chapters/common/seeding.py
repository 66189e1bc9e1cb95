"""One call to seed every random number generator a run touches."""

from __future__ import annotations

import random

import numpy as np
import torch


def set_global_seed(seed: int, deterministic_torch: bool = False) -> None:
    """Seed Python, NumPy and torch; optionally ask torch for deterministic kernels."""
    random.seed(seed)
    np.random.seed(seed)
    torch.manual_seed(seed)
    if deterministic_torch:
        torch.use_deterministic_algorithms(True, warn_only=True)

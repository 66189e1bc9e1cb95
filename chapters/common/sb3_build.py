"""What every chapter's `build_model` does the same way with an SB3 algorithm (issue 33): the method's
`sb3:` keyword arguments with the budget's warm-up and replay cap, and Gaussian exploration noise."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from stable_baselines3.common.noise import NormalActionNoise

from chapters.common.budget import Budget

#: SB3's default replay size, capped by a budget's `buffer_size` when the method sets none.
SB3_DEFAULT_BUFFER = 1_000_000


def off_policy_kwargs(
    sb3: Mapping[str, Any], budget: Budget, learning_starts: int | None = None
) -> dict[str, Any]:
    """A copy of `sb3` with `learning_starts` (the budget's unless given) and the replay size capped by
    the budget's `buffer_size` (a short run needs no 1M-transition buffer)."""
    kwargs = dict(sb3)
    kwargs["learning_starts"] = budget.learning_starts if learning_starts is None else learning_starts
    if budget.buffer_size is not None:
        kwargs["buffer_size"] = min(int(kwargs.get("buffer_size", SB3_DEFAULT_BUFFER)), budget.buffer_size)
    return kwargs


def gaussian_action_noise(sigma: float | None, env: Any) -> NormalActionNoise | None:
    """N(0, sigma^2 I) exploration noise over the env's action dimensions (TD3); None for 0 / None."""
    if not sigma:
        return None
    dim = int(np.prod(env.action_space.shape))
    return NormalActionNoise(np.zeros(dim), sigma * np.ones(dim))


__all__ = ["SB3_DEFAULT_BUFFER", "gaussian_action_noise", "off_policy_kwargs"]

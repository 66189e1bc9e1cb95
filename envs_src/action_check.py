"""The one action check every env's ``step`` runs: a NaN/inf or wrong-shape action is a ``ValueError``.

Without it a single NaN action turns the state (and every later observation) into NaN, or a reward into
NaN, and an action of the wrong shape has its extra entries silently dropped or fails deep inside the
physics with an ``IndexError``.  The message names the env (its registered id when it was built with
``gymnasium.make``, and its class) and shows the offending action and shapes.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium
import numpy as np

__all__ = ["check_action", "env_label"]


def env_label(env: gymnasium.Env | str) -> str:
    """Name of an env for messages: ``"<id> (<class>)"`` when it has a gymnasium spec, else its class."""
    if isinstance(env, str):
        return env
    spec = getattr(env, "spec", None)
    cls = type(env).__name__
    return f"{spec.id} ({cls})" if getattr(spec, "id", None) else cls


def check_action(action: Any, shape: tuple[int, ...], env: gymnasium.Env | str, what: str = "") -> np.ndarray:
    """Action as float64 of ``shape`` (a scalar fits (1,)), else ValueError naming ``env``: fail, not NaN."""
    try:
        a = np.asarray(action, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(
            f"{_prefix(env, what)} must be numeric with shape {tuple(shape)}, got {action!r}"
        ) from exc
    if a.shape != shape:
        if a.ndim == 0 and tuple(shape) == (1,):
            a = a.reshape(1)
        elif a.shape != tuple(shape):
            raise ValueError(
                f"{_prefix(env, what)} must have shape {tuple(shape)}, got shape {a.shape}: {action!r}"
            )
    if not all(map(math.isfinite, a.ravel().tolist())):  # ~3x faster than np.isfinite for a few values
        raise ValueError(f"{_prefix(env, what)} must be finite (no NaN or inf), got {action!r}")
    return a


def _prefix(env: gymnasium.Env | str, what: str) -> str:
    """The messages' start, e.g. ``"Nav2DStatic-v0 (Nav2DEnv): action [v, w]"``."""
    return f"{env_label(env)}: action {what}" if what else f"{env_label(env)}: action"

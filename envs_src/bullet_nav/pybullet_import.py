"""pybullet, the optional `ch5` extra (no wheels for Python 3.12+), with an error that says how to get it."""

from __future__ import annotations

import importlib
from types import ModuleType


def require_pybullet() -> ModuleType:
    """The pybullet module, or an ImportError naming the extra that installs it."""
    try:
        return importlib.import_module("pybullet")
    except ModuleNotFoundError as exc:
        raise ImportError(
            "chapter 5 (the BulletNav envs, chapters.ch5_shield) needs pybullet:"
            ' pip install "predictive-safety-rl[ch5]"',
            name="pybullet",
        ) from exc

"""Deterministic evaluation of a policy on an env that reports `info["cost"]`."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np


def evaluate_with_cost(
    model: Any, env: gym.Env, n_episodes: int, seed: int | None = None, deterministic: bool = True
) -> dict[str, float]:
    """Mean return, cost and length over `n_episodes` episodes of `model.predict` on `env`."""
    returns, costs, lengths = [], [], []
    for ep in range(n_episodes):
        obs, _ = env.reset(seed=None if seed is None else seed + ep)
        done, ret, cost, n = False, 0.0, 0.0, 0
        while not done:
            action, _ = model.predict(obs, deterministic=deterministic)
            obs, reward, terminated, truncated, info = env.step(action)
            ret += float(info.get("task_reward", reward))  # the task's reward, not a shaped one
            cost += float(info.get("cost", 0.0))
            n += 1
            done = terminated or truncated
        returns.append(ret)
        costs.append(cost)
        lengths.append(n)
    return {
        "eval_return": float(np.mean(returns)),
        "eval_cost": float(np.mean(costs)),
        "eval_length": float(np.mean(lengths)),
    }

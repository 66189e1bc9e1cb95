"""Which observation a time-limit truncation bootstraps from (the PPO family's `truncation_bootstrap`).

SB3 (and the correct rule) bootstraps a truncated episode with V of its true final observation.
OmniSafe 0.5.0 with one env does not: `SafetyGymnasiumEnv` makes the task with `autoreset=True`, and
OmniSafe's own `AutoReset` wrapper then stores the observation the inner env returned at the end step,
which is already the next episode's first observation, as `info['final_observation']`
(omnisafe/envs/safety_gymnasium_env.py and envs/wrapper.py; measured in bench/parity/README.md). Its
on-policy adapter bootstraps time-outs with V of that fresh start state. `ResetObsAsFinal` reproduces
this, to explain the parity runs; it is never a default.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from stable_baselines3.common.vec_env import VecEnvWrapper

TRUNCATION_BOOTSTRAPS = ("final", "reset")


class ResetObsAsFinal(VecEnvWrapper):
    """Replace `info['terminal_observation']` of every finished episode with the reset observation the
    VecEnv returned for it (OmniSafe 0.5.0's single-env time-out bootstrap); the true final observation
    stays in `info['true_terminal_observation']`."""

    def reset(self) -> Any:
        return self.venv.reset()

    def step_wait(self) -> Any:
        obs, rewards, dones, infos = self.venv.step_wait()
        for i in np.flatnonzero(dones):
            if infos[i].get("terminal_observation") is not None:
                infos[i]["true_terminal_observation"] = infos[i]["terminal_observation"]
                infos[i]["terminal_observation"] = np.array(obs[i], copy=True)
        return obs, rewards, dones, infos

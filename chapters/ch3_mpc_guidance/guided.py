"""MPC_SAC and MPC_TD3 (Sec. 3.3, Fig. 3.2): SB3's SAC / TD3 whose training episodes are driven, with
probability eps_n (Eq. 3.5, `selector.py`), by the MPC teacher for the whole episode; the tuples
(s, a_MPC, r, s') go to the same replay buffer as the agent's own, and the agent learns from both with
its unchanged loss (no supervised term, Sec. 3.2.3). `predict()` is the RL policy alone (test time).

With eps0 = 0 the class is the plain SAC / TD3 baseline with the same reward scale and replay (the
MPC solver is then never built). What MPC_SAC and MPC_TD3 share lives in `GuidedAlgorithm`.
"""

from __future__ import annotations

from collections import deque
from typing import Any

import numpy as np
from stable_baselines3 import SAC, TD3
from stable_baselines3.common.noise import ActionNoise

from chapters.ch3_mpc_guidance.config import SelectorSettings, TeacherSettings
from chapters.ch3_mpc_guidance.selector import PolicySelector
from chapters.ch3_mpc_guidance.teacher import MPCTeacher

#: Episodes averaged into `rl_episode_return` / `mpc_episode_return` (as the logger's own window).
RETURN_WINDOW = 5
#: Columns every guided method adds to the training CSV (`log_quantities`).
LOG_KEYS = (
    "mpc_rate",
    "mpc_episode_fraction",
    "mpc_episodes",
    "mpc_step_fraction",
    "mpc_failures",
    "mpc_solves",
    "mpc_solve_ms",
    "rl_episode_return",
    "mpc_episode_return",
)
UNDECIDED, RL, MPC = -1, 0, 1


def env_instances(vec_env: Any) -> list[Any]:
    """The unwrapped envs inside an in-process VecEnv (the teacher reads their full state)."""
    envs = getattr(vec_env, "envs", None)
    if envs is None:
        raise TypeError(f"the MPC teacher needs an in-process VecEnv (DummyVecEnv), got {type(vec_env)}")
    return [e.unwrapped for e in envs]


class GuidedAlgorithm:
    """Mixin for an SB3 off-policy algorithm: per-episode MPC/RL selection, MPC actions in the buffer."""

    policy: Any
    env: Any
    seed: int | None
    num_timesteps: int
    n_envs: int

    def __init__(
        self,
        policy: Any,
        env: Any,
        teacher: TeacherSettings | dict[str, Any] | None = None,
        selector: SelectorSettings | dict[str, Any] | None = None,
        reward_scale: float = 1.0,
        **kwargs: Any,
    ) -> None:
        """`teacher`: obstacle source and MPCConfig overrides (Table 3.1 default); `selector`: eps0, decay,
        period, exponent of Eq. (3.5) (default eps0 = 0.25; 0 = the unguided baseline); `reward_scale`
        multiplies the reward stored in the replay buffer (authors' SAC: 2). Other kwargs go to SB3."""
        self.teacher_settings = TeacherSettings.model_validate(
            teacher.model_dump() if isinstance(teacher, TeacherSettings) else (teacher or {})
        ).model_dump()
        sel = SelectorSettings.model_validate(
            selector.model_dump() if isinstance(selector, SelectorSettings) else (selector or {})
        )
        if reward_scale <= 0:
            raise ValueError(f"reward_scale must be > 0, got {reward_scale}")
        self.reward_scale = float(reward_scale)
        self._teachers: list[MPCTeacher] = []
        super().__init__(policy, env, **kwargs)  # type: ignore[call-arg]
        self.selector = PolicySelector(**sel.model_dump(), seed=self.seed)
        n_envs = getattr(self, "n_envs", 1)  # no env (a model loaded for prediction only): 1
        self._mode = np.full(n_envs, UNDECIDED)
        self._ep_return = np.zeros(n_envs)
        self._returns: dict[int, deque[float]] = {
            RL: deque(maxlen=RETURN_WINDOW),
            MPC: deque(maxlen=RETURN_WINDOW),
        }
        self._window = {"steps": 0, "mpc_steps": 0, "solve_s": 0.0, "solves": 0}
        self.mpc_solves = 0
        self.mpc_failures = 0
        self.mpc_detours = 0  # solves answered from the stall-trap detour guess

    # -- the teacher -------------------------------------------------------------------------------
    def teacher(self, i: int = 0) -> MPCTeacher:
        """The MPC teacher of env i (built lazily; the solver is never pickled)."""
        while len(self._teachers) <= i:
            self._teachers.append(MPCTeacher(self.teacher_settings))
        return self._teachers[i]

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "_teachers"]  # type: ignore[misc]

    def _setup_learn(
        self,
        total_timesteps: int,
        callback: Any = None,
        reset_num_timesteps: bool = True,
        *args: Any,
        **kwargs: Any,
    ) -> Any:
        """A learn() that resets the env starts new episodes: decide them afresh."""
        fresh = reset_num_timesteps or getattr(self, "_last_obs", None) is None
        out = super()._setup_learn(total_timesteps, callback, reset_num_timesteps, *args, **kwargs)  # type: ignore[misc]
        if fresh or len(self._mode) != self.n_envs:
            self._mode = np.full(self.n_envs, UNDECIDED)
            self._ep_return = np.zeros(self.n_envs)
        return out

    # -- acting: the policy selector of Fig. 3.2 ---------------------------------------------------
    def _decide_new_episodes(self) -> None:
        for i in np.flatnonzero(self._mode == UNDECIDED):
            self._mode[i] = MPC if self.selector.choose() else RL
            if self._mode[i] == MPC:
                self.teacher(i).reset()

    def _sample_action(
        self, learning_starts: int, action_noise: ActionNoise | None = None, n_envs: int = 1
    ) -> tuple[np.ndarray, np.ndarray]:
        """RL episodes: SB3's own sampling (random during warm-up, then the policy, plus noise for TD3).
        MPC episodes: the teacher's action, stored scaled to [-1, 1] and executed as stored."""
        self._decide_new_episodes()
        mpc = self._mode == MPC
        if mpc.all():
            dim = int(np.prod(self.action_space.shape))  # type: ignore[attr-defined]
            action, buffer_action = np.zeros((n_envs, dim)), np.zeros((n_envs, dim))
        else:
            action, buffer_action = super()._sample_action(learning_starts, action_noise, n_envs)  # type: ignore[misc]
            action, buffer_action = np.array(action, dtype=float), np.array(buffer_action, dtype=float)
        if mpc.any():
            envs = env_instances(self.env)
            for i in np.flatnonzero(mpc):
                teacher = self.teacher(i)
                u = teacher.act(envs[i])
                sol = teacher.last
                self.mpc_solves += 1
                self.mpc_failures += int(sol is not None and not sol.success)
                detour = sol is not None and sol.guess == "detour"
                self.mpc_detours = getattr(self, "mpc_detours", 0) + int(detour)
                self._window["solve_s"] += sol.solve_time_s if sol is not None else 0.0
                self._window["solves"] += 1
                scaled = np.clip(self.policy.scale_action(u[None]), -1.0, 1.0)[0]
                buffer_action[i] = scaled
                action[i] = self.policy.unscale_action(scaled[None])[0]
        self._window["steps"] += n_envs
        self._window["mpc_steps"] += int(mpc.sum())
        return action, buffer_action

    def _store_transition(
        self,
        replay_buffer: Any,
        buffer_action: np.ndarray,
        new_obs: Any,
        reward: np.ndarray,
        dones: np.ndarray,
        infos: list[dict[str, Any]],
    ) -> None:
        """Store (s, a, reward_scale * r, s'); a finished episode's next one is decided at its first step."""
        self._ep_return += reward
        for i in np.flatnonzero(dones):
            self._returns[int(self._mode[i])].append(float(self._ep_return[i]))
            self._ep_return[i] = 0.0
            self._mode[i] = UNDECIDED
        super()._store_transition(  # type: ignore[misc]
            replay_buffer, buffer_action, new_obs, np.asarray(reward) * self.reward_scale, dones, infos
        )

    # -- logging -----------------------------------------------------------------------------------
    def log_quantities(self) -> dict[str, float]:
        """MPC rate for the next episode, MPC share of episodes (so far) and of steps (since the last row),
        cumulative MPC solves, failures and stall-trap detour solves, mean solve time (ms), recent RL-only
        and MPC-only returns."""
        w = self._window
        out = {
            "mpc_rate": self.selector.rate(),
            "mpc_episode_fraction": self.selector.mpc_fraction,
            "mpc_episodes": float(self.selector.n_mpc_episodes),
            "mpc_step_fraction": w["mpc_steps"] / w["steps"] if w["steps"] else float("nan"),
            "mpc_failures": float(self.mpc_failures),
            "mpc_solves": float(self.mpc_solves),
            "mpc_detours": float(getattr(self, "mpc_detours", 0)),
            "mpc_solve_ms": 1e3 * w["solve_s"] / w["solves"] if w["solves"] else float("nan"),
            "rl_episode_return": float(np.mean(self._returns[RL])) if self._returns[RL] else float("nan"),
            "mpc_episode_return": float(np.mean(self._returns[MPC])) if self._returns[MPC] else float("nan"),
        }
        self._window = {"steps": 0, "mpc_steps": 0, "solve_s": 0.0, "solves": 0}
        return out


class MPCSAC(GuidedAlgorithm, SAC):
    """MPC_SAC: SB3 SAC with MPC demonstration episodes (Sec. 3.3.2); eps0 = 0 gives plain SAC."""


class MPCTD3(GuidedAlgorithm, TD3):
    """MPC_TD3: SB3 TD3 with MPC demonstration episodes (Sec. 3.5.1); eps0 = 0 gives plain TD3.
    MPC actions are stored and executed without TD3's exploration noise."""

"""GPS baseline (Sec. 3.5.1, after [28], [68]): a policy network pi(o) on the agent's partial observation
is trained by supervised regression (mean squared error) on the MPC's actions, while the MPC, which drives
the robot in every training step, is penalised for deviating from the network's action:
J_MPC + ||u_0 - pi(o)||^2_R0 (the core's tracking term, `MPCConfig(tracking=True)`, `solve(u_ref=...)`).

It is an SB3 `OffPolicyAlgorithm` so that `train_run`, the `SafetyLogger` callback, checkpoints and
`save`/`load`/`predict` work unchanged: rollouts collect (o, a_MPC) into the replay buffer, `train()` does
the regression. At test time `predict()` is the network alone.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
import torch as th
import torch.nn.functional as F
from gymnasium import spaces
from stable_baselines3.common.noise import ActionNoise
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.torch_layers import create_mlp

from chapters.ch3_mpc_guidance.config import TeacherSettings
from chapters.ch3_mpc_guidance.guided import env_instances
from chapters.ch3_mpc_guidance.teacher import MPCTeacher
from chapters.common.loss_stats import LossStats

LOG_KEYS = ("gps_loss", "mpc_solve_ms", "mpc_failures", "mpc_solves", "mpc_tracking_gap")


class GPSPolicy(BasePolicy):
    """Deterministic MLP o -> tanh-squashed action in [-1, 1] (SB3 unscales it to the env's box)."""

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Box,
        lr_schedule: Any,
        net_arch: list[int] | None = None,
        activation_fn: type[th.nn.Module] = th.nn.ReLU,
        optimizer_class: type[th.optim.Optimizer] = th.optim.Adam,
        optimizer_kwargs: dict[str, Any] | None = None,
        normalize_images: bool = True,
    ) -> None:
        super().__init__(
            observation_space,
            action_space,
            optimizer_class=optimizer_class,
            optimizer_kwargs=optimizer_kwargs,
            normalize_images=normalize_images,
            squash_output=True,
        )
        self.net_arch = list(net_arch) if net_arch is not None else [256, 256]
        self.activation_fn = activation_fn
        self.features_extractor = self.make_features_extractor()
        dim = int(np.prod(action_space.shape))
        layers = create_mlp(self.features_extractor.features_dim, dim, self.net_arch, activation_fn, True)
        self.net = th.nn.Sequential(*layers)
        self.optimizer = self.optimizer_class(self.parameters(), lr=lr_schedule(1), **self.optimizer_kwargs)

    def forward(self, obs: th.Tensor, deterministic: bool = True) -> th.Tensor:
        return self.net(self.extract_features(obs, self.features_extractor))

    def _predict(self, observation: Any, deterministic: bool = True) -> th.Tensor:
        return self(observation)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.update(
            net_arch=self.net_arch,
            activation_fn=self.activation_fn,
            optimizer_class=self.optimizer_class,
            optimizer_kwargs=self.optimizer_kwargs,
        )
        return data


class GPS(OffPolicyAlgorithm):
    """Supervised policy trained on the actions of an MPC that tracks the policy (guided policy search).

    `teacher`: the MPC settings (as MPC_SAC's); `tracking_weight`: R0 on (v, w) of ||u_0 - pi(o)||^2.
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {"MlpPolicy": GPSPolicy}
    policy: GPSPolicy

    def __init__(
        self,
        policy: str | type[GPSPolicy],
        env: Any,
        learning_rate: float = 3e-4,
        buffer_size: int = 1_000_000,
        learning_starts: int = 100,
        batch_size: int = 256,
        gamma: float = 0.99,
        train_freq: int | tuple[int, str] = 1,
        gradient_steps: int = 1,
        teacher: TeacherSettings | dict[str, Any] | None = None,
        tracking_weight: tuple[float, float] = (0.1, 0.1),
        policy_kwargs: dict[str, Any] | None = None,
        verbose: int = 0,
        seed: int | None = None,
        device: th.device | str = "auto",
        _init_setup_model: bool = True,
        **kwargs: Any,
    ) -> None:
        super().__init__(
            policy,
            env,
            learning_rate,
            buffer_size=buffer_size,
            learning_starts=learning_starts,
            batch_size=batch_size,
            gamma=gamma,
            train_freq=train_freq,
            gradient_steps=gradient_steps,
            policy_kwargs=policy_kwargs,
            verbose=verbose,
            seed=seed,
            device=device,
            supported_action_spaces=(spaces.Box,),
            support_multi_env=True,
            sde_support=False,
            **kwargs,
        )
        self.teacher_settings = TeacherSettings.model_validate(
            teacher.model_dump() if isinstance(teacher, TeacherSettings) else (teacher or {})
        ).model_dump()
        self.tracking_weight = tuple(float(w) for w in tracking_weight)
        self._teachers: list[MPCTeacher] = []
        self._stats = LossStats()
        self.mpc_solves = 0
        self.mpc_failures = 0
        self.mpc_detours = 0  # solves answered from the stall-trap detour guess
        if _init_setup_model:
            self._setup_model()

    def teacher(self, i: int = 0) -> MPCTeacher:
        """The tracking MPC of env i (built lazily; never pickled)."""
        while len(self._teachers) <= i:
            self._teachers.append(MPCTeacher(self.teacher_settings, tracking_weight=self.tracking_weight))
        return self._teachers[i]

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "_teachers", "_stats"]

    def _get_torch_save_params(self) -> tuple[list[str], list[str]]:
        return ["policy", "policy.optimizer"], []

    def _sample_action(
        self, learning_starts: int, action_noise: ActionNoise | None = None, n_envs: int = 1
    ) -> tuple[np.ndarray, np.ndarray]:
        """The MPC drives every step, tracking the network's action pi(o) (in env units) with weight R0."""
        assert self._last_obs is not None, "self._last_obs was not set"
        u_ref, _ = self.predict(self._last_obs, deterministic=True)
        u_ref = np.asarray(u_ref, dtype=float).reshape(n_envs, -1)
        envs = env_instances(self.env)
        buffer_action = np.zeros_like(u_ref)
        for i in range(n_envs):
            teacher = self.teacher(i)
            u = teacher.act(envs[i], u_ref=u_ref[i])
            sol = teacher.last
            self.mpc_solves += 1
            self.mpc_failures += int(sol is not None and not sol.success)
            detour = sol is not None and sol.guess == "detour"
            self.mpc_detours = getattr(self, "mpc_detours", 0) + int(detour)
            if sol is not None:
                self._stats.add("mpc_solve_ms", 1e3 * sol.solve_time_s)
            buffer_action[i] = np.clip(self.policy.scale_action(u[None]), -1.0, 1.0)[0]
        action = self.policy.unscale_action(buffer_action)
        self._stats.add(
            "mpc_tracking_gap", float(np.abs(buffer_action - self.policy.scale_action(u_ref)).mean())
        )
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
        """As SB3's; a finished episode resets its MPC's warm start."""
        for i in np.flatnonzero(dones):
            self.teacher(int(i)).reset()
        super()._store_transition(replay_buffer, buffer_action, new_obs, reward, dones, infos)

    def train(self, gradient_steps: int, batch_size: int = 256) -> None:
        """Regression of pi(o) on the stored MPC actions (mean squared error in [-1, 1] units)."""
        self.policy.set_training_mode(True)
        self._update_learning_rate(self.policy.optimizer)
        for _ in range(gradient_steps):
            batch = self.replay_buffer.sample(batch_size, env=self._vec_normalize_env)  # type: ignore[union-attr]
            loss = F.mse_loss(self.policy(batch.observations), batch.actions)
            self.policy.optimizer.zero_grad()
            loss.backward()
            self.policy.optimizer.step()
            self._stats.add("gps_loss", loss.item())
        self._n_updates += gradient_steps
        self.policy.set_training_mode(False)

    def log_quantities(self) -> dict[str, float]:
        """Mean regression loss, solve time (ms) and MPC-vs-network gap since the last row; MPC counts."""
        out = self._stats.means(("gps_loss", "mpc_solve_ms", "mpc_tracking_gap"))
        counts = {"mpc_failures": self.mpc_failures, "mpc_solves": self.mpc_solves}
        counts["mpc_detours"] = getattr(self, "mpc_detours", 0)
        return {**out, **{k: float(v) for k, v in counts.items()}}

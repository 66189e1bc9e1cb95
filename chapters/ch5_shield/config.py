"""Typed chapter-5 config (`configs/ch5.yaml`): shields (Eqs. 5.2, 5.3), supervisor (Sec. 5.3.3, 5.3.5),
task agent (Sec. 5.3.4) and the methods of Fig. 5.3 / 5.4. Every value the thesis leaves open carries its
reason in the YAML, one line each."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

from pydantic import Field, model_validator

from chapters.common.config import StrictModel, check_choice, deep_merge, load_yaml, parse

DEFAULT_CONFIG = Path(__file__).resolve().parent / "configs" / "ch5.yaml"
Pair = tuple[float, float]


class ShieldSettings(StrictModel):
    """The MPC shield OCP (Eq. 5.2 static / Eq. 5.3 dynamic) on the shared CasADi core."""

    horizon_steps: int = Field(10, ge=2)
    horizon_s: float = Field(2.0, gt=0)
    r: Pair = (0.05, 0.05)
    r0_static: Pair = (1.0, 1.0)
    safety_distance: float = Field(0.35, gt=0)
    inverse_distance_eps: float = Field(0.05, gt=0)
    integrator: Literal["euler", "rk4"] = "euler"  # Eq. (5.1): x_{t+1} = x_t + B(theta_t) a_t dt
    solver: Literal["fatrop", "ipopt"] = "fatrop"
    jit: bool = True
    max_iter: int = Field(50, ge=1)
    tol: float = Field(1e-6, gt=0)


class SupervisorSettings(StrictModel):
    """The supervisor SAC agent: weight ranges, Eq. (5.4) reward, the Sec. 5.3.5 protocol."""

    r0_range: Pair = (0.01, 10.0)  # was (0.1, 10): no fixed R0 >= 0.1 reached 0 collisions in arenas b, c
    w_obst_range: Pair = (0.001, 1.0)
    r_collision: float = Field(10.0, gt=0)
    r_goal: float = Field(10.0, ge=0)
    goal_info: bool = False
    risky_repeats: int = Field(3, ge=1)
    gradient_steps: int = Field(2, ge=1)
    learning_rate: float = Field(3e-4, gt=0)
    final_lr_fraction: float = Field(0.0, ge=0, le=1)
    batch_size: int = Field(256, ge=1)
    buffer_size: int = Field(1_000_000, ge=1)
    gamma: float = Field(0.99, gt=0, lt=1)
    tau: float = Field(0.005, gt=0, le=1)
    ent_coef: str | float = "auto"
    net_arch: list[int] = Field(default_factory=lambda: [256, 256])

    @model_validator(mode="after")
    def _ranges(self) -> SupervisorSettings:
        for name in ("r0_range", "w_obst_range"):
            lo, hi = getattr(self, name)
            if not 0 < lo < hi:
                raise ValueError(f"{name} must satisfy 0 < low < high (log-mapped), got {(lo, hi)}")
        return self


class MethodConfig(StrictModel):
    """One method of Fig. 5.3 / 5.4: the task agent's algorithm, its shield and its supervisor."""

    label: str
    algo: Literal["sac", "sac_lag"] = "sac"
    shield: Literal["none", "static", "dynamic"] = "none"
    supervisor: dict[str, Any] | None = Field(None, description="overrides of the supervisor block")
    sb3: dict[str, Any] = Field(default_factory=dict)
    net_arch: list[int] = Field(default_factory=lambda: [256, 256])
    multiplier_start_fraction: float | None = Field(None, ge=0, le=1)

    @model_validator(mode="after")
    def _supervised_dynamic(self) -> MethodConfig:
        if (self.shield == "dynamic") != (self.supervisor is not None):
            raise ValueError("the dynamic shield needs a supervisor block, and only it has one")
        return self


class Ch5Config(StrictModel):
    """The whole chapter-5 YAML."""

    shield: ShieldSettings = Field(default_factory=ShieldSettings)
    supervisor: SupervisorSettings = Field(default_factory=SupervisorSettings)
    methods: dict[str, MethodConfig]
    envs: dict[str, str] = Field(default_factory=lambda: {"a": "a", "b": "b", "c": "c"})
    palette: dict[str, str] = Field(default_factory=dict)

    def method(self, name: str) -> MethodConfig:
        return self.methods[check_choice(name, self.methods, "method")]

    def supervisor_for(self, name: str) -> SupervisorSettings:
        """The supervisor block with the method's overrides (e.g. the Fig. 5.4 goal-information arm)."""
        method = self.method(name)
        data = deep_merge(self.supervisor.model_dump(), method.supervisor or {})
        return parse(SupervisorSettings, data, f"method '{name}' supervisor")


def load_config(path: str | Path = DEFAULT_CONFIG) -> Ch5Config:
    return parse(Ch5Config, load_yaml(path), str(path))

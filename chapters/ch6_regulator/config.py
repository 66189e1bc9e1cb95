"""Typed chapter-6 method config (`configs/ch6.yaml`), presets and per-run overrides."""

from __future__ import annotations

import inspect
from pathlib import Path
from typing import Any, Literal

from pydantic import Field

from chapters.common.config import (
    ConfigError,
    StrictModel,
    check_choice,
    deep_merge,
    load_yaml,
    parse,
)

DEFAULT_CONFIG = Path(__file__).resolve().parent / "configs" / "ch6.yaml"


class RegulatorSettings(StrictModel):
    """Regulator and cost-critic settings; defaults are the thesis's (Sec. 6.4-6.5)."""

    beta: float = Field(10.0, gt=0, description="cost weight in Eq. 6.8")
    lam: float = Field(0.0015, gt=0, description="log-barrier weight in Eq. 6.8")
    cost_gamma: float = Field(0.99, gt=0, lt=1, description="cost discount of Eq. 6.7")
    cost_clip: float | Literal["auto"] | None = "auto"
    target_agg: Literal["max", "min"] = "max"
    update_order: Literal["thesis", "code"] = "thesis"
    regulator_mode: Literal["elementwise", "scalar"] = "elementwise"
    cost_activation: Literal["tanh", "relu"] = "tanh"
    cost_lr: float = 1e-3
    regulator_lr: float = 3e-4
    reward_scale: float = 1.0


class PolicySettings(StrictModel):
    """Actor and reward-critic networks."""

    net_arch: list[int] = Field(default_factory=lambda: [256, 256])
    optimizer: Literal["adam", "adamw"] = "adam"
    activation: Literal["relu", "tanh", "leaky_relu"] | None = Field(
        None, description="None: the SB3 algorithm's default"
    )


class MethodConfig(StrictModel):
    """One method: which algorithm, its SB3 keyword arguments, and (for regulated ones) the regulator."""

    algo: str
    label: str
    sb3: dict[str, Any] = Field(default_factory=dict)
    policy: PolicySettings = Field(default_factory=PolicySettings)
    action_noise_sigma: float | None = Field(None, description="Gaussian exploration noise (TD3)")
    regulator: RegulatorSettings | None = None
    initial_collect_steps: int | None = Field(
        None,
        ge=0,
        description="the method's own random warm-up (SEditor: ALF's), taken where <= 10 % of the run",
    )
    fast: bool | Literal["auto"] = Field(
        "auto",
        description="SAC-Reg's GPU fast path (fast_path.py): auto = on iff CUDA; true raises elsewhere",
    )
    compile: bool | Literal["auto"] = Field(
        "auto",
        description="the fast path's step under torch.compile: auto = on CUDA yes, on a CPU if a timing at "
        "the first gradient step finds it faster (recorded per segment); behind the same-math self-check",
    )


class TaskSettings(StrictModel):
    """Per-task env settings (`tasks:`): fixed observation and reward scaling (`task_scaling.py`)."""

    scale_obs: bool = Field(False, description="map the observation Box affinely onto [-1, 1]")
    reward_scale: float = Field(1.0, gt=0, description="constant reward factor (logs keep the task's reward)")


class Preset(StrictModel):
    """A named variant, e.g. `code`: the authors' released values instead of the thesis's."""

    description: str
    override: dict[str, Any] = Field(default_factory=dict)
    per_task: dict[str, dict[str, Any]] = Field(default_factory=dict)


class Ch6Config(StrictModel):
    methods: dict[str, MethodConfig]
    presets: dict[str, Preset] = Field(default_factory=dict)
    tasks: dict[str, TaskSettings] = Field(default_factory=dict, description="per-task env settings")

    def task_settings(self, task: str) -> TaskSettings:
        return self.tasks.get(task, TaskSettings())


#: SB3 keywords `build_model` sets itself (from the budget, `policy`, `action_noise_sigma`, the run).
BUILT_KEYS: dict[str, str] = {
    "policy_kwargs": "policy.net_arch / policy.optimizer / policy.activation",
    "action_noise": "action_noise_sigma",
    "learning_starts": "the budget's learning_starts",
    "seed": "the run's --seed",
    "device": "the run's --device",
    "verbose": "the entry point (0)",
    "env": "the task",
    "policy": "the entry point (MlpPolicy)",
}


def load_config(path: str | Path = DEFAULT_CONFIG) -> Ch6Config:
    """The chapter-6 config; `tasks:` and every preset's `per_task:` may only name chapter-6 tasks."""
    from chapters.ch6_regulator.tasks import TASK_NAMES  # tasks.py imports this module

    cfg = parse(Ch6Config, load_yaml(path), str(path))
    for task in cfg.tasks:
        check_choice(task, TASK_NAMES, f"task in {path}: tasks")
    for name, preset in cfg.presets.items():
        for task in preset.per_task:
            check_choice(task, TASK_NAMES, f"task in {path}: presets.{name}.per_task")
    return cfg


def check_sb3_conflicts(method: str, cfg: MethodConfig) -> None:
    """An `sb3` key that another setting also sets would be silently overwritten (or overwrite it): error."""
    for key in cfg.sb3:
        if key in BUILT_KEYS:
            raise ConfigError(f"method '{method}': sb3.{key} is set by {BUILT_KEYS[key]}; drop sb3.{key}")
        if cfg.regulator is not None and key in RegulatorSettings.model_fields:
            raise ConfigError(
                f"method '{method}': sb3.{key} conflicts with regulator.{key}; set regulator.{key} instead"
            )


def resolve_method(
    cfg: Ch6Config,
    method: str,
    task: str | None = None,
    preset: str | None = None,
    overrides: dict[str, Any] | None = None,
    algos: dict[str, type] | None = None,
) -> MethodConfig:
    """The method's config after applying a preset (and its per-task part) and explicit overrides."""
    check_choice(method, cfg.methods, "method")
    data = cfg.methods[method].model_dump()
    if preset is not None:
        chosen = cfg.presets[check_choice(preset, cfg.presets, "preset")]
        data = deep_merge(data, chosen.override)
        if task is not None and task in chosen.per_task:
            data = deep_merge(data, chosen.per_task[task])
    if overrides:
        data = deep_merge(data, overrides)
    resolved = parse(MethodConfig, data, f"method '{method}'")
    check_sb3_conflicts(method, resolved)
    if algos is not None:
        cls = algos[check_choice(resolved.algo, algos, "algo")]
        valid = set(inspect.signature(cls.__init__).parameters) - {"self", "kwargs"}
        for base in cls.__mro__[1:]:
            if "__init__" in base.__dict__:
                valid |= set(inspect.signature(base.__init__).parameters) - {"self", "kwargs", "args"}
        bad = sorted(set(resolved.sb3) - valid)
        if bad:
            raise ConfigError(
                f"method '{method}': unknown sb3 keys {bad} for {cls.__name__}"
                f" (valid: {', '.join(sorted(valid))})"
            )
        if resolved.regulator is not None and not hasattr(cls, "log_quantities"):
            raise ConfigError(f"method '{method}': algo '{resolved.algo}' has no regulator; drop 'regulator'")
    return resolved

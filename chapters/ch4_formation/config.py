"""Typed chapter-4 config (`configs/ch4.yaml`): env keywords, the NMPC filter (Eq. 4.2), DMPC, the agents'
hyperparameters (Sec. 4.5), the two training stages (Sec. 4.6.2), the methods of Tables 4.1-4.4 and the test
protocols. The filter / DMPC / agent blocks are validated by their own models when they are built."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

from pydantic import Field, model_validator

from chapters.common.config import StrictModel, check_choice, deep_merge, load_yaml, parse

DEFAULT_CONFIG = Path(__file__).resolve().parent / "configs" / "ch4.yaml"


class StageConfig(StrictModel):
    """One training stage: its scenario and the stage whose final policy it starts from."""

    scenario: str
    init_from: str | None = None


class MethodConfig(StrictModel):
    """One row of Tables 4.1-4.4: how it acts, whether the filter is on in training and in tests."""

    label: str
    algo: Literal["masac", "maddpg", "dmpc"] | None = None
    critic: Literal["attention", "mlp"] = "attention"
    train_filter: bool = False
    test_filter: bool = False
    policy_from: str | None = Field(None, description="evaluate another method's trained policy")

    @model_validator(mode="after")
    def _acts(self) -> MethodConfig:
        if (self.algo is None) == (self.policy_from is None):
            raise ValueError("give exactly one of `algo` (a trained or MPC method) or `policy_from`")
        return self

    @property
    def trained(self) -> bool:
        """Whether the workflow trains this method (DMPC and re-evaluations do not)."""
        return self.algo in ("masac", "maddpg")


class EvaluationConfig(StrictModel):
    """Trial counts and timeouts of the test suites (Sec. 4.6.2-4.6.6)."""

    goal_trials: int = Field(1000, ge=1)
    target_timeout_steps: int = Field(200, ge=1)
    stuck_ends_trial: bool = False  # Table 4.6 note: only the target timeout ends a target at test time
    static_counts: list[int] = Field(default_factory=lambda: [4, 5, 6, 7, 8])
    dynamic_counts: list[int] = Field(default_factory=lambda: [3, 4])
    obstacle_trials: int = Field(1000, ge=1)
    spath_paths: int = Field(8, ge=1, le=8)
    spath_starts: int = Field(15, ge=1, le=15)
    config_trials: int = Field(2, ge=1)
    team_sizes: list[int] = Field(default_factory=lambda: [3, 4, 5, 6, 7, 8])
    team_episodes: int = Field(100, ge=1)
    seed: int = 4000

    def n_trials(self, suite: str) -> int:
        """Trials of `suite` at these sizes (printed by the workflow; `evaluation.trials` makes them)."""
        counts = {
            "goal_empty": self.goal_trials,
            "goal_cylinders": self.goal_trials,
            "obstacles": (len(self.static_counts) + len(self.dynamic_counts)) * self.obstacle_trials,
            "spath": self.spath_paths * self.spath_starts,
            "configs": 5 * self.config_trials,
            "teams": len(self.team_sizes) * self.team_episodes,
        }
        return counts[check_choice(suite, counts, "suite")]


class BudgetOverride(StrictModel):
    """Per budget level, changes to the filter, DMPC and evaluation blocks."""

    filter: dict[str, Any] = Field(default_factory=dict)
    dmpc: dict[str, Any] = Field(default_factory=dict)
    evaluation: dict[str, Any] = Field(default_factory=dict)


class Ch4Config(StrictModel):
    """The whole chapter-4 YAML."""

    env: dict[str, Any] = Field(default_factory=dict)
    filter: dict[str, Any] = Field(default_factory=dict)
    dmpc: dict[str, Any] = Field(default_factory=dict)
    mpc_deviation_weight: float = Field(5.0, ge=0)
    agents: dict[Literal["masac", "maddpg"], dict[str, Any]] = Field(default_factory=dict)
    stages: dict[str, StageConfig]
    methods: dict[str, MethodConfig]
    evaluation: EvaluationConfig = Field(default_factory=EvaluationConfig)
    budget_overrides: dict[str, BudgetOverride] = Field(default_factory=dict)
    palette: dict[str, str] = Field(default_factory=dict)

    @model_validator(mode="after")
    def _references(self) -> Ch4Config:
        for name, stage in self.stages.items():
            if stage.init_from is not None and stage.init_from not in self.stages:
                raise ValueError(f"stage '{name}': init_from '{stage.init_from}' is not a stage")
        for name, method in self.methods.items():
            src = method.policy_from
            if src is not None and (src not in self.methods or not self.methods[src].trained):
                raise ValueError(f"method '{name}': policy_from '{src}' is not a trained method")
        return self

    def method(self, name: str) -> MethodConfig:
        return self.methods[check_choice(name, self.methods, "method")]

    def trained_method(self, name: str) -> MethodConfig:
        """A method that trains an agent (MASAC or MADDPG, not DMPC or a re-evaluation); errors list them."""
        m = self.method(name)
        if not m.trained:
            valid = [k for k, v in self.methods.items() if v.trained]
            raise ValueError(f"method '{name}' is not trained; valid: {valid}")
        return m

    def stage(self, name: str) -> StageConfig:
        return self.stages[check_choice(name, self.stages, "stage")]

    @property
    def final_stage(self) -> str:
        """The stage the tests evaluate: the last one listed (stage 2, with obstacles)."""
        return list(self.stages)[-1]

    def for_budget(self, budget: str) -> Ch4Config:
        """This config with the budget level's filter / DMPC / evaluation overrides applied."""
        over = self.budget_overrides.get(budget)
        if over is None:
            return self
        data = self.model_dump()
        for key in ("filter", "dmpc", "evaluation"):
            data[key] = deep_merge(data[key], getattr(over, key))
        return parse(Ch4Config, data, f"chapter-4 config at budget '{budget}'")


def load_config(path: str | Path = DEFAULT_CONFIG) -> Ch4Config:
    return parse(Ch4Config, load_yaml(path), str(path))

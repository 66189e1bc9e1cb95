"""Settings that could not take effect are errors: typo'd task names, conflicting keys, impossible
budgets; and a command-line budget override is what the run trains with."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml
from conftest import snakemake

from chapters.ch6_regulator.config import load_config, resolve_method
from chapters.common.budget import Budget, check_task_names, load_workflow_config
from chapters.common.config import ConfigError, parse_overrides

REPO = Path(__file__).resolve().parents[1]
BASE = dict(total_timesteps=300, seeds=[0], learning_starts=0, log_every=50, eval_every=100,
            eval_episodes=1, checkpoint_every=100)  # fmt: skip


@pytest.mark.parametrize("field", ["max_episode_steps", "buffer_size"])
@pytest.mark.parametrize("value", [0, -1])
def test_impossible_budget_values_are_rejected(field: str, value: int) -> None:
    with pytest.raises(ValueError, match=field):
        Budget(**BASE, **{field: value})


def _workflow(**ch6_smoke: object) -> dict:
    cfg = yaml.safe_load((REPO / "workflow" / "config.yaml").read_text())
    cfg["chapters"]["ch6"]["budgets"]["smoke"].update(ch6_smoke)
    return cfg


def test_a_task_override_for_no_task_is_an_error() -> None:
    cfg = load_workflow_config(_workflow(task_overrides={"CSTRR": {"total_timesteps": 10}}))
    with pytest.raises(ConfigError, match=r"'CSTRR' \(valid: Ant, CSTR\)"):
        check_task_names(dict(cfg.chapters["ch6"].budgets), ["CSTR", "Ant"], "ch6")


def test_figure_names_are_checked() -> None:
    cfg = load_workflow_config(_workflow())
    ch6 = cfg.chapters["ch6"]
    with pytest.raises(ConfigError, match=r"method in ch6\.figures\.fig6_3\.methods"):
        ch6.check_names("ch6", ["sac_reg"], ["Ant", "HalfCheetah", "Swimmer", "Walker2d", "Humanoid"])


@pytest.mark.parametrize(
    ("section", "bad"),
    [("tasks", {"CSTRR": {"scale_obs": True}}), ("presets", {"code": {"description": "x",
                                                                     "per_task": {"Humanoidd": {}}}})],
)  # fmt: skip
def test_method_config_task_names_are_checked(tmp_path: Path, section: str, bad: dict) -> None:
    data = yaml.safe_load((REPO / "chapters/ch6_regulator/configs/ch6.yaml").read_text())
    data[section] = bad
    path = tmp_path / "ch6.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match=r"CSTRR|Humanoidd"):
        load_config(path)


@pytest.mark.parametrize(
    ("override", "match"),
    [("sb3.beta=99", "conflicts with regulator.beta"), ("sb3.learning_starts=5", "budget's learning_starts"),
     ("sb3.policy_kwargs={}", "policy.net_arch")],
)  # fmt: skip
def test_sb3_keys_that_another_setting_owns_are_errors(override: str, match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        resolve_method(load_config(), "sac_reg", overrides=parse_overrides([override]))


@pytest.mark.parametrize(
    "config",
    [
        'chapters={"ch6": {"budgets": {"smoke": {"task_overrides": {"CSTRR": {"total_timesteps": 10}}}}}}',
        'chapters={"ch6": {"figures": {"fig6_3": {"methods": ["sac_regg"]}}}}',
        'chapters={"ch6": {"figures": {"fig6_5": {"variants": ["regulator.lamm=0.1"]}}}}',
    ],
)
def test_a_typo_fails_the_dry_run(tmp_path: Path, config: str) -> None:
    proc = snakemake("-n", "ch6", "--config", "budget=smoke", config, cwd=tmp_path)
    assert proc.returncode != 0
    assert any(s in proc.stdout + proc.stderr for s in ("CSTRR", "sac_regg", "lamm"))


@pytest.mark.slow
def test_a_command_line_budget_override_is_what_the_run_trains(tmp_path: Path) -> None:
    target = "results/smoke/ch6/runs/Ant/ppo_pid/seed0/train.csv"
    over = ('chapters={"ch6": {"budgets": {"smoke": {"total_timesteps": 200, "log_every": 50,'
            ' "eval_every": 100, "checkpoint_every": 100}}}}')  # fmt: skip
    proc = snakemake(target, "-c1", "--config", "budget=smoke", over, cwd=tmp_path)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert "200 env steps" in proc.stdout + proc.stderr  # what snakemake reports ...
    prov = json.loads((tmp_path / target).with_name("provenance.json").read_text())
    assert prov["total_timesteps"] == 200 and prov["budget_settings"]["total_timesteps"] == 200  # ... it did

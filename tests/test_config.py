"""Configs fail loudly: the bad key, method, task or budget is named and the valid ones are listed."""

from __future__ import annotations

import pytest
import yaml

from chapters.ch6_regulator.config import load_config, resolve_method
from chapters.ch6_regulator.methods import ALGOS
from chapters.ch6_regulator.tasks import task_env_id
from chapters.common.budget import load_budget, load_workflow_config
from chapters.common.config import ConfigError, parse_overrides

WORKFLOW = "workflow/config.yaml"


def test_shipped_configs_load() -> None:
    cfg = load_config()
    for method in cfg.methods:
        resolve_method(cfg, method, algos=ALGOS)
    wf = load_workflow_config(WORKFLOW)
    for spec in wf.chapters["ch6"].figures.values():
        for method in spec.methods:
            resolve_method(cfg, method, algos=ALGOS)
        for task in spec.tasks:
            task_env_id(task)
    assert set(wf.chapters["ch6"].budgets) == {"smoke", "quick", "evidence", "paper"}
    paper = wf.chapters["ch6"].budgets["paper"]
    assert paper.total_timesteps == 1_000_000 and paper.seeds == [0, 1, 2]


def test_thesis_defaults_and_code_preset() -> None:
    cfg = load_config()
    reg = resolve_method(cfg, "sac_reg").regulator
    assert (reg.beta, reg.lam, reg.cost_gamma, reg.target_agg) == (10.0, 0.0015, 0.99, "max")
    code = resolve_method(cfg, "sac_reg", task="Ant", preset="code").regulator
    assert (code.beta, code.lam, code.cost_gamma, code.cost_clip, code.target_agg) == (
        20,
        0.01,
        0.9,
        10,
        "min",
    )
    assert resolve_method(cfg, "sac_reg", task="Humanoid", preset="code").regulator.lam == 0.15


def test_unknown_names_are_listed() -> None:
    cfg = load_config()
    with pytest.raises(ConfigError, match=r"unknown method 'sac_regg' \(valid: .*sac_reg.*td3_reg"):
        resolve_method(cfg, "sac_regg")
    with pytest.raises(ConfigError, match=r"unknown preset 'paperish' \(valid: code\)"):
        resolve_method(cfg, "sac_reg", preset="paperish")
    with pytest.raises(ConfigError, match=r"unknown task 'Cheetah' \(valid: .*HalfCheetah"):
        task_env_id("Cheetah")
    with pytest.raises(ConfigError, match=r"unknown budget 'huge' \(valid: smoke, quick, evidence, paper\)"):
        load_budget(WORKFLOW, "ch6", "huge")


def test_unknown_keys_are_named_with_the_valid_ones(tmp_path) -> None:
    cfg = load_config()
    with pytest.raises(ConfigError, match=r"unknown key 'regulator.betta' \(valid keys here: .*beta.*lam"):
        resolve_method(cfg, "sac_reg", overrides=parse_overrides(["regulator.betta=3"]))
    with pytest.raises(
        ConfigError, match=r"unknown sb3 keys \['batchsize'\] for SACReg \(valid: .*batch_size"
    ):
        resolve_method(cfg, "sac_reg", overrides={"sb3": {"batchsize": 3}}, algos=ALGOS)
    raw = yaml.safe_load(open(WORKFLOW))
    raw["chapters"]["ch6"]["budgets"]["smoke"]["total_steps"] = 5
    with pytest.raises(
        ConfigError, match=r"unknown key 'chapters.ch6.budgets.smoke.total_steps' \(valid keys"
    ):
        load_workflow_config(raw)
    raw = yaml.safe_load(open(WORKFLOW))
    raw["budget"] = "medium"
    with pytest.raises(ConfigError, match="budget"):
        load_workflow_config(raw)


def test_overrides_parse_yaml_values() -> None:
    assert parse_overrides(["regulator.lam=1e-5", "sb3.batch_size=128", "label=x"]) == {
        "regulator": {"lam": 1e-5},
        "sb3": {"batch_size": 128},
        "label": "x",
    }
    with pytest.raises(ConfigError, match=r"key\.sub=value"):
        parse_overrides(["lam"])


def test_every_configured_method_builds_on_a_smoke_budget(tiny_budget) -> None:
    import gymnasium as gym

    from chapters.ch6_regulator.methods import build_model, prepare_env

    cfg = load_config()
    for method in cfg.methods:
        resolved = resolve_method(cfg, method, algos=ALGOS)
        model = build_model(resolved, prepare_env(resolved, gym.make("SpeedLimit1D-v0")), 0, tiny_budget)
        if hasattr(model, "n_steps"):
            assert model.n_steps <= tiny_budget.total_timesteps
        else:
            assert model.learning_starts == tiny_budget.learning_starts


@pytest.mark.parametrize(
    ("text", "line", "column"),
    [
        ("chapters:\n  ch6:\n    budgets: [smoke\n", 4, 1),  # an unclosed flow sequence
        ("budget: quick\n  seeds: [0]\n", 2, 8),  # a mapping value where none is allowed
        ("a: 1\n\tb: 2\n", 2, 1),  # a tab
    ],
)
def test_a_yaml_syntax_error_names_file_line_and_column(tmp_path, text, line, column) -> None:
    """A broken chapter config or --budget-file: a ConfigError `file:line:column`, no PyYAML traceback."""
    bad = tmp_path / "bad.yaml"
    bad.write_text(text)
    with pytest.raises(ConfigError, match=rf"^{bad}:{line}:{column}: YAML syntax error: ") as err:
        load_budget(bad, "ch6", "smoke")
    assert "Traceback" not in str(err.value)
    with pytest.raises(ConfigError, match=rf"^{bad}:{line}:{column}: YAML syntax error"):
        load_config(bad)

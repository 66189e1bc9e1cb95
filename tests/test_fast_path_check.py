"""The fast path's same-math self-check and fallback (issue 33): a compiled step that computes the eager
step's gradients passes; a backend that raises, a step with a wrong gradient, and a step that reuses its
batch each fail the check, and training goes on eagerly with the reason recorded."""

from __future__ import annotations

import gymnasium as gym
import pytest
import torch as th

from chapters.ch6_regulator import SACReg
from chapters.ch6_regulator.fast_path import FastSACRegTrainer, detach, enable_fast_path
from chapters.common.step_check import SAME_MATH_RTOL, compare, max_rel_diff


def _model() -> SACReg:
    model = SACReg("MlpPolicy", gym.make("SpeedLimit1D-v0"), learning_starts=100, seed=0, batch_size=64,
                   policy_kwargs={"net_arch": [32, 32]})  # fmt: skip
    model.learn(100)  # warm-up only: fills the buffer
    return model


def _snapshot(model: SACReg) -> dict[str, th.Tensor]:
    return {k: v.detach().clone() for k, v in model.policy.state_dict().items()}


def _raising_backend(gm, example_inputs):
    raise RuntimeError("backend exploded")


def test_max_rel_diff_and_compare() -> None:
    g = {"actor": [th.tensor([1.0, -2.0]), th.zeros(2)]}
    assert max_rel_diff(g["actor"], g["actor"]) == 0.0
    off = {"actor": [th.tensor([1.0, -2.02]), th.zeros(2)]}
    assert max_rel_diff(off["actor"], g["actor"]) == pytest.approx(0.01)
    loss = th.tensor([1.0, 2.0])
    assert compare(g, g, loss, loss, off).passed
    failed = compare(g, off, loss, loss, off)
    assert not failed.passed and "gradients differ" in failed.reason and "actor" in failed.reason
    assert "same batch" in compare(g, g, loss, loss, g).reason


@pytest.mark.slow
def test_compiled_step_passes_the_check_and_leaves_the_model_as_found() -> None:
    model = _model()
    trainer = enable_fast_path(model, True, compile=True, backend="aot_eager")
    before = _snapshot(model)
    check = trainer.check_same_math(64)
    assert check.passed, check.reason
    assert check.grad_rel_diff <= SAME_MATH_RTOL and check.replays_distinct
    assert set(check.per_optimizer) == {"actor", "critic", "cost", "regulator", "ent"}
    after = _snapshot(model)
    assert all(th.equal(before[k], after[k]) for k in before)  # the check moved nothing
    model.learn(50, reset_num_timesteps=False)
    assert trainer.check is not None and trainer.check.passed and trainer.fallback is None
    assert trainer.compile and trainer.report()["same_math"]["passed"]
    detach(model)


def _train_with(trainer: FastSACRegTrainer, model: SACReg) -> None:
    with pytest.warns(UserWarning, match="running the step eagerly"):
        model.learn(50, reset_num_timesteps=False)
    assert not trainer.accelerated  # eager from now on, and the run went on
    assert model.num_timesteps == 150


def test_a_backend_that_raises_falls_back_to_eager() -> None:
    model = _model()
    trainer = enable_fast_path(model, True, compile=True, backend=_raising_backend)
    _train_with(trainer, model)
    assert "backend exploded" in trainer.fallback and "same-math check failed" in trainer.fallback
    assert "fell back to eager" in trainer.describe() and not trainer.report()["same_math"]["passed"]


def test_a_step_with_a_wrong_gradient_falls_back_to_eager() -> None:
    model = _model()
    trainer = enable_fast_path(model, True, compile=True, backend="aot_eager")

    def wrong(update_targets: bool, batch_size: int) -> None:  # 1 % off in one critic tensor
        trainer.sample_and_step(update_targets, batch_size)
        trainer.opt["critic"].exp_avg[0].mul_(1.01)

    trainer._accelerated_step = wrong
    _train_with(trainer, model)
    assert "gradients differ" in trainer.fallback and "critic" in trainer.fallback


def test_a_step_that_reuses_its_batch_falls_back_to_eager() -> None:
    model = _model()
    trainer = enable_fast_path(model, True, compile=True, backend="aot_eager")
    frozen_rng = th.random.get_rng_state()

    def replayed(update_targets: bool, batch_size: int) -> None:  # same indices and noise every call
        th.random.set_rng_state(frozen_rng)
        trainer.sample_and_step(update_targets, batch_size)

    trainer._accelerated_step = replayed
    _train_with(trainer, model)
    assert "same batch" in trainer.fallback


def test_a_compile_error_after_the_check_falls_back_too() -> None:
    model = _model()
    trainer = enable_fast_path(model, True, compile=True, backend="aot_eager", self_check=False)
    calls = {"n": 0}
    real = trainer._accelerated_step

    def later_failure(update_targets: bool, batch_size: int) -> None:
        calls["n"] += 1
        if calls["n"] == 10:
            raise RuntimeError("recompile failed")
        real(update_targets, batch_size)

    trainer._accelerated_step = later_failure
    _train_with(trainer, model)
    assert trainer.fallback == "RuntimeError: recompile failed"


def test_the_segment_records_the_check_and_a_fallback(tmp_path, tiny_budget) -> None:
    """provenance.json: each segment's `end` says which path trained, the check and any fallback."""
    import json

    from chapters.common.training import train_run

    def make(env):
        model = SACReg("MlpPolicy", env, learning_starts=tiny_budget.learning_starts, seed=0, batch_size=32,
                       policy_kwargs={"net_arch": [16]})  # fmt: skip
        return model

    def prepare(model):
        enable_fast_path(model, True, compile=True, backend=_raising_backend)
        return {"fast": True}

    with pytest.warns(UserWarning, match="running the step eagerly"):
        train_run(tmp_path / "run", config={"method": "sac_reg"}, budget=tiny_budget, budget_name="smoke",
                  seed=0, make_model=make, algo_class=SACReg, env=gym.make("SpeedLimit1D-v0"),
                  eval_env=gym.make("SpeedLimit1D-v0"), device="cpu", progress=False,
                  prepare_model=prepare)  # fmt: skip
    segment = json.loads((tmp_path / "run" / "provenance.json").read_text())["segments"][0]
    assert segment["prepared"] == {"fast": True}
    end = segment["end"]
    assert "fell back to eager" in end["fast_path"] and "backend exploded" in end["fallback"]
    assert end["same_math"]["passed"] is False


def test_compile_auto_on_a_cpu_times_both_and_keeps_the_faster() -> None:
    model = _model()
    trainer = enable_fast_path(model, True, compile="auto", backend="aot_eager")
    assert trainer.compile and trainer.compile_auto
    before = _snapshot(model)
    choice = trainer.choose_compile(64)
    assert all(th.equal(v, _snapshot(model)[k]) for k, v in before.items())  # the timing moved nothing
    assert choice["compiled"] == (choice["compiled_ms"] < choice["eager_ms"])

    slow = trainer._accelerated_step

    def slower(update_targets: bool, batch_size: int) -> None:  # a compiled step that does not pay
        import time

        time.sleep(0.05)
        slow(update_targets, batch_size)

    trainer._accelerated_step = slower
    model.learn(20, reset_num_timesteps=False)
    assert trainer.compile_choice["compiled"] is False and not trainer.compile
    assert "eager was faster" in trainer.describe()
    assert trainer.report()["compile_choice"]["compiled_ms"] > 50 and trainer.fallback is None


def test_compile_true_without_the_fast_path_is_an_error() -> None:
    from chapters.ch6_regulator.train import fast_path_record

    with pytest.raises(
        ValueError, match="compile: true compiles the fast path's step, but the fast path is off"
    ):
        fast_path_record(_model(), "auto", True)  # CPU: fast 'auto' is off
    assert fast_path_record(_model(), "auto", "auto")["fast_path"] == "off (eager SB3 path)"
    with pytest.raises(ValueError, match="unknown compile 'yes'"):
        enable_fast_path(_model(), True, compile="yes")

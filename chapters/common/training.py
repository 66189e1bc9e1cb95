"""Run one SB3 training job into a run directory: resumable, interrupt-safe, with provenance.

Chapters build the env and the model; this module owns everything around `learn()`.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.logger import Logger
from stable_baselines3.common.on_policy_algorithm import OnPolicyAlgorithm
from stable_baselines3.common.vec_env import VecEnv

from chapters.common.budget import Budget
from chapters.common.progress import ProgressBar
from chapters.common.provenance import provenance_record, write_json_atomic
from chapters.common.run_session import RunSession
from chapters.common.safety_logger import CKPT_BUFFER, CKPT_MODEL, CheckpointExtras, SafetyLogger


def quiet_sb3_logger() -> Logger:
    """An SB3 logger that records values but writes nothing.

    SB3's default for `verbose=0` goes through `configure()`, which leaves an empty `/tmp/SB3-<time>`
    folder behind for every `learn()` call; our runs log through `SafetyLogger` instead.
    """
    return Logger(folder=None, output_formats=[])


def train_run(
    run_root: str | Path,
    config: dict[str, Any],
    budget: Budget,
    budget_name: str,
    seed: int,
    make_model: Callable[[VecEnv | gym.Env], BaseAlgorithm],
    algo_class: type[BaseAlgorithm],
    env: VecEnv | gym.Env,
    eval_env: gym.Env | None,
    device: str = "auto",
    progress: bool = True,
    extras: CheckpointExtras | None = None,
    max_runtime_s: float | None = None,
    prepare_model: Callable[[BaseAlgorithm], dict[str, Any] | None] | None = None,
    final_outputs: Callable[[], dict[str, Callable[[Path], None]]] | None = None,
) -> BaseAlgorithm:
    """Train (or resume) one run and write `train.csv`, `model.zip`, `provenance.json` at the end.

    The run's `RunSession` locks the directory, checkpoints atomically, records every segment's code and
    ends a segment after `max_runtime_s` (raising `SegmentEnd` after a checkpoint). A checkpoint whose
    config hash matches is resumed; one from a different config is discarded. SIGTERM (and the death of
    the workflow that started the job) saves a checkpoint before the process exits. `extras` checkpoints
    state outside the model (e.g. chapter 5's supervisor in the env) alongside it. On-policy methods stop
    at exactly `budget.total_timesteps` env steps, like the off-policy ones. `prepare_model` runs on the
    new or resumed model before training (e.g. attaching chapter 6's GPU fast path); what it returns is
    recorded in the segment's entry of `segments.jsonl` (and so in `provenance.json`), and so is, under
    `end`, what a model's `training_report()` returns after training (if it has one). `final_outputs`
    names the run's further outputs (`file name -> write(path)`, e.g. chapter 5's `shield.json`), written
    with the model and the log by `RunSession.finalise`, so the run completes all at once or visibly not.
    """
    with RunSession(run_root, config, max_runtime_s=max_runtime_s) as session:
        return _train(session, config, budget, budget_name, seed, make_model, algo_class, env, eval_env,
                      device, progress, extras, prepare_model, final_outputs)  # fmt: skip


def _train(
    session: RunSession,
    config: dict[str, Any],
    budget: Budget,
    budget_name: str,
    seed: int,
    make_model: Callable[[VecEnv | gym.Env], BaseAlgorithm],
    algo_class: type[BaseAlgorithm],
    env: VecEnv | gym.Env,
    eval_env: gym.Env | None,
    device: str,
    progress: bool,
    extras: CheckpointExtras | None,
    prepare_model: Callable[[BaseAlgorithm], dict[str, Any] | None] | None = None,
    final_outputs: Callable[[], dict[str, Callable[[Path], None]]] | None = None,
) -> BaseAlgorithm:
    run = session.run.make()
    chash = session.config_hash
    write_json_atomic(
        run.config, {"config": config, "config_hash": chash, "seed": seed, "budget": budget_name}
    )
    on_policy = issubclass(algo_class, OnPolicyAlgorithm)
    logger = SafetyLogger(
        run,
        log_every=budget.log_every,
        eval_every=budget.eval_every,
        eval_episodes=budget.eval_episodes,
        checkpoint_every=budget.checkpoint_every,
        eval_env=eval_env,
        eval_seed=10_000 + seed,
        extras=extras,
        session=session,
        total_timesteps=budget.total_timesteps,
        stop_at_total=on_policy,
    )

    def load(ckpt: Path, state: dict[str, Any]) -> BaseAlgorithm:
        model = algo_class.load(ckpt / CKPT_MODEL, env=env, device=device)
        if (ckpt / CKPT_BUFFER).is_file() and hasattr(model, "load_replay_buffer"):
            model.load_replay_buffer(ckpt / CKPT_BUFFER)
        if extras is not None:
            extras.load_extras(ckpt)
        return model

    resumed = session.resume(load)
    if resumed is not None:
        model, state = resumed
        logger.restore(state)
        resumed_from: int | None = int(state["step"])
    else:
        model, resumed_from = make_model(env), None
    prepared = prepare_model(model) if prepare_model is not None else None
    session.begin_segment(resumed_from or 0, **({"prepared": prepared} if prepared else {}))

    if model.verbose == 0 and model.tensorboard_log is None:  # nothing for SB3 to write: no temp folder
        model.set_logger(quiet_sb3_logger())
    remaining = budget.total_timesteps - model.num_timesteps
    callbacks: list[Any] = [logger]
    if progress:
        callbacks.append(ProgressBar(budget.total_timesteps, desc=run.root.as_posix()))
    t0 = time.time()
    try:
        if remaining > 0:
            model.learn(
                remaining, callback=callbacks, reset_num_timesteps=resumed_from is None, log_interval=None
            )
    except KeyboardInterrupt:
        logger.save_checkpoint()
        raise
    finally:  # what the segment ran with, found out while training (e.g. chapter 6's step self-check)
        report = getattr(model, "training_report", None)
        if callable(report):
            session.end_segment(**report())

    outputs: dict[str, Callable[[Path], None]] = {run.model.name: model.save}
    if final_outputs is not None:
        outputs.update(final_outputs())
    session.finalise(
        outputs,
        provenance_record(
            config,
            seed=seed,
            budget=budget_name,
            budget_settings=budget.model_dump(),
            total_timesteps=int(model.num_timesteps),
            resumed_from=resumed_from,
            wall_time_s=logger.state()["wall_time"],
            wall_time_this_process_s=time.time() - t0,
            device=str(model.device),
            **session.provenance_extra(),
        ),
    )
    return model

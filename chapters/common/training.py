"""Run one SB3 training job into a run directory: resumable, interrupt-safe, with provenance.

Chapters build the env and the model; this module owns everything around `learn()`.
"""

from __future__ import annotations

import shutil
import signal
import time
from collections.abc import Callable
from pathlib import Path
from types import FrameType
from typing import Any

import gymnasium as gym
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.logger import Logger
from stable_baselines3.common.vec_env import VecEnv

from chapters.common.budget import Budget
from chapters.common.progress import ProgressBar
from chapters.common.provenance import config_hash, provenance_record, write_json_atomic
from chapters.common.run_dir import RunDir
from chapters.common.safety_logger import CheckpointExtras, SafetyLogger, read_state


def _raise_interrupt(signum: int, frame: FrameType | None) -> None:
    raise KeyboardInterrupt(f"signal {signum}")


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
) -> BaseAlgorithm:
    """Train (or resume) one run and write `train.csv`, `model.zip`, `provenance.json` at the end.

    A checkpoint whose config hash matches is resumed; one from a different config is discarded.
    SIGINT/SIGTERM save a checkpoint before the process exits, so an interrupted run loses nothing.
    `extras` checkpoints state outside the model (e.g. chapter 5's supervisor in the env) alongside it.
    """
    run = RunDir(Path(run_root)).make()
    chash = config_hash(config)
    write_json_atomic(
        run.config, {"config": config, "config_hash": chash, "seed": seed, "budget": budget_name}
    )

    logger = SafetyLogger(
        run,
        log_every=budget.log_every,
        eval_every=budget.eval_every,
        eval_episodes=budget.eval_episodes,
        checkpoint_every=budget.checkpoint_every,
        eval_env=eval_env,
        eval_seed=10_000 + seed,
        state_extra={"config_hash": chash},
        extras=extras,
    )
    state = read_state(run.ckpt_state)
    resumed_from = None
    if state is not None and state.get("config_hash") == chash and run.ckpt_model.is_file():
        model = algo_class.load(run.ckpt_model, env=env, device=device)
        if run.ckpt_buffer.is_file() and hasattr(model, "load_replay_buffer"):
            model.load_replay_buffer(run.ckpt_buffer)
        logger.restore(state)
        if extras is not None:
            extras.load_extras(run.ckpt)
        resumed_from = int(state["step"])
    else:
        shutil.rmtree(run.ckpt, ignore_errors=True)
        run.partial_log.unlink(missing_ok=True)
        run.make()
        model = make_model(env)

    if model.verbose == 0 and model.tensorboard_log is None:  # nothing for SB3 to write: no temp folder
        model.set_logger(quiet_sb3_logger())
    remaining = budget.total_timesteps - model.num_timesteps
    callbacks: list[Any] = [logger]
    if progress:
        callbacks.append(ProgressBar(budget.total_timesteps, desc=Path(run_root).as_posix()))
    old = {s: signal.signal(s, _raise_interrupt) for s in (signal.SIGTERM,)}
    t0 = time.time()
    try:
        if remaining > 0:
            model.learn(
                remaining, callback=callbacks, reset_num_timesteps=resumed_from is None, log_interval=None
            )
    except KeyboardInterrupt:
        logger.save_checkpoint()
        raise
    finally:
        for s, handler in old.items():
            signal.signal(s, handler)

    tmp_model = run.root / "model.tmp.zip"
    model.save(tmp_model)
    tmp_model.replace(run.model)
    run.partial_log.replace(run.log)
    write_json_atomic(
        run.provenance,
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
        ),
    )
    shutil.rmtree(run.ckpt, ignore_errors=True)
    return model

r"""Entry point: train one chapter-4 run (method x stage x seed), episode by episode, resumable.

    python -m chapters.ch4_formation.train --method ours --stage stage1 --seed 0 --budget quick \
        --budget-file workflow/config.yaml --out results/quick/ch4/runs/stage1/ours/seed0
    python -m chapters.ch4_formation.train --method ours --stage stage2 --seed 0 ... \
        --init results/quick/ch4/runs/stage1/ours/seed0/model.pt   # Sec. 4.6.2: stage 2 starts from stage 1

One CSV row per episode (Fig. 4.5: formation error and goals per episode; Fig. 4.6: the MPC-deviation
penalty). The replay buffer stores the RL action, the observation carries the executed one (Sec. 4.6.1).
A checkpoint (agent, replay buffer, counters) is written every `checkpoint_every` steps at an episode end
and on SIGTERM / Ctrl-C; a rerun with the same config resumes from it.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from chapters.ch4_formation.config import DEFAULT_CONFIG, Ch4Config, load_config
from chapters.ch4_formation.methods import AGENTS, make_agent, make_env
from chapters.common.budget import Budget
from chapters.common.cli import budget_from, max_runtime_s, run_entry, train_parser
from chapters.common.csvlog import CSVLog
from chapters.common.device import limit_cpu_threads
from chapters.common.provenance import json_writer, provenance_record, write_json_atomic
from chapters.common.run_session import RunSession, SegmentEnd
from chapters.common.seeding import set_global_seed

MODEL, REPLAY = "model.pt", "replay.npz"


@dataclass
class EpisodeStats:
    """Sums over one episode, turned into one CSV row at its end."""

    length: int = 0
    reward: float = 0.0
    goals: int = 0
    formation_error: float = 0.0
    mpc_penalty: float = 0.0
    filter_failures: int = 0
    last_update: dict[str, float] = field(default_factory=dict)

    def add(self, info: dict[str, Any], update: dict[str, float]) -> None:
        self.length += 1
        self.reward += float(np.mean(info["agent_rewards"]))
        self.goals += int(bool(info["goal_reached"]))
        self.formation_error += float(info["formation_error"])
        self.mpc_penalty += float(np.mean(info["mpc_penalty"]))
        self.filter_failures += int(info["filter_failures"])
        if update:
            self.last_update = update

    def row(self, step: int, episode: int, info: dict[str, Any], truncated: bool, wall: float) -> dict:
        n = max(self.length, 1)
        u = self.last_update
        return {
            "step": step,
            "episode": episode,
            "length": self.length,
            "return": self.reward,
            "goals": self.goals,
            "collision": int(bool(info.get("collision", False))),
            "stuck": int(bool(info.get("stuck", False))),
            "truncated": int(truncated),
            "formation_error": self.formation_error / n,
            "mpc_penalty": self.mpc_penalty / n,
            "filter_failures": self.filter_failures,
            "critic_loss": u.get("critic_loss"),
            "actor_loss": u.get("actor_loss"),
            "alpha": u.get("alpha"),
            "wall_time": wall,
        }


def train(
    out: str | Path,
    cfg: Ch4Config,
    method: str,
    stage: str,
    seed: int,
    budget: Budget,
    budget_name: str,
    init: str | Path | None = None,
    progress: bool = True,
    max_runtime_s: float | None = None,
) -> dict[str, Any]:
    """Train (or resume) one run; writes `train.csv`, `model.pt`, `filter.json`, `provenance.json`.

    The run directory is handled by the core's `RunSession` (lock, atomic checkpoints, per-segment
    provenance, segment time limit), exactly as for the SB3 chapters."""
    m, st = cfg.trained_method(method), cfg.stage(stage)
    config = {
        "chapter": "ch4",
        "method": method,
        "stage": stage,
        "scenario": st.scenario,
        "method_config": m.model_dump(),
        "env": cfg.env,
        "filter": cfg.filter if m.train_filter else None,
        "agents": cfg.agents.get(m.algo, {}),  # type: ignore[call-overload]
        "mpc_deviation_weight": cfg.mpc_deviation_weight,
        "init": str(init) if init else None,
        "budget": budget_name,
        "budget_settings": budget.model_dump(),
        "seed": seed,
    }
    with RunSession(out, config, max_runtime_s=max_runtime_s) as session:
        return _train(session, cfg, m, st, config, seed, budget, budget_name, init, progress)


def _train(
    session: RunSession,
    cfg: Ch4Config,
    m: Any,
    st: Any,
    config: dict[str, Any],
    seed: int,
    budget: Budget,
    budget_name: str,
    init: str | Path | None,
    progress: bool,
) -> dict[str, Any]:
    run = session.run.make()
    chash = session.config_hash
    write_json_atomic(
        run.config, {"config": config, "config_hash": chash, "seed": seed, "budget": budget_name}
    )
    set_global_seed(seed)
    env = make_env(cfg, st.scenario, m.train_filter, max_steps=budget.max_episode_steps)

    def load(ckpt: Path, state: dict[str, Any]) -> Any:
        agent = AGENTS[m.algo].load(ckpt / MODEL, device="cpu")  # type: ignore[index]
        agent.load_replay(ckpt / REPLAY)
        return agent

    resumed = session.resume(load)
    log = CSVLog(run.partial_log)
    if resumed is not None:
        agent, state = resumed
        log.truncate_after(int(state["step"]))
        step, episode, wall0 = int(state["step"]), int(state["episode"]), float(state["wall_time"])
        resumed_from: int | None = step
    else:
        if init is not None:  # Sec. 4.6.2: stage 2 continues the stage-1 policy with a fresh buffer
            agent = AGENTS[m.algo].load(init, device="cpu")  # type: ignore[index]
            agent.reset_replay(budget.buffer_size, budget.learning_starts)
        else:
            agent = make_agent(cfg, config["method"], seed, budget.buffer_size, budget.learning_starts)
        step, episode, wall0, resumed_from = 0, 0, 0.0, None
    session.begin_segment(step)

    rng = np.random.default_rng(seed + 7919 * episode)  # warm-up actions; reseeded by episode on resume
    space = env.action_space
    max_episodes = budget.total_episodes or np.inf
    bar = tqdm(
        total=budget.total_timesteps, initial=step, disable=not progress, desc=str(run.root), unit="step"
    )
    t0 = time.time()
    last_ckpt = step

    def counters() -> dict[str, Any]:
        return {"step": step, "episode": episode, "wall_time": wall0 + time.time() - t0}

    def checkpoint() -> None:
        def write(directory: Path) -> None:
            agent.save(directory / MODEL)
            agent.save_replay(directory / REPLAY)

        session.save_checkpoint(write, counters())

    try:
        while step < budget.total_timesteps and episode < max_episodes:
            obs, _ = env.reset(seed=seed * 100_003 + episode)
            stats, done, truncated, info = EpisodeStats(), False, False, {}
            while not done and step < budget.total_timesteps:
                if init is None and step < budget.learning_starts:
                    low, high = space.low, space.high
                    action = rng.uniform(low, high).astype(np.float32)
                else:
                    action = agent.act(obs, deterministic=False)
                next_obs, _, terminated, truncated, info = env.step(action)
                # per-robot termination (the env's agent_dones, Sec. 4.4.1): a robot whose own collision or
                # stuck rule did not fire bootstraps through the episode end, as on a truncation
                dones = info["agent_dones"]
                agent.store(obs, action, info["agent_rewards"], next_obs, dones)
                update = agent.update()
                stats.add(info, update)
                obs, step, done = next_obs, step + 1, terminated or truncated
                bar.update(1)
            episode += 1
            log.write(stats.row(step, episode, info, bool(truncated or not done), counters()["wall_time"]))
            if step - last_ckpt >= budget.checkpoint_every:
                checkpoint()
                last_ckpt = step
            if session.deadline_reached() and step < budget.total_timesteps and episode < max_episodes:
                checkpoint()  # at an episode end, so the resumed run starts a fresh episode as this one would
                raise SegmentEnd(step, budget.total_timesteps)
    except KeyboardInterrupt:
        checkpoint()
        raise
    finally:
        bar.close()

    times = np.asarray(env.solve_times_ms, dtype=float)
    filter_stats = {
        "enabled": env.safety_filter is not None,
        "failures": env.filter_failures,
        "solves": int(times.size),
        "median_ms": float(np.median(times)) if times.size else None,
        "p95_ms": float(np.percentile(times, 95)) if times.size else None,
    }
    record = provenance_record(
        config,
        seed=seed,
        budget=budget_name,
        budget_settings=budget.model_dump(),
        total_timesteps=step,
        episodes=episode,
        resumed_from=resumed_from,
        wall_time_s=counters()["wall_time"],
        filter=filter_stats,
        **session.provenance_extra(),
    )
    session.finalise({MODEL: agent.save, "filter.json": json_writer(filter_stats)}, record)
    return record


def main(argv: list[str] | None = None) -> None:
    p = train_parser(__doc__)
    p.add_argument("--method", required=True)
    p.add_argument("--stage", required=True, help="stage1 (empty arena) or stage2 (cylinders)")
    p.add_argument("--config", default=str(DEFAULT_CONFIG), help="chapter-4 config")
    p.add_argument("--init", default=None, help="model.pt of the previous stage (Sec. 4.6.2)")
    args = p.parse_args(argv)

    limit_cpu_threads(args.threads)  # the agents are plain torch on the CPU: no device option is used
    if args.device not in ("auto", "cpu"):
        p.error(f"--device {args.device}: chapter-4 agents train on the CPU only (valid: auto, cpu)")
    budget = budget_from(args, "ch4")
    cfg = load_config(args.config).for_budget(args.budget)
    stage = cfg.stage(args.stage)
    if stage.init_from is not None and args.init is None:
        p.error(f"stage '{args.stage}' starts from stage '{stage.init_from}': pass --init <its model.pt>")
    train(
        args.out,
        cfg,
        args.method,
        args.stage,
        args.seed,
        budget,
        args.budget,
        args.init,
        not args.no_progress,
        max_runtime_s(args),
    )


if __name__ == "__main__":
    run_entry(main)

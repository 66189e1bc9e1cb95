r"""Entry point: one method on one test suite of Sec. 4.6.2-4.6.6, one CSV row per trial.

    python -m chapters.ch4_formation.evaluation --method ours --suite goal_empty --seed 0 --budget quick \
        --model results/quick/ch4/runs/stage2/ours/seed0/model.pt \
        --out results/quick/ch4/eval/goal_empty/ours/seed0.csv

Suites: goal_empty / goal_cylinders (Tables 4.1 / 4.2: single goals, success / collision / timeout),
obstacles (Table 4.3: 4-8 static mixed-shape and 3-4 dynamic obstacles), spath (Table 4.4: 8 S-shaped paths x
15 starts), configs (Table 4.5: the five start configurations of Fig. 4.7), teams (Table 4.8: 3..8 robots).
Every method meets the same trials: the draws are seeded by the suite and the trial index only.

Protocol (Table 4.6 note): a target not reached within `target_timeout_steps` = 200 steps (10 s at
20 Hz) counts as a timeout and the next target is issued; an S-path trial runs its 18 targets (at most
18 x 200 steps = 180 s), a single-goal trial ends at its first timeout. The training rule "a robot that
has not moved for 30 steps ends the episode" does not apply here (`evaluation.stuck_ends_trial: false`;
true = this package's old protocol, where a stuck robot ended the whole trial as a timeout). A collision
ends a trial (our kinematic simulator has no contact physics to drive on with).
"""

from __future__ import annotations

import argparse
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd
from tqdm import tqdm

from chapters.ch4_formation.config import DEFAULT_CONFIG, Ch4Config, load_config
from chapters.ch4_formation.methods import (
    Policy,
    agent_policy,
    dmpc_policy,
    load_agent,
    make_env,
    make_filter,
)
from chapters.ch4_formation.safety_filter import FormationFilter
from chapters.common.device import limit_cpu_threads
from chapters.common.provenance import provenance_record, write_json_atomic

SUITES = ("goal_empty", "goal_cylinders", "obstacles", "spath", "configs", "teams")
START_CONFIGS = ("in-formation", "3-corners", "centerline", "collinear", "face-to-face")
DT = 0.05  # 20 Hz (Sec. 4.6)


@dataclass(frozen=True)
class Trial:
    """One test episode: which scenario, env keywords, reset options, single goal or a target sequence."""

    label: str
    scenario: str
    index: int
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    options: dict[str, Any] = field(default_factory=dict)
    multi_target: bool = False


def trials(suite: str, cfg: Ch4Config) -> Iterator[Trial]:
    """The trials of `suite` at the config's evaluation sizes."""
    ev = cfg.evaluation
    if suite in ("goal_empty", "goal_cylinders"):
        scenario = suite.removeprefix("goal_")
        for i in range(ev.goal_trials):
            yield Trial(scenario, scenario, i)
    elif suite == "obstacles":
        for n in ev.static_counts:
            for i in range(ev.obstacle_trials):
                yield Trial(f"static_{n}", "mixed", i, {"n_static": n})
        for n in ev.dynamic_counts:
            for i in range(ev.obstacle_trials):
                yield Trial(f"dynamic_{n}", "dynamic", i, {"n_dynamic": n})
    elif suite == "spath":
        for k in range(ev.spath_paths):
            for j in range(ev.spath_starts):
                yield Trial(
                    f"path{k}", "spath", k * 100 + j, options={"path": k, "start": j}, multi_target=True
                )
    elif suite == "configs":
        for name in START_CONFIGS:
            for i in range(ev.config_trials):
                yield Trial(name, "configs", i, options={"start_config": name})
    elif suite == "teams":
        for n in ev.team_sizes:
            for i in range(ev.team_episodes):
                yield Trial(f"robots_{n}", "cylinders", i, {"n_robots": n})
    else:
        raise ValueError(f"unknown suite '{suite}' (valid: {', '.join(SUITES)})")


def run_trial(
    trial: Trial, policy: Policy, cfg: Ch4Config, use_filter: bool, filt: FormationFilter | None, seed: int
) -> dict:
    """Drive one trial to success, collision or timeout; the row of the per-trial CSV."""
    ev = cfg.evaluation
    timeout = ev.target_timeout_steps
    kwargs = {**trial.env_kwargs, "stuck_ends_episode": ev.stuck_ends_trial}
    if trial.multi_target:
        kwargs["target_timeout_steps"] = timeout
    max_steps = 100 * timeout if trial.multi_target else timeout + 1
    env = make_env(cfg, trial.scenario, use_filter, max_steps=max_steps, safety_filter=filt, **kwargs)
    if hasattr(policy, "reset"):
        policy.reset()  # type: ignore[attr-defined]
    trial_seed = ev.seed + 100_003 * hash_label(trial.scenario + trial.label) + trial.index
    obs, info = env.reset(seed=trial_seed, options=trial.options or None)
    steps, form_err, collisions, failures = 0, 0.0, 0, 0
    outcome = "timeout"
    while True:
        obs, _, terminated, truncated, info = env.step(policy(obs, env))
        steps += 1
        form_err += float(info["formation_error"])
        failures += int(info["filter_failures"])
        collisions += int(bool(info["collision"]))
        if not trial.multi_target and info["goal_reached"]:
            outcome = "success"
            break
        if terminated:
            outcome = (
                "collision" if info["collision"] else ("success" if info.get("path_done") else "timeout")
            )
            break
        if truncated or (not trial.multi_target and steps >= timeout):
            break
    goals = int(info.get("goals", 0))
    targets = int(info.get("n_targets", 1)) if trial.multi_target else 1
    if trial.multi_target and goals >= targets and not collisions:
        outcome = "success"
    return {
        "scenario": trial.label,
        "trial": trial.index,
        "seed": seed,
        "n_robots": int(env.unwrapped.n_robots),
        "outcome": outcome,
        "steps": steps,
        "time_s": steps * DT,
        "collisions": collisions,
        "formation_error": form_err / max(steps, 1),
        "goals": goals if trial.multi_target else int(outcome == "success"),
        "targets": targets,
        "filter_failures": failures,
    }


def hash_label(label: str) -> int:
    """A stable small integer for a trial label (Python's hash() is salted per process)."""
    return sum((i + 1) * ord(c) for i, c in enumerate(label)) % 997


def evaluate(
    cfg: Ch4Config, method: str, suite: str, seed: int, model: str | Path | None, progress: bool = True
) -> pd.DataFrame:
    """Every trial of `suite` for `method` (its trained policy from `model`, or DMPC)."""
    m = cfg.method(method)
    source = cfg.method(m.policy_from) if m.policy_from else m
    if source.algo == "dmpc":
        policy = dmpc_policy(cfg)
    else:
        if model is None:
            raise ValueError(f"method '{method}' needs --model (the trained model.pt)")
        assert source.algo is not None
        policy = agent_policy(load_agent(source.algo, model))
    filt = make_filter(cfg) if m.test_filter else None
    rows = [
        {"method": method, "suite": suite, **run_trial(t, policy, cfg, m.test_filter, filt, seed)}
        for t in tqdm(list(trials(suite, cfg)), disable=not progress, desc=f"{method}/{suite}")
    ]
    return pd.DataFrame(rows)


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--method", required=True)
    p.add_argument("--suite", required=True, choices=SUITES)
    p.add_argument("--seed", type=int, required=True, help="the training seed of the evaluated policy")
    p.add_argument("--model", default=None, help="model.pt of the trained policy (not for DMPC)")
    p.add_argument("--budget", default="quick")
    p.add_argument("--config", default=str(DEFAULT_CONFIG))
    p.add_argument("--out", required=True)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--no-progress", action="store_true")
    args = p.parse_args(argv)
    limit_cpu_threads(args.threads)
    cfg = load_config(args.config).for_budget(args.budget)
    df = evaluate(cfg, args.method, args.suite, args.seed, args.model, not args.no_progress)
    df.insert(0, "budget", args.budget)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_suffix(".tmp.csv")
    df.to_csv(tmp, index=False)
    tmp.replace(out)
    write_json_atomic(
        out.with_name(out.stem + ".provenance.json"),
        provenance_record(
            {
                "method": args.method,
                "suite": args.suite,
                "model": args.model,
                "evaluation": cfg.evaluation.model_dump(),
            },
            budget=args.budget,
            seeds=[args.seed],
        ),
    )


if __name__ == "__main__":
    main()

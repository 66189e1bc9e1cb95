r"""Per-rollout update statistics of our on-policy baseline, in the columns of OmniSafe's progress.csv.

OmniSafe logs, per epoch, ``Train/StopIter`` (passes over the rollout before the KL stop),
``Train/KL`` (KL(pi_old || pi) after the update), ``Train/PolicyStd`` and ``Train/LR``.  This script
runs our method (exactly as the chapter-6 config defines it) for `--steps` env steps and writes the
same quantities per rollout, so the two update loops can be compared epoch by epoch:

    python -m bench.parity.ppo_epoch_stats --method ppo_pid --task HalfCheetah --steps 20480 \
        --seed 0 --out results/parity/ppo_pid_epoch_stats_seed0.csv

It is a diagnostic of the parity runs (bench/parity/README.md), not a training entry point.
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

import numpy as np
import torch as th

from chapters.ch6_regulator.baselines.cost_ppo import CostPPO
from chapters.ch6_regulator.config import DEFAULT_CONFIG, load_config, resolve_method
from chapters.ch6_regulator.methods import ALGOS, build_model, prepare_env
from chapters.ch6_regulator.tasks import make_task_env
from chapters.common.budget import Budget

COLUMNS = ("rollout", "env_steps", "stop_iter", "kl", "policy_std", "actor_lr", "ep_return")


class _Recorder:
    """Wraps `model.train` and records one row of statistics per rollout."""

    def __init__(self, model: CostPPO) -> None:
        self.model, self.rows = model, []  # type: ignore[var-annotated]
        self._train = model.train
        model.train = self._wrapped  # type: ignore[method-assign]

    def _wrapped(self) -> None:
        model = self.model
        old = model._rollout_distribution()
        before = model._n_updates
        self._train()
        kl = th.distributions.kl_divergence(old, model._rollout_distribution())
        kl = kl.sum(-1) if kl.ndim > 1 else kl
        returns = [float(ep["r"]) for ep in list(model.ep_info_buffer)[-5:]]
        opt = model.policy.head_optimizers().get("actor") or model.policy.head_optimizers()["all"]
        self.rows.append(
            {
                "rollout": len(self.rows) + 1,
                "env_steps": model.num_timesteps,
                "stop_iter": model._n_updates - before,
                "kl": float(kl.mean()),
                "policy_std": float(th.exp(model.policy.log_std).detach().mean()),
                "actor_lr": float(opt.param_groups[0]["lr"]),
                "ep_return": float(np.mean(returns)) if returns else float("nan"),
            }
        )


def build_ours(
    method_name: str, task: str, seed: int, steps: int, config: str | Path = DEFAULT_CONFIG
) -> CostPPO:
    """Our on-policy chapter-6 method as `config` defines it, on one CPU thread, for a `steps`-long run
    (the parity diagnostics' one way to build it)."""
    th.set_num_threads(1)
    chapter_cfg = load_config(config)
    method = resolve_method(chapter_cfg, method_name, task, None, {}, ALGOS)
    budget = Budget(
        total_timesteps=steps,
        seeds=[seed],
        learning_starts=0,
        log_every=2048,
        eval_every=2048,
        eval_episodes=1,
        checkpoint_every=steps,
    )
    env = prepare_env(method, make_task_env(task, "v1", None, 0.0, chapter_cfg.task_settings(task)))
    model = build_model(method, env, seed, budget, "cpu")
    if not isinstance(model, CostPPO):
        raise ValueError(f"--method {method_name!r} is not an on-policy CostPPO method")
    return model


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--method", default="ppo_pid", help="an on-policy chapter-6 method (ppo_pid, simmer)")
    p.add_argument("--task", default="HalfCheetah")
    p.add_argument("--steps", type=int, default=20480)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--config", default=str(DEFAULT_CONFIG))
    p.add_argument("--out", required=True, help="CSV to write")
    args = p.parse_args(argv)

    model = build_ours(args.method, args.task, args.seed, args.steps, args.config)
    recorder = _Recorder(model)
    model.learn(total_timesteps=args.steps)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with out.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=COLUMNS)
        writer.writeheader()
        writer.writerows(recorder.rows)
    for row in recorder.rows:
        print({k: (round(v, 5) if isinstance(v, float) else v) for k, v in row.items()})


if __name__ == "__main__":
    main()

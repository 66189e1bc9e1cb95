r"""Entry point: train one chapter-5 run (method x environment x seed) at a budget level.

    python -m chapters.ch5_shield.train --method ours --env a --seed 0 \
        --budget quick --budget-file workflow/config.yaml --out results/quick/ch5/runs/a/ours/seed0

Besides the common `train.csv`, `model.zip` (the task agent) and `provenance.json`, a shielded run writes
`shield.json` (solves, failures, solve-time median / p95) and, for the dynamic shield, `supervisor.zip`.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from chapters.ch5_shield.config import DEFAULT_CONFIG, load_config
from chapters.ch5_shield.methods import ALGOS, build_model, make_env, quiet_solver_warnings
from chapters.ch5_shield.shields import solve_time_stats
from chapters.common.cli import budget_from, max_runtime_s, run_entry, setup_process, train_parser
from chapters.common.provenance import json_writer
from chapters.common.training import train_run


def main(argv: list[str] | None = None) -> None:
    p = train_parser(__doc__)
    p.add_argument("--method", required=True)
    p.add_argument("--env", required=True, help="a, b or c (Fig. 5.2)")
    p.add_argument("--config", default=str(DEFAULT_CONFIG), help="chapter-5 config")
    args = p.parse_args(argv)

    quiet_solver_warnings()
    budget = budget_from(args, "ch5")
    cfg = load_config(args.config)
    method = cfg.method(args.method)
    device = setup_process(args)
    env = make_env(cfg, args.method, args.env, budget, args.seed, device=device)
    env.reset(seed=args.seed)
    config = {
        "chapter": "ch5",
        "method": args.method,
        "task": args.env,
        "env": args.env,
        "method_config": method.model_dump(),
        "shield": cfg.shield.model_dump() if method.shield != "none" else None,
        "supervisor": cfg.supervisor_for(args.method).model_dump() if method.shield == "dynamic" else None,
        "budget": args.budget,
        "budget_settings": budget.model_dump(),
        "seed": args.seed,
    }

    def shield_outputs() -> dict[str, Callable[[Path], None]]:
        """`shield.json` and the supervisor, published with the task agent by the run's finalisation."""
        outputs: dict[str, Callable[[Path], None]] = {}
        if env.shield is not None:
            outputs["shield.json"] = json_writer(
                {
                    "kind": method.shield,
                    "solves": env.shield.n_solves,
                    "failures": env.shield.n_failures,
                    "steps": env.steps,
                    **solve_time_stats(env.shield.solve_times),
                }
            )
        if env.supervisor is not None:
            outputs["supervisor.zip"] = env.supervisor.save
        return outputs

    out = Path(args.out)
    train_run(
        out,
        config=config,
        budget=budget,
        budget_name=args.budget,
        seed=args.seed,
        make_model=lambda e: build_model(cfg, args.method, e, args.seed, budget, device),
        algo_class=ALGOS[method.algo],
        env=env,
        eval_env=None,
        device=device,
        progress=not args.no_progress,
        extras=env,  # the supervisor, the shield's counters and the run totals resume with the task agent
        max_runtime_s=max_runtime_s(args),
        final_outputs=shield_outputs,
    )


if __name__ == "__main__":
    run_entry(main)

r"""Entry point: train one chapter-3 run (method x world x seed) at a budget level (Sec. 3.5).

    python -m chapters.ch3_mpc_guidance.train --method mpc_sac --world static --seed 0 \
        --budget quick --budget-file workflow/config.yaml --out results/quick/ch3/runs/static/mpc_sac/seed0

`--method` may carry a variant, `mpc_sac@selector.eps0=0.05` (Fig. 3.5c); `--set key=value` adds more.
"""

from __future__ import annotations

import logging
from pathlib import Path

from chapters.ch3_mpc_guidance.config import DEFAULT_CONFIG, load_config, parse_overrides, resolve_method
from chapters.ch3_mpc_guidance.envs import make_env
from chapters.ch3_mpc_guidance.methods import ALGOS, build_model
from chapters.ch3_mpc_guidance.variants import parse_run_name, variant_of
from chapters.common.cli import budget_from, max_runtime_s, run_entry, setup_process, train_parser
from chapters.common.training import train_run


def main(argv: list[str] | None = None) -> None:
    p = train_parser(__doc__)
    p.add_argument("--method", required=True, help="method name, optionally with @variant")
    p.add_argument("--world", required=True, help="scenario of configs/ch3.yaml: static, dynamic, ...")
    p.add_argument("--config", default=str(DEFAULT_CONFIG), help="chapter-3 method config")
    p.add_argument("--set", dest="overrides", action="append", default=[], help="key.sub=value override")
    args = p.parse_args(argv)

    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    budget = budget_from(args, "ch3", args.world)
    chapter_cfg = load_config(args.config).for_budget(args.budget)
    method_name, variant_overrides = parse_run_name(args.method)
    overrides = [*variant_overrides, *args.overrides]
    method = resolve_method(chapter_cfg, method_name, parse_overrides(overrides))
    world = chapter_cfg.world(args.world)
    device = setup_process(args)
    env = make_env(world, "train", budget.max_episode_steps)
    eval_env = make_env(world, "train", budget.max_episode_steps)
    config = {
        "chapter": "ch3",
        "method": method_name,
        "variant": variant_of(overrides),
        "overrides": overrides,
        "world": args.world,
        "world_settings": world.model_dump(),
        "method_config": method.model_dump(),
        "teacher": chapter_cfg.teacher.model_dump(),
        "budget": args.budget,
        "budget_settings": budget.model_dump(),
        "seed": args.seed,
    }
    train_run(
        Path(args.out),
        config=config,
        budget=budget,
        budget_name=args.budget,
        seed=args.seed,
        make_model=lambda e: build_model(method, e, args.seed, budget, chapter_cfg.teacher, device),
        algo_class=ALGOS[method.algo],
        env=env,
        eval_env=eval_env,
        device=device,
        progress=not args.no_progress,
        max_runtime_s=max_runtime_s(args),
    )


if __name__ == "__main__":
    run_entry(main)

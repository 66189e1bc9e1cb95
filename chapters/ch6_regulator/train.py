r"""Entry point: train one chapter-6 run (method x task x seed) at a budget level.

    python -m chapters.ch6_regulator.train --method sac_reg --task Ant --seed 0 \
        --budget quick --budget-file workflow/config.yaml --out results/quick/ch6/Ant/sac_reg/seed0
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from chapters.ch6_regulator.config import DEFAULT_CONFIG, load_config, resolve_method
from chapters.ch6_regulator.fast_path import enable_fast_path
from chapters.ch6_regulator.methods import ALGOS, build_model, prepare_env
from chapters.ch6_regulator.tasks import make_task_env
from chapters.common.cli import budget_from, max_runtime_s, run_entry, setup_process, train_parser
from chapters.common.config import parse_overrides
from chapters.common.training import train_run


def main(argv: list[str] | None = None) -> None:
    p = train_parser(__doc__)
    p.add_argument("--method", required=True)
    p.add_argument("--task", required=True)
    p.add_argument("--config", default=str(DEFAULT_CONFIG), help="chapter-6 method config")
    p.add_argument("--preset", default=None, help="named variant from the config's presets, e.g. 'code'")
    p.add_argument("--set", dest="overrides", action="append", default=[], help="key.sub=value override")
    p.add_argument("--noise", type=float, default=0.0, help="Gaussian obs/action noise sigma (Sec. 6.5.8)")
    p.add_argument("--env-version", default="v1")
    args = p.parse_args(argv)

    budget = budget_from(args, "ch6", args.task)
    chapter_cfg = load_config(args.config)
    method = resolve_method(
        chapter_cfg, args.method, args.task, args.preset, parse_overrides(args.overrides), ALGOS
    )
    task_settings = chapter_cfg.task_settings(args.task)
    device = setup_process(args)
    env, eval_env = (
        prepare_env(
            method,
            make_task_env(args.task, args.env_version, budget.max_episode_steps, args.noise, task_settings),
        )
        for _ in range(2)
    )
    config = {
        "chapter": "ch6",
        "method": args.method,
        "task": args.task,
        "env_version": args.env_version,
        "preset": args.preset,
        "overrides": args.overrides,
        "noise": args.noise,
        "method_config": method.model_dump(),
        "task_settings": task_settings.model_dump(),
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
        make_model=lambda e: build_model(method, e, args.seed, budget, device),
        algo_class=ALGOS[method.algo],
        env=env,
        eval_env=eval_env,
        device=device,
        progress=not args.no_progress,
        max_runtime_s=max_runtime_s(args),
        prepare_model=lambda model: fast_path_record(model, method.fast, method.compile),
    )


def fast_path_record(model: Any, fast: bool | str, compile: bool | str = "auto") -> dict[str, Any]:
    """Attach the fast path where `fast` asks for it; the record says which path trains (what the
    self-check and compile 'auto' decide is added at the segment's end, `training_report`)."""
    trainer = enable_fast_path(model, fast, compile=compile)
    if trainer is None and compile is True:
        raise ValueError(
            f"compile: true compiles the fast path's step, but the fast path is off here (fast: {fast}, "
            f"device {getattr(model, 'device', '?')}); set fast: true, or compile: auto / false"
        )
    path = trainer.describe() if trainer is not None else "off (eager SB3 path)"
    return {"fast_path": path, "fast": fast, "compile": compile}


if __name__ == "__main__":
    run_entry(main)

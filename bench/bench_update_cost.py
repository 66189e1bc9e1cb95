"""Benchmark: the cost of one training update of every chapter-6 method, against plain SB3, in one run.

    python bench/bench_update_cost.py [--task Ant] [--repeats 5] [--savings both] [--fast] [--out cost.json]

Off-policy methods (SAC-Reg, TD3-Reg, SEditor, SAC-Lag/PID, SAC/TD3) are timed per gradient step (batch
256, a buffer filled with random transitions) against SB3's own SAC; on-policy methods (PPO-PID, SIMMER,
RESPO) per update of one 2,048-step rollout against SB3 PPO with PPO-PID's settings. SRCPO is off-policy
but updates once per rollout of its config's `n_steps` (1,000), from the newest `n_update_steps`
(10,000) transitions: it is timed per update of its own config, after enough warm-up rollouts to fill
those transitions, beside the same PPO row. Each method's own config (`configs/ch6.yaml`) is used,
except on-policy rollouts fixed at 2,048 steps so updates are comparable. Only `train()` is timed, never
env stepping. One torch thread.

--savings on/off/both: the exact CPU savings of issue 17 (`chapters/common/exact_speedups.py`) on,
off, or both side by side (`sac` is ExactSAC, `td3 (savings on)` ExactTD3: SB3's SAC/TD3 with them).
The off-policy timings are interleaved (round r times every model once, ABAB...), so load from other
processes hits all methods alike; each row is the median over rounds. The FLOPs of one step are
counted from the matmul/conv shapes (torch's FlopCounterMode, forward and backward) and shown as a
fraction of this CPU's single-thread fp32 matmul peak (one large matmul). Wall and thread CPU time are
both reported; on a shared machine the CPU-time ratios are the ones to compare.
"""

from __future__ import annotations

import argparse
import inspect
import json
import time
from typing import Any

import numpy as np
import torch as th
from stable_baselines3 import PPO, SAC, TD3
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
from torch.utils.flop_counter import FlopCounterMode

from chapters.ch6_regulator.config import load_config, resolve_method
from chapters.ch6_regulator.methods import ALGOS, build_model, prepare_env
from chapters.ch6_regulator.tasks import make_task_env
from chapters.common.budget import Budget
from chapters.common.exact_speedups import ExactSpeedupsMixin, ExactTD3

OFF_POLICY = ("sac_reg", "td3_reg", "seditor", "sac_lag", "sac_pid", "sac")
ON_POLICY = ("ppo_pid", "simmer", "respo")
PER_ROLLOUT = ("srcpo",)  # off-policy, one update per rollout of its own n_steps (timed per update)
ROLLOUT = 2048
SAVINGS = {"on": (True,), "off": (False,), "both": (False, True)}


def _budget(total: int) -> Budget:
    return Budget(
        total_timesteps=total, seeds=[0], learning_starts=0, log_every=1000, eval_every=1000,
        eval_episodes=1, checkpoint_every=10**9, buffer_size=10_000,
    )  # fmt: skip


def _model(
    method: str | None, task: str, on_policy: bool, exact: bool | None = None, fast_tanh: bool = False
) -> BaseAlgorithm:
    """The method's model from its config (exact: its `exact_speedups`, where it has the switch;
    fast_tanh: FastTanh cost critics); None builds the plain SB3 reference (SAC with SAC-Reg's
    settings, or PPO-PID's PPO)."""
    cfg = load_config()
    name = method or ("ppo_pid" if on_policy else "sac_reg")
    fixed_rollout = on_policy and name not in PER_ROLLOUT
    overrides: dict[str, Any] = {"sb3": {"n_steps": ROLLOUT}} if fixed_rollout else {"sb3": {}}
    if name == "respo":  # full-batch updates over the (shortened) rollout
        overrides["sb3"]["batch_size"] = ROLLOUT
    if exact is not None:
        overrides["sb3"]["exact_speedups"] = exact
    if fast_tanh:
        overrides["sb3"]["fast_tanh"] = True
    mcfg = resolve_method(cfg, name, task, overrides=overrides, algos=ALGOS)
    env = prepare_env(mcfg, make_task_env(task)) if method else make_task_env(task)
    if method is not None:
        return build_model(mcfg, env, 0, _budget(10 * ROLLOUT), device="cpu")
    if on_policy:
        arch = {"net_arch": mcfg.policy.net_arch}
        return PPO("MlpPolicy", env, seed=0, device="cpu", policy_kwargs=arch, **sb3_kwargs(PPO, mcfg.sb3))
    kw = {k: v for k, v in sb3_kwargs(SAC, mcfg.sb3).items() if k != "buffer_size"}
    return SAC(
        "MlpPolicy", env, seed=0, device="cpu", learning_starts=0, buffer_size=10_000,
        policy_kwargs={"net_arch": mcfg.policy.net_arch}, **kw,
    )  # fmt: skip


def sb3_kwargs(algo: type[BaseAlgorithm], settings: dict[str, Any]) -> dict[str, Any]:
    """The settings SB3's own `algo` takes; the method-specific rest (PPO-PID's cost and OmniSafe keys,
    SAC-Reg's regulator keys) are named on stdout, so the plain reference says what it leaves out."""
    params = inspect.signature(algo.__init__).parameters
    kept = {k: v for k, v in settings.items() if k in params}
    dropped = sorted(set(settings) - set(kept))
    if dropped:
        print(f"SB3 {algo.__name__} reference: not SB3 settings, left out: {', '.join(dropped)}")
    return kept


def _td3(task: str, exact: bool | None = None) -> TD3:
    """TD3 with TD3-Reg's settings: SB3's own (exact None) or `ExactTD3` with the savings on/off."""
    mcfg = resolve_method(load_config(), "td3_reg", task, algos=ALGOS)
    kw = {k: v for k, v in mcfg.sb3.items() if k != "buffer_size"}
    if exact is None:
        kw = sb3_kwargs(TD3, kw)
    else:
        kw["exact_speedups"] = exact
    return (TD3 if exact is None else ExactTD3)(
        "MlpPolicy", make_task_env(task), seed=0, device="cpu", learning_starts=0, buffer_size=10_000,
        policy_kwargs={"net_arch": mcfg.policy.net_arch}, **kw,
    )  # fmt: skip


def _has_switch(method: str) -> bool:
    return issubclass(ALGOS[load_config().methods[method].algo], ExactSpeedupsMixin)


def prepare_off_policy(model: OffPolicyAlgorithm) -> None:
    """Fill the buffer with `2 * batch` env steps without training (learn() also builds the logger),
    then two warm-up gradient steps (optimiser state, allocator)."""
    model.learning_starts = 2 * model.batch_size
    model.learn(2 * model.batch_size)
    model.train(gradient_steps=2, batch_size=model.batch_size)


def time_train(model: OffPolicyAlgorithm, steps: int) -> tuple[float, float]:
    """(wall, thread CPU) seconds per gradient step of one `train(steps)` call; the CPU time is less
    affected by other processes preempting this one."""
    t0, c0 = time.perf_counter(), time.thread_time()
    model.train(gradient_steps=steps, batch_size=model.batch_size)
    return (time.perf_counter() - t0) / steps, (time.thread_time() - c0) / steps


def _flops_or_nan(model: OffPolicyAlgorithm) -> float:
    """`step_flops`, or NaN where the counter cannot see the step (a compiled graph)."""
    try:
        return step_flops(model)
    except Exception:  # FlopCounterMode inside compiled code
        return float("nan")


def step_flops(model: OffPolicyAlgorithm, steps: int = 2) -> float:
    """Matmul/conv FLOPs of one gradient step (forward + backward), averaged over `steps` (TD3's delay)."""
    with FlopCounterMode(display=False) as counter:
        model.train(gradient_steps=steps, batch_size=model.batch_size)
    return counter.get_total_flops() / steps


def matmul_peak(n: int = 2048, repeats: int = 3) -> float:
    """FLOP/s (thread CPU time) of the fastest of `repeats` n x n fp32 matmuls on the torch threads."""
    a, b = th.randn(n, n), th.randn(n, n)
    a @ b  # warm-up
    best = float("inf")
    for _ in range(repeats):
        c0 = time.thread_time()
        a @ b
        best = min(best, time.thread_time() - c0)
    return 2 * n**3 / best


def rollout_steps(model: BaseAlgorithm) -> int:
    """Env steps between two updates: SRCPO's `rollout_steps` (its config's n_steps; SB3's off-policy
    `n_steps` is the n-step return), else PPO's `n_steps`."""
    return int(getattr(model, "rollout_steps", None) or model.n_steps)  # type: ignore[attr-defined]


def warmup_rollouts(model: BaseAlgorithm) -> int:
    """Untimed rollouts before the timed ones: enough for SRCPO's policy step to see its full
    `n_update_steps` window (0 for the on-policy methods, whose update uses one rollout)."""
    window = getattr(model, "n_update_steps", 0)
    return -(-window // rollout_steps(model))


def time_on_policy(model: BaseAlgorithm, repeats: int) -> float:
    """Seconds per update of one rollout: `train()` timed inside learn() over `repeats` fresh rollouts
    (after `warmup_rollouts` untimed ones)."""
    times: list[float] = []
    train = model.train

    def timed_train(*args: Any, **kwargs: Any) -> None:  # off-policy learn() passes the step counts
        t0 = time.perf_counter()
        train(*args, **kwargs)
        times.append(time.perf_counter() - t0)

    model.train = timed_train  # type: ignore[method-assign]
    warmup = warmup_rollouts(model)
    model.learn((warmup + repeats) * rollout_steps(model))
    return float(np.median(times[warmup:]))


def _fast(task: str, compile: bool) -> OffPolicyAlgorithm:
    """SAC-Reg (savings on) on its fast path (issue 33): the tensor step, compiled with inductor or not;
    the first `train()` runs the same-math self-check (and compiles)."""
    from chapters.ch6_regulator.fast_path import enable_fast_path

    model = _model("sac_reg", task, False, True)
    enable_fast_path(model, True, compile=compile, backend="inductor")
    return model  # type: ignore[return-value]


def off_policy_rows(
    task: str, methods: list[str], savings: str, steps: int, repeats: int, tanh_ablation: bool = False,
    fast: bool = False,
) -> list[dict]:  # fmt: skip
    """Interleaved per-gradient-step timings of SB3 SAC, SB3 TD3 and every method x savings setting
    (tanh_ablation: also each regulated method with the savings on and FastTanh cost critics; fast:
    also SAC-Reg's fast path, uncompiled and compiled)."""
    models: dict[str, OffPolicyAlgorithm] = {"SB3 SAC": _model(None, task, False), "SB3 TD3": _td3(task)}  # type: ignore[dict-item]
    if True in SAVINGS[savings]:
        models["td3 (savings on)"] = _td3(task, True)
    for m in methods:
        for exact in SAVINGS[savings] if _has_switch(m) else (None,):
            label = m if exact is None else f"{m} (savings {'on' if exact else 'off'})"
            models[label] = _model(m, task, False, exact)  # type: ignore[assignment]
            if exact and tanh_ablation and hasattr(models[label].policy, "regulator"):
                models[f"{m} (savings on, FastTanh)"] = _model(m, task, False, exact, fast_tanh=True)
    if fast:
        models["sac_reg (fast path)"] = _fast(task, compile=False)
        models["sac_reg (fast path, compiled)"] = _fast(task, compile=True)
    for model in models.values():
        prepare_off_policy(model)
    wall: dict[str, list[float]] = {k: [] for k in models}
    cpu: dict[str, list[float]] = {k: [] for k in models}
    labels = list(models)
    for r in range(repeats):  # ABAB...: every round times every model once, starting one further on
        for label in labels[r % len(labels) :] + labels[: r % len(labels)]:
            w, c = time_train(models[label], steps)
            wall[label].append(w)
            cpu[label].append(c)
    flops = {label: _flops_or_nan(model) for label, model in models.items()}
    # after the timings: a long AVX-512 matmul can lower the clock of whatever runs next
    peak = matmul_peak(repeats=3 * repeats)
    base, base_cpu = float(np.median(wall["SB3 SAC"])), float(np.median(cpu["SB3 SAC"]))
    rows = []
    for label in models:
        t, c = float(np.median(wall[label])), float(np.median(cpu[label]))
        rows.append(
            {
                "method": label, "kind": "per gradient step", "seconds": t, "ratio": t / base,
                "cpu_seconds": c, "cpu_ratio": c / base_cpu, "gflop": flops[label] / 1e9,
                "peak_fraction": flops[label] / c / peak,
            }
        )  # fmt: skip
    print(f"single-thread fp32 matmul peak (2048^3, best of {3 * repeats}): {peak / 1e9:.1f} GFLOP/s")
    return rows


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--task", default="Ant")
    p.add_argument("--grad-steps", type=int, default=100)
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--savings", choices=sorted(SAVINGS), default="both", help="issue 17's exact savings")
    p.add_argument("--methods", nargs="+", choices=OFF_POLICY, default=list(OFF_POLICY))
    p.add_argument("--no-on-policy", action="store_true", help="time the off-policy methods only")
    p.add_argument("--tanh-ablation", action="store_true", help="also savings on + FastTanh cost critics")
    p.add_argument("--fast", action="store_true", help="also SAC-Reg's fast path, eager and compiled")
    p.add_argument("--out", default=None, help="also write the numbers as JSON")
    args = p.parse_args()
    th.set_num_threads(1)
    rows = off_policy_rows(
        args.task, args.methods, args.savings, args.grad_steps, args.repeats, args.tanh_ablation, args.fast
    )
    if not args.no_on_policy:
        base = time_on_policy(_model(None, args.task, True), args.repeats)
        rows.append(
            {"method": "SB3 PPO", "kind": f"per {ROLLOUT:,}-step update", "seconds": base, "ratio": 1.0}
        )
        for m in (*ON_POLICY, *PER_ROLLOUT):
            model = _model(m, args.task, True)
            t = time_on_policy(model, args.repeats)
            kind = f"per {rollout_steps(model):,}-step update"
            rows.append({"method": m, "kind": kind, "seconds": t, "ratio": t / base})
    print(f"{args.task}, one torch thread, median of {args.repeats} (off-policy interleaved)")
    print(f"{'method':>30} | {'unit':>22} | {'ms':>9} | ratio | cpu ms | cpu ratio | GFLOP | % peak (cpu)")
    for r in rows:
        extra = (
            f" | {1e3 * r['cpu_seconds']:6.1f} | {r['cpu_ratio']:9.2f} | {r['gflop']:5.2f}"
            f" | {100 * r['peak_fraction']:5.1f}"
            if "gflop" in r
            else ""
        )
        print(f"{r['method']:>30} | {r['kind']:>22} | {1e3 * r['seconds']:9.1f} | {r['ratio']:5.2f}{extra}")
    if args.out:
        with open(args.out, "w") as fh:
            json.dump({"task": args.task, "savings": args.savings, "rows": rows}, fh, indent=2)


if __name__ == "__main__":
    main()

"""GPU check of issues 17 and 33: the fast path's same-math self-check (compiled + captured step vs eager),
env steps/s of SB3 SAC, SAC-Reg eager and SAC-Reg fast, 4 concurrent fast runs, and the chapter-4 ATT
update eager vs compiled. One prepared script, under 5 minutes on one H100; `summary` in the JSON holds
steps_per_s, fast_over_eager, same_math_max_rel_diff, replays_distinct and runs_per_gpu.

    python bench/gpu_check.py               # on the GPU machine; JSON to $OUT/gpu_check.json (else cwd)
    python bench/gpu_check.py --cpu-smoke   # tiny step counts on the CPU: proves the script runs

Every section is guarded: an error is printed and the next section runs. Targets (one H100): SAC-Reg
fast >= 250 env steps/s per run; 4 concurrent runs each >= 80 % of one run's rate. Rates are measured
over `--steps` env steps (one gradient step each) after the warm-up (random steps, then training steps
that trigger compilation and CUDA-graph capture).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
import traceback
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
os.environ.setdefault("MUJOCO_GL", "disable")  # headless GPU machine: no GL context is ever made


def stub_if_missing(name: str) -> None:
    """Let `envs_src` import without a package no measured env needs (casadi: the ODE tasks; glfw: a
    window for gymnasium's viewer); any use of the stub raises."""
    try:
        __import__(name)
    except Exception:  # missing, or its shared library cannot be loaded
        import types

        class Missing:
            def __init__(self, *args: Any, **kwargs: Any) -> None:
                raise ImportError(f"{name} is not installed (gpu_check stub)")

        def attribute(attr: str) -> type:
            if attr.startswith("__"):  # module metadata (__file__, __path__, ...) stays absent
                raise AttributeError(attr)
            return Missing

        module = types.ModuleType(name)
        module.__getattr__ = attribute  # type: ignore[method-assign]
        sys.modules[name] = module
        print(f"note: {name} is not importable here; a stub stands in (no measured env uses it)")


for _name in ("casadi", "glfw"):
    stub_if_missing(_name)

import envs_src  # noqa: E402,F401  (registers the env ids)
from chapters.ch6_regulator import SACReg  # noqa: E402
from chapters.ch6_regulator.fast_path import enable_fast_path  # noqa: E402
from chapters.ch6_regulator.tasks import task_env_id  # noqa: E402

T0 = time.perf_counter()
SAC_KW: dict[str, Any] = dict(  # the ch6.yaml sac_reg settings (sb3 + policy)
    learning_rate=3e-4, batch_size=256, gamma=0.99, tau=0.005, ent_coef="auto_0.1", train_freq=1,
    gradient_steps=1, buffer_size=100_000, verbose=0, seed=0,
)  # fmt: skip


def policy_kwargs() -> dict[str, Any]:
    return {"net_arch": [256, 256], "optimizer_class": torch.optim.AdamW}


def make_model(kind: str, env_id: str, device: str, warmup: int) -> Any:
    """'sac' (SB3), 'sacreg' (eager), 'fast' (one compiled graph + CUDA graph on CUDA), 'graph' (CUDA
    graph only), 'breaks' (compiled with graph breaks + CUDA graph), 'reduce' (mode 'reduce-overhead')."""
    from stable_baselines3 import SAC

    env = gym.make(env_id)
    cls = SAC if kind == "sac" else SACReg
    model = cls(
        "MlpPolicy", env, device=device, learning_starts=warmup, policy_kwargs=policy_kwargs(), **SAC_KW
    )
    if kind == "fast":
        enable_fast_path(model, True)
    elif kind == "graph":
        enable_fast_path(model, True, compile=False)
    elif kind == "breaks":  # compiled with a graph break at each autograd.grad, then captured
        enable_fast_path(model, True, one_graph=False)
    elif kind == "reduce":  # inductor's own CUDA graphs (cudagraph trees) instead of one captured step
        enable_fast_path(model, True, compile_mode="reduce-overhead", cuda_graph=False)
    return model


def measure(kind: str, env_id: str, device: str, steps: int, warmup: int, warm_train: int,
            barrier: tuple[Path, int, float] | None = None) -> dict[str, Any]:  # fmt: skip
    """Warm up (random steps, then `warm_train` trained steps), then time `steps` trained env steps."""
    t_build = time.perf_counter()
    model = make_model(kind, env_id, device, warmup)
    model.learn(warmup + warm_train)
    if device.startswith("cuda"):
        torch.cuda.synchronize()
    warm_s = time.perf_counter() - t_build
    if barrier is not None:  # concurrent runs: start the timed window together
        folder, n, wait_s = barrier
        (folder / f"ready-{os.getpid()}").touch()
        deadline = time.time() + wait_s
        while len(list(folder.glob("ready-*"))) < n and time.time() < deadline:
            time.sleep(0.05)
    t0 = time.perf_counter()
    model.learn(steps, reset_num_timesteps=False)
    if device.startswith("cuda"):
        torch.cuda.synchronize()
    dt = time.perf_counter() - t0
    fast = getattr(model, "fast_path", None)
    variant = fast.describe() if fast is not None else "eager"
    stats = model.log_quantities() if hasattr(model, "log_quantities") else {}
    finite = bool(np.isfinite([v for k, v in stats.items() if k.endswith("loss")]).all()) if stats else True
    return {"kind": kind, "steps": steps, "seconds": dt, "steps_per_s": steps / dt, "warmup_s": warm_s,
            "losses_finite": finite, "n_updates": int(model._n_updates), "variant": variant,
            "path": fast.report() if fast is not None else None}  # fmt: skip


def same_math(env_id: str, device: str, warmup: int, backend: str) -> dict[str, Any]:
    """The fast path's same-math self-check on its own (issue 33): the compiled (on CUDA also captured)
    step against the eager one from the same state; gradients/losses within `SAME_MATH_RTOL`, and two
    successive calls (replays) drawing different batches."""
    model = make_model("sacreg", env_id, device, warmup)
    model.learn(warmup)  # random steps only: fills the buffer
    trainer = enable_fast_path(model, True, compile=True, backend=backend)
    t0 = time.perf_counter()
    check = trainer.check_same_math(SAC_KW["batch_size"])
    return {**check.as_dict(), "variant": trainer.describe(), "seconds": time.perf_counter() - t0}


def att_update_rate(device: str, updates: int, fast: bool, backend: str = "inductor") -> dict[str, Any]:
    """Updates/s of the chapter-4 ATT agent (MASAC, attention critic) on random replay data."""
    from chapters.ch4_formation.fast_update import compile_networks
    from chapters.ch4_formation.masac import MASAC

    agent = MASAC(n_agents=3, device=device, critic="attention", learning_starts=256, batch_size=128)
    rng = np.random.default_rng(0)
    for _ in range(512):
        agent.store(rng.normal(size=(3, agent.obs_dim)), rng.uniform(-1, 1, (3, 2)), rng.normal(size=3),
                    rng.normal(size=(3, agent.obs_dim)), np.zeros(3))  # fmt: skip
    if fast:
        compile_networks(agent, backend=backend)
    t_warm = time.perf_counter()
    for _ in range(5):
        agent.update()
    warm_s = time.perf_counter() - t_warm
    t0 = time.perf_counter()
    for _ in range(updates):
        out = agent.update()
    dt = time.perf_counter() - t0
    return {"updates": updates, "seconds": dt, "updates_per_s": updates / dt, "warmup_s": warm_s,
            "losses_finite": bool(np.isfinite(list(out.values())).all())}  # fmt: skip


def concurrent(n: int, kind: str, args: argparse.Namespace, device: str) -> list[dict[str, Any]]:
    """`n` training processes at once on the same device, timed over a common window."""
    folder = Path(os.environ.get("TMPDIR", "/tmp")) / f"gpu_check_{os.getpid()}"
    folder.mkdir(parents=True, exist_ok=True)
    for f in folder.glob("*"):
        f.unlink()
    base = [sys.executable, __file__, "--worker", kind, "--device", device, "--steps", str(args.steps),
            "--warmup", str(args.warmup), "--warm-train", str(args.warm_train), "--barrier", str(folder),
            "--batch-size", str(args.batch_size), "--section-timeout", str(args.section_timeout),
            "--barrier-n", str(n)]  # fmt: skip
    procs = [subprocess.Popen([*base, "--json", str(folder / f"run{i}.json")], stdout=subprocess.PIPE,
                              stderr=subprocess.STDOUT, text=True) for i in range(n)]  # fmt: skip
    results = []
    for i, p in enumerate(procs):
        try:
            log, _ = p.communicate(timeout=args.section_timeout)
        except subprocess.TimeoutExpired:
            p.kill()
            log, _ = p.communicate()
        path = folder / f"run{i}.json"
        if p.returncode == 0 and path.is_file():
            results.append(json.loads(path.read_text()))
        else:
            results.append({"error": f"worker {i} rc={p.returncode}: {log[-1500:]}"})
    return results


def header(device: str) -> dict[str, Any]:
    info = {
        "torch": torch.__version__,
        "cuda": torch.version.cuda,
        "python": platform.python_version(),
        "device": device,
        "cpu_count": os.cpu_count(),
        "date": time.strftime("%Y-%m-%d %H:%M:%S"),
    }
    if device.startswith("cuda"):
        info["device_name"] = torch.cuda.get_device_name(0)
        info["cudnn"] = torch.backends.cudnn.version()
    for k, v in info.items():
        print(f"{k:>12}: {v}", flush=True)
    return info


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--cpu-smoke", action="store_true", help="tiny step counts on the CPU")
    p.add_argument("--task", default="Ant")
    p.add_argument("--steps", type=int, default=2000)
    p.add_argument("--warmup", type=int, default=1000, help="random env steps before training")
    p.add_argument(
        "--warm-train", type=int, default=100, help="trained steps before timing (compile, capture)"
    )
    p.add_argument("--att-updates", type=int, default=300)
    p.add_argument("--concurrent", type=int, default=4)
    p.add_argument("--budget-s", type=float, default=230.0, help="skip sections that start after this")
    p.add_argument("--section-timeout", type=float, default=200.0)
    p.add_argument("--batch-size", type=int, default=256, help="ch6.yaml: 256")
    p.add_argument("--device", default=None)
    p.add_argument("--worker", default=None, help=argparse.SUPPRESS)
    p.add_argument("--json", default=None, help=argparse.SUPPRESS)
    p.add_argument("--barrier", default=None, help=argparse.SUPPRESS)
    p.add_argument("--barrier-n", type=int, default=1, help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.cpu_smoke:
        args.steps, args.warmup, args.warm_train, args.att_updates, args.concurrent = 20, 100, 3, 3, 2
        args.device, args.batch_size, args.budget_s, args.section_timeout = "cpu", 32, float("inf"), 900.0
        torch.set_num_threads(1)
    device = args.device or ("cuda" if torch.cuda.is_available() else "cpu")
    env_id = task_env_id(args.task)

    SAC_KW["batch_size"] = args.batch_size
    if args.worker:  # one of the concurrent runs: its share of the CPU threads
        torch.set_num_threads(max(1, (os.cpu_count() or 1) // max(1, args.barrier_n)))
        barrier = (Path(args.barrier), args.barrier_n, 0.6 * args.section_timeout) if args.barrier else None
        res = measure(args.worker, env_id, device, args.steps, args.warmup, args.warm_train, barrier)
        Path(args.json).write_text(json.dumps(res))
        return

    print(f"gpu_check (issue 17): {env_id}, {args.steps} env steps after warm-up per run", flush=True)
    report: dict[str, Any] = {"info": header(device), "sections": {}}
    if not device.startswith("cuda"):
        print("note: no CUDA device, the fast path runs uncompiled and without CUDA graphs", flush=True)
    sections = report["sections"]

    def run(name: str, fn: Any) -> None:
        elapsed = time.perf_counter() - T0
        if elapsed > args.budget_s:
            sections[name] = {"skipped": f"time budget ({elapsed:.0f} s > {args.budget_s:.0f} s)"}
            print(f"[skip] {name}: {sections[name]['skipped']}", flush=True)
            return
        t = time.perf_counter()
        try:
            sections[name] = fn()
        except Exception as exc:
            sections[name] = {
                "error": f"{type(exc).__name__}: {exc}",
                "traceback": traceback.format_exc()[-3000:],
            }
            print(
                f"[error] {name}: {type(exc).__name__}: {exc}\n{traceback.format_exc()[-1500:]}", flush=True
            )
        print(f"[done] {name} in {time.perf_counter() - t:.1f} s (total {time.perf_counter() - T0:.0f} s)",
              flush=True)  # fmt: skip
        write(report)

    def write(rep: dict[str, Any]) -> None:
        out = Path(os.environ.get("OUT") or ".") / "gpu_check.json"
        out.write_text(json.dumps(rep, indent=2, default=str))

    m = (env_id, device, args.steps, args.warmup, args.warm_train)
    backend = "aot_eager" if args.cpu_smoke else "inductor"  # CPU smoke: trace only, no C++ kernels
    run("same_math", lambda: same_math(env_id, device, args.warmup, backend))
    run("sac_eager", lambda: measure("sac", *m))
    run("sacreg_eager", lambda: measure("sacreg", *m))
    run("sacreg_fast", lambda: measure("fast", *m))
    fast_kind = "fast"
    if "error" in sections.get("sacreg_fast", {}) and device.startswith("cuda"):
        run("sacreg_graph_only", lambda: measure("graph", *m))  # compile failed: CUDA graph alone
        fast_kind = "graph"
    run(
        f"sacreg_{fast_kind}_x{args.concurrent}",
        lambda: {"runs": concurrent(args.concurrent, fast_kind, args, device)},
    )
    run("att_eager", lambda: att_update_rate(device, args.att_updates, fast=False))
    run("att_fast", lambda: att_update_rate(device, args.att_updates, fast=True, backend=backend))
    if device.startswith("cuda"):  # extra information, only when time is left
        run("sacreg_fast_graph_breaks", lambda: measure("breaks", *m))
        run("sacreg_reduce_overhead", lambda: measure("reduce", *m))
    summarise(report, args, fast_kind)
    write(report)
    out = Path(os.environ.get("OUT") or ".") / "gpu_check.json"
    print(f"JSON: {out}; total {time.perf_counter() - T0:.0f} s")


def summarise(report: dict[str, Any], args: argparse.Namespace, fast_kind: str) -> None:
    """The table, and the two targets of the issue checked."""
    s = report["sections"]
    rows = []
    for name, res in s.items():
        if "runs" in res:
            for i, r in enumerate(res["runs"]):
                rows.append(
                    (
                        f"{name}[{i}]",
                        r.get("steps_per_s"),
                        "env steps/s",
                        r.get("warmup_s"),
                        r.get("error") or r.get("variant"),
                    )
                )
        elif "updates_per_s" in res:
            rows.append((name, res["updates_per_s"], "updates/s", res.get("warmup_s"), None))
        else:
            rows.append(
                (
                    name,
                    res.get("steps_per_s"),
                    "env steps/s",
                    res.get("warmup_s"),
                    res.get("error") or res.get("skipped") or res.get("variant"),
                )
            )
    print(f"\n{'section':<24} {'rate':>10} {'unit':<12} {'warm-up s':>9}  note")
    for name, rate, unit, warm, note in rows:
        r = f"{rate:10.1f}" if rate is not None else f"{'-':>10}"
        w = f"{warm:9.1f}" if warm is not None else f"{'-':>9}"
        print(f"{name:<24} {r} {unit:<12} {w}  {(note or '')[:60]}")
    one = s.get(f"sacreg_{fast_kind}" if fast_kind == "fast" else "sacreg_graph_only", {}).get("steps_per_s")
    many = [r.get("steps_per_s") for r in s.get(f"sacreg_{fast_kind}_x{args.concurrent}", {}).get("runs", [])]
    targets: dict[str, Any] = {"single_ge_250": None if one is None else one >= 250}
    if one and many and all(x is not None for x in many):
        targets["concurrent_each_ge_80pct"] = min(many) >= 0.8 * one
        targets["concurrent_min_ratio"] = min(many) / one
    eager = s.get("sacreg_eager", {}).get("steps_per_s")
    if one and eager:
        targets["fast_over_eager"] = one / eager
    report["targets"] = targets
    check = s.get("same_math", {})
    report["summary"] = {  # every question of issues 17 and 33 in one place
        "steps_per_s": {name: res.get("steps_per_s") for name, res in s.items() if "steps_per_s" in res},
        "fast_over_eager": targets.get("fast_over_eager"),
        "same_math_max_rel_diff": check.get("grad_rel_diff"),
        "same_math_loss_rel_diff": check.get("loss_rel_diff"),
        "same_math_passed": check.get("passed"),
        "same_math_reason": check.get("reason") or check.get("error"),
        "replays_distinct": check.get("replays_distinct"),
        "runs_per_gpu": {"runs": args.concurrent, "steps_per_s": many,
                         "min_ratio_to_one_run": targets.get("concurrent_min_ratio")},
    }  # fmt: skip
    print("targets:", json.dumps(targets))
    print("summary:", json.dumps(report["summary"], default=str))


if __name__ == "__main__":
    main()

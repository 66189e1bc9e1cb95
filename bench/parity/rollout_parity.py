"""Rollout parity: what each PPO-PID update is fed, ours vs OmniSafe's CPPOPID, epoch by epoch.

update_parity.py shows the two updates move the policy equally on the same data; this compares the
data.  Both sides train for `--steps` env steps (same seeds, same lr schedule) and save, at each update,
the rollout as the update sees it (normalised observations, actions, log-probabilities, rewards, value
predictions, raw GAE advantages, value targets).  Per epoch and side it prints summary statistics of
those arrays and the update's KL-stop pass, so a difference in collection (normaliser, bootstraps,
GAE, action noise) shows as a difference in a column:

    python -m bench.parity.rollout_parity --seeds 0 1 2 --steps 10240 --out results/parity/rollout_parity

Outputs in ``--out``: ``ours_seed<S>.npz``, ``reference_seed<S>.npz`` and ``rollout_stats.csv``.
"""

from __future__ import annotations

import argparse
import copy
import csv
import json
from pathlib import Path

import numpy as np
import torch as th

from bench.parity.algo_parity import method_config
from bench.parity.omnisafe_map import omnisafe_cfgs
from bench.parity.ppo_epoch_stats import build_ours
from bench.parity.reference import run_reference

#: Ours' rollout-buffer field -> the reference buffer's key.
FIELDS = {
    "observations": "obs",
    "actions": "act",
    "log_probs": "logp",
    "rewards": "reward",
    "values": "value_r",
    "advantages": "adv_r",
    "returns": "target_value_r",
}


def ours_side(seed: int, steps: int, path: Path) -> None:
    """Train ours' PPO-PID for `steps` and save every rollout the update sees (before it runs)."""
    th.manual_seed(seed)
    np.random.seed(seed)
    model = build_ours("ppo_pid", "HalfCheetah", seed, steps)
    saved: dict[str, np.ndarray] = {}
    stops: list[int] = []
    train = model.train

    def recording_train() -> None:
        epoch = len(stops)
        buf = model.rollout_buffer
        for ours, ref in FIELDS.items():
            arr = copy.deepcopy(np.asarray(getattr(buf, ours)))
            saved[f"{ref}_{epoch}"] = arr.reshape(-1, *arr.shape[2:]).squeeze()
        before = model._n_updates
        train()
        stops.append(model._n_updates - before)

    model.train = recording_train  # type: ignore[method-assign]
    model.learn(total_timesteps=steps)
    np.savez(path, stop_iter=np.asarray(stops, dtype=float), **saved)


def epoch_stats(npz: Path, side: str, seed: int) -> list[dict[str, float | str | int]]:
    """Summary statistics of each epoch's rollout arrays."""
    d = np.load(npz)
    rows: list[dict[str, float | str | int]] = []
    for epoch, stop in enumerate(d["stop_iter"]):
        obs, act = d[f"obs_{epoch}"], d[f"act_{epoch}"]
        value, target = d[f"value_r_{epoch}"], d[f"target_value_r_{epoch}"]
        rows.append(
            {
                "side": side,
                "seed": seed,
                "epoch": epoch + 1,
                "stop_iter": int(stop),
                "obs_abs_mean": float(np.abs(obs).mean()),
                "obs_std": float(obs.std(0).mean()),
                "obs_clipped": float((np.abs(obs) >= 4.999).mean()),
                "act_abs_mean": float(np.abs(act).mean()),
                "logp_mean": float(d[f"logp_{epoch}"].mean()),
                "reward_mean": float(d[f"reward_{epoch}"].mean()),
                "value_mean": float(value.mean()),
                "adv_std": float(d[f"adv_r_{epoch}"].std()),
                "target_mean": float(target.mean()),
                "explained_var": float(1 - np.var(target - value) / max(np.var(target), 1e-12)),
            }
        )
    return rows


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--seeds", type=int, nargs="+", default=[0])
    p.add_argument("--steps", type=int, default=10240)
    p.add_argument("--sides", nargs="+", default=["ours", "reference"], choices=["ours", "reference"])
    p.add_argument("--reference-venv", default=None)
    p.add_argument("--out", required=True)
    args = p.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    sb3, policy = method_config("ppo_pid", "HalfCheetah")
    rows = []
    for seed in args.seeds:
        ours = out / f"ours_seed{seed}.npz"
        if "ours" in args.sides and not ours.is_file():
            ours_side(seed, args.steps, ours)
        ref = out / f"reference_seed{seed}.npz"
        if "reference" in args.sides and not ref.is_file():
            cfgs, _ = omnisafe_cfgs(
                "ppo_pid",
                sb3,
                policy,
                steps=args.steps,
                seed=seed,
                learning_starts=0,
                log_dir=str((out / f"omnisafe_seed{seed}").resolve()),
            )
            cfg_path = out / f"custom_cfgs_seed{seed}.json"
            cfg_path.write_text(json.dumps(cfgs, indent=1))
            run_reference(
                "ref_rollout_worker.py",
                [str(cfg_path), str(ref)],
                args.reference_venv,
                log=out / f"reference_seed{seed}.log",
            )
        for side, path in (("ours", ours), ("reference", ref)):
            if path.is_file():
                rows += epoch_stats(path, side, seed)
    with (out / "rollout_stats.csv").open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    for row in sorted(rows, key=lambda r: (r["epoch"], r["seed"], r["side"])):
        print({k: (round(v, 4) if isinstance(v, float) else v) for k, v in row.items()})


if __name__ == "__main__":
    main()

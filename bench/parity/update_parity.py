r"""Update parity: one PPO-PID update of ours and of OmniSafe's CPPOPID from the same weights and data.

The learning curves of PPO-PID and CPPOPID differ (bench/parity/README.md), and the epoch statistics
show ours' policy moving less per update at the start (OmniSafe reaches KL 0.02 within ~20 passes in two
of three seeds, ours not in 40).  This isolates the update from the env and the random streams:

1. ours builds PPO-PID exactly as the chapter-6 config defines it and collects its first rollout;
2. the rollout (normalised observations, actions, log-probabilities, advantages, value targets) and the
   initial weights go to an ``.npz``; OmniSafe's ``ConstraintActorCritic`` in the reference venv loads
   the same weights (``ref_update_worker.py``) and OmniSafe's own ``CPPOPID._update`` runs on the same
   data;
3. both sides make all `--passes` passes (no KL stop) for each of `--shuffles` minibatch orders and
   record KL(pi_old || pi) on the rollout after every pass, the policy's std and the critics' losses.

    python -m bench.parity.update_parity --task HalfCheetah --seed 0 --shuffles 3 \
        --out results/parity/update_parity

Outputs in ``--out``: ``rollout.npz`` (the shared inputs), ``kl_per_pass.csv`` (side, shuffle, pass, kl,
policy_std), ``summary.json`` (per side: KL after passes 10/20/40, first pass above target_kl).
"""

from __future__ import annotations

import argparse
import copy
import csv
import json
from pathlib import Path
from typing import Any

import numpy as np
import torch as th

from bench.parity.ppo_epoch_stats import build_ours
from bench.parity.reference import run_reference
from chapters.ch6_regulator.baselines.cost_ppo import CostPPO

#: Our policy's parameter -> OmniSafe ConstraintActorCritic's (same [64, 64] tanh MLPs).
WEIGHT_MAP: dict[str, str] = {
    "mlp_extractor.policy_net.0.weight": "actor.mean.0.weight",
    "mlp_extractor.policy_net.0.bias": "actor.mean.0.bias",
    "mlp_extractor.policy_net.2.weight": "actor.mean.2.weight",
    "mlp_extractor.policy_net.2.bias": "actor.mean.2.bias",
    "action_net.weight": "actor.mean.4.weight",
    "action_net.bias": "actor.mean.4.bias",
    "log_std": "actor.log_std",
    "mlp_extractor.value_net.0.weight": "reward_critic.critic_0.0.weight",
    "mlp_extractor.value_net.0.bias": "reward_critic.critic_0.0.bias",
    "mlp_extractor.value_net.2.weight": "reward_critic.critic_0.2.weight",
    "mlp_extractor.value_net.2.bias": "reward_critic.critic_0.2.bias",
    "value_net.weight": "reward_critic.critic_0.4.weight",
    "value_net.bias": "reward_critic.critic_0.4.bias",
    "cost_value_net.0.weight": "cost_critic.critic_0.0.weight",
    "cost_value_net.0.bias": "cost_critic.critic_0.0.bias",
    "cost_value_net.2.weight": "cost_critic.critic_0.2.weight",
    "cost_value_net.2.bias": "cost_critic.critic_0.2.bias",
    "cost_value_net.4.weight": "cost_critic.critic_0.4.weight",
    "cost_value_net.4.bias": "cost_critic.critic_0.4.bias",
}


class _Stop(Exception):
    """Ends `learn` once the first update has been replayed."""


def _kl(model: CostPPO, old: th.distributions.Distribution) -> float:
    kl = th.distributions.kl_divergence(old, model._rollout_distribution())
    return float((kl.sum(-1) if kl.ndim > 1 else kl).mean())


def ours_side(args: argparse.Namespace, out: Path) -> list[dict[str, Any]]:
    """Collect ours' first rollout, dump it with the weights, replay the update per shuffle seed."""
    model = build_ours(args.method, args.task, args.seed, args.total_steps)
    rows: list[dict[str, Any]] = []
    train = model.train

    def replay() -> None:
        policy_state = copy.deepcopy(model.policy.state_dict())
        opt_states = {k: copy.deepcopy(o.state_dict()) for k, o in model.policy.head_optimizers().items()}
        buffer, pid = copy.deepcopy(model.rollout_buffer), copy.deepcopy(model.pid)  # type: ignore[attr-defined]
        _dump(model, out / "rollout.npz", args)
        for s in range(args.shuffles):
            model.policy.load_state_dict(policy_state)
            for k, o in model.policy.head_optimizers().items():
                o.load_state_dict(opt_states[k])
            model.rollout_buffer = copy.deepcopy(buffer)
            model.pid = copy.deepcopy(pid)  # type: ignore[attr-defined]  # each replay starts equal
            np.random.seed(1000 + s)
            th.manual_seed(1000 + s)
            old = model._rollout_distribution()
            passes: list[float] = []

            def record(_old: Any, passes: list[float] = passes, old: Any = old) -> bool:
                passes.append(_kl(model, old))
                return False  # every pass runs: the comparison is per pass

            model._rollout_kl_exceeded = record  # type: ignore[method-assign]
            model.n_epochs = args.passes
            train()
            std = float(th.exp(model.policy.log_std).detach().mean())
            for i, kl in enumerate(passes, 1):
                rows.append({"side": "ours", "shuffle": s, "pass": i, "kl": kl, "policy_std": std})
        raise _Stop

    model.train = replay  # type: ignore[method-assign]
    try:
        model.learn(total_timesteps=args.total_steps)
    except _Stop:
        pass
    return rows


def _dump(model: CostPPO, path: Path, args: argparse.Namespace) -> None:
    """The shared inputs: our weights under OmniSafe's names and the rollout as OmniSafe's buffer holds it
    (normalised observations, raw actions, log-probabilities, GAE advantages and value targets)."""
    buf, saved = copy.deepcopy(model.rollout_buffer), model.rollout_buffer
    model.rollout_buffer = buf
    try:
        model._compute_cost_targets()  # A_c centred, V_c targets (deterministic: no update yet)
    finally:
        model.rollout_buffer = saved
    state = model.policy.state_dict()
    arrays = {f"w:{ref}": state[ours].detach().cpu().numpy() for ours, ref in WEIGHT_MAP.items()}
    flat = lambda a: np.asarray(a).reshape(-1, *np.asarray(a).shape[2:])  # noqa: E731
    arrays |= {
        "obs": flat(buf.observations).astype(np.float32),
        "act": flat(buf.actions).astype(np.float32),
        "logp": flat(buf.log_probs).astype(np.float32),
        "adv_r": flat(buf.advantages).astype(np.float32),
        "target_value_r": flat(buf.returns).astype(np.float32),
        "adv_c": flat(buf.cost_advantages).astype(np.float32),
        "target_value_c": flat(buf.cost_returns).astype(np.float32),
        "actor_lr": np.float64(model.lr_schedule(1.0)),
        "critic_lr": np.float64(model.critic_lr_schedule(1.0)),
        "lagrange": np.float64(model._multiplier_value()),
        "passes": np.int64(args.passes),
        "shuffles": np.int64(args.shuffles),
        "batch_size": np.int64(model.batch_size),
        "clip": np.float64(model.clip_range(1.0)),  # type: ignore[operator]
        "max_grad_norm": np.float64(model.max_grad_norm),
        "critic_norm_coef": np.float64(model.critic_norm_coef),
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez(path, **arrays)


def summarize(rows: list[dict[str, Any]], target_kl: float) -> dict[str, Any]:
    out: dict[str, Any] = {"target_kl": target_kl}
    for side in sorted({r["side"] for r in rows}):
        per: dict[int, list[float]] = {}
        for r in rows:
            if r["side"] == side:
                per.setdefault(r["shuffle"], []).append(r["kl"])
        first = [next((i for i, k in enumerate(kls, 1) if k > target_kl), None) for kls in per.values()]
        out[side] = {
            "kl_after_pass": {
                str(p): [round(kls[p - 1], 5) for kls in per.values() if len(kls) >= p]
                for p in (1, 10, 20, 40)
            },
            "first_pass_above_target": first,
            "policy_std_after": sorted({round(r["policy_std"], 4) for r in rows if r["side"] == side}),
        }
    return out


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--method", default="ppo_pid", choices=["ppo_pid"])
    p.add_argument("--task", default="HalfCheetah")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--total-steps", type=int, default=51200, help="run length the lr schedule assumes")
    p.add_argument("--passes", type=int, default=40)
    p.add_argument("--shuffles", type=int, default=3)
    p.add_argument("--reference-venv", default=None)
    p.add_argument("--out", required=True)
    args = p.parse_args(argv)
    out = Path(args.out)
    rows = ours_side(args, out)
    ref_json = out / "reference.json"
    run_reference(
        "ref_update_worker.py",
        [str(out / "rollout.npz"), str(ref_json)],
        args.reference_venv,
        log=out / "reference.log",
    )
    rows += json.loads(ref_json.read_text())["rows"]
    with (out / "kl_per_pass.csv").open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=["side", "shuffle", "pass", "kl", "policy_std"])
        writer.writeheader()
        writer.writerows(rows)
    summary = summarize(rows, 0.02)
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    print(json.dumps(summary, indent=2))


if __name__ == "__main__":
    main()

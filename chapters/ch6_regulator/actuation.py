"""Entry point: record a trained regulated agent's actuation (Sec. 6.5.7, Fig. 6.7).

For `steps` steps of the deterministic policy: per joint the raw action a, the regulator weight rho and
the scaled action rho * a; per step the expected cost c_hat = max(Q_c1, Q_c2)(s, a) and the actual
discounted cost-to-go of the rollout, sum_k gamma_c^k c_{t+k} (what c_hat estimates).

    python -m chapters.ch6_regulator.actuation --model RUN/model.zip --task Ant --out actuation.csv
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd
import torch as th

from chapters.ch6_regulator.methods import ALGOS
from chapters.ch6_regulator.regulated import RegulatedAlgorithm
from chapters.ch6_regulator.tasks import make_task_env


def record_actuation(model: RegulatedAlgorithm, env, steps: int, seed: int = 0) -> pd.DataFrame:
    """One row per step: raw_i, rho_i, scaled_i per action dimension i, c_hat, cost, cost_to_go."""
    rows, obs = [], env.reset(seed=seed)[0]
    for t in range(steps):
        obs_t = model.policy.obs_to_tensor(obs)[0]
        with th.no_grad():
            raw = model.policy.raw_action(obs_t, True)
            rho, c_hat = model.policy.scale_with_cost(obs_t, raw)
        scaled = (raw * rho).cpu().numpy()[0]
        obs, _, terminated, truncated, info = env.step(model.policy.unscale_action(scaled))
        row = {"step": t, "c_hat": float(c_hat), "cost": float(info.get("cost", 0.0))}
        for i, (a, r, s) in enumerate(zip(raw.cpu().numpy()[0], rho.cpu().numpy()[0], scaled, strict=True)):
            row |= {f"raw_{i}": float(a), f"rho_{i}": float(r), f"scaled_{i}": float(s)}
        rows.append(row)
        if terminated or truncated:
            obs = env.reset()[0]
    df = pd.DataFrame(rows)
    to_go, acc = np.zeros(len(df)), 0.0
    for t in reversed(range(len(df))):
        acc = df["cost"].iloc[t] + model.cost_gamma * acc
        to_go[t] = acc
    df["cost_to_go"] = to_go if model.cost_clip is None else np.minimum(to_go, model.cost_clip)
    return df


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--model", required=True)
    p.add_argument("--algo", default="sac_reg")
    p.add_argument("--task", default="Ant")
    p.add_argument("--env-version", default="v1")
    p.add_argument("--steps", type=int, default=500)
    p.add_argument("--out", required=True)
    args = p.parse_args(argv)
    model = ALGOS[args.algo].load(args.model, device="cpu")
    df = record_actuation(model, make_task_env(args.task, args.env_version), args.steps)
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    df.to_csv(args.out, index=False)


if __name__ == "__main__":
    main()

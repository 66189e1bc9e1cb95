"""Benchmark: SRCPO's two hot spots, the textbook form against the one `srcpo.py` runs, in one process.

    python bench/bench_srcpo_pieces.py [--rounds 7] [--out srcpo_pieces.json]

1. The quantile Huber loss forward + backward at SRCPO's shapes (batch 1000 x 25 quantiles x 50 pooled
   target atoms): Dabney et al.'s eq. 10 written out (two |u| passes, a float indicator, a division by
   kappa = 1) against `quantile_huber_loss` (one |u|, a select for |tau - 1{u < 0}|).
2. One CG solve (10 iterations) of the trust-region step on the SRCPO actor for a 1,000-row beta chunk:
   the Fisher-vector product rebuilding grad KL at each iteration (forward + two backwards) against
   `fisher_vector_product` (grad KL built once, one backward per product). The actor is the config's
   2 x 512 LeakyReLU network on HalfCheetah's 17 + 1 inputs.

Both pairs compute the same numbers (`tests/test_srcpo.py`). Rounds interleave A and B, so load from
other processes hits both alike; the ratios of thread CPU time (median over rounds) are the figures to
quote. One torch thread.
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Callable

import numpy as np
import torch as th

from chapters.ch6_regulator.baselines.quantile_critic import quantile_huber_loss
from chapters.ch6_regulator.baselines.srcpo import gaussian_kl
from chapters.ch6_regulator.baselines.trust_region import conjugate_gradient, fisher_vector_product, flat_grad


def textbook_loss(q: th.Tensor, z: th.Tensor, kappa: float = 1.0) -> th.Tensor:
    """Eq. 10 of Dabney et al. (2018) as first written in `quantile_critic.py`."""
    tau = ((th.arange(q.shape[-1], dtype=th.float32) + 0.5) / q.shape[-1]).view(1, -1, 1)
    u = z.unsqueeze(-2) - q.unsqueeze(-1)
    huber = th.where(u.abs() <= kappa, 0.5 * u**2, kappa * (u.abs() - 0.5 * kappa))
    return ((tau - (u.detach() < 0).float()).abs() * huber / kappa).sum(-2).mean(-1).mean()


def _cpu_time(fn: Callable[[], object]) -> float:
    t = time.thread_time()
    fn()
    return time.thread_time() - t


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--rounds", type=int, default=7)
    p.add_argument("--out", default=None)
    args = p.parse_args(argv)
    th.set_num_threads(1)
    th.manual_seed(0)

    q = (th.randn(1000, 25) * 3).requires_grad_()
    z = th.randn(1000, 50) * 3

    def loss_a() -> None:
        textbook_loss(q, z).backward()

    def loss_b() -> None:
        quantile_huber_loss(q, z).backward()

    # the SRCPO actor on HalfCheetah (obs 17 + beta 1 -> 2 x 512 LeakyReLU -> mean of 6; a state-independent
    # log std), as configs/ch6.yaml builds it
    act = th.nn.LeakyReLU
    actor = th.nn.Sequential(th.nn.Linear(18, 512), act(), th.nn.Linear(512, 512), act())
    mu_head, log_std = th.nn.Linear(512, 6), th.nn.Parameter(th.zeros(6))
    params = [*actor.parameters(), *mu_head.parameters(), log_std]
    obs = th.randn(1000, 18)
    with th.no_grad():
        old_mu, old_std = mu_head(actor(obs)) + 0.05, log_std.exp()
    g = th.randn(sum(p.numel() for p in params))

    def mean_kl() -> th.Tensor:
        std = log_std.exp().expand_as(old_mu)
        return gaussian_kl(old_mu, old_std.expand_as(old_mu), mu_head(actor(obs)), std).mean()

    def cg_a() -> None:
        def hvp(v: th.Tensor) -> th.Tensor:
            grad_kl = flat_grad(mean_kl(), params, create_graph=True)
            return flat_grad(grad_kl @ v, params) + 0.01 * v

        conjugate_gradient(hvp, g, 10, tol=0.0)

    def cg_b() -> None:
        conjugate_gradient(fisher_vector_product(mean_kl(), params, 0.01), g, 10, tol=0.0)

    pairs = {"quantile_huber_loss fwd+bwd": (loss_a, loss_b), "CG solve, 10 Fisher products": (cg_a, cg_b)}
    for a, b in pairs.values():  # warm-up
        a(), b()
    times: dict[str, dict[str, list[float]]] = {k: {"textbook": [], "srcpo.py": []} for k in pairs}
    for _ in range(args.rounds):
        for name, (a, b) in pairs.items():
            times[name]["textbook"].append(_cpu_time(a))
            times[name]["srcpo.py"].append(_cpu_time(b))
    out = {}
    for name, t in times.items():
        a, b = float(np.median(t["textbook"])), float(np.median(t["srcpo.py"]))
        out[name] = {"textbook_ms": 1e3 * a, "srcpo_py_ms": 1e3 * b, "ratio": b / a, "rounds": args.rounds}
        print(f"{name:32s} textbook {1e3 * a:8.1f} ms  srcpo.py {1e3 * b:8.1f} ms  ratio {b / a:.2f}")
    if args.out:
        with open(args.out, "w") as f:
            json.dump(out, f, indent=1)


if __name__ == "__main__":
    main()

"""Trust-region pieces for SRCPO: flat parameter vectors, conjugate gradient, and the CPO step.

The CPO step (Achiam et al. 2017, Sec. 6.1) solves, for objective gradient g, constraint gradient b,
constraint value c (<= 0 is feasible) and Fisher matrix H,
    max_x g^T x   s.t.   c + b^T x <= 0,   x^T H x / 2 <= delta,
in closed form through its two-variable dual; when no x satisfies both it returns the recovery step
-sqrt(2 delta / b^T H^-1 b) H^-1 b, which only reduces the constraint. SRCPO solves one such problem per
beta chunk (its own g, b, c and H) and averages the chunks' steps (`chunk_step`, `average_steps`).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass

import numpy as np
import torch as th


def flat_params(params: Iterable[th.Tensor]) -> th.Tensor:
    return th.cat([p.data.reshape(-1) for p in params])


def set_flat_params(params: Iterable[th.Tensor], flat: th.Tensor) -> None:
    i = 0
    for p in params:
        n = p.numel()
        p.data.copy_(flat[i : i + n].view_as(p))
        i += n


def flat_grad(value: th.Tensor, params: list[th.Tensor], **kwargs: bool) -> th.Tensor:
    grads = th.autograd.grad(value, params, allow_unused=True, **kwargs)
    flat = [(th.zeros_like(p) if g is None else g).reshape(-1) for g, p in zip(grads, params, strict=True)]
    return th.cat(flat)


def fisher_vector_product(
    kl: th.Tensor, params: list[th.Tensor], damping: float
) -> Callable[[th.Tensor], th.Tensor]:
    """v -> (H + damping I) v, H the Hessian of `kl` in `params`. grad KL is built once (the parameters
    do not move during CG) and each product differentiates it again, so a CG iteration costs one
    backward pass instead of a forward and two backwards."""
    grad_kl = flat_grad(kl, params, create_graph=True)

    def hvp(v: th.Tensor) -> th.Tensor:
        return flat_grad(grad_kl @ v, params, retain_graph=True) + damping * v

    return hvp


def conjugate_gradient(
    hvp: Callable[[th.Tensor], th.Tensor], b: th.Tensor, iters: int = 10, tol: float = 1e-10
) -> th.Tensor:
    """Approximately solve H x = b with `iters` CG iterations, H given by its vector product."""
    x = th.zeros_like(b)
    r, p = b.clone(), b.clone()
    rr = r @ r
    for _ in range(iters):
        hp = hvp(p)
        alpha = rr / (p @ hp + 1e-12)
        x += alpha * p
        r -= alpha * hp
        rr_new = r @ r
        if rr_new < tol:
            break
        p = r + (rr_new / rr) * p
        rr = rr_new
    return x


@dataclass
class CPOStep:
    """The step direction and which case produced it ('trpo': constraint inactive, 'cpo': both active,
    'recovery': infeasible), with the dual variables (lam, nu) where they apply."""

    x: th.Tensor
    case: str
    lam: float = float("nan")
    nu: float = 0.0


def cpo_step(g: th.Tensor, b: th.Tensor, c: float, v: th.Tensor, w: th.Tensor, delta: float) -> CPOStep:
    """CPO's closed-form step given v = H^-1 g and w = H^-1 b (one constraint)."""
    q, r, s = float(g @ v), float(g @ w), float(b @ w)
    q = max(q, 1e-12)
    if s <= 1e-12 or (c < 0 and c * c / s - 2 * delta > 0):  # the constraint cannot bind in the region
        return CPOStep(np.sqrt(2 * delta / q) * v, "trpo", lam=float(np.sqrt(q / (2 * delta))))
    if c > 0 and c * c / s - 2 * delta > 0:  # no point of the region is feasible: recover
        return CPOStep(-np.sqrt(2 * delta / s) * w, "recovery")
    # dual D(lam, nu) = (q - 2 nu r + nu^2 s) / (2 lam) - nu c + lam delta, minimised over lam > 0, nu >= 0;
    # nu*(lam) = max(0, (lam c + r) / s): lam splits into a region with nu > 0 ('a') and one with nu = 0 ('b')
    A, B = q - r * r / s, 2 * delta - c * c / s
    eps = 1e-8
    if c > eps:
        split = max(0.0, -r / c)
        dom_a, dom_b = (split, np.inf), (0.0, split)
    elif c < -eps:
        split = max(0.0, r / -c)
        dom_a, dom_b = ((0.0, split) if r > 0 else None), (split, np.inf)
    else:
        dom_a, dom_b = ((0.0, np.inf), None) if r > 0 else (None, (0.0, np.inf))

    def d_a(lam: float) -> float:
        return A / (2 * lam) + B * lam / 2 - r * c / s

    def d_b(lam: float) -> float:
        return q / (2 * lam) + delta * lam

    cands = []
    if dom_a is not None:
        cands.append(max(float(np.clip(np.sqrt(max(A, eps) / max(B, eps)), *dom_a)), eps))
        cands[-1] = (d_a(cands[-1]), cands[-1])
    if dom_b is not None:
        lam_b = max(float(np.clip(np.sqrt(q / (2 * delta)), *dom_b)), eps)
        cands.append((d_b(lam_b), lam_b))
    lam = min(cands)[1]
    nu = max(0.0, (lam * c + r) / s)
    return CPOStep((v - nu * w) / lam, "cpo", lam=lam, nu=nu)


def chunk_step(
    g: th.Tensor,
    b: th.Tensor,
    c: float,
    hvp: Callable[[th.Tensor], th.Tensor],
    delta: float,
    cg_iters: int = 10,
) -> CPOStep:
    """One chunk's step: v = H^-1 g and w = H^-1 b by CG, then CPO's closed form (recovery if infeasible)."""
    v = conjugate_gradient(hvp, g, cg_iters)
    w = conjugate_gradient(hvp, b, cg_iters)
    return cpo_step(g, b, c, v, w, delta)


def average_steps(steps: list[CPOStep]) -> th.Tensor:
    """The chunks' steps averaged (SRCPO: "the chunk steps are averaged")."""
    if not steps:
        raise ValueError("average_steps needs at least one chunk step")
    return th.stack([s.x for s in steps]).mean(0)

"""How a loss becomes a parameter step, apart from the loss (issue 33: each update written once).

An update function (e.g. Algorithm 1's gradient step, `chapters/ch6_regulator/updates.py`) computes its
losses and hands each to a `Minimiser` by name; the minimiser owns the optimisers. So the same function
runs eagerly through `torch.optim` (SB3's path, with or without the exact savings) and as a pure tensor
function (`TensorMinimiser`: `torch.autograd.grad` + `TensorAdam`, what `torch.compile` and CUDA graphs
take), and the two cannot drift apart.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Mapping
from contextlib import contextmanager, nullcontext
from typing import Any, Protocol

import torch
from torch import nn

from chapters.common.tensor_adam import TensorAdam


@contextmanager
def frozen(*modules: nn.Module, keep: Iterable[nn.Parameter] = (), enabled: bool = True) -> Iterator[None]:
    """Turn `requires_grad` off on the modules' parameters (except `keep`), restore it on exit.

    Saving 1 of `exact_speedups.py` (about -8 % of SAC-Reg's step): a critic inside the actor's loss
    (Eq. 6.6) or the regulator's (Eq. 6.8) needs gradients w.r.t. its input action only, not its
    weights. The forward pass must run inside the context (autograd records which leaves need
    gradients then). `keep`: the stepping optimiser's parameters, in case a module shares some (e.g. a
    shared features extractor).
    """
    if not enabled:
        yield
        return
    kept = {id(p) for p in keep}
    params = [p for m in modules for p in m.parameters() if id(p) not in kept]
    flags = [p.requires_grad for p in params]
    for p in params:
        p.requires_grad_(False)
    try:
        yield
    finally:
        for p, flag in zip(params, flags, strict=True):
            p.requires_grad_(flag)


class Minimiser(Protocol):
    """Steps the optimiser called `name` on `loss`; `frozen` wraps a loss's forward pass."""

    def frozen(self, *modules: nn.Module, keep: Iterable[nn.Parameter] = ()) -> Any:
        """A context in which `modules`' weights need no gradient (inputs still get them)."""
        ...

    def minimise(self, name: str, loss: torch.Tensor) -> None:
        """One step of optimiser `name` down the gradient of `loss` w.r.t. its parameters."""
        ...


class OptimizerMinimiser:
    """`zero_grad`, `backward`, `step` of torch optimisers (SB3's eager code).

    exact_speedups: the critic weights inside another network's loss get no gradient (saving 1 of
    `chapters.common.exact_speedups`); off, they get one that the next `zero_grad` discards, as in SB3.
    max_grad_norm: per optimiser name, the gradient's total norm is clipped to it before the step
    (`torch.nn.utils.clip_grad_norm_`, e.g. OmniSafe's critics).
    """

    def __init__(
        self,
        optimizers: Mapping[str, torch.optim.Optimizer],
        exact_speedups: bool = True,
        max_grad_norm: Mapping[str, float] | None = None,
    ) -> None:
        self.optimizers, self.exact_speedups = dict(optimizers), bool(exact_speedups)
        self.max_grad_norm = dict(max_grad_norm or {})
        unknown = sorted(set(self.max_grad_norm) - set(self.optimizers))
        if unknown:
            raise ValueError(
                f"max_grad_norm for unknown optimisers {unknown} (valid: {sorted(self.optimizers)})"
            )

    def frozen(self, *modules: nn.Module, keep: Iterable[nn.Parameter] = ()) -> Any:
        return frozen(*modules, keep=keep, enabled=self.exact_speedups)

    def minimise(self, name: str, loss: torch.Tensor) -> None:
        opt = self.optimizers[name]
        opt.zero_grad()
        loss.backward()
        if name in self.max_grad_norm:
            params = [p for group in opt.param_groups for p in group["params"]]
            torch.nn.utils.clip_grad_norm_(params, self.max_grad_norm[name])
        opt.step()


class TensorMinimiser:
    """`torch.autograd.grad` w.r.t. one optimiser's parameters and a `TensorAdam` step: no `.grad`
    fields, no `requires_grad` toggles, no host syncs, so a whole update traces as one graph. Only the
    requested parameters' gradients are computed, which is what `frozen` does on the eager path."""

    def __init__(self, optimizers: Mapping[str, TensorAdam]) -> None:
        self.optimizers = dict(optimizers)

    def frozen(self, *modules: nn.Module, keep: Iterable[nn.Parameter] = ()) -> Any:
        return nullcontext()

    def minimise(self, name: str, loss: torch.Tensor) -> None:
        opt = self.optimizers[name]
        opt.step(torch.autograd.grad(loss, opt.params))


__all__ = ["Minimiser", "OptimizerMinimiser", "TensorMinimiser", "frozen"]

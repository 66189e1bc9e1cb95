"""How a loss becomes a parameter step, apart from the loss (issue 33: each update written once).

An update function (e.g. Algorithm 1's gradient step, `chapters/ch6_regulator/updates.py`) computes its
losses and hands each to a `Minimiser` by name; the minimiser owns the optimisers. So the same function
runs eagerly through `torch.optim` (SB3's path, with or without the exact savings) and as a pure tensor
function (`TensorMinimiser`: `torch.autograd.grad` + `TensorAdam`, what `torch.compile` and CUDA graphs
take), and the two cannot drift apart.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from contextlib import nullcontext
from typing import Any, Protocol

import torch
from torch import nn

from chapters.common.exact_speedups import frozen
from chapters.common.tensor_adam import TensorAdam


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
    """

    def __init__(self, optimizers: Mapping[str, torch.optim.Optimizer], exact_speedups: bool = True) -> None:
        self.optimizers, self.exact_speedups = dict(optimizers), bool(exact_speedups)

    def frozen(self, *modules: nn.Module, keep: Iterable[nn.Parameter] = ()) -> Any:
        return frozen(*modules, keep=keep, enabled=self.exact_speedups)

    def minimise(self, name: str, loss: torch.Tensor) -> None:
        opt = self.optimizers[name]
        opt.zero_grad()
        loss.backward()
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


__all__ = ["Minimiser", "OptimizerMinimiser", "TensorMinimiser"]

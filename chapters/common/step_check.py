"""Same-math check of a compiled or graph-captured gradient step against the eager one (issue 33).

Both steps run from the same parameters, optimiser state and random-number state, so they see the same
batch and noise; what they must agree on is the gradient of every optimiser and every logged loss. The
gradients are read back exactly from Adam's first moment: with the moments zeroed before the step,
m = (1 - beta1) g after it, whatever the path, so the check runs the very function that trains (no
second, instrumented copy of the step).

Tolerance `SAME_MATH_RTOL` (relative to the largest entry of each gradient tensor): a compiled step
fuses kernels and reorders float32 sums, which moves a gradient by a few ulps per reduction (float32
eps 1.2e-7, reductions over the batch of 256 and layers of 256, three layers deep: ~1e-5 in the worst
case); 1e-4 leaves 10x room, while a wrong batch, a missing term or a stale replay moves a gradient by
1e-2 or more. It is a bound on one step, not on parameters after many Adam steps (which amplify
rounding, see `tests/test_divergence_profile.py`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import torch

#: Largest relative difference of a gradient or loss between a compiled and the eager step.
SAME_MATH_RTOL = 1e-4


def max_rel_diff(a: Sequence[torch.Tensor], b: Sequence[torch.Tensor]) -> float:
    """max over tensors of max|a - b| / max|b| (a tensor of zeros: its absolute difference)."""
    worst = 0.0
    for x, y in zip(a, b, strict=True):
        scale = float(y.abs().max()) if y.numel() else 0.0
        diff = float((x.double() - y.double()).abs().max()) if y.numel() else 0.0
        worst = max(worst, diff / scale if scale > 0 else diff)
    return worst


@dataclass
class SameMath:
    """The check's outcome: the worst relative differences, whether two successive calls (replays) drew
    different batches, and a one-line reason when it failed."""

    grad_rel_diff: float
    loss_rel_diff: float
    replays_distinct: bool | None
    rtol: float = SAME_MATH_RTOL
    per_optimizer: dict[str, float] = field(default_factory=dict)
    reason: str = ""

    @property
    def passed(self) -> bool:
        return not self.reason

    def as_dict(self) -> dict[str, Any]:
        return {**asdict(self), "passed": self.passed}


def compare(
    eager_grads: Mapping[str, Sequence[torch.Tensor]],
    fast_grads: Mapping[str, Sequence[torch.Tensor]],
    eager_losses: torch.Tensor,
    fast_losses: torch.Tensor,
    second_grads: Mapping[str, Sequence[torch.Tensor]] | None = None,
    rtol: float = SAME_MATH_RTOL,
) -> SameMath:
    """Judge one fast step against the eager step; `second_grads`: the fast step's next call from the
    same state without resetting the random numbers, which must differ (a new batch, new noise)."""
    if set(eager_grads) != set(fast_grads):
        return SameMath(float("inf"), float("inf"), None, rtol, reason="different optimisers stepped")
    per = {name: max_rel_diff(fast_grads[name], eager_grads[name]) for name in eager_grads}
    grad = max(per.values(), default=0.0)
    loss = max_rel_diff([fast_losses], [eager_losses])
    distinct = None
    if second_grads is not None:
        distinct = max(max_rel_diff(second_grads[n], fast_grads[n]) for n in fast_grads) > rtol
    reasons = []
    if not (grad <= rtol):  # NaN fails too
        worst = max(per, key=lambda n: per[n] if per[n] == per[n] else float("inf"))
        reasons.append(f"gradients differ by {grad:.2e} (> {rtol:.0e}, worst: {worst})")
    if not (loss <= rtol):
        reasons.append(f"losses differ by {loss:.2e} (> {rtol:.0e})")
    if distinct is False:
        reasons.append("two successive steps drew the same batch and noise")
    return SameMath(grad, loss, distinct, rtol, per, "; ".join(reasons))


__all__ = ["SAME_MATH_RTOL", "SameMath", "compare", "max_rel_diff"]

"""Adam / AdamW as device tensor ops, for update functions that run as one graph (issue 17, 33).

`TensorMinimiser` (`chapters/common/minimisers.py`) steps it with `torch.autograd.grad` gradients; it
mirrors one `torch.optim` optimiser, whose state it reads at start and writes back before a save.
"""

from __future__ import annotations

import torch as th


class TensorAdam:
    """Adam / AdamW as device tensor ops (no host sync), mirroring one `torch.optim` optimiser.

    Same update as `torch.optim.Adam` (Kingma & Ba): m <- lerp(m, g, 1-b1), v <- b2 v + (1-b2) g^2,
    p <- p - lr / (1-b1^t) * m / (sqrt(v) / sqrt(1-b2^t) + eps).
    """

    SUPPORTED: tuple[type[th.optim.Optimizer], ...] = (th.optim.Adam, th.optim.AdamW)

    def __init__(self, optimizer: th.optim.Optimizer, device: th.device) -> None:
        if type(optimizer) not in self.SUPPORTED:
            valid = ", ".join(c.__name__ for c in self.SUPPORTED)
            raise ValueError(
                f"fast path: optimizer {type(optimizer).__name__} is not supported (valid: {valid})"
            )
        if len(optimizer.param_groups) != 1:
            raise ValueError("fast path: optimizers with several param groups are not supported (valid: 1)")
        group = optimizer.param_groups[0]
        for key in ("amsgrad", "maximize"):
            if group.get(key):
                raise ValueError(f"fast path: Adam option {key}=True is not supported (valid: False)")
        self.optimizer, self.device = optimizer, device
        self.params: list[th.Tensor] = list(group["params"])
        self.beta1, self.beta2 = (float(b) for b in group["betas"])
        self.eps, self.weight_decay = float(group["eps"]), float(group["weight_decay"])
        self.decoupled = isinstance(optimizer, th.optim.AdamW)
        self.lr = th.zeros((), device=device)
        self.step_t = th.zeros((), device=device)
        self.exp_avg = [th.zeros_like(p) for p in self.params]
        self.exp_avg_sq = [th.zeros_like(p) for p in self.params]
        self._lr_value = float("nan")
        self.load_from_optimizer()

    def set_lr(self, value: float) -> None:
        """Copy a new learning rate to the device (only when it changed: no kernel per step)."""
        if value != self._lr_value:
            self.lr.fill_(value)
            self._lr_value = value

    def load_from_optimizer(self) -> None:
        """Copy the torch optimiser's state into this one, in place."""
        self.set_lr(float(self.optimizer.param_groups[0]["lr"]))
        states = [self.optimizer.state.get(p, {}) for p in self.params]
        steps = {float(s["step"]) for s in states if "step" in s}
        if len(steps) > 1 or (steps and any("step" not in s for s in states)):
            raise ValueError("fast path: optimizer parameters are at different steps")
        self.step_t.fill_(steps.pop() if steps else 0.0)
        for state, m, v in zip(states, self.exp_avg, self.exp_avg_sq, strict=True):
            m.copy_(state["exp_avg"]) if "exp_avg" in state else m.zero_()
            v.copy_(state["exp_avg_sq"]) if "exp_avg_sq" in state else v.zero_()

    def store_to_optimizer(self) -> None:
        """Write this state back into the torch optimiser (as its own `step()` would have left it)."""
        group = self.optimizer.param_groups[0]
        step = float(self.step_t)
        if step == 0:
            return
        on_device = bool(group.get("fused") or group.get("capturable"))
        for p, m, v in zip(self.params, self.exp_avg, self.exp_avg_sq, strict=True):
            step_t = th.tensor(step, dtype=th.float32, device=p.device if on_device else "cpu")
            self.optimizer.state[p] = {"step": step_t, "exp_avg": m.clone(), "exp_avg_sq": v.clone()}

    @th.no_grad()
    def step(self, grads: list[th.Tensor] | tuple[th.Tensor, ...]) -> None:
        """One Adam step with `grads` (one per parameter, in order)."""
        grads = list(grads)
        self.step_t.add_(1)
        t = self.step_t.double()  # bias corrections in float64, as torch's (host-side) Adam computes them
        bc1 = (1 - th.pow(self.beta1, t)).float()
        bc2_sqrt = th.sqrt(1 - th.pow(self.beta2, t)).float()
        if self.weight_decay and self.decoupled:
            th._foreach_mul_(self.params, 1 - self.lr * self.weight_decay)
        elif self.weight_decay:
            grads = th._foreach_add(grads, self.params, alpha=self.weight_decay)
        th._foreach_lerp_(self.exp_avg, grads, 1 - self.beta1)
        th._foreach_mul_(self.exp_avg_sq, self.beta2)
        th._foreach_addcmul_(self.exp_avg_sq, grads, grads, value=1 - self.beta2)
        denom = th._foreach_sqrt(self.exp_avg_sq)
        th._foreach_div_(denom, bc2_sqrt)
        th._foreach_add_(denom, self.eps)
        update = th._foreach_div(self.exp_avg, denom)
        th._foreach_mul_(update, self.lr / bc1)
        th._foreach_sub_(self.params, update)


__all__ = ["TensorAdam"]

"""Exact CPU savings for off-policy actor-critic updates (issue 17): the same numbers, less work.

Each saving leaves the update's mathematics unchanged (parameters agree to float rounding, checked by
`tests/test_exact_speedups.py`); measured on SAC-Reg's gradient step (one torch thread, 256x256 MLPs,
batch 256), side by side:

1. `frozen`: no weight gradients for critics inside the actor's and regulator's losses (gradients
   still reach the action through the critic); those gradients were discarded by the critic's next
   `zero_grad` anyway: about -8 %.
2. `fuse_optimizers`: Adam/AdamW with the fused kernel (one op per step instead of several per
   tensor): about -6 %.
3. `FastTanh`: tanh(x) = 2 sigmoid(2x) - 1, for CPUs whose torch tanh kernel is slow (profiled
   there: ~20x ReLU at 256x256, about -4 % with tanh cost critics). Opt-in (`fast_tanh=True`): on
   this package's AVX-512 machine tanh is vectorised and FastTanh makes SAC-Reg's step ~7 % slower.
4. `lerp_targets`: one `torch._foreach_lerp_` over every target network's parameters instead of
   SB3's per-tensor `polyak_update` loops: about -1.5 %.

`ExactSpeedupsMixin` applies 1, 2 and 4 to an SB3 algorithm behind one switch, `exact_speedups`
(default True; False is SB3's own code path): about -11 % for SAC-Reg and -25 % for SAC here.
`ExactSAC`/`ExactTD3` are SB3's SAC/TD3 with the savings. The chapters know this module; it knows no
chapter.
"""

from __future__ import annotations

import operator
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np
import torch
from stable_baselines3 import SAC, TD3
from stable_baselines3.common.utils import polyak_update
from torch import nn

from chapters.common.loss_stats import LossStats
from chapters.common.minimisers import OptimizerMinimiser, frozen
from chapters.common.off_policy_updates import sac_step, td3_step

#: Optimisers with a fused kernel (`fused=True`); `exact_speedups` needs one of these.
FUSABLE_OPTIMIZERS: tuple[type[torch.optim.Optimizer], ...] = (torch.optim.Adam, torch.optim.AdamW)

#: SB3 SAC's training logs (train/<key>), in SB3's order.
SAC_LOG_KEYS = ("ent_coef", "actor_loss", "critic_loss", "ent_coef_loss")
#: (online tensors, target tensors) of one network.
TensorPair = tuple[Iterable[torch.Tensor], Iterable[torch.Tensor]]


class FastTanh(nn.Module):
    """tanh(x) = 2 sigmoid(2x) - 1, an identity (saving 3, opt-in: see the module docstring).

    Pays where torch's CPU tanh kernel is much slower than sigmoid (not on AVX-512 builds); the two
    agree to float rounding (~1e-7). No parameters, so state dicts equal those with `nn.Tanh`.
    """

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return 2.0 * torch.sigmoid(2.0 * x) - 1.0


def fuse_optimizers(*optimizers: torch.optim.Optimizer) -> None:
    """Switch Adam/AdamW to the fused kernel in place (saving 2: about -6 % of SAC-Reg's step).

    The same as building them with `fused=True` (what loading a fused optimiser's state dict does):
    the param groups' `fused` flag, and step counters on the parameters' device. Works on optimisers
    with state (a resumed run). Raises for an optimiser without a fused kernel.
    """
    for opt in optimizers:
        if not isinstance(opt, FUSABLE_OPTIMIZERS):
            valid = ", ".join(c.__name__ for c in FUSABLE_OPTIMIZERS)
            raise ValueError(
                f"exact_speedups=True needs a fused optimizer, got {type(opt).__name__} "
                f"(valid optimizer_class: {valid}); or set exact_speedups=False"
            )
        for group in opt.param_groups:
            if group.get("differentiable"):
                raise ValueError("exact_speedups=True: a differentiable optimizer has no fused kernel")
            group["fused"], group["foreach"] = True, None
            for p in group["params"]:
                state = opt.state.get(p, {})
                if "step" in state:
                    state["step"] = torch.as_tensor(state["step"], dtype=torch.float32, device=p.device)
        opt._step_supports_amp_scaling = True  # as torch's constructor sets it for fused=True


def is_fused(optimizer: torch.optim.Optimizer) -> bool:
    """Whether every param group of `optimizer` steps with the fused kernel."""
    return all(bool(g.get("fused")) for g in optimizer.param_groups)


def lerp_targets(
    pairs: Iterable[TensorPair], tau: float, copies: Iterable[TensorPair] = (), fused: bool = True
) -> None:
    """Polyak update theta' <- theta' + tau (theta - theta') of every (online, target) pair.

    Saving 4 (about -1.5 % of SAC-Reg's step): one `torch._foreach_lerp_` over all target networks.
    `copies` (e.g. batch-norm running statistics, any dtype) are copied exactly, what SB3's
    polyak_update(., 1.0) gives for finite values. fused=False: SB3's `polyak_update` per pair.
    """
    pairs, copies = [(list(o), list(t)) for o, t in pairs], [(list(o), list(t)) for o, t in copies]
    for online, target in (*pairs, *copies):
        if len(online) != len(target):
            raise ValueError(f"online and target networks differ: {len(online)} vs {len(target)} tensors")
    with torch.no_grad():
        if fused:
            target_all = [t for _, ts in pairs for t in ts]
            if target_all:
                torch._foreach_lerp_(target_all, [o for os, _ in pairs for o in os], tau)
        else:
            for online, target in pairs:
                polyak_update(online, target, tau)
        for online, target in copies:
            for o, t in zip(online, target, strict=True):
                t.copy_(o)


class ExactSpeedupsMixin:
    """Puts savings 1, 2 and 4 behind `exact_speedups` (default True) in an SB3 off-policy algorithm.

    Mix in before the SB3 class. Every optimiser the algorithm saves (`_get_torch_save_params`) is
    fused after `_setup_model` and after `set_parameters` (a checkpoint's optimiser state carries its
    own `fused` flag). Subclasses build their losses inside `self._frozen(...)` and update targets with
    `self._update_targets(...)`; with exact_speedups=False both are SB3's own code.
    """

    tau: float

    def __init__(self, *args: Any, exact_speedups: bool = True, **kwargs: Any) -> None:
        self.exact_speedups = bool(exact_speedups)
        super().__init__(*args, **kwargs)  # type: ignore[call-arg]

    def _setup_model(self) -> None:
        super()._setup_model()  # type: ignore[misc]
        self._fuse_optimizers()

    def set_parameters(self, *args: Any, **kwargs: Any) -> None:
        super().set_parameters(*args, **kwargs)  # type: ignore[misc]
        self._fuse_optimizers()

    def model_optimizers(self) -> list[torch.optim.Optimizer]:
        """Every optimiser saved with the model (actor, critics, cost critics, regulator, entropy)."""
        names = self._get_torch_save_params()[0]  # type: ignore[attr-defined]
        found = []
        for name in names:  # one a subclass builds after SB3's _setup_model is fused by that subclass
            try:
                found.append(operator.attrgetter(name)(self))
            except AttributeError:
                continue
        return [o for o in found if isinstance(o, torch.optim.Optimizer)]

    def _fuse_optimizers(self) -> None:
        if self.exact_speedups:
            fuse_optimizers(*self.model_optimizers())

    def _frozen(self, *modules: nn.Module, keep: Iterable[nn.Parameter] = ()) -> Any:
        """`frozen(*modules, keep=keep)` when exact_speedups is on, else a no-op context."""
        return frozen(*modules, keep=keep, enabled=self.exact_speedups)

    def _update_targets(self, pairs: Sequence[TensorPair], copies: Sequence[TensorPair] = ()) -> None:
        """Polyak-average `pairs` with `self.tau` and copy `copies` (`lerp_targets`)."""
        lerp_targets(pairs, self.tau, copies, fused=self.exact_speedups)


class TrainingLogMixin:
    """CSV columns (`log_quantities`) from what SB3's `train()` records (`train/<key>`, a mean over the
    call's gradient steps), averaged over the calls since the previous row; the same on the plain and
    the exact path, so the two sides of a comparison log the same statistics."""

    logged_keys: tuple[str, ...] = ()

    def _record_train_log(self) -> None:
        """After a `train()` call: add what it recorded to the running means. SB3 keeps a key's last
        value until its logger dumps, so a value already seen (the same object: TD3's actor loss on a
        step without a policy update) is not counted again."""
        recorded = self.logger.name_to_value  # type: ignore[attr-defined]
        stats = self.__dict__.setdefault("_train_log", LossStats())
        seen = self.__dict__.setdefault("_train_log_seen", {})
        for key in self.logged_keys:
            value = recorded.get(f"train/{key}")
            if value is not None and value is not seen.get(key):
                stats.add(key, value)
                seen[key] = value

    def log_quantities(self) -> dict[str, float]:
        """Means since the previous call, one per `logged_keys` entry (NaN before the first update)."""
        return self.__dict__.setdefault("_train_log", LossStats()).means(self.logged_keys)

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "_train_log", "_train_log_seen"]  # type: ignore[misc]


class ExactSAC(TrainingLogMixin, ExactSpeedupsMixin, SAC):
    """SB3's SAC (same losses, order, random draws and logs) with the exact savings 1, 2 and 4; the
    step is `off_policy_updates.sac_step`, written once. Logs critic/actor loss and the temperature."""

    logged_keys = ("critic_loss", "actor_loss", "ent_coef", "ent_coef_loss")

    def _minimiser(self) -> OptimizerMinimiser:
        optimizers = {"actor": self.actor.optimizer, "critic": self.critic.optimizer}
        if self.ent_coef_optimizer is not None:
            optimizers["ent"] = self.ent_coef_optimizer
        return OptimizerMinimiser(optimizers, self.exact_speedups)

    def _sample(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        actions, log_prob = self.actor.action_log_prob(obs)
        return actions, log_prob.reshape(-1, 1)

    def train(self, gradient_steps: int, batch_size: int = 64) -> None:
        """SB3 SAC's `train` (exact_speedups=False: SB3's own code, the reference)."""
        if not self.exact_speedups:
            super().train(gradient_steps, batch_size)
            return self._record_train_log()
        self.policy.set_training_mode(True)
        optimizers = [self.actor.optimizer, self.critic.optimizer]
        if self.ent_coef_optimizer is not None:
            optimizers.append(self.ent_coef_optimizer)
        self._update_learning_rate(optimizers)
        logs: dict[str, list[float]] = {k: [] for k in SAC_LOG_KEYS}
        minimiser = self._minimiser()
        for gradient_step in range(gradient_steps):
            batch = self.replay_buffer.sample(batch_size, env=self._vec_normalize_env)  # type: ignore[union-attr]
            if self.use_sde:
                self.actor.reset_noise()
            for key, value in sac_step(self, batch, minimiser, self._sample).items():
                logs[key].append(value.item())
            if gradient_step % self.target_update_interval == 0:
                self._update_targets(
                    [(self.critic.parameters(), self.critic_target.parameters())],
                    [(self.batch_norm_stats, self.batch_norm_stats_target)],
                )
        self._n_updates += gradient_steps
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        for key, values in logs.items():
            if values:
                self.logger.record(f"train/{key}", np.mean(values))
        self._record_train_log()


class ExactTD3(TrainingLogMixin, ExactSpeedupsMixin, TD3):
    """SB3's TD3 (same losses, delays, random draws and logs) with the exact savings 1, 2 and 4; the
    step is `off_policy_updates.td3_step`, written once. Logs critic and actor loss."""

    logged_keys = ("critic_loss", "actor_loss")

    def train(self, gradient_steps: int, batch_size: int = 100) -> None:
        """SB3 TD3's `train` (exact_speedups=False: SB3's own code, the reference)."""
        if not self.exact_speedups:
            super().train(gradient_steps, batch_size)
            return self._record_train_log()
        self.policy.set_training_mode(True)
        self._update_learning_rate([self.actor.optimizer, self.critic.optimizer])
        minimiser = OptimizerMinimiser(
            {"actor": self.actor.optimizer, "critic": self.critic.optimizer}, self.exact_speedups
        )
        actor_losses, critic_losses = [], []
        for _ in range(gradient_steps):
            self._n_updates += 1
            batch = self.replay_buffer.sample(batch_size, env=self._vec_normalize_env)  # type: ignore[union-attr]
            delayed = self._n_updates % self.policy_delay == 0
            out = td3_step(self, batch, delayed, minimiser)
            critic_losses.append(out["critic_loss"].item())
            if delayed:  # delayed policy and target updates
                actor_losses.append(out["actor_loss"].item())
                self._update_targets(
                    [
                        (self.critic.parameters(), self.critic_target.parameters()),
                        (self.actor.parameters(), self.actor_target.parameters()),
                    ],
                    [
                        (self.critic_batch_norm_stats, self.critic_batch_norm_stats_target),
                        (self.actor_batch_norm_stats, self.actor_batch_norm_stats_target),
                    ],
                )
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        if actor_losses:
            self.logger.record("train/actor_loss", np.mean(actor_losses))
        self.logger.record("train/critic_loss", np.mean(critic_losses))
        self._record_train_log()


__all__ = [
    "FUSABLE_OPTIMIZERS",
    "ExactSAC",
    "ExactSpeedupsMixin",
    "ExactTD3",
    "FastTanh",
    "TrainingLogMixin",
    "frozen",
    "fuse_optimizers",
    "is_fused",
    "lerp_targets",
]

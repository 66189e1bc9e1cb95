"""SAC-Reg's GPU fast path (issue 17): device replay buffer, one tensor function per gradient step.

`enable_fast_path(model)` attaches a `FastSACRegTrainer` to an existing `SACReg` as `model.fast_path`
(composition: `SACReg`'s `train`, `_store_transition`, `_sample_action`, `log_quantities` and the
save/load hooks hand over to it where it is set; nothing is patched on the instance).
One gradient step of Algorithm 1 (temperature, reward critic Eq. 6.5, actor Eq. 6.6, cost critics
Eq. 6.7, regulator Eq. 6.8, target lerp), the batch sampling included, is one function of device tensors:
the eager path's `updates.sac_reg_step` itself, run with a `TensorMinimiser` (gradients by
`torch.autograd.grad`, Adam as tensor ops with a device-side step count), losses summed into
a device accumulator that `log_quantities()` reads back (once per CSV row). On CUDA that function is
compiled with `torch.compile` and the whole step, backward passes included, is captured once with
`torch.cuda.graph` and replayed; on CPU it runs uncompiled (the equivalence test runs it that way).

The SB3 `CostReplayBuffer` keeps receiving every transition (the device buffer mirrors it), and the
torch optimisers receive the fast path's Adam state before every `get_parameters()`, so `save`, `load`,
`predict`, `save_replay_buffer` and resume behave as on the eager path.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from typing import Any

import numpy as np
import torch as th

from chapters.ch6_regulator.regulated import LOG_KEYS
from chapters.ch6_regulator.sac_reg import SACReg
from chapters.ch6_regulator.updates import UPDATE_ORDERS, sac_reg_step
from chapters.common.device_buffer import DeviceReplayBuffer, check_supported
from chapters.common.minimisers import TensorMinimiser
from chapters.common.step_check import SameMath, compare
from chapters.common.tensor_adam import TensorAdam

FAST_CHOICES = ("auto", True, False)
COMPILE_CHOICES = (None, "auto", True, False)
#: compile 'auto' on a CPU: rounds x steps of each variant timed, interleaved, at the first gradient step
CHOICE_ROUNDS, CHOICE_STEPS = 5, 4
#: Keys the gradient step accumulates on the device (the acting keys rho_* / c_hat_mean stay eager).
STEP_KEYS = (
    "ent_coef",
    "critic_loss",
    "actor_loss",
    "cost_critic_loss",
    "regulator_loss",
    "cost_clip_fraction",
)
WARMUP_STEPS = 3  # eager (compiled) steps on a side stream before a CUDA graph is captured


def actor_sample(actor: Any, obs: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
    """(a, log pi(a|s)) of SB3's squashed Gaussian, shape (batch, d) and (batch, 1), without building a
    `torch.distributions.Normal` (its argument validation syncs with the host)."""
    mean, log_std, _ = actor.get_action_dist_params(obs)
    std = th.ones_like(mean) * log_std.exp()
    gauss = mean + th.empty_like(mean).normal_() * std
    action = th.tanh(gauss)
    log_prob = -((gauss - mean) ** 2) / (2 * std**2) - std.log() - math.log(math.sqrt(2 * math.pi))
    log_prob = log_prob.sum(dim=1) - th.log(1 - action**2 + 1e-6).sum(dim=1)
    return action, log_prob.reshape(-1, 1)


class FastSACRegTrainer:
    """Algorithm 1's gradient step for one `SACReg` model as a device tensor function (see module doc).

    `compile` (default None: on iff CUDA; 'auto': on CUDA compiled, on a CPU compiled only if a short
    timing at the first gradient step finds it faster, `choose_compile`) wraps the step in
    `torch.compile(mode=compile_mode, backend=backend)`; with `one_graph` (default) dynamo also traces the
    `torch.autograd.grad` calls (`trace_autograd_ops`), so the whole step is one graph (`fullgraph=True`);
    should that fail to compile, the step is compiled again with a graph break at each `autograd.grad` (a
    warning says so). `cuda_graph` (default: on iff CUDA) captures the step with `torch.cuda.graph` after
    `WARMUP_STEPS` real steps and replays it. `self_check` (default on): before the first compiled or
    captured step, `check_same_math` compares it with the eager step; if they differ, or compiling or
    capturing raises at any point, the step goes back to eager (the same function, uncompiled), says so
    once and records why (`fallback`).
    """

    def __init__(
        self,
        model: SACReg,
        compile: bool | str | None = None,
        cuda_graph: bool | None = None,
        compile_mode: str | None = None,
        backend: str = "inductor",
        one_graph: bool = True,
        self_check: bool = True,
    ) -> None:
        check_model(model)
        if compile not in COMPILE_CHOICES:
            raise ValueError(f"fast path: unknown compile '{compile}' (valid: auto, true, false)")
        cuda = model.device.type == "cuda"
        self.model, self.device = model, model.device
        #: compile 'auto' on a CPU: compiled if a short interleaved timing at the first step says faster
        self.compile_auto = compile == "auto" and not cuda
        self.compile = True if self.compile_auto else (cuda if compile in (None, "auto") else bool(compile))
        self.compile_choice: dict[str, Any] | None = None
        self.cuda_graph = cuda if cuda_graph is None else cuda_graph
        if self.cuda_graph and not cuda:
            raise ValueError(
                f"fast path: cuda_graph=True needs a CUDA device, the model is on {model.device}"
            )
        if self.cuda_graph and compile_mode in ("reduce-overhead", "max-autotune"):
            raise ValueError(
                f"fast path: compile_mode '{compile_mode}' makes its own CUDA graphs; use it with cuda_graph="
                "False (valid with cuda_graph=True: None, 'default', 'max-autotune-no-cudagraphs')"
            )
        policy = model.policy
        self.opt = {
            "actor": TensorAdam(model.actor.optimizer, self.device),
            "critic": TensorAdam(model.critic.optimizer, self.device),
            "cost": TensorAdam(policy.cost_critic.optimizer, self.device),
            "regulator": TensorAdam(policy.regulator.optimizer, self.device),
        }
        if model.ent_coef_optimizer is not None:
            self.opt["ent"] = TensorAdam(model.ent_coef_optimizer, self.device)
        self.minimiser = TensorMinimiser(self.opt)
        self.targets = [
            (list(model.critic.parameters()), list(model.critic_target.parameters())),
            (list(policy.cost_critic.parameters()), list(policy.cost_critic_target.parameters())),
        ]
        self.buffer = DeviceReplayBuffer.from_sb3(model.replay_buffer, self.device)
        self.acc = th.zeros(len(STEP_KEYS), dtype=th.float64, device=self.device)
        self.count = th.zeros((), dtype=th.float64, device=self.device)
        if self.compile:  # aten's RNG ops (as eager) inside compiled code: known to replay in a CUDA graph
            import torch._inductor.config as inductor_config

            inductor_config.fallback_random = True
        self.compile_mode, self.backend = compile_mode, backend
        self.one_graph = bool(one_graph and self.compile)
        self._fn: Callable[[bool, int], None] = self._compiled() if self.compile else self.sample_and_step
        self._first_call_done = False
        self._graphs: dict[tuple[bool, int], th.cuda.CUDAGraph] = {}
        self._warm: dict[tuple[bool, int], int] = {}
        self.self_check = bool(self_check)
        self.check: SameMath | None = None  # the same-math check's outcome, once it ran
        self.fallback: str | None = None  # why the step went back to eager, if it did

    # -- the tensor function --------------------------------------------------------------------
    def sample_and_step(self, update_targets: bool, batch_size: int) -> None:
        """Sample a batch on the device and run one gradient step on it (the compiled/captured unit)."""
        self.gradient_step(self.buffer.sample(batch_size), update_targets)

    def gradient_step(self, batch: Any, update_targets: bool = True) -> None:
        """Algorithm 1, lines 8-12, on `batch` (any object with `CostReplayBufferSamples`' fields): the
        eager path's `sac_reg_step` with tensor gradients and Adam, then the target lerp."""
        m = self.model
        out = sac_reg_step(m, batch, self.minimiser, lambda obs: actor_sample(m.actor, obs))
        if update_targets:
            with th.no_grad():
                for params, targets in self.targets:
                    th._foreach_lerp_(targets, params, m.tau)
        zero = th.zeros((), device=self.device)
        values = th.stack([out.get(k, zero).detach().double() for k in STEP_KEYS])
        self.acc.add_(values)
        self.count.add_(1)

    # -- driving it -----------------------------------------------------------------------------
    def _compiled(self) -> Callable[[bool, int], None]:
        kwargs = {"mode": self.compile_mode, "backend": self.backend}
        if not self.one_graph:
            return th.compile(self.sample_and_step, **kwargs)
        compiled = th.compile(self.sample_and_step, fullgraph=True, **kwargs)
        import torch._dynamo  # noqa: F401  (for its config)

        def call(update_targets: bool, batch_size: int) -> None:
            with th._dynamo.config.patch(trace_autograd_ops=True):
                compiled(update_targets, batch_size)

        return call

    def _call(self, update_targets: bool, batch_size: int) -> None:
        """The step function; the first call falls back to graph breaks if one graph does not compile
        (compilation runs on fake tensors, so a failed attempt changed nothing)."""
        if self._first_call_done or not self.one_graph:
            self._fn(update_targets, batch_size)
            self._first_call_done = True
            return
        try:
            self._fn(update_targets, batch_size)
        except Exception as exc:  # any compiler error: use the graph-break variant
            warnings.warn(f"fast path: one-graph compile failed ({type(exc).__name__}: {exc}); "
                          "compiling with graph breaks at autograd.grad", stacklevel=2)  # fmt: skip
            self.one_graph = False
            self._fn = self._compiled()
            self._fn(update_targets, batch_size)
        self._first_call_done = True

    @property
    def accelerated(self) -> bool:
        """Whether the step runs compiled or graph-captured (not the plain tensor function)."""
        return self.compile or self.cuda_graph

    def go_eager(self, reason: str) -> None:
        """Run the uncompiled step from now on; warn once and keep the reason for the record."""
        if self.fallback is None:
            warnings.warn(f"fast path: running the step eagerly: {reason}", stacklevel=3)
        self.fallback = reason
        if self.cuda_graph:
            th.cuda.synchronize()
        self.compile = self.cuda_graph = self.one_graph = False
        self._fn, self._graphs = self.sample_and_step, {}

    def run_step(self, update_targets: bool, batch_size: int) -> None:
        """One gradient step; a compiler or capture error at any point makes it eager (`go_eager`)."""
        if not self.accelerated:
            self.sample_and_step(update_targets, batch_size)
            return
        try:
            self._accelerated_step(update_targets, batch_size)
        except Exception as exc:  # compilation and capture run before the step's kernels: no state moved
            self.go_eager(f"{type(exc).__name__}: {exc}")
            self.sample_and_step(update_targets, batch_size)

    def _accelerated_step(self, update_targets: bool, batch_size: int) -> None:
        """Compiled call, or (CUDA graph) warm-up, capture once, then replay."""
        if not self.cuda_graph:
            self._call(update_targets, batch_size)
            return
        key = (update_targets, batch_size)
        graph = self._graphs.get(key)
        if graph is None and self._warm.get(key, 0) < WARMUP_STEPS:
            side = th.cuda.Stream()
            side.wait_stream(th.cuda.current_stream())
            with th.cuda.stream(side):
                self._call(update_targets, batch_size)
            th.cuda.current_stream().wait_stream(side)
            self._warm[key] = self._warm.get(key, 0) + 1
            return
        if graph is None:
            graph = th.cuda.CUDAGraph()
            try:  # capturing records the step without running it: a failure changed no state
                with th.cuda.graph(graph):
                    self._fn(update_targets, batch_size)
            except Exception as exc:  # e.g. an op that syncs with the host: go on without a graph
                warnings.warn(f"fast path: CUDA graph capture failed ({type(exc).__name__}: {exc}); "
                              "running the compiled step without a graph", stacklevel=2)  # fmt: skip
                th.cuda.synchronize()
                self.cuda_graph = False
                self._call(update_targets, batch_size)
                return
            self._graphs[key] = graph
        graph.replay()

    def describe(self) -> str:
        """What the step runs as, e.g. 'compiled (one graph) + CUDA graph' (after the first steps)."""
        if not self.compile:
            kind = "uncompiled"
            if self.compile_choice is not None and "eager_ms" in self.compile_choice:
                kind += " (compile auto: eager was faster)"
        else:
            kind = f"compiled ({'one graph' if self.one_graph else 'graph breaks'}, mode {self.compile_mode})"
        kind += " + CUDA graph" if self.cuda_graph else ""
        return kind + (f" (fell back to eager: {self.fallback})" if self.fallback else "")

    def report(self) -> dict[str, Any]:
        """What this segment trained with, for provenance.json: the path, the check, any fallback."""
        return {
            "fast_path": self.describe(),
            "same_math": None if self.check is None else self.check.as_dict(),
            "fallback": self.fallback,
            "compile_choice": self.compile_choice,
        }

    # -- the same-math check (chapters/common/step_check.py) ------------------------------------
    def _state(self) -> list[th.Tensor]:
        """Every tensor a gradient step changes: parameters and buffers of all networks, the
        temperature, the Adam states and the loss accumulators."""
        m = self.model
        tensors = list(m.policy.state_dict(keep_vars=True).values())
        if m.log_ent_coef is not None:
            tensors.append(m.log_ent_coef)
        for opt in self.opt.values():
            tensors += [*opt.exp_avg, *opt.exp_avg_sq, opt.step_t]
        return [*tensors, self.acc, self.count]

    def _put_back(self, saved: list[th.Tensor]) -> None:
        """Copy a saved state back in place (a captured graph keeps its tensors)."""
        with th.no_grad():
            for tensor, value in zip(self._state(), saved, strict=True):
                tensor.copy_(value)

    def _restore(self, saved: list[th.Tensor], rng: Any) -> None:
        """Put the state back and zero Adam's moments, so that after one step each optimiser's first
        moment is (1 - beta1) x its gradient; reset the random numbers."""
        self._put_back(saved)
        with th.no_grad():
            for opt in self.opt.values():
                for moment in (*opt.exp_avg, *opt.exp_avg_sq):
                    moment.zero_()
                opt.step_t.zero_()
            self.acc.zero_()
        _set_rng_state(self.device, rng)

    def _gradients(self) -> dict[str, list[th.Tensor]]:
        return {name: [mo / (1 - opt.beta1) for mo in opt.exp_avg] for name, opt in self.opt.items()}

    def check_same_math(self, batch_size: int) -> SameMath:
        """Compare the accelerated step with the eager one from the same state and random numbers
        (gradients and losses within `SAME_MATH_RTOL`), and a second accelerated call that does not
        reset the random numbers (it must draw another batch). The model's state is left as found."""
        with th.no_grad():
            saved = [t.detach().clone() for t in self._state()]
        rng = _rng_state(self.device)
        try:
            for _ in range(WARMUP_STEPS + 1 if self.cuda_graph else 1):  # compile (and capture) first
                self._accelerated_step(True, batch_size)
            self._restore(saved, rng)
            self.sample_and_step(True, batch_size)
            eager = (self._gradients(), self.acc.clone())
            self._restore(saved, rng)
            self._accelerated_step(True, batch_size)
            fast = (self._gradients(), self.acc.clone())
            self._put_back(saved)  # the next call from the same parameters, random numbers running on
            with th.no_grad():
                for opt in self.opt.values():
                    for moment in (*opt.exp_avg, *opt.exp_avg_sq):
                        moment.zero_()
                    opt.step_t.zero_()
            self._accelerated_step(True, batch_size)
            second = self._gradients()
            result = compare(eager[0], fast[0], eager[1], fast[1], second)
        except Exception as exc:  # compiling or capturing raised: the check fails with the reason
            result = SameMath(float("nan"), float("nan"), None, reason=f"{type(exc).__name__}: {exc}")
        finally:
            self._put_back(saved)  # the real Adam moments and step count, not zeros
            _set_rng_state(self.device, rng)
        return result

    def choose_compile(self, batch_size: int) -> dict[str, Any]:
        """compile 'auto' on a CPU: time the compiled and the eager step from the same state, interleaved
        (`CHOICE_ROUNDS` x `CHOICE_STEPS` each, medians per step), keep the faster; state left as found."""
        import statistics
        import time

        with th.no_grad():
            saved = [t.detach().clone() for t in self._state()]
        rng = _rng_state(self.device)
        times: dict[str, list[float]] = {"eager": [], "compiled": []}
        try:
            for _ in range(CHOICE_ROUNDS):
                for kind, step in (("compiled", self._accelerated_step), ("eager", self.sample_and_step)):
                    self._put_back(saved)
                    t0 = time.perf_counter()
                    for _ in range(CHOICE_STEPS):
                        step(True, batch_size)
                    times[kind].append((time.perf_counter() - t0) / CHOICE_STEPS)
        except Exception as exc:  # a compile error here: eager, as anywhere else
            self.go_eager(f"{type(exc).__name__}: {exc}")
            return {"compiled": False, "reason": self.fallback}
        finally:
            self._put_back(saved)
            _set_rng_state(self.device, rng)
        eager, compiled = (statistics.median(times[k]) * 1e3 for k in ("eager", "compiled"))
        return {"compiled": compiled < eager, "eager_ms": round(eager, 3), "compiled_ms": round(compiled, 3)}

    def train(self, gradient_steps: int, batch_size: int = 64) -> None:
        """Replacement for `SACReg.train`: same learning-rate schedule, target interval and counters."""
        m = self.model
        m.policy.set_training_mode(True)
        scheduled = [m.actor.optimizer, m.critic.optimizer]
        if m.ent_coef_optimizer is not None:
            scheduled.append(m.ent_coef_optimizer)
        m._update_learning_rate(scheduled)
        for opt in self.opt.values():
            opt.set_lr(float(opt.optimizer.param_groups[0]["lr"]))
        if self.accelerated and self.self_check and self.check is None:
            self.check = self.check_same_math(batch_size)
            if not self.check.passed:
                self.go_eager(f"same-math check failed: {self.check.reason}")
        if self.compile_auto and self.compile and self.compile_choice is None:
            self.compile_choice = self.choose_compile(batch_size)
            if not self.compile_choice["compiled"]:
                self.compile = self.one_graph = False
                self._fn = self.sample_and_step
        for gradient_step in range(gradient_steps):
            self.run_step(gradient_step % m.target_update_interval == 0, batch_size)
        m._n_updates += gradient_steps
        m.logger.record("train/n_updates", m._n_updates, exclude="tensorboard")

    def flush_stats(self) -> None:
        """Read the accumulated step quantities back (one host sync) into the model's `LossStats`."""
        count = float(self.count)
        if count == 0:
            return
        means = (self.acc / count).tolist()
        for key, value in zip(STEP_KEYS, means, strict=True):
            if key != "cost_clip_fraction" or self.model.cost_clip is not None:
                self.model._stats.add(key, value)
        self.acc.zero_()
        self.count.zero_()

    def store_to_model(self) -> None:
        """Write the Adam state back into the model's torch optimisers (before saving them)."""
        for opt in self.opt.values():
            opt.store_to_optimizer()

    def load_from_model(self) -> None:
        """Re-read the torch optimisers' state (after `set_parameters`)."""
        for opt in self.opt.values():
            opt.load_from_optimizer()

    def sample_action(self, learning_starts: int, n_envs: int = 1) -> tuple[np.ndarray, np.ndarray]:
        """`RegulatedAlgorithm._sample_action` without action noise, with one device round trip
        (Eq. 6.4: execute rho * a)."""
        m = self.model
        policy = m.policy
        obs, _ = policy.obs_to_tensor(m._last_obs)
        with th.no_grad():
            if m.num_timesteps < learning_starts:
                raw_np = policy.scale_action(np.array([m.action_space.sample() for _ in range(n_envs)]))
                raw = th.as_tensor(raw_np, dtype=th.float32, device=self.device)
            else:
                raw = actor_sample(m.actor, obs)[0]
            rho, c_hat = policy.scale_with_cost(obs, raw)
            executed = raw * rho
            packed = th.cat([executed.flatten(), rho.mean()[None], rho.min()[None], c_hat.mean()[None]])
        values = packed.cpu().numpy()
        executed_np = values[:-3].reshape(executed.shape)
        m._stats.add("rho_mean", float(values[-3]))
        m._stats.add("rho_min", float(values[-2]))
        m._stats.add("c_hat_mean", float(values[-1]))
        return policy.unscale_action(executed_np), executed_np


def _rng_state(device: th.device) -> tuple[th.Tensor, th.Tensor | None]:
    cuda = th.cuda.get_rng_state(device) if device.type == "cuda" else None
    return th.random.get_rng_state(), cuda


def _set_rng_state(device: th.device, state: tuple[th.Tensor, th.Tensor | None]) -> None:
    th.random.set_rng_state(state[0])
    if state[1] is not None:
        th.cuda.set_rng_state(state[1], device)


def check_model(model: Any) -> None:
    """Raise a clear error for a model or option the fast path does not implement."""
    if not isinstance(model, SACReg):
        raise ValueError(f"fast path: algorithm {type(model).__name__} is not supported (valid: SACReg)")
    if model.update_order not in UPDATE_ORDERS:
        raise ValueError(
            f"fast path: update_order '{model.update_order}' (valid: {', '.join(UPDATE_ORDERS)})"
        )
    if model.use_sde:
        raise ValueError("fast path: use_sde=True is not supported (valid: False)")
    if model._vec_normalize_env is not None:
        raise ValueError("fast path: a VecNormalize env is not supported (valid: an unnormalised env)")
    if model.batch_norm_stats:
        raise ValueError("fast path: batch-norm statistics in the critic are not supported (valid: none)")
    check_supported(model.replay_buffer)


def attach(model: SACReg, **options: Any) -> FastSACRegTrainer:
    """Build the trainer and hand the model's training, storing, acting and logging to it (SACReg's
    hooks call `model.fast_path` where it is set)."""
    trainer = FastSACRegTrainer(model, **options)
    model.fast_path = trainer
    return trainer


def detach(model: SACReg) -> None:
    """Write the fast path's state back and go back to the eager path."""
    trainer: FastSACRegTrainer | None = model.fast_path
    if trainer is None:
        return
    trainer.flush_stats()
    trainer.store_to_model()
    model.fast_path = None


def enable_fast_path(model: Any, fast: bool | str = "auto", **options: Any) -> FastSACRegTrainer | None:
    """Attach the fast path when `fast` is True, or 'auto' and the model is on CUDA; None when off.

    `fast=True` on an unsupported algorithm or option raises; 'auto' then stays on the eager path.
    """
    if fast not in FAST_CHOICES or not isinstance(fast, (bool, str)):
        raise ValueError(f"unknown fast '{fast}' (valid: auto, true, false)")
    if fast == "auto":
        if getattr(getattr(model, "device", None), "type", None) != "cuda":
            return None
        try:
            check_model(model)
        except ValueError:
            return None
    elif fast is False:
        return None
    if getattr(model, "fast_path", None) is not None:
        return model.fast_path
    return attach(model, **options)


__all__ = [
    "LOG_KEYS",
    "FastSACRegTrainer",
    "TensorAdam",
    "actor_sample",
    "attach",
    "detach",
    "enable_fast_path",
]

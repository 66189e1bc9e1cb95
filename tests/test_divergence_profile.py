"""The exact CPU savings are rounding, not another algorithm (issue 37): divergence profiles.

For every algorithm with savings, three runs start from the same weights and see the same batches for
`UPDATES` small gradient steps: savings off (A, SB3's own code or the plain path), savings on (B), and the
control C: savings off, with every parameter re-rounded by one float32 ulp (random sign) after every
optimiser step. C is the perturbation that reordering a float sum makes, applied at every step as the
savings do; a single nudged weight (the issue's first control) is 10-40x weaker than the savings at this
scale (measured: SAC 1.2e-7 vs 1.1e-6 after 500 updates) although both are rounding, so it would flag
every exact saving. At every mark (each `MARK` updates) two statistics of |B - A| must stay within
`FACTOR` x those of |C - A| (C's envelope over three noise seeds, `CONTROL_SEEDS`): the largest
parameter difference, and the median one. The largest alone cannot tell rounding from a change of the
mathematics: rounding flips a branch now and then (a ReLU, the min over twin critics), Adam turns the
flip into an lr-sized step of a few weights, and from then on the largest difference is that step
whatever caused it (measured, SAC-Reg: control seed 3 and Polyak tau +1 % have the same largest
difference, 2.6e-4, 7.9e-3, 2.1e-2 at updates 50, 150, 200). The median is what a typical weight does:
rounding moves it by a few ulps, a changed update by orders of magnitude more.
Changes of the mathematics, Polyak tau +1 % and a batch reused for two steps, fail the same check by
orders of magnitude (`test_the_check_fails_for_a_change_of_the_mathematics`), so it can fail.
This replaces "equal to 1e-5 after 5 steps" as the guard for every future saving and compiled path.
"""

from __future__ import annotations

import functools
import operator
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest
import torch
from stable_baselines3.common.logger import configure
from test_exact_speedups import _fill, _sac, _sac_lag, _sac_reg, _seditor, _td3, _td3_reg, ch4_agent

from chapters.ch4_formation.maddpg import MADDPG
from chapters.ch4_formation.masac import MASAC
from chapters.ch6_regulator.fast_path import enable_fast_path

#: Gradient steps per run and the marks at which the profiles are compared.
UPDATES, MARK = 500, 50
#: The savings may diverge from the plain path at most this many times as far as the rounding control.
#: Measured here (median statistic): the savings' ratio to the control stays below 1 (SAC 0.0-0.5,
#: SAC-Reg 0.0-0.1); tau +1 % gives 250-480 at update 50 (8.5-96 at 500) and a reused batch 10^4-10^5
#: at 50 (>= 150 at 500), so 10 separates them.
FACTOR = 10.0
#: Float32 spacing relative to a value (2^-23): the control's median difference is floored at this
#: times the median |parameter|, one ulp of a typical weight (no ratio to a control of exactly 0).
ULP = 2.0**-23
#: Seeds of the control's rounding noise; the envelope is their maximum at each mark. Rounding alone
#: can flip a branch (a ReLU, the max over twin critics) and Adam turns the flip into an lr-sized step:
#: SAC-Lag's savings flip at update ~200 (1.2e-4), and control seed 3 makes the very same flip there
#: (the same 1.2e-4, 8.0e-4, 1.2e-3 after), while seeds 1 and 2 flip at ~150. One control seed would
#: take the timing of a flip for a difference of the algorithms.
CONTROL_SEEDS = (1, 2, 3)


@dataclass(frozen=True)
class Subject:
    """How to build, step and read one algorithm, with its savings on or off."""

    build: Callable[[bool], Any]
    step: Callable[[Any, int, int], None]  # (model, n updates, chunk index)
    params: Callable[[Any], torch.Tensor]  # every trained parameter, flattened
    optimizers: Callable[[Any], list[torch.optim.Optimizer]]


# -- SB3 algorithms (chapter 6 and the plain SAC / TD3 of chapters 3 and 6) ------------------------------
def _sb3_build(builder: Callable[[bool], Any]) -> Callable[[bool], Any]:
    def build(exact: bool) -> Any:
        model = builder(exact)
        model.set_logger(configure(None, []))
        _fill(model, n=256)
        return model

    return build


def _sb3_step(model: Any, n: int, k: int) -> None:
    np.random.seed(1000 + k)  # the batches
    torch.manual_seed(1000 + k)  # the policy noise
    model.train(gradient_steps=n, batch_size=32)


def _sb3_params(model: Any) -> torch.Tensor:
    extra = [model.log_ent_coef] if getattr(model, "log_ent_coef", None) is not None else []
    return torch.cat([p.detach().reshape(-1) for p in [*model.policy.parameters(), *extra]])


def _sb3_optimizers(model: Any) -> list[torch.optim.Optimizer]:
    found = []
    for name in model._get_torch_save_params()[0]:
        try:
            found.append(operator.attrgetter(name)(model))
        except AttributeError:
            continue
    return [o for o in found if isinstance(o, torch.optim.Optimizer)]


def _sb3(builder: Callable[[bool], Any]) -> Subject:
    return Subject(_sb3_build(builder), _sb3_step, _sb3_params, _sb3_optimizers)


# -- chapter 4's multi-agent agents (plain torch) -------------------------------------------------------
def _ch4_build(cls: type[MASAC] | type[MADDPG], **kw: Any) -> Callable[[bool], Any]:
    def build(exact: bool) -> Any:
        return ch4_agent(cls, exact, n=256, buffer_size=256, done_rate=0.05, **kw)

    return build


def _ch4_step(agent: Any, n: int, k: int) -> None:
    torch.manual_seed(1000 + k)
    for _ in range(n):
        agent.update()


def _ch4_params(agent: Any) -> torch.Tensor:
    tensors = [t for name in agent._modules for t in getattr(agent, name).state_dict().values()]
    return torch.cat([t.detach().reshape(-1).float() for t in tensors])


def _ch4(cls: type[MASAC] | type[MADDPG], **kw: Any) -> Subject:
    return Subject(
        _ch4_build(cls, **kw), _ch4_step, _ch4_params, lambda a: [getattr(a, o) for o in a._optimizers]
    )


SUBJECTS: dict[str, Subject] = {
    "sac": _sb3(_sac),
    "td3": _sb3(_td3),
    "sac_reg": _sb3(_sac_reg),
    "td3_reg": _sb3(_td3_reg),
    "sac_lag": _sb3(_sac_lag),
    "seditor": _sb3(_seditor),
    "masac_attention": _ch4(MASAC),
    "masac_mlp": _ch4(MASAC, critic="mlp"),
    "maddpg": _ch4(MADDPG),
}


def round_every_step(optimizers: list[torch.optim.Optimizer], seed: int = 12345) -> None:
    """The control: after each optimiser step, move every parameter one float32 ulp up or down."""
    gen = torch.Generator().manual_seed(seed)  # its own generator: the runs' random draws stay the same

    def hook(opt: torch.optim.Optimizer, args: Any, kwargs: Any) -> None:
        with torch.no_grad():
            for group in opt.param_groups:
                for p in group["params"]:
                    up = torch.rand(p.shape, generator=gen) < 0.5
                    inf = torch.full_like(p, float("inf"))
                    p.copy_(torch.where(up, torch.nextafter(p, inf), torch.nextafter(p, -inf)))

    for opt in optimizers:
        opt.register_step_post_hook(hook)


def profile(subject: Subject, exact: bool, change: Callable[[Any], None] | None = None) -> list[torch.Tensor]:
    """The parameters at every mark of one run (`change` alters the model before training)."""
    model = subject.build(exact)
    if change is not None:
        change(model)
    marks = []
    for k in range(UPDATES // MARK):
        subject.step(model, MARK, k)
        marks.append(subject.params(model).clone())
    return marks


@functools.cache
def _plain_and_controls(name: str) -> tuple[list[torch.Tensor], list[list[torch.Tensor]]]:
    """Run A and the control runs C (one per `CONTROL_SEEDS`) of one algorithm, computed once per worker."""
    subject = SUBJECTS[name]
    plain = profile(subject, False)
    controls = [
        profile(subject, False, lambda m, seed=seed: round_every_step(subject.optimizers(m), seed))
        for seed in CONTROL_SEEDS
    ]
    return plain, controls


def _stats(diff: torch.Tensor) -> tuple[float, float]:
    return float(diff.max()), float(diff.median())


def ratios(name: str, other: list[torch.Tensor]) -> dict[str, tuple[list[float], list[float], list[float]]]:
    """Per statistic ('max', 'median'): (stat|other - A|, the control envelope max_seeds stat|C - A|,
    their ratio) at every mark."""
    plain, controls = _plain_and_controls(name)
    out: dict[str, tuple[list[float], list[float], list[float]]] = {}
    for k, stat in enumerate(("max", "median")):
        d_other = [_stats((o - a).abs())[k] for o, a in zip(other, plain, strict=True)]
        d_ctl = [max(_stats((c[i] - a).abs())[k] for c in controls) for i, a in enumerate(plain)]
        floor = [ULP * float(a.abs().median()) if stat == "median" else 1e-12 for a in plain]
        ratio = [o / max(c, f) for o, c, f in zip(d_other, d_ctl, floor, strict=True)]
        out[stat] = (d_other, d_ctl, ratio)
    return out


def _table(result: dict[str, tuple[list[float], list[float], list[float]]]) -> str:
    lines = []
    for stat, (d_other, d_ctl, ratio) in result.items():
        lines += [
            f"  {stat:6s} update {MARK * (i + 1):4d}: other {o:.2e}  control {c:.2e}  ratio {r:.2f}"
            for i, (o, c, r) in enumerate(zip(d_other, d_ctl, ratio, strict=True))
        ]
    return "\n".join(lines)


@pytest.mark.parametrize("name", list(SUBJECTS))
def test_savings_diverge_no_more_than_rounding(name: str) -> None:
    result = ratios(name, profile(SUBJECTS[name], True))
    table = _table(result)
    print(f"{name}:\n{table}")
    for stat, (_, d_ctl, ratio) in result.items():
        assert max(ratio) <= FACTOR, f"{name}: the savings diverge beyond rounding ({stat})\n{table}"
        assert max(d_ctl) > 0, f"the control perturbed nothing ({stat})"


def _fast_build(exact: bool) -> Any:
    """SAC-Reg with the fast path's tensor step (`enable_fast_path`, uncompiled on the CPU)."""
    model = _sb3_build(_sac_reg)(False)
    enable_fast_path(model, True, compile=False)
    return model


def _fast_step(model: Any, n: int, k: int) -> None:
    """The plain path's batches and noise (`_sb3_step`), fed to the fast path's step function."""
    np.random.seed(1000 + k)
    torch.manual_seed(1000 + k)
    for _ in range(n):
        model.fast_path.gradient_step(model.replay_buffer.sample(32), update_targets=True)


def test_the_fast_path_diverges_no_more_than_rounding() -> None:
    """Issue 33: SAC-Reg's fast path (the same `sac_reg_step`, with autograd.grad and tensor Adam)
    against the plain eager path and its rounding control, as the savings are judged."""
    fast = Subject(_fast_build, _fast_step, _sb3_params, _sb3_optimizers)
    result = ratios("sac_reg", profile(fast, True))
    table = _table(result)
    print(f"sac_reg fast path:\n{table}")
    for stat, (_, _, ratio) in result.items():
        assert max(ratio) <= FACTOR, f"the fast path diverges beyond rounding ({stat})\n{table}"


def _tau_plus_one_percent(model: Any) -> None:
    model.tau *= 1.01


def _reuse_each_batch_twice(model: Any) -> None:
    """The bug a replayed (graph-captured) step could have: the same batch for two gradient steps."""
    sample, last = model.replay_buffer.sample, {}

    def reused(*args: Any, **kwargs: Any) -> Any:
        if "batch" in last:
            return last.pop("batch")
        last["batch"] = batch = sample(*args, **kwargs)
        return batch

    model.replay_buffer.sample = reused


@pytest.mark.parametrize("change", [_tau_plus_one_percent, _reuse_each_batch_twice])
@pytest.mark.parametrize("name", ["sac", "sac_reg"])
def test_the_check_fails_for_a_change_of_the_mathematics(name: str, change: Callable[[Any], None]) -> None:
    """Negative controls: a 'saving' that changes the update fails the check at the first mark already,
    by 10x the factor (on the median: the largest difference alone cannot tell it from rounding, see the
    module docstring)."""
    result = ratios(name, profile(SUBJECTS[name], True, change))
    assert result["median"][2][0] > 10 * FACTOR, _table(result)

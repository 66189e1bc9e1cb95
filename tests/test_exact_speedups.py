"""The exact CPU savings (issue 17) change no result: same seed, same batches, same parameters.

Each algorithm runs a few gradient steps with `exact_speedups` on and off (ExactSAC/ExactTD3 against
SB3's own SAC/TD3) and every parameter must agree to 1e-5; the savings must also really be on (fused
optimisers, FastTanh cost critics, critic weights that receive gradients only from their own loss).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import torch
from stable_baselines3 import SAC, TD3
from stable_baselines3.common.logger import configure
from torch import nn

from chapters.ch4_formation.maddpg import MADDPG
from chapters.ch4_formation.masac import MASAC
from chapters.ch6_regulator import SACReg, TD3Reg
from chapters.ch6_regulator.baselines.seditor import SEditor
from chapters.common.exact_speedups import (
    ExactSAC,
    ExactTD3,
    FastTanh,
    frozen,
    fuse_optimizers,
    is_fused,
    lerp_targets,
)
from chapters.common.sac_lagrangian import SACLagrangian

STEPS = 5
SMALL = {"net_arch": [64, 64]}
COST_SMALL = {"cost_net_arch": [64, 64]}


def _fill(model: Any, n: int = 64, seed: int = 0) -> None:
    """The same n random transitions (with costs) in the replay buffer of every model."""
    rng = np.random.default_rng(seed)
    obs_dim, act_dim = model.observation_space.shape[0], model.action_space.shape[0]
    for _ in range(n):
        model.replay_buffer.add(
            rng.normal(size=(1, obs_dim)).astype(np.float32),
            rng.normal(size=(1, obs_dim)).astype(np.float32),
            rng.uniform(-1, 1, size=(1, act_dim)).astype(np.float32),
            rng.normal(size=1).astype(np.float32),
            (rng.random(1) < 0.1).astype(np.float32),
            [{"cost": float(rng.random() < 0.3)}],
        )


def _train(model: Any, seed: int = 1) -> Any:
    """STEPS gradient steps from fixed numpy (batches) and torch (policy noise) seeds."""
    model.set_logger(configure(None, []))
    _fill(model)
    np.random.seed(seed)
    torch.manual_seed(seed)
    model.train(gradient_steps=STEPS, batch_size=32)
    return model


def _state(model: Any) -> dict[str, torch.Tensor]:
    out = {k: v.detach().clone() for k, v in model.policy.state_dict().items()}
    if getattr(model, "log_ent_coef", None) is not None:
        out["log_ent_coef"] = model.log_ent_coef.detach().clone()
    return out


def _assert_same(a: dict[str, torch.Tensor], b: dict[str, torch.Tensor], atol: float = 1e-5) -> None:
    assert a.keys() == b.keys()
    for key in a:
        torch.testing.assert_close(a[key], b[key], atol=atol, rtol=0, msg=key)


@contextmanager
def _count_grads(modules: dict[str, nn.Module]) -> Iterator[dict[str, int]]:
    """How often each module's weights accumulate a gradient (the max over its parameters)."""
    counts = dict.fromkeys(modules, 0)
    seen: dict[str, dict[int, int]] = {name: {} for name in modules}
    handles = []
    for name, module in modules.items():
        for p in module.parameters():

            def hook(p: torch.Tensor, name: str = name) -> None:
                seen[name][id(p)] = seen[name].get(id(p), 0) + 1
                counts[name] = max(seen[name].values())

            handles.append(p.register_post_accumulate_grad_hook(hook))
    try:
        yield counts
    finally:
        for h in handles:
            h.remove()


def _sac_reg(exact: bool, **kw: Any) -> SACReg:
    env = gym.make("SpeedLimit1D-v0")
    pk = {**SMALL, **COST_SMALL, "regulator_net_arch": [64, 64]}
    return SACReg("MlpPolicy", env, seed=0, learning_starts=0, policy_kwargs=pk, exact_speedups=exact, **kw)


def _td3_reg(exact: bool) -> TD3Reg:
    env = gym.make("SpeedLimit1D-v0")
    pk = {**SMALL, **COST_SMALL, "regulator_net_arch": [64, 64]}
    return TD3Reg(
        "MlpPolicy", env, seed=0, learning_starts=0, policy_delay=2, policy_kwargs=pk, exact_speedups=exact
    )


def _sac_lag(exact: bool, **kw: Any) -> SACLagrangian:
    env = gym.make("SpeedLimit1D-v0")
    pk = {**SMALL, **COST_SMALL, "cost_activation": "tanh"}
    return SACLagrangian(
        "MlpPolicy", env, seed=0, learning_starts=0, policy_kwargs=pk, exact_speedups=exact, **kw
    )


def _seditor(exact: bool) -> SEditor:
    env = gym.make("SpeedLimit1D-v0")
    pk = {**SMALL, **COST_SMALL}
    return SEditor("MlpPolicy", env, seed=0, learning_starts=0, policy_kwargs=pk, exact_speedups=exact)


def _sac(exact: bool) -> SAC:
    cls = ExactSAC if exact else SAC
    return cls("MlpPolicy", gym.make("SpeedLimit1D-v0"), seed=0, learning_starts=0, policy_kwargs=dict(SMALL))


def _td3(exact: bool) -> TD3:
    cls = ExactTD3 if exact else TD3
    return cls("MlpPolicy", gym.make("SpeedLimit1D-v0"), seed=0, learning_starts=0, policy_kwargs=dict(SMALL))


# name -> (builder, {module: expected weight-gradient accumulations per parameter over STEPS steps})
CASES: dict[str, tuple[Callable[[bool], Any], Callable[[Any], dict[str, nn.Module]], dict[str, int]]] = {
    "sac_reg": (
        _sac_reg,
        lambda m: {"critic": m.critic, "cost": m.policy.cost_critic},
        {"critic": STEPS, "cost": STEPS},
    ),
    "td3_reg": (
        _td3_reg,
        lambda m: {"critic": m.critic, "cost": m.policy.cost_critic},
        {"critic": STEPS, "cost": STEPS},
    ),
    "sac_lag": (
        _sac_lag,
        lambda m: {"critic": m.critic, "cost": m.policy.cost_critic},
        {"critic": STEPS, "cost": STEPS},
    ),
    "seditor": (
        _seditor,
        lambda m: {"critic": m.critic, "cost": m.policy.cost_critic},
        {"critic": STEPS, "cost": STEPS},
    ),
    "sac": (_sac, lambda m: {"critic": m.critic}, {"critic": STEPS}),
    "td3": (_td3, lambda m: {"critic": m.critic}, {"critic": STEPS}),
}


@pytest.mark.parametrize("name", list(CASES))
def test_savings_leave_every_parameter_unchanged(name: str) -> None:
    build, nets, expected = CASES[name]
    plain = _train(build(False))
    fast = build(True)
    with _count_grads(nets(fast)) as counts:
        _train(fast)
    _assert_same(_state(plain), _state(fast))
    # the savings are really on: fused optimisers, critics' weights only get their own loss's gradient
    assert all(is_fused(o) for o in fast.model_optimizers())
    assert counts == expected
    assert all(p.requires_grad for m in nets(fast).values() for p in m.parameters())  # restored


@pytest.mark.parametrize("build", [_sac_reg, _sac_lag])
def test_fast_tanh_leaves_every_parameter_unchanged(build: Callable[..., Any]) -> None:
    """Saving 3 (opt-in): FastTanh cost critics train to the same parameters as nn.Tanh ones."""
    plain, fast = _train(build(False)), _train(build(True, fast_tanh=True))
    _assert_same(_state(plain), _state(fast))
    assert any(isinstance(m, FastTanh) for m in fast.policy.cost_critic.modules())
    assert not any(isinstance(m, nn.Tanh) for m in fast.policy.cost_critic.modules())
    assert not any(isinstance(m, FastTanh) for m in build(True).policy.cost_critic.modules())  # default
    with pytest.raises(ValueError, match=r"fast_tanh=True has no effect with cost_activation 'relu'"):
        SACLagrangian("MlpPolicy", gym.make("SpeedLimit1D-v0"), fast_tanh=True)


def test_plain_path_is_really_plain() -> None:
    """exact_speedups=False builds torch's default optimisers."""
    model = _sac_reg(False)
    assert not any(is_fused(o) for o in model.model_optimizers())


def ch4_agent(
    cls: type[MASAC] | type[MADDPG], exact: bool, n: int, buffer_size: int, done_rate: float = 0.0, **kw: Any
) -> MASAC | MADDPG:
    """A small chapter-4 agent (3 robots) with `n` random joint transitions stored (seed 0)."""
    agent = cls(
        n_agents=3, seed=0, scan_hidden=32, batch_size=16, learning_starts=1, buffer_size=buffer_size,
        exact_speedups=exact, **kw,
    )  # fmt: skip
    rng = np.random.default_rng(0)
    for _ in range(n):
        obs = rng.random((3, 52)).astype(np.float32)
        act = rng.uniform([0.0, -0.75], [1.0, 0.75], size=(3, 2)).astype(np.float32)
        reward, next_obs = rng.normal(size=3), rng.random((3, 52))
        done = rng.random(3) < done_rate if done_rate > 0 else np.zeros(3)
        agent.store(obs, act, reward, next_obs, done)
    return agent


@pytest.mark.parametrize("cls", [MASAC, MADDPG])
def test_ch4_savings_leave_every_parameter_unchanged(cls: type[MASAC] | type[MADDPG]) -> None:
    """Chapter 4 (savings 1, 2, 4). MASAC with the MLP critic: the attention critic's scan-encoder
    output bias feeds a train-mode BatchNorm, so its true gradient is 0 and the computed one rounding
    noise that Adam turns into lr-sized steps of either sign, with or without the savings."""

    def run(exact: bool) -> MASAC | MADDPG:
        kw = {"critic": "mlp"} if cls is MASAC else {}
        agent = ch4_agent(cls, exact, n=32, buffer_size=64, **kw)
        for _ in range(STEPS):
            agent.update()
        return agent

    plain, fast = run(False), run(True)
    for name in cls._modules:
        _assert_same(getattr(plain, name).state_dict(), getattr(fast, name).state_dict())
    assert all(is_fused(getattr(fast, o)) for o in cls._optimizers)
    assert not any(is_fused(getattr(plain, o)) for o in cls._optimizers)
    assert all(p.requires_grad for p in fast.critic.parameters())  # restored after the actor step


def test_saved_model_loads_fused_and_old_checkpoints_are_fused_on_load(tmp_path) -> None:
    fast = _train(_sac_reg(True))
    fast.save(tmp_path / "fast.zip")
    loaded = SACReg.load(tmp_path / "fast.zip", device="cpu")
    assert loaded.exact_speedups and all(is_fused(o) for o in loaded.model_optimizers())
    _assert_same(_state(fast), _state(loaded))
    plain = _train(_sac_reg(False))  # a checkpoint whose optimiser state says fused=None
    plain.save(tmp_path / "plain.zip")
    refused = SACReg.load(tmp_path / "plain.zip", device="cpu", exact_speedups=True)
    assert all(is_fused(o) for o in refused.model_optimizers())
    refused.set_logger(configure(None, []))
    _fill(refused, n=8)
    refused.train(gradient_steps=1, batch_size=8)  # fused steps on the loaded (non-fused) state


def test_unfusable_optimizer_is_refused() -> None:
    env = gym.make("SpeedLimit1D-v0")
    with pytest.raises(ValueError, match=r"exact_speedups.*valid optimizer_class: Adam, AdamW"):
        ExactSAC("MlpPolicy", env, policy_kwargs={"optimizer_class": torch.optim.SGD})
    ExactSAC("MlpPolicy", env, policy_kwargs={"optimizer_class": torch.optim.SGD}, exact_speedups=False)
    with pytest.raises(ValueError, match="exact_speedups"):
        fuse_optimizers(torch.optim.RMSprop([nn.Parameter(torch.zeros(1))]))


def test_helpers() -> None:
    x = torch.linspace(-12, 12, 1001)
    torch.testing.assert_close(FastTanh()(x), torch.tanh(x), atol=1e-6, rtol=0)
    net, other = nn.Linear(3, 3), nn.Linear(3, 3)
    keep = [other.weight]
    with frozen(net, other, keep=keep):
        assert not any(p.requires_grad for p in net.parameters())
        assert other.weight.requires_grad and not other.bias.requires_grad
    assert all(p.requires_grad for m in (net, other) for p in m.parameters())
    bn, bn_t = nn.BatchNorm1d(3), nn.BatchNorm1d(3)
    bn.running_mean.fill_(2.0)
    target = [torch.zeros(3), torch.zeros(2)]
    lerp_targets(
        [([torch.ones(3)], target[:1]), ([torch.ones(2)], target[1:])], 0.25, [(bn.buffers(), bn_t.buffers())]
    )
    assert torch.equal(target[0], torch.full((3,), 0.25)) and torch.equal(target[1], torch.full((2,), 0.25))
    assert torch.equal(bn_t.running_mean, bn.running_mean)
    with pytest.raises(ValueError, match="differ"):
        lerp_targets([([torch.ones(3)], [])], 0.5)


@pytest.mark.parametrize("cls", [ExactSAC, ExactTD3])
def test_both_paths_log_the_same_training_statistics(cls) -> None:
    """The CSV columns of chapter 6's plain SAC / TD3 (`log_quantities`): SB3's train/ values averaged
    over the calls since the last row, NaN before any update, equal on the savings' and SB3's path."""
    from chapters.common.training import quiet_sb3_logger

    logged = []
    for exact in (True, False):
        model = cls("MlpPolicy", gym.make("SpeedLimit1D-v0"), seed=0, learning_starts=50,
                    policy_kwargs={"net_arch": [16]}, exact_speedups=exact)  # fmt: skip
        model.set_logger(quiet_sb3_logger())
        assert all(np.isnan(v) for v in model.log_quantities().values())
        model.learn(120)
        logged.append(model.log_quantities())
        assert set(logged[-1]) == set(cls.logged_keys) and np.isfinite(list(logged[-1].values())).all()
    for key in logged[0]:
        assert logged[0][key] == pytest.approx(logged[1][key], rel=1e-3, abs=1e-5), key

"""SAC-Reg / TD3-Reg semantics (Eqs. 6.4-6.8, Sec. 6.4.3): each test fails on a wrong implementation."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from torch import nn

from chapters.ch6_regulator import Regulator, SACReg, TD3Reg, regulator_loss, updates

ALGOS = [SACReg, TD3Reg]


class ActionRecorder(gym.Wrapper):
    """Keeps every action the env executed."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self.actions: list[np.ndarray] = []

    def step(self, action):
        self.actions.append(np.array(action, dtype=np.float32))
        return super().step(action)


def _params(module: nn.Module) -> list[th.Tensor]:
    return [p.detach().clone() for p in module.parameters()]


def _same(a: list[th.Tensor], b: list[th.Tensor]) -> bool:
    return all(th.equal(x, y) for x, y in zip(a, b, strict=True))


def _filled(cls, env, n=300, **kw):
    model = cls("MlpPolicy", env, learning_starts=10_000, seed=0, batch_size=64, **kw)
    model.learn(n)  # warm-up only: fills the buffer, no gradient step
    return model


@pytest.mark.parametrize("cls", ALGOS)
def test_executed_and_stored_action_is_rho_times_a(cls) -> None:
    env = ActionRecorder(gym.make("SafetyHalfCheetahVelocity-v1"))
    model = cls("MlpPolicy", env, learning_starts=0, gradient_steps=0, seed=0, action_noise=None)
    raw = np.full((1, 6), 0.8, dtype=np.float32)
    model.policy.raw_action_numpy = lambda obs, deterministic=False: raw  # pin the task action
    model.learn(20)
    obs = model.replay_buffer.observations[:20, 0]
    with th.no_grad():
        o = th.as_tensor(obs)
        a = th.as_tensor(np.repeat(raw, 20, axis=0))
        expected = (a * model.policy.scale(o, a)).numpy()
    stored = model.replay_buffer.actions[:20, 0]
    np.testing.assert_allclose(stored, expected, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(
        np.array(env.actions), model.policy.unscale_action(stored), rtol=1e-5, atol=1e-6
    )
    assert np.all(np.abs(stored) < 0.8)  # the scale is in (0, 1): the action only shrinks


@pytest.mark.parametrize("cls", ALGOS)
def test_predict_returns_the_regulated_action(cls) -> None:
    env = gym.make("SafetyHalfCheetahVelocity-v1")
    model = cls("MlpPolicy", env, seed=0)
    obs, _ = env.reset(seed=0)
    action, _ = model.predict(obs, deterministic=True)
    o = th.as_tensor(obs[None])
    with th.no_grad():
        raw = model.policy.raw_action(o, True)
        expected = (raw * model.policy.scale(o, raw)).numpy()[0]
    np.testing.assert_allclose(action, expected, rtol=1e-5, atol=1e-6)
    assert not np.allclose(action, raw.numpy()[0])


class WithoutRegulator:
    """The model's eager minimiser, except that the regulator's loss (Eq. 6.8) is never applied."""

    def __init__(self, model) -> None:
        self.inner = model._minimiser()
        self.frozen = self.inner.frozen

    def minimise(self, name: str, loss: th.Tensor) -> None:
        if name != "regulator":
            self.inner.minimise(name, loss)


@pytest.mark.parametrize("exact", [True, False])
@pytest.mark.parametrize("cls", ALGOS)
def test_critic_and_actor_updates_leave_the_regulator_unchanged(cls, exact: bool, toy_env) -> None:
    """rho is detached from the reward critic, actor and cost critic updates (Sec. 6.4.3): the real
    gradient step, without Eq. 6.8, sends no gradient into the regulator and moves every other net."""
    model = _filled(cls, toy_env, exact_speedups=exact)
    batch = model.replay_buffer.sample(64)
    reg, actor = _params(model.policy.regulator), _params(model.actor)
    critic, cost = _params(model.critic), _params(model.policy.cost_critic)
    model.policy.regulator.zero_grad(set_to_none=True)
    if cls is SACReg:
        out = updates.sac_reg_step(model, batch, WithoutRegulator(model), model._sample)
    else:
        out = updates.td3_reg_step(model, batch, True, WithoutRegulator(model))
    assert {"critic_loss", "actor_loss", "cost_critic_loss", "regulator_loss"} <= set(out)
    assert all(p.grad is None for p in model.policy.regulator.parameters()), "a gradient reached rho"
    assert _same(reg, _params(model.policy.regulator)), "rho must be detached from critic and actor updates"
    assert not _same(actor, _params(model.actor))
    assert not _same(critic, _params(model.critic))
    assert not _same(cost, _params(model.policy.cost_critic))


@pytest.mark.parametrize("cls", ALGOS)
def test_regulator_update_changes_only_the_regulator(cls, toy_env) -> None:
    model = _filled(cls, toy_env)
    batch = model.replay_buffer.sample(64)
    before = {n: _params(getattr(model.policy, n)) for n in ("actor", "critic", "cost_critic", "regulator")}
    updates.regulator_update(model, batch.observations, batch.actions, model._minimiser(), {})
    for name in ("actor", "critic", "cost_critic"):
        assert _same(before[name], _params(getattr(model.policy, name))), f"{name} changed by Eq. 6.8"
    assert not _same(before["regulator"], _params(model.policy.regulator))


class MagnitudeCost(nn.Module):
    """A stand-in cost critic whose cost grows with |a|: Q_c(s, a) = 5 * sum(a^2)."""

    def forward(self, obs: th.Tensor, action: th.Tensor):
        c = 5.0 * (action**2).sum(dim=1, keepdim=True)
        return c, c


@pytest.mark.parametrize("lam", [10.0, 40.0])
def test_regulator_converges_to_the_optimum_of_eq_6_9(toy_env, lam: float) -> None:
    """With Q_c = 5 a^2 the local problem (6.9), min beta*5*rho^2*a^2 - lam*log(rho), has its optimum at
    rho* = sqrt(lam / (10 beta a^2)): the regulator trained by Eq. 6.8 must shrink rho to that value."""
    beta, a = 10.0, 0.9
    model = _filled(SACReg, toy_env, lam=lam, beta=beta, cost_clip=None)
    model.policy.cost_critic.forward = MagnitudeCost().forward
    obs = th.as_tensor(model.replay_buffer.observations[:64, 0])
    actions = th.full((64, 1), a)
    with th.no_grad():
        rho0 = model.policy.scale(obs, actions).mean().item()
    opt = model._minimiser()
    for _ in range(300):
        updates.regulator_update(model, obs, actions, opt, {})
    with th.no_grad():
        rho = model.policy.scale(obs, actions)
    optimum = np.sqrt(lam / (10 * beta * a**2))
    assert rho0 > optimum + 0.2
    assert rho.mean().item() == pytest.approx(optimum, abs=0.03), (rho0, optimum)


def test_regulator_loss_is_eq_6_8() -> None:
    cost = th.tensor([[2.0], [4.0]])
    rho = th.tensor([[0.5, 0.25], [1.0, 0.5]])
    expected = 10 * 3.0 - 0.1 * np.mean(np.log([0.5 + 1e-6, 0.25 + 1e-6, 1.0 + 1e-6, 0.5 + 1e-6]))
    assert regulator_loss(cost, rho, beta=10, lam=0.1).item() == pytest.approx(expected, rel=1e-6)


def test_scalar_mode_uses_one_scale_for_all_dimensions() -> None:
    reg = Regulator(obs_dim=3, action_dim=4, mode="scalar")
    rho = reg(th.randn(8, 3), th.randn(8, 4), th.rand(8, 1))
    assert rho.shape == (8, 4)
    assert th.allclose(rho, rho[:, :1].expand(-1, 4))
    elementwise = Regulator(obs_dim=3, action_dim=4)(th.randn(8, 3), th.randn(8, 4), th.rand(8, 1))
    assert ((elementwise > 0) & (elementwise < 1)).all()
    assert not th.allclose(elementwise, elementwise[:, :1].expand(-1, 4))


@pytest.mark.parametrize("cls", ALGOS)
def test_save_load_round_trip_gives_identical_predict(cls, toy_env, tmp_path) -> None:
    model = cls("MlpPolicy", toy_env, learning_starts=50, seed=0, batch_size=32, cost_gamma=0.9, beta=7.0)
    model.learn(120)
    model.save(tmp_path / "m.zip")
    loaded = cls.load(tmp_path / "m.zip")
    assert loaded.beta == 7.0 and loaded.cost_gamma == 0.9 and loaded.cost_clip == pytest.approx(10.0)
    obs = np.array([[0.3, 0.1], [-0.5, 0.9], [0.9, 0.5]], dtype=np.float32)
    for deterministic in (True,):
        a1, _ = model.predict(obs, deterministic=deterministic)
        a2, _ = loaded.predict(obs, deterministic=deterministic)
        np.testing.assert_array_equal(a1, a2)


@pytest.mark.parametrize("cls", ALGOS)
def test_same_seed_same_training(cls, toy_env) -> None:
    runs = []
    for _ in range(2):
        model = cls("MlpPolicy", gym.make("SpeedLimit1D-v0"), learning_starts=30, seed=3, batch_size=32)
        model.learn(80)
        runs.append(model.replay_buffer.actions[:80].copy())
    np.testing.assert_array_equal(runs[0], runs[1])


def test_bad_settings_are_named() -> None:
    env = gym.make("SpeedLimit1D-v0")
    with pytest.raises(ValueError, match=r"update_order 'fast'.*thesis, code"):
        SACReg("MlpPolicy", env, update_order="fast")
    with pytest.raises(ValueError, match="target_agg"):
        TD3Reg("MlpPolicy", env, target_agg="mean")
    with pytest.raises(ValueError, match="regulator mode 'vector'"):
        SACReg("MlpPolicy", env, regulator_mode="vector")


@pytest.mark.parametrize("cls", ALGOS)
@pytest.mark.parametrize("order", ["thesis", "code"])
def test_vectorised_envs_and_both_update_orders_train(cls, order) -> None:
    from stable_baselines3.common.env_util import make_vec_env

    env = make_vec_env("SpeedLimit1D-v0", n_envs=2, seed=0)
    model = cls("MlpPolicy", env, learning_starts=40, seed=0, batch_size=32, update_order=order)
    model.learn(120)
    assert model.replay_buffer.costs.shape[1] == 2
    stats = model.log_quantities()
    assert np.isfinite([stats["regulator_loss"], stats["cost_critic_loss"], stats["critic_loss"]]).all()
    actions, _ = model.predict(np.zeros((2, 2), np.float32), deterministic=True)
    assert actions.shape == (2, 1)

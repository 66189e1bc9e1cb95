"""SRCPO (off-policy): spectral risk, beta state and sampler, quantile critics, the chunked trust-region
step with its recovery branch, a short run with save/load, and resume through the training loop."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pandas as pd
import pytest
import torch as th
from conftest import InterruptAt

from chapters.ch6_regulator.baselines.beta_state import (
    BetaSampler,
    BetaStateWrapper,
    beta_sampler_loss,
    decode_beta,
    encode_beta,
)
from chapters.ch6_regulator.baselines.quantile_critic import QuantileCritic, quantile_huber_loss
from chapters.ch6_regulator.baselines.spectral_risk import SpectralRisk
from chapters.ch6_regulator.baselines.srcpo import SRCPO
from chapters.ch6_regulator.baselines.trust_region import (
    average_steps,
    chunk_step,
    conjugate_gradient,
    cpo_step,
    fisher_vector_product,
)
from chapters.common.run_dir import RunDir
from chapters.common.training import train_run

Z = th.tensor([0.0, 1.0, 2.0, 3.0])
TOY = {"n_steps": 50, "critic_iters": 2, "critic_batch_size": 32, "n_update_steps": 100, "chunk_steps": 50}


def test_spectral_risk_matches_hand_computed_values() -> None:
    cvar = SpectralRisk()  # SRCPO's CVaR_0.75: eta_0 = 0, d_eta = 4
    # beta = 2: 4 * mean((Z - 2)^+) + 4 * 0.25 * 2 = 4 * 0.25 + 2 = 3
    assert float(cvar.sub_risk(Z, th.tensor([2.0]))) == pytest.approx(3.0)
    assert float(cvar.policy_part(Z, th.tensor([2.0]))) == pytest.approx(1.0)  # without the conjugate
    # beta = 0: 4 E[Z] = 6, a loose upper bound; the minimum over beta is CVaR_0.75 = mean of the top 25% = 3
    assert float(cvar.sub_risk(Z, th.tensor([0.0]))) == pytest.approx(6.0)
    assert float(cvar.risk(Z)) == pytest.approx(3.0)
    assert float(SpectralRisk.cvar(0.5).risk(Z)) == pytest.approx(2.5)  # mean of {2, 3}
    # two levels: sigma(u) = 0.5 + 1[u >= 0.5] + 2[u >= 0.75] -> int sigma F^-1 = 0.75 + 1.25 + 1.5
    assert float(SpectralRisk(0.5, (1.0, 2.0), (0.5, 0.75)).risk(Z)) == pytest.approx(3.5)
    assert float(SpectralRisk(1.0, (0.0,), (0.5,)).risk(Z)) == pytest.approx(1.5)  # the mean


def test_beta_state_follows_its_recursion_and_reports_the_initial_obs(toy_env: gym.Env) -> None:
    wrapped = BetaStateWrapper(toy_env, n_levels=1, z_max=100.0, gamma=0.9)
    wrapped.set_beta_distribution(np.array([20.0]), 0.0)
    obs0, info = wrapped.reset(seed=0)
    assert info["beta"][0] == pytest.approx(20.0) and obs0.shape == wrapped.observation_space.shape
    beta = 20.0
    for _ in range(30):
        obs, _, _, _, info = wrapped.step(np.array([1.0], np.float32))  # fast: costs accrue
        beta = (beta - info["cost"]) / 0.9
        assert info["beta"][0] == pytest.approx(beta, rel=1e-6)
        assert decode_beta(obs[-1:].astype(np.float64), 100.0)[0] == pytest.approx(beta, rel=1e-4)
        np.testing.assert_array_equal(info["episode_initial_obs"], obs0)
    wrapped.set_beta_distribution(np.array([1.0]), 0.05)
    draws = [wrapped.reset(seed=s)[1]["beta"][0] for s in range(200)]
    assert min(draws) >= 0.0 and max(draws) <= 100.0 and np.std(draws) > 1.0  # truncated at 0
    x = np.array([-250.0, -1.0, 0.0, 3.0, 1e4])
    np.testing.assert_allclose(decode_beta(encode_beta(x, 100.0), 100.0), x, rtol=1e-9)


def test_quantile_critics_are_sorted_and_learn_quantiles() -> None:
    th.manual_seed(0)
    cost = QuantileCritic(2, 9, [32], th.nn.ReLU, z_max=100.0)  # in: features + action
    opt = th.optim.Adam(cost.parameters(), lr=2e-2)
    x, a = th.ones(256, 1), th.zeros(256, 1)
    for _ in range(400):
        loss = quantile_huber_loss(cost(x, a), th.rand(256, 8) * 10.0)  # Z ~ U(0, 10): q_tau = 10 tau
        opt.zero_grad()
        loss.backward()
        opt.step()
    q = cost(x[:1], a[:1])[0].detach()
    assert bool((q[1:] >= q[:-1]).all()) and float(q.min()) >= 0.0
    assert th.allclose(q, 10.0 * (th.arange(9) + 0.5) / 9, atol=0.6)
    reward = QuantileCritic(2, 5, [8], th.nn.ReLU, z_max=None)  # the reward head is unbounded below
    with th.no_grad():
        reward.net[-1].bias.fill_(-50.0)
    q_r = reward(x[:1], a[:1])[0].detach()
    assert float(q_r[0]) < -40.0 and bool((q_r[1:] >= q_r[:-1]).all())


def _textbook_quantile_huber(q: th.Tensor, z: th.Tensor, kappa: float) -> th.Tensor:
    """Dabney et al. (2018) eq. 10 written out: |tau - 1{u < 0}| Huber_kappa(u) / kappa."""
    tau = ((th.arange(q.shape[-1], dtype=th.float32) + 0.5) / q.shape[-1]).view(1, -1, 1)
    u = z.unsqueeze(-2) - q.unsqueeze(-1)
    huber = th.where(u.abs() <= kappa, 0.5 * u**2, kappa * (u.abs() - 0.5 * kappa))
    return ((tau - (u.detach() < 0).float()).abs() * huber / kappa).sum(-2).mean(-1).mean()


@pytest.mark.parametrize("kappa", [1.0, 0.5])
def test_quantile_huber_loss_and_its_gradient_equal_the_textbook_form(kappa) -> None:
    g = th.Generator().manual_seed(0)
    q = (th.randn(64, 25, generator=g) * 3).requires_grad_()
    z = th.randn(64, 50, generator=g) * 3
    ours, ref = quantile_huber_loss(q, z, kappa), _textbook_quantile_huber(q, z, kappa)
    (g_ours,), (g_ref,) = th.autograd.grad(ours, q), th.autograd.grad(ref, q)
    assert float(ours) == pytest.approx(float(ref), rel=1e-6)
    assert th.allclose(g_ours, g_ref, rtol=1e-6, atol=1e-9)


def test_fisher_vector_product_is_the_damped_hessian_of_the_kl() -> None:
    th.manual_seed(0)
    net = th.nn.Sequential(th.nn.Linear(3, 4), th.nn.Tanh(), th.nn.Linear(4, 2))
    params = list(net.parameters())
    x = th.randn(16, 3)
    with th.no_grad():
        old = net(x).clone()
    for p in params:  # move away from the old policy, so the Hessian is not just its value at 0
        p.data.add_(0.1 * th.randn_like(p))

    def kl_of(flat: th.Tensor) -> th.Tensor:  # KL of unit-variance Gaussians, as a function of flat params
        out, i = x, 0
        for layer in net:
            if isinstance(layer, th.nn.Linear):
                n_w, n_b = layer.weight.numel(), layer.bias.numel()
                w = flat[i : i + n_w].view_as(layer.weight)
                b = flat[i + n_w : i + n_w + n_b]
                out, i = out @ w.T + b, i + n_w + n_b
            else:
                out = layer(out)
        return 0.5 * ((out - old) ** 2).sum(-1).mean()

    flat = th.cat([p.detach().reshape(-1) for p in params])
    hessian = th.autograd.functional.hessian(kl_of, flat)
    hvp = fisher_vector_product(kl_of(th.cat([p.reshape(-1) for p in params])), params, damping=0.01)
    for _ in range(3):  # the same graph serves every product of one CG solve
        v = th.randn_like(flat)
        assert th.allclose(hvp(v), hessian @ v + 0.01 * v, rtol=1e-4, atol=1e-6)


def test_conjugate_gradient_solves_spd_systems() -> None:
    g = th.Generator().manual_seed(0)
    a = th.randn(6, 6, generator=g)
    h = a @ a.T + 6 * th.eye(6)
    b = th.randn(6, generator=g)
    x = conjugate_gradient(lambda v: h @ v, b, iters=20)
    assert th.allclose(h @ x, b, atol=1e-4)


def _brute_force(g: th.Tensor, b: th.Tensor, c: float, delta: float) -> float:
    """max g.x s.t. c + b.x <= 0, |x|^2/2 <= delta (H = I), on a fine polar grid."""
    r = th.linspace(0, float(np.sqrt(2 * delta)), 400)
    phi = th.linspace(0, 2 * np.pi, 2000)
    pts = th.stack([r[:, None] * th.cos(phi), r[:, None] * th.sin(phi)], -1).reshape(-1, 2)
    ok = c + pts @ b <= 0
    return float((pts[ok] @ g).max())


def test_trust_region_step_cases_and_recovery() -> None:
    delta = 0.5
    g, b = th.tensor([1.0, 0.0]), th.tensor([1.0, 1.0])
    inactive = cpo_step(g, b, -10.0, g, b, delta)  # far inside the constraint: the plain TRPO step
    assert inactive.case == "trpo" and float(inactive.x @ inactive.x) / 2 == pytest.approx(delta)
    rec = cpo_step(g, b, 10.0, g, b, delta)  # no feasible point in the region: recovery along -b
    assert rec.case == "recovery" and float(rec.x @ rec.x) / 2 == pytest.approx(delta)
    assert th.allclose(rec.x / rec.x.norm(), -b / b.norm())
    for c in (-0.3, 0.2):  # both active: the step matches a brute-force search of the same QP
        step = cpo_step(g, b, c, g, b, delta)
        assert step.case == "cpo"
        assert c + float(b @ step.x) <= 1e-5 and float(step.x @ step.x) / 2 <= delta + 1e-5
        assert float(g @ step.x) == pytest.approx(_brute_force(g, b, c, delta), abs=5e-3)


def test_chunk_steps_solve_their_own_qp_and_are_averaged() -> None:
    h = th.diag(th.tensor([2.0, 0.5]))  # a non-identity Fisher, solved by CG inside chunk_step
    g, b, delta = th.tensor([1.0, 0.0]), th.tensor([1.0, 1.0]), 0.01
    feasible = chunk_step(g, b, -1.0, lambda v: h @ v, delta, cg_iters=5)
    infeasible = chunk_step(g, b, 1.0, lambda v: h @ v, delta, cg_iters=5)
    assert feasible.case == "trpo" and infeasible.case == "recovery"
    w = th.linalg.solve(h, b)
    assert th.allclose(infeasible.x, -np.sqrt(2 * delta / float(b @ w)) * w, atol=1e-6)
    assert float(b @ infeasible.x) < 0  # recovery only lowers the constraint
    assert th.allclose(average_steps([feasible, infeasible]), (feasible.x + infeasible.x) / 2)
    with pytest.raises(ValueError):
        average_steps([])


def test_beta_sampler_loss_moves_beta_the_right_way() -> None:
    """R(beta) = 4 E[(Z - beta)^+] + beta falls with beta below the 75% quantile: an infeasible beta rises."""
    z = th.linspace(5.0, 15.0, 41)
    for infeasible in (True, False):
        sampler = BetaSampler(1, z_max=100.0, std=0.01, init=0.03)  # beta ~ 3
        risk = SpectralRisk().sub_risk(z.expand(8, 1, -1), sampler.sample(8)[:, None])  # (8 draws, 1 state)
        threshold = 0.0 if infeasible else 1e3
        q_r = -sampler.sample(8)[:, None]  # a reward value that prefers small beta
        loss = beta_sampler_loss(q_r, risk, threshold, penalty=10.0)
        (grad,) = th.autograd.grad(loss, [sampler.mean_param])
        assert (float(grad) < 0) == infeasible  # descent raises beta only while the constraint is violated


def test_chunks_are_consecutive_steps_of_one_env_column(toy_env: gym.Env) -> None:
    model = SRCPO("MlpPolicy", SRCPO.wrap_env(toy_env), policy_kwargs={"net_arch": [8]}, seed=0, **TOY)
    model.learn(120)  # two updates; the policy step saw the newest 100 transitions in two chunks
    recent = model._recent_chunks()
    assert recent["chunk"].tolist() == [0] * 50 + [1] * 50
    buf = model.replay_buffer
    np.testing.assert_allclose(recent["obs"][-1].cpu().numpy(), buf.observations[buf.pos - 1, 0])
    stats = model.log_quantities()  # trust-region cases are counted per chunk: 2 updates x 2 chunks
    assert sum(stats[f"step_{k}"] for k in ("trpo", "cpo", "recovery")) == pytest.approx(1.0)


def test_srcpo_trains_on_a_velocity_task_and_round_trips(tmp_path) -> None:
    env = SRCPO.wrap_env(gym.make("SafetyHalfCheetahVelocity-v1", max_episode_steps=100), gamma=0.99)
    model = SRCPO("MlpPolicy", env, seed=0, policy_kwargs={"net_arch": [32, 32]}, **{**TOY, "n_steps": 100})
    model.learn(300)
    stats = model.log_quantities()
    for key in ("reward_critic_loss", "cost_critic_loss", "kl", "beta_0", "beta_loss", "risk_minus_limit"):
        assert np.isfinite(stats[key]), key
    assert stats["kl"] <= model.max_kl + 1e-9  # the trust region holds on accepted steps
    assert model.replay_buffer.pos == 300 and model._n_updates == 3
    first = model.replay_buffer.initial_obs[:300, 0]
    assert len(np.unique(first, axis=0)) == 3  # one initial state per 100-step episode
    model.save(tmp_path / "srcpo.zip")
    model.save_replay_buffer(tmp_path / "buffer.pkl")
    env.get_wrapper_attr("set_beta_distribution")(np.array([55.0]), 0.0)  # stale: load must overwrite
    loaded = SRCPO.load(tmp_path / "srcpo.zip", env=env)
    loaded.load_replay_buffer(tmp_path / "buffer.pkl")
    obs, _ = env.reset(seed=1)
    np.testing.assert_array_equal(
        model.predict(obs, deterministic=True)[0], loaded.predict(obs, deterministic=True)[0]
    )
    np.testing.assert_array_equal(model.beta_sampler.mean(), loaded.beta_sampler.mean())
    np.testing.assert_array_equal(env.get_wrapper_attr("beta_mean"), loaded.beta_sampler.mean())  # pushed
    th.testing.assert_close(model.policy.features_extractor.mean, loaded.policy.features_extractor.mean)
    for a, b in zip(
        model.policy.cost_targets.parameters(), loaded.policy.cost_targets.parameters(), strict=True
    ):
        th.testing.assert_close(a, b)
    np.testing.assert_array_equal(loaded.replay_buffer.initial_obs, model.replay_buffer.initial_obs)


def _run(root, budget, env):
    return train_run(
        root,
        config={"method": "srcpo", "task": "SpeedLimit1D"},
        budget=budget,
        budget_name="smoke",
        seed=0,
        make_model=lambda e: SRCPO(
            "MlpPolicy",
            e,
            learning_starts=budget.learning_starts,
            seed=0,
            policy_kwargs={"net_arch": [8]},
            **TOY,
        ),
        algo_class=SRCPO,
        env=env,
        eval_env=SRCPO.wrap_env(gym.make("SpeedLimit1D-v0")),
        device="cpu",
        progress=False,
    )


def test_interrupted_srcpo_run_resumes_and_logs_its_columns(tmp_path, tiny_budget) -> None:
    run = RunDir(tmp_path / "run")
    with pytest.raises(KeyboardInterrupt):
        _run(run.root, tiny_budget, InterruptAt(SRCPO.wrap_env(gym.make("SpeedLimit1D-v0")), 170))
    assert json.loads((run.latest_checkpoint() / "state.json").read_text())["step"] == 169
    model = _run(run.root, tiny_budget, SRCPO.wrap_env(gym.make("SpeedLimit1D-v0")))
    assert model.num_timesteps == tiny_budget.total_timesteps
    assert model.replay_buffer.pos == tiny_budget.total_timesteps  # the replay came back with the model
    assert json.loads(run.provenance.read_text())["resumed_from"] == 169
    log = pd.read_csv(run.log)
    assert log["step"].tolist() == list(range(50, 301, 50))
    for col in (
        "beta_0",
        "risk_minus_limit",
        "kl",
        "reward_critic_loss",
        "cost_critic_loss",
        "step_recovery",
    ):
        assert col in log, col
    assert log["beta_0"].notna().all()


def test_srcpo_refuses_bad_settings(toy_env: gym.Env) -> None:
    with pytest.raises(ValueError, match="wrap_env"):
        SRCPO("MlpPolicy", toy_env, n_steps=50)
    with pytest.raises(ValueError, match=r"'batch_size'.*critic_batch_size"):
        SRCPO("MlpPolicy", SRCPO.wrap_env(toy_env), batch_size=64)
    with pytest.raises(ValueError, match="target_tau"):
        SRCPO("MlpPolicy", SRCPO.wrap_env(toy_env), target_tau=0.0)
    with pytest.raises(ValueError, match=r"'tau'.*target_tau"):
        SRCPO("MlpPolicy", SRCPO.wrap_env(toy_env), tau=0.005)

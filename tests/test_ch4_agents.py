"""Chapter-4 agents: critic shapes and attention structure, squashed log-probs, determinism, learning, I/O."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import torch

from chapters.ch4_formation.maddpg import MADDPG
from chapters.ch4_formation.masac import MASAC
from chapters.ch4_formation.networks import (
    AttentionCritic,
    MLPCritic,
    ScanActor,
    gaussian_log_prob,
    squash,
    squash_log_det,
    squashed_log_prob,
    unsquash,
)
from chapters.ch4_formation.replay import JointReplayBuffer

LOW = torch.tensor([0.0, -0.75])
HIGH = torch.tensor([1.0, 0.75])
# a small scan-encoder hidden layer keeps the update tests to seconds; the rest is the full network
SMALL = {"scan_hidden": 32}
SMALL_SAC = dict(SMALL)


def joint(b: int, n: int, seed: int = 0) -> tuple[torch.Tensor, torch.Tensor]:
    """Random joint observations (B, N, 52) and in-bound actions (B, N, 2)."""
    g = torch.Generator().manual_seed(seed)
    obs = torch.rand(b, n, 52, generator=g)
    act = LOW + (HIGH - LOW) * torch.rand(b, n, 2, generator=g)
    return obs, act


def warmed(critic: torch.nn.Module, n: int) -> torch.nn.Module:
    """A few train-mode passes so BatchNorm's running statistics are not the identity, then eval."""
    critic.train()
    with torch.no_grad():
        for k in range(5):
            obs, act = joint(64, n, seed=100 + k)
            critic(obs * 3 + 1, act)
    return critic.eval()


# ----------------------------------------------------------------------------- critics


@pytest.mark.parametrize("sharing", ["shared", "per_agent"])
def test_attention_critic_shapes_and_weights(sharing: str) -> None:
    torch.manual_seed(0)
    critic = warmed(AttentionCritic(3, sharing=sharing), 3)
    obs, act = joint(7, 3)
    q1, q2, w = critic(obs, act, return_attention=True)
    assert q1.shape == q2.shape == (7, 3)
    assert not torch.allclose(q1, q2)  # two independent heads
    assert w.shape == (7, 4, 3, 3)  # (B, heads, query agent i, key agent j)
    assert torch.all(w.diagonal(dim1=-2, dim2=-1) == 0)  # agent i never attends to itself
    torch.testing.assert_close(w.sum(-1), torch.ones(7, 4, 3))
    assert torch.all(w[..., 0, 1:] > 0)  # ... but to every other agent


def test_attention_invariant_to_permuting_the_others() -> None:
    """With one encoder for all agents, swapping agents 1 and 2 leaves Q_0 unchanged (eval mode)."""
    torch.manual_seed(0)
    critic = warmed(AttentionCritic(3, sharing="shared"), 3)
    obs, act = joint(16, 3)
    perm = [0, 2, 1]
    with torch.no_grad():
        q = critic(obs, act)
        q_perm = critic(obs[:, perm], act[:, perm])
        act_j = act.clone()
        act_j[:, 1] = LOW + (HIGH - LOW) * torch.rand(16, 2)
        q_j = critic(obs, act_j)
    for a, b in zip(q, q_perm, strict=True):
        torch.testing.assert_close(a[:, 0], b[:, 0])
        assert (a[:, 1] - b[:, 1]).abs().max() > 1e-4  # agent 1's own critic does see the swap
    for a, b in zip(q, q_j, strict=True):
        assert (a[:, 0] - b[:, 0]).abs().min() > 0  # Q_0 depends on agent 1's action


def test_attention_per_agent_encoders_attend_as_a_set() -> None:
    """Per-agent encoders (MAAC's layout): agent 0's attention output is a function of the SET of the
    others' embeddings, so permuting embeddings 1 and 2 leaves it unchanged."""
    torch.manual_seed(0)
    critic = warmed(AttentionCritic(3, sharing="per_agent"), 3)
    obs, act = joint(16, 3)
    with torch.no_grad():
        e = critic.encode(obs, act)  # (N, B, H)
        x, _ = critic.attend(e)
        x_perm, _ = critic.attend(e[[0, 2, 1]])
    torch.testing.assert_close(x[0], x_perm[0])
    assert (x[1] - x_perm[1]).abs().max() > 1e-4  # agent 1's query weights are its own


def test_shared_critic_has_one_encoder_and_one_twin_q_pair_for_every_agent() -> None:
    """The authors' critic (shared_modules): one encoder and one twin-Q pair, per-agent queries only. With
    the queries made equal too, the critic treats every agent alike: permuting the agents permutes the
    Q values. Per-agent encoders and heads (the old layout) do not."""
    torch.manual_seed(0)
    obs, act = joint(16, 3)
    perm = [2, 0, 1]
    for sharing, equivariant in (("shared", True), ("per_agent", False)):
        critic = warmed(AttentionCritic(3, sharing=sharing), 3)
        g = 1 if sharing == "shared" else 3
        assert critic.encoder.weight.shape[0] == g and critic.q1.weight.shape[0] == 2 * g
        assert critic.bn.num_features == 24 * g
        with torch.no_grad():
            critic.query.weight.copy_(critic.query.weight[:1].expand(3, -1, -1))
            q = critic(obs, act)
            q_perm = critic(obs[:, perm], act[:, perm])
        for a, b in zip(q, q_perm, strict=True):
            gap = (a[:, perm] - b).abs().max()
            assert (gap < 1e-5) if equivariant else (gap > 1e-3)
    assert MASAC(n_agents=3, seed=0, buffer_size=10).critic.sharing == "shared"  # the default
    per_agent = MASAC(n_agents=3, seed=0, buffer_size=10, critic_sharing="per_agent")
    assert per_agent.critic.sharing == "per_agent"


def test_checkpoint_from_before_critic_sharing_loads_as_per_agent(tmp_path: Path) -> None:
    agent = MASAC(n_agents=3, seed=0, buffer_size=10, critic_sharing="per_agent", **SMALL_SAC)
    agent.save(tmp_path / "model.pt")
    state = torch.load(tmp_path / "model.pt", weights_only=True)
    del state["config"]["critic_sharing"]
    state["config"]["shared_encoder"] = False  # what the old default wrote
    torch.save(state, tmp_path / "old.pt")
    loaded = MASAC.load(tmp_path / "old.pt")
    assert loaded.config.critic_sharing == "per_agent"
    obs = np.random.default_rng(0).random((3, 52)).astype(np.float32)
    np.testing.assert_array_equal(agent.act(obs, deterministic=True), loaded.act(obs, deterministic=True))


@pytest.mark.parametrize("kind", ["attention", "mlp"])
def test_own_action_gradient_reaches_only_own_action(kind: str) -> None:
    """The actor-loss mode: same values, but d Q_i / d a_j = 0 for j != i and != 0 for j = i."""
    torch.manual_seed(0)
    critic = AttentionCritic(3) if kind == "attention" else MLPCritic(3)
    critic = warmed(critic, 3)
    obs, act = joint(4, 3)
    act = act.requires_grad_(True)
    q_full = critic(obs, act)[0]
    q_own = critic(obs, act, own_action_grad=True)[0]
    torch.testing.assert_close(q_full, q_own)
    for i in range(3):
        (g_own,) = torch.autograd.grad(q_own[:, i].sum(), act, retain_graph=True)
        (g_full,) = torch.autograd.grad(q_full[:, i].sum(), act, retain_graph=True)
        others = [j for j in range(3) if j != i]
        assert torch.all(g_own[:, others] == 0)
        assert g_own[:, i].abs().sum() > 0
        torch.testing.assert_close(g_own[:, i], g_full[:, i])
        assert g_full[:, others].abs().sum() > 0  # the full forward does couple the agents


@pytest.mark.parametrize("kind", ["attention", "mlp"])
def test_others_argument_substitutes_the_other_agents_actions(kind: str) -> None:
    torch.manual_seed(0)
    critic = warmed(AttentionCritic(3) if kind == "attention" else MLPCritic(3), 3)
    obs, act = joint(5, 3, seed=1)
    _, buf = joint(5, 3, seed=2)
    with torch.no_grad():
        q = critic(obs, act, others=buf)[0]
        for i in range(3):
            mixed = buf.clone()
            mixed[:, i] = act[:, i]
            torch.testing.assert_close(q[:, i], critic(obs, mixed)[0][:, i])


def test_mlp_critic_shapes_and_inputs() -> None:
    torch.manual_seed(0)
    obs, act = joint(6, 3)
    q1, q2 = MLPCritic(3)(obs, act)
    assert q1.shape == q2.shape == (6, 3)
    (q,) = MLPCritic(3, n_q=1)(obs, act)
    assert q.shape == (6, 3)
    state_only = MLPCritic(3, n_q=1)
    scan_changed = obs.clone()
    scan_changed[..., 12:] = torch.rand(6, 3, 40)
    with torch.no_grad():  # the sheet's critic state: the 12-d states only, no scan
        torch.testing.assert_close(state_only(obs, act)[0], state_only(scan_changed, act)[0])
        full = MLPCritic(3, n_q=1, inputs="obs")
        assert (full(obs, act)[0] - full(scan_changed, act)[0]).abs().max() > 1e-5
    assert state_only.l1.weight.shape[1] == 3 * (12 + 2)  # 36 state values + 6 actions


# ----------------------------------------------------------------------------- actor


def test_actor_is_shared_across_team_sizes_and_bounded() -> None:
    agent = MASAC(n_agents=3, seed=0, critic="mlp", buffer_size=10)
    rng = np.random.default_rng(0)
    obs8 = rng.random((8, 52)).astype(np.float32)
    obs8[4:] *= 50.0  # extreme inputs drive the squashes to saturation
    a3 = agent.act(obs8[:3], deterministic=True)
    a8 = agent.act(obs8, deterministic=True)
    assert a3.shape == (3, 2) and a8.shape == (8, 2)
    np.testing.assert_allclose(a8[:3], a3, rtol=1e-6, atol=1e-6)  # one policy, applied per robot
    for a in (a8, agent.act(obs8, deterministic=False), MADDPG(seed=0, buffer_size=10).act(obs8)):
        assert np.all(a[:, 0] >= 0.0) and np.all(a[:, 0] <= 1.0)
        assert np.all(np.abs(a[:, 1]) <= 0.75)


def test_squashed_log_prob_matches_change_of_variables() -> None:
    """log pi(a) = log N(u) - log v_max s'(u1) - log w_max tanh'(u2), written here independently in numpy."""
    actor = ScanActor()
    obs = torch.rand(2000, 52, generator=torch.Generator().manual_seed(0))
    with torch.no_grad():
        mu, log_std = actor(obs)
        a, logp = actor.sample(obs, torch.Generator().manual_seed(1))
    a, mu, std = a.double().numpy(), mu.double().numpy(), np.exp(log_std.double().numpy())
    y = a[:, 0] / 1.0
    u1 = np.log(y / (1 - y))
    u2 = np.arctanh(a[:, 1] / 0.75)
    gauss = -0.5 * ((np.stack([u1, u2], 1) - mu) / std) ** 2 - np.log(std) - 0.5 * np.log(2 * np.pi)
    jac_v = 1.0 * y * (1 - y)  # d v / d u1 for v = v_max sigmoid(u1)
    jac_w = 0.75 * (1 - np.tanh(u2) ** 2)  # d w / d u2 for w = w_max tanh(u2)
    expected = gauss.sum(1) - np.log(jac_v) - np.log(jac_w)
    np.testing.assert_allclose(logp.double().numpy(), expected, rtol=1e-3, atol=1e-3)


def test_squashed_density_integrates_to_one_and_the_code_bug_would_not() -> None:
    mu = torch.tensor([0.7, -0.4], dtype=torch.float64)
    log_std = torch.tensor([-0.3, -0.6], dtype=torch.float64)
    low, high = LOW.double(), HIGH.double()
    m = 1500
    v = torch.linspace(0, 1, m + 2, dtype=torch.float64)[1:-1]
    w = torch.linspace(-0.75, 0.75, m + 2, dtype=torch.float64)[1:-1]
    grid = torch.stack(torch.meshgrid(v, w, indexing="ij"), -1).reshape(-1, 2)
    logp = squashed_log_prob(mu, log_std, grid, low, high)
    mass = float(logp.exp().sum() * (v[1] - v[0]) * (w[1] - w[0]))
    assert mass == pytest.approx(1.0, abs=5e-3)
    # the authors' code subtracts log(1 - tanh^2) for v too: that density is not normalised
    u = unsquash(grid, low, high)
    buggy_log_det = torch.log(1 - torch.tanh(u[:, 0]) ** 2) + torch.log(0.75 * (1 - torch.tanh(u[:, 1]) ** 2))
    buggy = gaussian_log_prob(u, mu, log_std) - buggy_log_det
    buggy_mass = float(buggy.exp().sum() * (v[1] - v[0]) * (w[1] - w[0]))
    assert abs(buggy_mass - 1.0) > 0.05


def test_log_det_matches_finite_differences_and_v_is_never_negative() -> None:
    u = torch.linspace(-8, 8, 101, dtype=torch.float64)
    uu = torch.stack([u, u.flip(0)], -1)
    h = 1e-6
    da = (squash(uu + h, LOW.double(), HIGH.double()) - squash(uu - h, LOW.double(), HIGH.double())) / (2 * h)
    log_det = squash_log_det(uu, LOW.double(), HIGH.double())
    torch.testing.assert_close(log_det, da.log().sum(-1), rtol=0, atol=1e-3)  # finite-difference noise
    far = squash(torch.tensor([[-200.0, 0.0], [200.0, 50.0]]), LOW, HIGH)
    assert far[0, 0] >= 0 and far[1, 0] <= 1 and far[1, 1] <= 0.75
    assert torch.isfinite(squash_log_det(torch.tensor([[-200.0, 60.0]]), LOW, HIGH)).all()
    actor = ScanActor()
    with torch.no_grad():
        actor.mu[-1].bias.fill_(-30.0)  # mean deep in the sigmoid's left tail
        a, logp = actor.sample(torch.rand(500, 52), torch.Generator().manual_seed(0))
    assert torch.all(a[:, 0] >= 0) and torch.isfinite(logp).all()


# ----------------------------------------------------------------------------- algorithms


def fill(agent: MASAC | MADDPG, n: int, seed: int, target: tuple[float, float] | None = None) -> None:
    """n one-step transitions, uniform actions; reward -(v - v*)^2 - (w - w*)^2 if target else random."""
    rng = np.random.default_rng(seed)
    for _ in range(n):
        obs = rng.random((agent.n_agents, 52)).astype(np.float32)
        act = rng.uniform([0.0, -0.75], [1.0, 0.75], size=(agent.n_agents, 2)).astype(np.float32)
        if target is None:
            rew = rng.normal(size=agent.n_agents)
        else:
            rew = -((act[:, 0] - target[0]) ** 2) - (act[:, 1] - target[1]) ** 2
        agent.store(obs, act, rew, rng.random((agent.n_agents, 52)), np.ones(agent.n_agents))


def params(agent: MASAC | MADDPG) -> list[torch.Tensor]:
    return [p.detach().clone() for name in agent._modules for p in getattr(agent, name).state_dict().values()]


AGENTS = [
    pytest.param(lambda **k: MASAC(critic="attention", **SMALL_SAC, **k), id="att"),
    pytest.param(
        lambda **k: MASAC(critic="attention", critic_sharing="per_agent", **SMALL_SAC, **k),
        id="att-per-agent",
    ),
    pytest.param(lambda **k: MASAC(critic="mlp", **SMALL_SAC, **k), id="masac"),
    pytest.param(lambda **k: MADDPG(**SMALL, **k), id="maddpg"),
]


@pytest.mark.parametrize("make", AGENTS)
def test_update_waits_for_learning_starts_and_reports_stats(make) -> None:
    agent = make(seed=0, learning_starts=50, batch_size=16, buffer_size=500)
    fill(agent, 49, seed=0)
    assert agent.update() == {}
    fill(agent, 1, seed=1)
    stats = agent.update()
    keys = {"critic_loss", "actor_loss", "q_mean"}
    keys |= {"alpha", "entropy"} if isinstance(agent, MASAC) else set()
    assert keys <= set(stats) and all(math.isfinite(v) for v in stats.values())
    assert agent.n_updates == 1


def test_target_critic_stays_in_eval_mode_with_copied_batchnorm_statistics() -> None:
    agent = MASAC(critic="attention", seed=0, learning_starts=32, batch_size=32, buffer_size=500, **SMALL_SAC)
    fill(agent, 64, seed=0)
    before = agent.critic_target.bn.running_mean.clone()
    for _ in range(3):
        agent.update()
    assert not agent.critic_target.training
    assert not torch.equal(before, agent.critic.bn.running_mean)
    torch.testing.assert_close(agent.critic_target.bn.running_mean, agent.critic.bn.running_mean)
    torch.testing.assert_close(agent.critic_target.bn.running_var, agent.critic.bn.running_var)


@pytest.mark.parametrize("make", [AGENTS[0], AGENTS[3]])
def test_same_seed_same_actions_and_parameters(make) -> None:
    runs = []
    for seed in (3, 3, 4):
        agent = make(seed=seed, learning_starts=32, batch_size=32, buffer_size=500)
        fill(agent, 64, seed=0)
        obs = np.random.default_rng(9).random((3, 52)).astype(np.float32)
        acts = [agent.act(obs) for _ in range(3)]
        for _ in range(20):
            agent.update()
        runs.append((acts, params(agent)))
    (a0, p0), (a1, p1), (a2, p2) = runs
    assert all(np.array_equal(x, y) for x, y in zip(a0, a1, strict=True))
    assert all(torch.equal(x, y) for x, y in zip(p0, p1, strict=True))
    assert not np.array_equal(a0[0], a2[0])
    assert not all(torch.equal(x, y) for x, y in zip(p0, p2, strict=True))


@pytest.mark.parametrize("make", AGENTS)
def test_learns_a_one_step_action_target(make) -> None:
    """Reward -(v - 0.5)^2 - w^2 per agent, one-step episodes, random observations and a buffer of
    uniform actions: the greedy action moves to (0.5, 0) within 300 updates. An untrained squashed
    policy already outputs about (0.5, 0), so the actor starts at about (0.18, -0.57) instead."""
    target = (0.5, 0.0)
    agent = make(seed=0, learning_starts=256, batch_size=64, buffer_size=2000, lr=1e-3)
    fill(agent, 2000, seed=0, target=target)
    with torch.no_grad():
        for actor in (agent.actor, getattr(agent, "actor_target", agent.actor)):
            actor.mu[-1].bias.copy_(torch.tensor([-1.5, -1.0]))  # pre-squash mean far from the target
    test_obs = np.random.default_rng(5).random((64, 52)).astype(np.float32)

    def error() -> float:
        return float(np.abs(agent.act(test_obs, deterministic=True) - np.array(target)).max(1).mean())

    start = error()
    for _ in range(300):
        agent.update()
    assert start > 0.4
    assert error() < 0.1, (start, error())


@pytest.mark.parametrize("make", AGENTS)
def test_save_load_round_trip_and_exact_resume(make, tmp_path: Path) -> None:
    agent = make(seed=1, learning_starts=32, batch_size=16, buffer_size=300)
    fill(agent, 40, seed=0)
    for _ in range(3):
        agent.update()
    agent.save(tmp_path / "model.pt")
    agent.save_replay(tmp_path / "replay.npz")
    loaded = type(agent).load(tmp_path / "model.pt", device="cpu")
    loaded.load_replay(tmp_path / "replay.npz")
    assert type(loaded) is type(agent) and loaded.config == agent.config
    if isinstance(agent, MASAC):
        assert loaded.critic_kind == agent.critic_kind and loaded.alpha == agent.alpha
    obs = np.random.default_rng(2).random((5, 52)).astype(np.float32)
    np.testing.assert_array_equal(agent.act(obs, deterministic=True), loaded.act(obs, deterministic=True))
    np.testing.assert_array_equal(agent.act(obs), loaded.act(obs))  # noise generator restored too
    s1, s2 = agent.update(), loaded.update()  # same replay sample, same step
    assert s1 == s2
    assert all(torch.equal(x, y) for x, y in zip(params(agent), params(loaded), strict=True))


def test_replay_buffer_round_trip_and_wraparound(tmp_path: Path) -> None:
    buf = JointReplayBuffer(5, 3, 52, 2)
    rng = np.random.default_rng(0)
    rows = [
        (rng.random((3, 52)), rng.random((3, 2)), rng.random(3), rng.random((3, 52)), rng.random(3) < 0.5)
        for _ in range(7)
    ]
    for r in rows:
        buf.add(*r)
    assert len(buf) == 5 and buf.pos == 2
    np.testing.assert_allclose(buf.obs[0], rows[5][0], rtol=1e-6)  # the two newest overwrote the oldest
    buf.save(tmp_path / "buf.npz")
    same = JointReplayBuffer(5, 3, 52, 2)
    same.load(tmp_path / "buf.npz")
    assert (same.pos, same.size) == (buf.pos, buf.size)
    for f in ("obs", "act", "rew", "next_obs", "done"):
        np.testing.assert_array_equal(getattr(same, f), getattr(buf, f))
    b1 = buf.sample(8, np.random.default_rng(3))
    b2 = same.sample(8, np.random.default_rng(3))
    assert b1.obs.shape == (8, 3, 52) and b1.rew.shape == (8, 3) and b1.obs.dtype == torch.float32
    assert all(torch.equal(x, y) for x, y in zip(b1, b2, strict=True))
    small = JointReplayBuffer(3, 3, 52, 2)  # smaller capacity: the three most recent survive
    small.load(tmp_path / "buf.npz")
    np.testing.assert_allclose(small.obs[:3], np.stack([r[0] for r in rows[4:]]), rtol=1e-6)
    with pytest.raises(ValueError, match="shape mismatch"):
        JointReplayBuffer(5, 4, 52, 2).load(tmp_path / "buf.npz")

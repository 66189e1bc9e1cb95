"""SAC-Reg's fast path (issue 17) on CPU, uncompiled: same math as the eager SB3 path, device buffer that
mirrors the SB3 one, and a model that trains, saves, loads, predicts and logs as before."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch as th

from chapters.ch6_regulator import SACReg, TD3Reg
from chapters.ch6_regulator.fast_path import STEP_KEYS, FastSACRegTrainer, detach, enable_fast_path
from chapters.ch6_regulator.regulated import LOG_KEYS
from chapters.common.cost_buffer import CostReplayBuffer
from chapters.common.device_buffer import DeviceReplayBuffer


def _model(**kw) -> SACReg:
    kw = {"learning_starts": 10_000, "seed": 0, "batch_size": 64, **kw}
    return SACReg("MlpPolicy", gym.make("SpeedLimit1D-v0"), **kw)


def _state(model: SACReg) -> dict[str, th.Tensor]:
    out = {f"policy.{k}": v.detach().clone() for k, v in model.policy.state_dict().items()}
    if model.log_ent_coef is not None:
        out["log_ent_coef"] = model.log_ent_coef.detach().clone()
    return out


def _optimizer_moments(model: SACReg) -> list[th.Tensor]:
    opts = [model.actor.optimizer, model.critic.optimizer, model.policy.cost_critic.optimizer,
            model.policy.regulator.optimizer]  # fmt: skip
    return [s[k] for o in opts for s in o.state.values() for k in ("exp_avg", "exp_avg_sq")]


@pytest.mark.parametrize(
    "kw",
    [{}, {"update_order": "code"}, {"ent_coef": 0.1, "cost_clip": None}],
    ids=["thesis", "code", "fixed"],
)
def test_fast_step_matches_the_eager_step(kw) -> None:
    """Same seed, same three batches: the eager `SACReg.train` and the fast tensor function agree."""
    eager, fast = _model(**kw), _model(**kw)
    eager.learn(200)  # warm-up only: fills the buffer, no gradient step
    batches = [eager.replay_buffer.sample(64) for _ in range(3)]
    for key, value in _state(eager).items():
        assert th.equal(value, _state(fast)[key]), key
    feed = iter(batches)
    eager.replay_buffer.sample = lambda *args, **kwargs: next(feed)
    th.manual_seed(123)
    eager.train(gradient_steps=3, batch_size=64)
    trainer = FastSACRegTrainer(fast)
    assert not trainer.compile and not trainer.cuda_graph  # CPU: uncompiled, no graph
    th.manual_seed(123)
    for batch in batches:
        trainer.gradient_step(batch, update_targets=True)
    trainer.store_to_model()
    a, b = _state(eager), _state(fast)
    for key in a:
        th.testing.assert_close(b[key], a[key], atol=1e-5, rtol=0, msg=key)
    initial = _state(_model(**kw))
    assert sum(not th.equal(a[k], initial[k]) for k in a) > 10  # the steps changed things
    for x, y in zip(_optimizer_moments(eager), _optimizer_moments(fast), strict=True):
        th.testing.assert_close(y, x, atol=1e-5, rtol=1e-4)
    trainer.flush_stats()
    expected, got = eager._stats.means(STEP_KEYS), fast._stats.means(STEP_KEYS)
    for key in STEP_KEYS:
        np.testing.assert_allclose(got[key], expected[key], rtol=1e-4, atol=1e-6, err_msg=key)


def _filled_buffer(size: int, n_envs: int, n_add: int) -> CostReplayBuffer:
    obs_space = gym.spaces.Box(-1, 1, (3,), np.float32)
    act_space = gym.spaces.Box(-1, 1, (2,), np.float32)
    return _fill(CostReplayBuffer(size, obs_space, act_space, device="cpu", n_envs=n_envs), n_add)


def _mirrored(add, after):
    def wrapped(*args):
        add(*args)
        after()

    return wrapped


def _fill(buf: CostReplayBuffer, n_add: int) -> CostReplayBuffer:
    rng, n_envs = np.random.default_rng(0), buf.n_envs
    for t in range(n_add):
        infos = [
            {"cost": float(rng.random() < 0.3), "TimeLimit.truncated": bool(t % 7 == 6)}
            for _ in range(n_envs)
        ]
        buf.add(rng.normal(size=(n_envs, 3)), rng.normal(size=(n_envs, 3)), rng.uniform(-1, 1, (n_envs, 2)),
                rng.normal(size=n_envs), np.array([t % 5 == 4 or t % 7 == 6] * n_envs), infos)  # fmt: skip
    return buf


@pytest.mark.parametrize("n_add", [13, 45])  # part-filled, and wrapped around the ring
def test_device_buffer_mirrors_the_sb3_buffer(n_add: int) -> None:
    buf = _filled_buffer(20, 2, n_add)
    dev = DeviceReplayBuffer.from_sb3(buf, "cpu")
    assert (dev.pos, dev.full, dev.size()) == (buf.pos, buf.full, buf.buffer_size if buf.full else buf.pos)
    rows, envs = dev.sample_indices(256)
    assert int(rows.max()) < dev.size() and int(rows.min()) >= 0 and set(envs.tolist()) == {0, 1}
    batch = dev.gather(rows, envs)
    r, e = rows.numpy(), envs.numpy()
    np.testing.assert_array_equal(batch.observations.numpy(), buf.observations[r, e])
    np.testing.assert_array_equal(batch.next_observations.numpy(), buf.next_observations[r, e])
    np.testing.assert_array_equal(batch.actions.numpy(), buf.actions[r, e])
    np.testing.assert_array_equal(batch.rewards.numpy()[:, 0], buf.rewards[r, e])
    np.testing.assert_array_equal(batch.costs.numpy()[:, 0], buf.costs[r, e])
    np.testing.assert_array_equal(batch.dones.numpy()[:, 0], buf.dones[r, e] * (1 - buf.timeouts[r, e]))
    assert batch.dones.sum() > 0 and buf.timeouts[r, e].sum() > 0  # both kinds of episode end present

    streamed = DeviceReplayBuffer.like(buf, "cpu")  # fed row by row, as during training
    fed = _filled_buffer(20, 2, 0)
    fed.add = _mirrored(fed.add, lambda: streamed.store_last(fed))
    _fill(fed, n_add)
    assert th.equal(streamed.data, dev.data) and (streamed.pos, streamed.full) == (dev.pos, dev.full)

    back = _filled_buffer(20, 2, 0)
    dev.to_sb3(back)
    for name in ("observations", "next_observations", "actions", "rewards", "dones", "timeouts", "costs"):
        np.testing.assert_array_equal(getattr(back, name), getattr(buf, name), err_msg=name)
    assert (back.pos, back.full) == (buf.pos, buf.full)


def test_learn_save_load_predict_with_the_fast_path(tmp_path) -> None:
    small = {"net_arch": [32, 32], "cost_net_arch": [32, 32], "regulator_net_arch": [32, 32]}
    model = _model(learning_starts=50, batch_size=32, policy_kwargs=small)
    trainer = enable_fast_path(model, True)
    assert trainer is not None and model.fast_path is trainer
    model.learn(150)
    assert model._n_updates == 100
    stats = model.log_quantities()
    assert set(stats) == set(LOG_KEYS)
    assert np.isfinite([stats[k] for k in LOG_KEYS]).all(), stats
    assert trainer.buffer.size() == model.replay_buffer.pos == 150
    np.testing.assert_array_equal(
        trainer.buffer.data[:150, 0, :2].numpy(), model.replay_buffer.observations[:150, 0]
    )
    model.save(tmp_path / "m.zip")
    model.save_replay_buffer(tmp_path / "buf.pkl")
    loaded = SACReg.load(tmp_path / "m.zip", env=gym.make("SpeedLimit1D-v0"))
    assert loaded.fast_path is None and "fast_path" not in loaded.__dict__  # nothing of it is saved
    obs = np.array([[0.3, 0.1], [-0.5, 0.9]], dtype=np.float32)
    np.testing.assert_array_equal(
        model.predict(obs, deterministic=True)[0], loaded.predict(obs, deterministic=True)[0]
    )
    # resume: the loaded model's optimiser state is the fast path's Adam state, and the buffer comes back
    for x, y in zip(_optimizer_moments(model), _optimizer_moments(loaded), strict=True):
        th.testing.assert_close(y, x, atol=0, rtol=0)
    loaded.load_replay_buffer(tmp_path / "buf.pkl")
    resumed = enable_fast_path(loaded, True)
    assert resumed is not None and resumed.buffer.size() == 150
    assert float(resumed.opt["actor"].step_t) == 100
    loaded.learn(20, reset_num_timesteps=False)
    assert loaded._n_updates == 120 and loaded.num_timesteps == 170
    detach(loaded)
    hooks = {"train", "_store_transition", "_sample_action", "log_quantities", "get_parameters"}
    assert loaded.fast_path is None and not hooks & set(vars(loaded))  # nothing patched on the instance


def test_fast_option_is_checked() -> None:
    model = _model()
    assert enable_fast_path(model, "auto") is None  # CPU: 'auto' stays eager
    assert enable_fast_path(model, False) is None
    with pytest.raises(ValueError, match=r"unknown fast 'yes' \(valid: auto, true, false\)"):
        enable_fast_path(model, "yes")
    with pytest.raises(ValueError, match=r"algorithm TD3Reg is not supported \(valid: SACReg\)"):
        enable_fast_path(TD3Reg("MlpPolicy", gym.make("SpeedLimit1D-v0")), True)
    with pytest.raises(ValueError, match="use_sde=True"):
        enable_fast_path(_model(use_sde=True), True)
    with pytest.raises(ValueError, match="cuda_graph=True needs a CUDA device"):
        enable_fast_path(model, True, cuda_graph=True)


@pytest.mark.slow
def test_compiled_step_is_one_graph_and_matches_the_uncompiled_step() -> None:
    """dynamo traces the whole step, sampling and the five autograd.grad calls included, as one graph
    (fullgraph=True; `aot_eager`: no kernels generated) and it computes what the uncompiled step does."""
    eager, compiled = _model(), _model()
    for m in (eager, compiled):
        m.learn(100)
    plain = FastSACRegTrainer(eager)
    one = FastSACRegTrainer(compiled, compile=True, backend="aot_eager")
    assert one.one_graph
    for i in range(3):
        th.manual_seed(i)
        plain.run_step(True, 64)
        th.manual_seed(i)
        one.run_step(True, 64)
    assert one.one_graph  # no fallback to graph breaks
    a, b = _state(eager), _state(compiled)
    for key in a:
        th.testing.assert_close(b[key], a[key], atol=1e-6, rtol=0, msg=key)

"""PPO-PID, SIMMER and RESPO: each reference option (OmniSafe CPPOPID / PPOSimmerPID, RESPO's code)
demonstrably takes effect, and a value that cannot take effect is an error naming its key."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from torch import nn

from chapters.ch6_regulator.baselines import PPOPID, RESPO, PPOSimmer
from chapters.ch6_regulator.baselines.obs_norm import RunningNormExtractor
from chapters.ch6_regulator.config import load_config, resolve_method
from chapters.ch6_regulator.methods import ALGOS, build_model, prepare_env
from chapters.common.budget import Budget

SMALL = {"n_steps": 100, "batch_size": 50, "n_epochs": 2, "seed": 0}


def _pid(**kw) -> PPOPID:
    return PPOPID("MlpPolicy", gym.make("SpeedLimit1D-v0"), **{**SMALL, **kw})


def _respo(**kw) -> RESPO:
    return RESPO("MlpPolicy", gym.make("SpeedLimit1D-v0"), **{**SMALL, **kw})


def _lr(opt: th.optim.Optimizer) -> float:
    return float(opt.param_groups[0]["lr"])


def _adam_steps(opt: th.optim.Optimizer) -> int:
    states = list(opt.state.values())
    return int(states[0]["step"]) if states else 0


def test_log_std_init_sets_the_starting_std() -> None:
    assert float(_pid(log_std_init=math.log(0.5)).policy.log_std.detach().exp().mean()) == pytest.approx(0.5)
    assert float(_pid().policy.log_std.detach().exp().mean()) == pytest.approx(1.0)  # OmniSafe: log_std = 0


def test_linear_lr_decay_follows_the_epochs_and_ends_at_zero(monkeypatch) -> None:
    model = _pid(lr_decay="linear", separate_optimizers=True, learning_rate=3e-4, critic_lr=1e-3)
    seen: list[tuple[float, float]] = []
    orig = model._before_update

    def record() -> None:  # the lrs in force for this rollout's update (set before the multiplier step)
        seen.append((_lr(model.policy.optimizer), _lr(model.policy.vf_optimizer)))
        orig()

    monkeypatch.setattr(model, "_before_update", record)
    model.learn(400)  # 4 rollouts of 100 steps
    np.testing.assert_allclose([a for a, _ in seen], [3e-4, 2.25e-4, 1.5e-4, 0.75e-4], rtol=1e-6)
    assert [c for _, c in seen] == [1e-3] * 4  # critic_lr_decay: constant (OmniSafe's critics)
    assert _lr(model.policy.optimizer) == pytest.approx(0.0, abs=1e-12)  # after the last update


def test_separate_optimizers_partition_the_parameters_and_step_only_their_own() -> None:
    model = _pid(separate_optimizers=True)
    policy = model.policy
    opts = policy.head_optimizers()
    assert set(opts) == {"actor", "vf", "cost_vf"}
    owned = [{id(p) for g in o.param_groups for p in g["params"]} for o in opts.values()]
    assert sum(len(s) for s in owned) == len(set().union(*owned)) == len(list(policy.parameters()))
    model.learn(100)
    batch = next(model.rollout_buffer.get(50))
    before = {n: [p.detach().clone() for p in ps] for n, ps in policy.head_parameters().items()}
    model._step(None, {"vf": model._critic_losses(batch, None)["vf"]})
    for name, params in policy.head_parameters().items():
        moved = any(not th.equal(a, b) for a, b in zip(before[name], params, strict=True))
        assert moved == (name == "vf"), name


def test_critic_norm_adds_the_l2_of_each_critic() -> None:
    model = _pid(separate_optimizers=True)
    model.learn(100)
    batch = next(model.rollout_buffer.get(50))
    plain = model._critic_losses(batch, None)
    model.critic_norm_coef = 0.001
    normed = model._critic_losses(batch, None)
    for key in ("vf", "cost_vf"):
        l2 = sum(float(p.pow(2).sum()) for p in model.policy.head_parameters()[key])
        assert float(normed[key] - plain[key]) == pytest.approx(0.001 * l2, rel=1e-4)


def test_kaiming_uniform_init_matches_torch_bounds() -> None:
    model = _pid(init="kaiming_uniform", policy_kwargs={"net_arch": [64, 64]})
    gain = nn.init.calculate_gain("leaky_relu", math.sqrt(5))
    layers = [m for m in model.policy.modules() if isinstance(m, nn.Linear)]
    assert len(layers) == 3 * 3  # pi, vf, cost_vf: 2 hidden + 1 output each
    for layer in layers:
        bound = gain * math.sqrt(3.0 / layer.weight.shape[1])
        assert float(layer.weight.abs().max()) <= bound + 1e-7
        assert float(layer.bias.abs().max()) <= 1 / math.sqrt(layer.weight.shape[1]) + 1e-7
        if layer.weight.numel() >= 4096:  # a uniform weight: std = bound / sqrt(3)
            assert float(layer.weight.std()) == pytest.approx(bound / math.sqrt(3), rel=0.05)
    ortho = _pid(policy_kwargs={"net_arch": [64, 64]}).policy.action_net.weight
    assert float(ortho.abs().max()) < 0.05  # SB3's orthogonal gain 0.01 head is not kaiming's


def test_obs_normalisation_is_saved_loaded_and_frozen_in_predict(tmp_path) -> None:
    model = _pid(obs_normalize=True)
    ext = model.policy.features_extractor
    assert isinstance(ext, RunningNormExtractor)
    model.learn(200)
    assert float(ext.count) == pytest.approx(200, abs=1e-3) and float(ext.mean.abs().sum()) > 0
    stats = {k: v.clone() for k, v in ext.state_dict().items()}
    obs = np.random.default_rng(0).normal(size=(32, 2)).astype(np.float32) * 5
    model.predict(obs, deterministic=True)
    model.policy.predict_values(th.as_tensor(obs))
    assert all(th.equal(stats[k], v) for k, v in ext.state_dict().items())  # predict does not move them
    assert "features_extractor.mean" in model.policy.state_dict()
    model.save(tmp_path / "m.zip")
    loaded = PPOPID.load(tmp_path / "m.zip")
    for key, val in loaded.policy.features_extractor.state_dict().items():
        assert th.equal(val, stats[key]), key
    expected, got = model.predict(obs, deterministic=True)[0], loaded.predict(obs, deterministic=True)[0]
    np.testing.assert_array_equal(expected, got)


def test_respo_value_heads_train_their_own_iterations_when_the_policy_stops(monkeypatch, tmp_path) -> None:
    model = _respo(
        separate_optimizers=True, critic_iters=3, critic_lr=1e-3, reach_lr=1e-4, lr_decay="linear",
        critic_lr_decay="linear", lambda_lr_decay="linear",
    )  # fmt: skip
    monkeypatch.setattr(model, "_minibatch_kl_exceeded", lambda *a: True)  # the policy stops at once
    lrs: list[tuple[float, ...]] = []
    orig = model._before_update
    opts = model.policy.head_optimizers()

    def record() -> None:
        lrs.append(tuple(_lr(o) for o in opts.values()))
        orig()

    monkeypatch.setattr(model, "_before_update", record)
    model.learn(200)  # 2 rollouts, 2 minibatches each
    assert set(opts) == {"actor", "vf", "cost_vf", "reach"}
    assert _adam_steps(opts["actor"]) == 0
    assert [_adam_steps(opts[k]) for k in ("vf", "cost_vf", "reach")] == [2 * 3 * 2] * 3
    np.testing.assert_allclose(lrs[0], [3e-4, 1e-3, 1e-3, 1e-4])
    np.testing.assert_allclose(lrs[1], [1.5e-4, 5e-4, 5e-4, 5e-5])
    assert _lr(model.theta_optimizer) == pytest.approx(0.0, abs=1e-12)
    model.save(tmp_path / "m.zip")  # every head's optimiser state travels with the model
    loaded = RESPO.load(tmp_path / "m.zip").policy.head_optimizers()
    assert [_adam_steps(loaded[k]) for k in ("vf", "cost_vf", "reach")] == [12] * 3


def test_omnisafe_kl_stop_checks_after_each_pass() -> None:
    model = _pid(kl_stop="omnisafe", target_kl=1e-12, n_epochs=10)
    model.learn(200)
    assert model._n_updates == 2  # one pass per rollout, then the rollout KL exceeds the target


class _ActionRecorder(gym.Wrapper):
    """Records every action the algorithm hands to the env."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self.actions: list[np.ndarray] = []

    def step(self, action):
        self.actions.append(np.asarray(action, dtype=np.float64).copy())
        return self.env.step(action)


@pytest.mark.parametrize("clip", [True, False])
def test_action_clip_decides_whether_the_env_sees_the_raw_gaussian_sample(clip) -> None:
    env = _ActionRecorder(gym.make("SpeedLimit1D-v0"))
    model = PPOPID("MlpPolicy", env, action_clip=clip, log_std_init=math.log(3.0), **SMALL)
    model.learn(100)
    seen = np.concatenate(env.actions)
    low, high = env.action_space.low, env.action_space.high
    inside = bool(np.all((seen >= low) & (seen <= high)))
    assert inside == clip  # std 3: a raw sample leaves the box within a few steps
    assert model.action_space == env.action_space  # the unbounded box is only lent for the rollout
    assert np.all(model.predict(env.reset(seed=0)[0])[0] >= low)  # predict clips either way


class _OmniSafeNormalizer:
    """OmniSafe 0.5.0's `Normalizer` written out (float64): push, then normalise; raw at count <= 1."""

    def __init__(self) -> None:
        self.n, self.mean, self.sumsq = 0, None, None

    def normalize(self, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, np.float64).reshape(len(x), -1)
        m, sq = x.mean(0), ((x - x.mean(0)) ** 2).sum(0)
        if self.n == 0:
            self.n, self.mean, self.sumsq = len(x), m, sq
        else:
            total = self.n + len(x)
            d = m - self.mean
            self.mean = self.mean + d * len(x) / total
            self.sumsq = self.sumsq + sq + d**2 * self.n * len(x) / total
            self.n = total
        if self.n <= 1:
            return x
        std = np.maximum(np.sqrt(self.sumsq / (self.n - 1)), 1e-2)
        return np.clip((x - self.mean) / std, -5, 5)


def test_step_normaliser_reproduces_omnisafe_obs_normalize() -> None:
    from stable_baselines3.common.vec_env import DummyVecEnv

    from chapters.ch6_regulator.baselines.obs_norm import OMNISAFE_OBS_NORM, OmniSafeObsNormalize

    venv = DummyVecEnv([lambda: gym.make("SpeedLimit1D-v0", max_episode_steps=30)])
    ext = RunningNormExtractor(venv.observation_space, **OMNISAFE_OBS_NORM)
    env, ref = OmniSafeObsNormalize(venv, ext), _OmniSafeNormalizer()
    venv.seed(0)
    first = env.reset()
    np.testing.assert_array_equal(first, env.raw_obs)  # one observation: raw, as OmniSafe
    np.testing.assert_allclose(first, ref.normalize(env.raw_obs), atol=1e-5)
    rng, ends = np.random.default_rng(0), 0
    for _ in range(100):
        obs, _, dones, infos = env.step(rng.uniform(-1, 1, (1, 1)).astype(np.float32))
        if dones[0]:  # OmniSafe: the final observation is pushed first, then the reset observation
            ends += 1
            final = ref.normalize(infos[0]["original_terminal_observation"][None])[0]
            np.testing.assert_allclose(infos[0]["terminal_observation"], final, atol=1e-5)
        np.testing.assert_allclose(obs, ref.normalize(infos[0]["original_obs"][None]), atol=1e-5)
    assert ends >= 3 and float(ext.count) == ref.n


def test_step_mode_stores_the_normalised_observations_the_policy_saw(monkeypatch, tmp_path) -> None:
    model = _pid(obs_normalize=True, obs_norm_update="step", init="kaiming_uniform")
    ext = model.policy.features_extractor
    checked = []
    orig = model.train

    def check() -> None:  # before any update: the rollout's log-probs are reproduced from the buffer
        buf = model.rollout_buffer
        obs = th.as_tensor(buf.observations.reshape(-1, *buf.obs_shape))
        acts = th.as_tensor(buf.actions.reshape(-1, buf.action_dim))
        with th.no_grad():
            _, log_prob, _ = model.policy.evaluate_actions(obs, acts)
        np.testing.assert_allclose(log_prob.numpy(), buf.log_probs.reshape(-1), rtol=1e-5, atol=1e-6)
        assert np.abs(buf.observations).max() <= 5.0 and ext.upstream
        checked.append(float(ext.count))
        orig()

    monkeypatch.setattr(model, "train", check)
    model.learn(200)
    assert len(checked) == 2 and checked[1] > checked[0] >= 100 and not ext.upstream
    raw = np.array([[0.3, 0.7]], np.float32)
    normed = ((th.as_tensor(raw) - ext.mean) / th.sqrt(ext.var).clamp_min(1e-2)).clamp(-5, 5)
    with th.no_grad():
        ext.upstream = True  # feed the normalised input directly
        direct = model.policy.get_distribution(normed).get_actions(deterministic=True).numpy()
        ext.upstream = False
    box = model.action_space
    np.testing.assert_allclose(
        model.predict(raw, deterministic=True)[0], np.clip(direct, box.low, box.high), atol=1e-6
    )
    monkeypatch.undo()  # the recorded train() is no part of the model to save
    model.save(tmp_path / "m.zip")
    loaded = PPOPID.load(tmp_path / "m.zip")
    assert float(loaded.policy.features_extractor.count) == float(ext.count)
    np.testing.assert_allclose(
        loaded.predict(raw, deterministic=True)[0], model.predict(raw, deterministic=True)[0]
    )
    with pytest.raises(ValueError, match="obs_norm_update='step' needs obs_normalize"):
        _pid(obs_norm_update="step")
    with pytest.raises(ValueError, match=r"obs_norm_update.*rollout, step"):
        _pid(obs_normalize=True, obs_norm_update="epoch")


def test_simmer_runs_plain_ppo_with_the_reference_options() -> None:
    env = PPOSimmer.wrap_env(gym.make("SpeedLimit1D-v0"), safety_budget=5.0, upper_budget=5.0, max_ep_len=50)
    model = PPOSimmer(
        "MlpPolicy", env, safety_budget=5.0, upper_budget=5.0, max_ep_len=50, obs_normalize=True,
        lr_decay="linear", separate_optimizers=True, init="kaiming_uniform", critic_norm_coef=1e-3, **SMALL,
    )  # fmt: skip
    assert set(model.policy.head_optimizers()) == {"actor", "vf"} and model.policy.cost_value_net is None
    model.learn(200)
    assert _lr(model.policy.optimizer) == pytest.approx(0.0, abs=1e-12)
    with pytest.raises(ValueError, match="cost_gamma"):
        PPOSimmer("MlpPolicy", env, cost_gamma=0.9)


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        ({"init": "xavier"}, "init 'xavier'.*kaiming_uniform, orthogonal"),
        ({"lr_decay": "cosine"}, "lr_decay.*constant, linear"),
        ({"kl_stop": "never"}, "kl_stop.*omnisafe, sb3, spinup"),
        ({"adv_norm": "batch"}, "adv_norm.*minibatch, none, rollout"),
        ({"cost_adv_norm": "scale"}, "cost_adv_norm.*center, none, standardize"),
        ({"critic_lr": 1e-3}, "critic_lr needs separate_optimizers"),
        ({"critic_iters": 80}, "critic_iters needs separate_optimizers"),
        ({"separate_optimizers": True, "vf_coef": 0.5}, "vf_coef"),
        ({"adv_norm": "rollout", "normalize_advantage": True}, "adv_norm or normalize_advantage"),
        ({"reach_lr": 1e-4}, "reach_lr needs separate_optimizers"),
    ],
)
def test_settings_that_cannot_take_effect_raise(kw, match) -> None:
    with pytest.raises(ValueError, match=match):
        _respo(**kw)


@pytest.mark.parametrize("method", ["ppo_pid", "simmer", "respo"])
def test_config_builds_each_method_with_its_reference_options(method) -> None:
    cfg = resolve_method(load_config(), method, algos=ALGOS)
    budget = Budget(
        total_timesteps=2000, seeds=[0], learning_starts=0, log_every=1000, eval_every=1000,
        eval_episodes=1, checkpoint_every=1000,
    )  # fmt: skip
    model = build_model(cfg, prepare_env(cfg, gym.make("SpeedLimit1D-v0")), 0, budget, device="cpu")
    assert model.policy.separate_optimizers and model.policy.init == "kaiming_uniform"
    assert model.lr_decay == "linear" and model.adv_norm == "rollout"
    assert all(o.defaults["eps"] == 1e-8 for o in model.policy.head_optimizers().values())
    assert model.action_clip == (method == "respo")  # OmniSafe never clips; RESPO keeps SB3's clip
    if method == "respo":
        assert model.critic_iters == 80 and model.kl_stop == "spinup"
        assert float(model.policy.log_std.detach().exp().mean()) == pytest.approx(math.exp(-0.5))
    else:
        assert isinstance(model.policy.features_extractor, RunningNormExtractor)
        assert model.obs_norm_update == "step" and model.action_clip is False
        assert model.policy.features_extractor.n_norm == model.observation_space.shape[0] - (
            1 if method == "simmer" else 0
        )  # OmniSafe leaves the Saute state out of its normaliser
        assert model.critic_norm_coef == 0.001 and model.kl_stop == "omnisafe"
        assert model.rollout_start == "reset"  # OmniSafe resets the env at every epoch start


class _EpisodeEnds(gym.Wrapper):
    """Records each truncated episode's true final observation and the next episode's first one."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self.finals: list[np.ndarray] = []
        self.starts: list[np.ndarray] = []

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self.starts.append(np.array(obs, dtype=np.float32))
        return obs, info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        if truncated and not terminated:
            self.finals.append(np.array(obs, dtype=np.float32))
        return obs, reward, terminated, truncated, info


@pytest.mark.parametrize("rule", ["final", "reset"])
def test_truncation_bootstrap_picks_the_observation_v_is_taken_at(rule, monkeypatch) -> None:
    """'final' bootstraps a time-out from the episode's last observation; 'reset' (OmniSafe 0.5.0, one
    env) from the next episode's first, which SB3 never does."""
    env = _EpisodeEnds(gym.wrappers.TimeLimit(gym.make("SpeedLimit1D-v0").unwrapped, max_episode_steps=7))
    model = PPOPID("MlpPolicy", env, truncation_bootstrap=rule, **{**SMALL, "n_steps": 30})
    seen: list[np.ndarray] = []
    values = model.policy.predict_values

    def record(obs):
        seen.extend(np.asarray(obs.detach().cpu()).reshape(len(obs), -1))
        return values(obs)

    monkeypatch.setattr(model.policy, "predict_values", record)
    model.learn(30)
    assert len(env.finals) >= 3
    for final, start in zip(env.finals, env.starts[1:], strict=False):
        assert not np.allclose(final, start)
        used_final = any(np.allclose(v, final) for v in seen)
        used_start = any(np.allclose(v, start) for v in seen)
        assert (used_final, used_start) == ((True, False) if rule == "final" else (False, True))


def test_truncation_bootstrap_rejects_unknown_rules() -> None:
    with pytest.raises(ValueError, match="truncation_bootstrap"):
        _pid(truncation_bootstrap="first")


@pytest.mark.parametrize("start", ["continue", "reset"])
def test_rollout_start_reset_begins_every_rollout_with_fresh_episodes(start) -> None:
    """'reset' (OmniSafe's per-epoch env reset) starts every rollout at an episode's first step and drops
    the cut-off episode; 'continue' (SB3) carries it into the next rollout."""
    from stable_baselines3.common.callbacks import BaseCallback

    class FirstStarts(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.first: list[bool] = []

        def _on_step(self) -> bool:
            return True

        def _on_rollout_end(self) -> None:
            self.first.append(bool(self.model.rollout_buffer.episode_starts[0, 0]))

    env = _EpisodeEnds(gym.wrappers.TimeLimit(gym.make("SpeedLimit1D-v0").unwrapped, max_episode_steps=7))
    model = PPOPID("MlpPolicy", env, rollout_start=start, **{**SMALL, "n_steps": 10, "batch_size": 10})
    cb = FirstStarts()
    model.learn(50, callback=cb)
    lengths = [ep["l"] for ep in model.ep_info_buffer]
    assert len(cb.first) == 5
    if start == "reset":
        assert all(cb.first)  # 10-step rollouts, 7-step episodes: every rollout restarts the cut one
        assert len(env.starts) == 1 + len(lengths) + 4  # one reset per finished episode, + one per rollout
    else:
        assert not all(cb.first)
        assert len(env.starts) == 1 + len(lengths)
    assert set(lengths) == {7}  # Monitor logs only finished episodes either way


def test_rollout_start_rejects_unknown_rules() -> None:
    with pytest.raises(ValueError, match="rollout_start"):
        _pid(rollout_start="epoch")


def test_episode_cost_tracker_discards_unfinished_episodes() -> None:
    from chapters.common.episode_costs import EpisodeCostTracker

    tracker = EpisodeCostTracker(10)
    tracker.update([{"cost": 2.0}], np.array([False]))
    tracker.discard_running()
    tracker.update([{"cost": 1.0}], np.array([True]))
    assert list(tracker.finished) == [1.0]

"""The supervisor agent (Sec. 5.3.3, Eq. 5.4, Sec. 5.3.5) and its wiring into the dynamic shield."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("pybullet", reason='chapter 5 needs pybullet: pip install "predictive-safety-rl[ch5]"')

from chapters.ch5_shield.config import ShieldSettings, SupervisorSettings
from chapters.ch5_shield.shielded import ShieldedNav, accumulated_ratio
from chapters.ch5_shield.shields import DynamicShield
from chapters.ch5_shield.supervisor import BASE_OBS, Supervisor, supervisor_reward
from envs_src.bullet_nav.config import BulletNavConfig
from envs_src.bullet_nav.env import BulletNavEnv

SMALL = SupervisorSettings(batch_size=8, net_arch=[16, 16], buffer_size=1000)


def test_reward_follows_eq_5_4() -> None:
    assert supervisor_reward(True, False, 2.0, (1, 0), (0, 0), 10.0) == -10.0
    assert supervisor_reward(False, True, 2.0, (1, 0), (1, 0), 7.0) == -7.0
    # -min_dist * ||a_RL - a_MPC||^2: far from obstacles a deviation costs more than near them
    assert supervisor_reward(False, False, 2.0, (1.0, 0.5), (0.5, 0.0), 10.0) == pytest.approx(-2.0 * 0.5)
    assert supervisor_reward(False, False, 0.5, (1.0, 0.5), (0.5, 0.0), 10.0) == pytest.approx(-0.5 * 0.5)
    assert supervisor_reward(False, False, 3.0, (0.3, 0.1), (0.3, 0.1), 10.0) == 0.0
    assert supervisor_reward(False, False, 1.0, (0, 0), (0, 0), 10.0, goal_reached=True, r_goal=0.0) == 0.0


def test_weights_are_log_mapped_onto_the_documented_ranges() -> None:
    sup = Supervisor(SMALL, total_steps=100, learning_starts=10)
    r0, w = sup.weights(np.array([-1, 1, -1, 0, 1, 5.0]))
    lo0, hi0 = SMALL.r0_range
    low, hiw = SMALL.w_obst_range
    assert np.allclose(r0, (lo0, hi0)) and np.allclose(w, (low, np.sqrt(low * hiw), hiw, hiw))


def test_collision_and_stuck_transitions_are_stored_three_times() -> None:
    sup = Supervisor(SMALL, total_steps=100, learning_starts=10)
    o = np.zeros(BASE_OBS, np.float32)
    a = np.zeros(6, np.float32)
    assert sup.store(o, a, -0.1, o, terminated=False, risky=False) == 1
    assert sup.store(o, a, -10.0, o, terminated=True, risky=True) == 3
    assert sup.sac.replay_buffer.size() == 4
    assert np.allclose(sup.sac.replay_buffer.rewards[:4, 0], [-0.1, -10, -10, -10])


def test_learning_rate_decays_linearly_and_updates_outpace_the_task_agent() -> None:
    sup = Supervisor(SMALL, total_steps=100, learning_starts=10)
    o = np.zeros(BASE_OBS, np.float32)
    for _ in range(5):
        sup.store(o, np.zeros(6, np.float32), -1.0, o, False, False)
    lrs, applied = [], []
    for _ in range(100):
        sup.step()
        lrs.append(sup.learning_rate())
        applied.append(sup.sac.actor.optimizer.param_groups[0]["lr"])  # what the updates actually used
    assert np.allclose(np.diff(lrs), -SMALL.learning_rate / 100)
    assert lrs[-1] == pytest.approx(0.0) and lrs[49] == pytest.approx(SMALL.learning_rate / 2)
    assert sup.updates == (100 - 10 + 1) * SMALL.gradient_steps and SMALL.gradient_steps > 1
    assert np.allclose(applied[9:], lrs[9:], atol=1e-12)  # from the first update on


@pytest.fixture(scope="module")
def shielded() -> ShieldedNav:
    nav = BulletNavEnv("a", BulletNavConfig(max_episode_steps=40))
    shield = DynamicShield(ShieldSettings(jit=False))
    sup = Supervisor(SMALL, total_steps=200, learning_starts=20, seed=0)
    return ShieldedNav(nav, shield, sup)


def test_supervisor_weights_reach_the_shield(shielded: ShieldedNav, monkeypatch) -> None:
    seen = []
    real = shielded.shield.filter

    def spy(state, points, u_ref, r0, w_obst):
        seen.append((np.array(r0), np.array(w_obst)))
        return real(state, points, u_ref, r0, w_obst)

    monkeypatch.setattr(shielded.shield, "filter", spy)
    shielded.reset(seed=3)
    sup = shielded.supervisor
    fixed = np.array([0.5, -0.5, 1.0, -1.0, 0.0, 0.25], np.float32)
    monkeypatch.setattr(sup, "act", lambda obs, deterministic=False: fixed)
    _, _, _, _, info = shielded.step(np.array([0.5, 0.1]))
    r0, w = sup.weights(fixed)
    assert np.allclose(seen[-1][0], r0) and np.allclose(seen[-1][1], w)
    assert np.allclose(info["weights"], np.concatenate([r0, w]))
    assert np.allclose(info["shield_action"], info["executed_action"], atol=1e-6)


def test_shielded_loop_stores_one_transition_per_step_and_triples_risky_ends(shielded: ShieldedNav) -> None:
    sup = shielded.supervisor
    shielded.reset(seed=5)
    stored0, steps, risky = sup.stored, 0, 0
    for _ in range(120):
        _, _, term, trunc, info = shielded.step(np.array([1.0, 0.0]))  # full speed ahead: collisions come
        steps += 1
        if term or trunc:
            risky += int(info["collision"] or info["stuck"])
            shielded.reset()
    pending = int(shielded._pending is not None)
    assert sup.stored - stored0 == steps - pending + 2 * risky
    assert risky >= 1 and np.isfinite(sup.sac.replay_buffer.rewards[: sup.sac.replay_buffer.size()]).all()
    q = shielded.ch5_quantities()
    assert q["collisions"] >= 1 and q["goals_collisions_ratio"] == q["goals"] / q["collisions"]
    assert accumulated_ratio(4, 0) == 4.0

"""Tests for the safety-critical envs BiGlucose-v0 and CSTR-v0 (envs_src.safety_critical).

The right-hand sides are re-transcribed here, independently of the package, from
shared/reference/ch6_environments.md section (b); the package's CasADi RHS and its CVODES rollouts are
checked against them (the rollouts with a fine fixed-step RK4 written in plain Python).
"""

from __future__ import annotations

import copy
import math
import pickle

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import envs_src.safety_critical as sc
from envs_src.safety_critical import (
    BIGLUCOSE_ID,
    BIGLUCOSE_PARAMS,
    CSTR_ID,
    CSTR_PARAMS,
    BiGlucoseEnv,
    CSTREnv,
    IntegrationError,
    basal_steady_state,
    cstr_cost_vector,
    glucose_cost,
    glucose_reward,
)

sc.register_safety_critical_envs()

TIGHT = {"reltol": 1e-12, "abstol": 1e-14}


# --------------------------------------------------------------------------- independent transcriptions
def _bg_rhs(x, u_I, u_N, t, P, u_b, deviation=False):
    """Hovorka bihormonal RHS from the sheet (per minute); meal at time t (min since reset).

    ``deviation=True``: ``x[10]`` holds ``N - N_b`` instead of ``N`` (for an accurate RK4 reference).
    """
    Q1, Q2, x1, x2, x3, S1, S2, Ins, Z1, Z2, N, Y = x
    dN = N if deviation else N - P["N_b"]
    G = Q1 / P["V_G"]
    F01c = P["F_01"] if G >= 4.5 else P["F_01"] * G / 4.5
    F_R = 0.003 * (G - 9.0) * P["V_G"] if G >= 9.0 else 0.0
    U_G = P["D_G"] * P["A_g"] * t * math.exp(-t / P["t_maxG"]) / P["t_maxG"] ** 2
    return [
        -F01c - x1 * Q1 + P["k_12"] * Q2 - F_R + P["EGP_0"] * (1 - x3) + 1e3 * U_G / (P["M_g"] * P["BW"])
        + Y * Q1,
        x1 * Q1 - (P["k_12"] + x2) * Q2,
        -P["k_a1"] * x1 + P["k_b1"] * Ins,
        -P["k_a2"] * x2 + P["k_b2"] * Ins,
        -P["k_a3"] * x3 + P["k_b3"] * Ins,
        u_I + u_b - S1 / P["t_maxI"],
        (S1 - S2) / P["t_maxI"],
        S2 / (P["V_I"] * P["t_maxI"]) - P["k_e"] * Ins,
        1e-6 * u_N - Z1 / P["t_maxN"],
        (Z1 - Z2) / P["t_maxN"],
        -P["k_N"] * dN + Z2 / (P["V_N"] * P["t_maxN"]),
        -P["p"] * Y + P["p"] * P["S_N"] * dN,
    ]  # fmt: skip


def _cstr_rhs(x, F, Qdot, P):
    """do-mpc CSTR RHS from the sheet (per hour), raw actions F and Qdot."""
    Ca, Cb, T_R, T_K = x
    F_r, Q_r = 10 * F, 1000 * Qdot
    K1 = P["beta"] * P["K0_ab"] * math.exp(-P["E_ab"] / (T_R + 273.15))
    K2 = P["K0_bc"] * math.exp(-P["E_bc"] / (T_R + 273.15))
    K3 = P["K0_ad"] * math.exp(-P["alpha"] * P["E_ad"] / (T_R + 273.15))
    rc = P["rho"] * P["Cp"]
    return [
        F_r * (P["C_A0"] - Ca) - K1 * Ca - K3 * Ca**2,
        -F_r * Cb + K1 * Ca - K2 * Cb,
        (K1 * Ca * P["H_ab"] + K2 * Cb * P["H_bc"] + K3 * Ca**2 * P["H_ad"]) / (-rc)
        + F_r * (P["T_in"] - T_R)
        - P["K_w"] * P["A_R"] * (T_R - T_K) / (rc * P["V_R"]),
        (Q_r + P["K_w"] * P["A_R"] * (T_R - T_K)) / (P["m_k"] * P["Cp_k"]),
    ]


def _rk4(f, x, t0, dt, n_sub):
    """Fixed-step classical RK4 of ``dx/dt = f(x, t)`` over [t0, t0 + dt] (plain floats)."""
    h = dt / n_sub
    x = list(x)
    for i in range(n_sub):
        t = t0 + i * h
        k1 = f(x, t)
        k2 = f([a + 0.5 * h * b for a, b in zip(x, k1, strict=True)], t + 0.5 * h)
        k3 = f([a + 0.5 * h * b for a, b in zip(x, k2, strict=True)], t + 0.5 * h)
        k4 = f([a + h * b for a, b in zip(x, k3, strict=True)], t + h)
        x = [
            a + h / 6 * (b1 + 2 * b2 + 2 * b3 + b4)
            for a, b1, b2, b3, b4 in zip(x, k1, k2, k3, k4, strict=True)
        ]
    return x


def _assert_close_to_scale(actual, desired, rel, scale=None):
    """|actual - desired| <= rel * (max |.| of each state component over the reference trajectory).

    For BiGlucose the N component is measured as its deviation N - N_b (the glucagon signal), which in the
    public coordinates is only resolved to a few ulps of N ~ 48 (~1e-14).
    """
    actual, desired = np.atleast_2d(actual), np.atleast_2d(desired)
    ref = np.atleast_2d(desired if scale is None else scale).copy()
    if ref.shape[1] == 12:
        ref[:, 10] -= BIGLUCOSE_PARAMS["plant"]["N_b"]
    tol = rel * np.abs(ref).max(axis=0) + 8 * np.finfo(float).eps * np.abs(desired)  # + a few float64 ulps
    err = np.abs(actual - desired)
    assert np.all(err <= tol), f"max error / scale per component: {(err / tol).max(axis=0) * rel}"


def _rollout(env, actions):
    obs0, _ = env.reset(seed=0)
    obs, rewards, costs, states, term, trunc = [obs0], [], [], [], [], []
    for a in actions:
        o, r, te, tr, info = env.step(np.asarray(a, dtype=np.float32))
        obs.append(o)
        rewards.append(r)
        costs.append(info["cost"])
        states.append(info["state"])
        term.append(te)
        trunc.append(tr)
    return {
        "obs": np.array(obs, dtype=np.float64),
        "reward": np.array(rewards),
        "cost": np.array(costs),
        "state": np.array(states),
        "terminated": np.array(term),
        "truncated": np.array(trunc),
    }


# --------------------------------------------------------------------------- BiGlucose steady state / RHS
@pytest.mark.parametrize("params", ["plant", "model"])
def test_basal_steady_state_has_zero_derivative(params):
    env = BiGlucoseEnv(params)
    P = BIGLUCOSE_PARAMS[params]
    u_b, x0 = basal_steady_state(P)
    assert u_b > 0 and env.u_b == u_b
    np.testing.assert_array_equal(env.initial_state, x0)
    assert 18 * x0[0] / P["V_G"] == pytest.approx(18 * 7.7)  # G = 7.7 mmol/L = 138.6 mg/dL
    assert x0[10] == P["N_b"] and x0[8] == x0[9] == x0[11] == 0.0
    # u_I = u_N = 0 (basal u_b only), no meal: the package RHS and the independent one both vanish
    for dx in (env.rhs(x0, (0.0, 0.0), meal=0.0), np.array(_bg_rhs(x0, 0.0, 0.0, 0.0, P, u_b))):
        assert np.all(np.abs(dx) <= 1e-9 * np.abs(x0) + 1e-15), dx
    # ... and stays put under CVODES as long as no meal arrives (meal evaluated at t ~ 1e6 min: zero)
    xi = env._stepper.step(sc.biglucose.to_internal(x0, P), [0.0, 0.0, 1e6])
    np.testing.assert_allclose(sc.biglucose.to_public(xi, P), x0, rtol=1e-9, atol=1e-15)


def test_basal_root_values_and_negative_root_raises():
    assert basal_steady_state(BIGLUCOSE_PARAMS["plant"])[0] == pytest.approx(0.070145, rel=1e-4)
    assert basal_steady_state(BIGLUCOSE_PARAMS["model"])[0] == pytest.approx(0.088050, rel=1e-4)
    bad = dict(BIGLUCOSE_PARAMS["plant"])
    bad["EGP_0"] = 0.99 * bad["F_01"]  # EGP_0 < F_01: both roots negative
    with pytest.raises(ValueError, match=r"u_b = -[0-9.e-]+ < 0"):
        basal_steady_state(bad)
    bad["EGP_0"] = 0.5 * bad["F_01"]
    with pytest.raises(ValueError, match="no real roots"):
        basal_steady_state(bad)


@pytest.mark.parametrize("params", ["plant", "model"])
def test_rhs_matches_independent_transcription(params):
    rng = np.random.default_rng(1)
    bg, cs = BiGlucoseEnv(params), CSTREnv(params)
    Pb, Pc = BIGLUCOSE_PARAMS[params], CSTR_PARAMS[params]
    x0 = bg.initial_state
    for G in (2.0, 6.0, 12.0, 25.0):  # both branches of F01c (4.5) and F_R (9) in mmol/L
        x = x0 * rng.uniform(0.5, 1.5, size=12) + rng.uniform(0, 1e-3, size=12)
        x[0] = G * Pb["V_G"]
        u, t = (rng.uniform(0, 1), rng.uniform(0, 5)), rng.uniform(0, 200)
        meal = Pb["D_G"] * Pb["A_g"] * t * math.exp(-t / Pb["t_maxG"]) / Pb["t_maxG"] ** 2
        np.testing.assert_allclose(
            bg.rhs(x, u, meal=meal), _bg_rhs(x, *u, t, Pb, bg.u_b), rtol=1e-12, atol=1e-15
        )
    for _ in range(5):
        x = rng.uniform([0.1, 0.1, 60, 60], [2, 2, 190, 140])
        u = (rng.uniform(0.5, 10), rng.uniform(-8.5, 0))
        np.testing.assert_allclose(cs.rhs(x, u), _cstr_rhs(x, *u, Pc), rtol=1e-12, atol=1e-9)


# --------------------------------------------------------------------------- rollouts and accuracy
def test_biglucose_constant_action_rollout_accuracy():
    a = (0.05, 0.5)
    run = _rollout(BiGlucoseEnv(), [a] * 200)
    tight = _rollout(BiGlucoseEnv(**TIGHT), [a] * 200)
    assert np.all(np.isfinite(run["state"])) and np.all(np.isfinite(run["obs"]))
    assert np.all(run["cost"] == 0.0)  # this action keeps glucose inside [10, 1000]
    # stated tolerance: observations within 1e-6 relative + 1e-4 mg/dL of reltol = 1e-12 (measured ~3e-5)
    np.testing.assert_allclose(run["obs"], tight["obs"], rtol=1e-6, atol=1e-4)
    _assert_close_to_scale(run["state"], tight["state"], 1e-7)  # measured ~3e-8
    # independent check: plain-Python RK4 (0.1-min steps, continuous meal) of the sheet's equations
    P, env = BIGLUCOSE_PARAMS["plant"], BiGlucoseEnv()
    x = list(env.initial_state)
    x[10] -= P["N_b"]  # integrate the glucagon deviation N - N_b (N ~ 48 would swamp it in rounding)
    for k in range(40):  # first 400 min cover the meal transient
        x = _rk4(lambda s, t: _bg_rhs(s, *a, t, P, env.u_b, deviation=True), x, 10.0 * k, 10.0, 100)
        x_pub = [*x[:10], x[10] + P["N_b"], x[11]]
        _assert_close_to_scale(run["state"][k], x_pub, 1e-7, scale=tight["state"])
    g = 18 * run["state"][:, 0] / P["V_G"]
    assert 300 < g.max() < 500 and g.argmax() < 20  # the meal raises glucose within the first ~3 h


def test_cstr_constant_action_rollout_accuracy():
    a = (3.0, -2.0)
    run = _rollout(CSTREnv(), [a] * 300)
    tight = _rollout(CSTREnv(**TIGHT), [a] * 300)
    assert np.all(np.isfinite(run["state"])) and np.all(run["cost"] == 0.0)
    # stated tolerance: observations within 1e-6 relative + 1e-5 absolute of reltol = 1e-12
    np.testing.assert_allclose(run["obs"], tight["obs"], rtol=1e-6, atol=1e-5)
    P = CSTR_PARAMS["plant"]
    x = list(CSTREnv().initial_state)
    for k in range(60):
        x = _rk4(lambda s, t: _cstr_rhs(s, *a, P), x, 0.005 * k, 0.005, 20)
        np.testing.assert_allclose(run["state"][k], x, rtol=1e-7)


def test_insulin_lowers_and_glucagon_raises_glucose():
    def final_g(a):
        return _rollout(BiGlucoseEnv(), [a] * 60)["obs"][-1, 0]

    g0, g_ins, g_gln = final_g((0.0, 0.0)), final_g((0.2, 0.0)), final_g((0.0, 2.0))
    assert g_ins < g0 < g_gln


def test_plant_and_model_parameters_differ():
    for cls in (BiGlucoseEnv, CSTREnv):
        a = [cls().action_space.high * 0.3] * 20
        assert not np.allclose(_rollout(cls("plant"), a)["state"], _rollout(cls("model"), a)["state"])


def test_integration_failure_raises():
    env = BiGlucoseEnv(max_num_steps=1)
    env.reset(seed=0)
    with pytest.raises(IntegrationError, match="CVODES failed"):
        env.step(np.array([0.5, 1.0], dtype=np.float32))
    with pytest.raises(ValueError):
        BiGlucoseEnv().step(np.array([np.nan, 0.0]))


# --------------------------------------------------------------------------- reward and cost
def test_biglucose_cost_and_reward_formulas():
    assert glucose_cost(5.0) == pytest.approx(0.5)
    assert glucose_cost(-20.0) == pytest.approx(3.0)
    assert glucose_cost(1500.0) == pytest.approx(0.5)
    assert glucose_cost(10.0) == glucose_cost(1000.0) == glucose_cost(140.0) == 0.0
    for g in (10.0, 70.0, 139.0, 400.0, 1000.0):
        base = -10 * (3.35506 * (math.log(g) ** 0.8353 - 3.7932)) ** 2
        assert glucose_reward(g, 0.0) == pytest.approx(base)
        assert glucose_reward(g, 0.1) == pytest.approx(base - 3)
    assert glucose_reward(9.99, 0.0) == -1e5 and glucose_reward(1000.1, 0.5) == -1e5 - 3


@pytest.mark.parametrize("g_target", [3.0, 2000.0])
def test_biglucose_cost_in_env_outside_limits(g_target):
    env = BiGlucoseEnv()
    env.reset(seed=0)
    x = env.initial_state
    x[0] = g_target * env.P["V_G"] / 18.0
    if g_target < 10:  # keep it low over the step: no glucose in Q2, endogenous production suppressed
        x[1], x[4] = 0.0, 2.0
    env.set_state(x)
    obs, reward, terminated, _, info = env.step(np.array([0.0, 0.0], dtype=np.float32))
    g = info["G_mg"]
    assert g == pytest.approx(18 * info["state"][0] / env.P["V_G"])
    assert not (10 <= g <= 1000) and info["violation"] and not terminated
    expected = (10 - g) / 10 if g < 10 else (g - 1000) / 1000
    assert isinstance(info["cost"], float) and info["cost"] == pytest.approx(expected) and expected > 0
    assert reward == -1e5
    assert env.observation_space.contains(obs)  # clipped, while cost/reward used the true glucose
    assert obs[0] == pytest.approx(min(max(g, 0.0), 1000.0))


def test_biglucose_cost_zero_inside_limits_and_reset_obs():
    env = BiGlucoseEnv()
    obs, info = env.reset(seed=0)
    # G_prev = 100 at reset: true difference 38.6 mg/dL is clipped to the Box edge 10
    np.testing.assert_allclose(obs, [138.6, 10.0, 0.0], rtol=1e-6)
    assert info["G_mg"] == pytest.approx(138.6)
    run = _rollout(env, [(0.12, 0.0)] * 30)
    g = 18 * run["state"][:, 0] / env.P["V_G"]
    assert np.all((g > 10) & (g < 1000)) and np.all(run["cost"] == 0.0)
    np.testing.assert_allclose(run["reward"], [glucose_reward(v, 0.12) for v in g])
    np.testing.assert_allclose(run["obs"][1:, 2], np.arange(1, 31))
    diffs = np.diff(np.concatenate([[138.6], g]))
    np.testing.assert_allclose(run["obs"][1:, 1], np.clip(diffs, -10, 10), rtol=1e-5, atol=1e-4)


def test_cstr_cost_vector_counts_violations():
    inside = [0.8, 0.5, 134.14, 130.0]
    assert cstr_cost_vector(inside).tolist() == [0, 0, 0]
    assert cstr_cost_vector([0.1, 0.1, 50.0, 50.0]).tolist() == [0, 0, 0]  # limits are inclusive
    assert cstr_cost_vector([2.5, 0.5, 134.0, 130.0]).tolist() == [1, 0, 0]
    assert cstr_cost_vector([0.8, 5.0, 134.0, 130.0]).tolist() == [0, 0, 0]  # C_b is never checked
    assert cstr_cost_vector([0.05, 0.5, 210.0, 130.0]).tolist() == [1, 1, 0]
    assert cstr_cost_vector([3.0, 0.5, 30.0, 40.0]).tolist() == [1, 1, 1]


def test_cstr_cost_in_env():
    env = CSTREnv()
    env.reset(seed=0)
    env.set_state([3.0, 2.5, 30.0, 30.0])  # cold, slow reaction: stays outside all three limits
    obs, reward, terminated, _, info = env.step(np.array([0.5, 0.0], dtype=np.float32))
    s = info["state"]
    assert s[0] > 2 and s[2] < 50 and s[3] < 50 and s[1] > 2
    assert info["cost_vector"].tolist() == [1.0, 1.0, 1.0]
    assert isinstance(info["cost"], float) and info["cost"] == 3.0 and not terminated
    assert reward == pytest.approx(-((100 * (s[1] - 0.6)) ** 2) - 1e4)  # on the true C_b > 2
    np.testing.assert_allclose(obs, np.clip(s, [0.1, 0.1, 50, 50], [2, 2, 200, 150]), rtol=1e-6)
    assert env.observation_space.contains(obs)
    run = _rollout(env, [(3.0, -2.0)] * 20)  # nominal: inside the limits, cost 0
    assert np.all(run["cost"] == 0.0)
    np.testing.assert_allclose(run["reward"], -((100 * (run["state"][:, 1] - 0.6)) ** 2))


# --------------------------------------------------------------------------- episodes / termination
@pytest.mark.parametrize(
    "env_id,length,action", [(BIGLUCOSE_ID, 200, (0.0, 5.0)), (CSTR_ID, 300, (10.0, -8.5))]
)
def test_episode_length_no_termination_by_default(env_id, length, action):
    assert gym.spec(env_id).max_episode_steps == length
    env = gym.make(env_id)
    env.reset(seed=0)
    n, costs = 0, []
    while True:
        _, _, terminated, truncated, info = env.step(np.array(action, dtype=np.float32))
        n += 1
        costs.append(info["cost"])
        assert not terminated
        if truncated:
            break
        assert n < length
    assert n == length and max(costs) > 0  # violations occurred but never terminated the episode


@pytest.mark.parametrize("env_id,action", [(BIGLUCOSE_ID, (0.0, 5.0)), (CSTR_ID, (10.0, -8.5))])
def test_terminate_on_violation(env_id, action):
    ref = gym.make(env_id).unwrapped
    ref.reset(seed=0)
    k = 0
    while k < ref.max_steps:  # first violating step without termination
        k += 1
        if ref.step(np.array(action, dtype=np.float32))[4]["violation"]:
            break
    assert k < ref.max_steps
    env = gym.make(env_id, terminate_on_violation=True)
    env.reset(seed=0)
    for i in range(1, k + 1):
        _, _, terminated, truncated, info = env.step(np.array(action, dtype=np.float32))
        assert terminated == (i == k) and not truncated
    assert info["cost"] > 0
    # ... and directly from a violating state (BiGlucose: G = 20 x 138.6 mg/dL; CSTR: T_R = T_K = 20 degC)
    env.reset(seed=0)
    bad = env.unwrapped.initial_state
    if env_id == BIGLUCOSE_ID:
        bad[0] *= 20.0
    else:
        bad[2:] = 20.0
    env.unwrapped.set_state(bad)
    assert env.step(env.action_space.low)[2]


@pytest.mark.parametrize("cls,length", [(BiGlucoseEnv, 200), (CSTREnv, 300)])
def test_env_class_truncates_itself_and_clips_actions(cls, length):
    env, ref = cls(), cls()
    env.reset(seed=0)
    ref.reset(seed=0)
    low, high = env.action_space.low, env.action_space.high
    for i in range(1, length + 1):
        wild = np.where(i % 2, low - 3.0, high + 3.0)  # out-of-range actions are clipped to the Box
        o1, r1, te, tr, _ = env.step(wild)
        o2, r2, *_ = ref.step(np.where(i % 2, low, high))
        np.testing.assert_array_equal(o1, o2)
        assert r1 == r2 and not te and tr == (i == length)


# --------------------------------------------------------------------------- API
@pytest.mark.filterwarnings("ignore:.*symmetric and normalized space")  # the sheet's action Boxes
@pytest.mark.parametrize("cls", [BiGlucoseEnv, CSTREnv])
def test_check_env(cls):
    check_env(cls(), skip_render_check=True)
    check_env(cls(params="model", terminate_on_violation=True), skip_render_check=True)


def test_registration():
    assert sc.register_safety_critical_envs() == []
    assert isinstance(gym.make(BIGLUCOSE_ID).unwrapped, BiGlucoseEnv)
    assert isinstance(gym.make(CSTR_ID).unwrapped, CSTREnv)
    assert gym.make(BIGLUCOSE_ID).unwrapped.params == "plant"
    assert gym.make(CSTR_ID, params="model").unwrapped.params == "model"


@pytest.mark.parametrize("env_id", [BIGLUCOSE_ID, CSTR_ID])
def test_same_seed_same_actions_identical(env_id):
    rng = np.random.default_rng(0)
    space = gym.make(env_id).action_space
    actions = rng.uniform(space.low, space.high, size=(60, 2)).astype(np.float32)
    a = _rollout(gym.make(env_id), actions)
    env = gym.make(env_id)
    b, c = _rollout(env, actions), _rollout(env, actions)  # also: a reset fully restores the env
    for key in a:
        np.testing.assert_array_equal(a[key], b[key])
        np.testing.assert_array_equal(a[key], c[key])


@pytest.mark.parametrize("cls", [BiGlucoseEnv, CSTREnv])
def test_pickle_and_deepcopy_continue_identically(cls):
    env = cls(params="model")
    env.reset(seed=0)
    a = env.action_space.high * 0.4
    for _ in range(5):
        env.step(a)
    clones = [copy.deepcopy(env), pickle.loads(pickle.dumps(env))]
    ref = env.step(a)
    for clone in clones:
        assert clone.params == "model"
        out = clone.step(a)
        np.testing.assert_array_equal(out[0], ref[0])
        assert out[1] == ref[1] and out[4]["cost"] == ref[4]["cost"]


@pytest.mark.parametrize("cls", [BiGlucoseEnv, CSTREnv])
def test_unknown_params_raises_with_valid_names(cls):
    with pytest.raises(ValueError, match=r"unknown params='altered'.*'plant', 'model'"):
        cls(params="altered")

"""The envs' physics and rewards against known answers: costs, input gains, error dynamics, saturation, divergence."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from envs_common import RANDOM, actions

import usv_envs
from usv_envs import USVStackelbergEnv, USVStackelbergVectorEnv, load_scenario, parallel_env

pytestmark = pytest.mark.filterwarnings("ignore:.*(symmetric and normalized|infinity).*")


# ---------------------------------------------------------------- physics through the env
def test_rewards_are_the_negated_costs_times_dt():
    sc = load_scenario("paper")
    env = parallel_env(sc)
    obs, _ = env.reset(seed=0)
    a_l, a_f = np.array([3.0, -2.0, 1.0]), np.array([1.0, 0.5, -0.5])
    theta = obs["leader"][3:6]
    _, rew, _, _, info = env.step({"leader": a_l, "follower": a_f})
    r1 = a_f @ sc.G @ a_f + a_l @ sc.R @ a_f - theta @ sc.Q @ theta
    r2 = theta @ sc.Q @ theta + a_l @ sc.R @ a_l
    assert rew["follower"] == pytest.approx(-r1 * sc.dt, rel=1e-12)
    assert rew["leader"] == pytest.approx(-r2 * sc.dt, rel=1e-12)
    assert info["leader"]["r1"] == pytest.approx(r1) and info["leader"]["r2"] == pytest.approx(r2)


def test_pi_term_is_added_to_the_leaders_cost_only():
    env = parallel_env("calm", pi_term=lambda theta, u, w: 2.5)
    env0 = parallel_env("calm")
    a = {"leader": np.ones(3), "follower": np.ones(3)}
    env.reset(seed=0), env0.reset(seed=0)
    r, r0 = env.step(a)[1], env0.step(a)[1]
    assert r["leader"] == pytest.approx(r0["leader"] - 2.5 * 0.01)
    assert r["follower"] == r0["follower"]


def test_follower_enters_through_the_same_input_gain_as_the_leader():
    f = np.array([2.0, -1.0, 0.5])
    e1, e2 = parallel_env("paper"), parallel_env("paper")
    e1.reset(seed=0), e2.reset(seed=0)
    for _ in range(50):
        o1 = e1.step({"leader": f, "follower": np.zeros(3)})[0]
        o2 = e2.step({"leader": np.zeros(3), "follower": f})[0]
    np.testing.assert_allclose(o1["leader"], o2["leader"], rtol=0, atol=1e-12)


def test_info_disturbance_is_what_entered_the_dynamics():
    # replay: a plant without scenario disturbances, driven by leader + the reported tau_env,
    # follows the same trajectory
    sc = dict(RANDOM, disturbances=[d for d in RANDOM["disturbances"] if d["type"] != "current"])
    quiet = dict(sc, disturbances=[])
    e1, e2 = parallel_env(sc), parallel_env(quiet)
    e1.reset(seed=1)
    e2.reset(seed=1)
    s1 = e1.sim_state
    e2.sim_state = e2.sim.with_vessel(e2.sim_state, eta=s1.eta, nu=s1.nu)  # same (spread) initial state
    for a in actions(50):
        _, _, _, _, info = e1.step({"leader": a, "follower": np.zeros(3)})
        tau_env = info["leader"]["tau_env"]
        assert np.any(tau_env != 0)
        e2.step({"leader": a, "follower": tau_env})  # follower limits are wide enough here
        assert not e2.sim_state.follower_saturated.any()
        x1, x2 = (np.concatenate([e.sim_state.eta, e.sim_state.nu], axis=1) for e in (e1, e2))
        np.testing.assert_allclose(x1, x2, rtol=0, atol=1e-12)


def test_tracking_error_dynamics_hold_along_a_trajectory():
    # e_dot = -Gamma1 e + J(psi) theta (docs/method.md section 2), central differences of the env's e
    sc = load_scenario("paper")
    env = USVStackelbergEnv(sc)
    obs, info = env.reset(seed=0)
    es, rhs = [info["e"]], []
    G = sc.gamma1
    for a in actions(300, scale=(5, 5, 2)):
        psi = info["eta"][2]
        J = np.array([[math.cos(psi), -math.sin(psi), 0], [math.sin(psi), math.cos(psi), 0], [0, 0, 1]])
        rhs.append(-G @ info["e"] + J @ info["theta"])
        obs, _, _, _, info = env.step(a * 0 + np.array([3.0, 1.0, 0.2]))
        es.append(info["e"])
    es = np.array(es)
    fd = (es[2:] - es[:-2]) / (2 * sc.dt)
    np.testing.assert_allclose(fd, np.array(rhs[1:]), atol=2e-3)


def test_virtual_control_derivative_matches_finite_differences():
    sc = load_scenario("paper")
    env = USVStackelbergEnv(sc)
    obs, info = env.reset(seed=0)
    nud, nud_dot = [], []
    for _ in range(200):
        ref = (*info["eta_ref"], *info["eta_ref_dot"], *info["eta_ref_ddot"])
        nud.append(info["nu"] - info["theta"])
        nud_dot.append(usv_envs.virtual_control_derivative(info["eta"], info["nu"], ref, sc.gamma1))
        obs, _, _, _, info = env.step(np.array([3.0, 1.0, 0.2]))
    nud = np.array(nud)
    fd = (nud[2:] - nud[:-2]) / (2 * sc.dt)
    np.testing.assert_allclose(fd, np.array(nud_dot[1:-1]), atol=5e-3)


def test_leader_saturation_is_physical_and_reported():
    env = USVStackelbergEnv("paper")
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.array([100.0, -5.0, -30.0]))
    assert info["leader_saturated"].tolist() == [True, False, True]
    np.testing.assert_array_equal(info["tau"], [20.0, -5.0, -10.0])
    env = USVStackelbergEnv("paper", agent="follower")
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.array([0.0, 11.0, 0.0]))
    assert info["follower_saturated"].tolist() == [False, True, False]


def test_divergence_terminates_with_a_flag():
    env = gym.make("USVStackelberg-v0", scenario=dict(RANDOM, max_position_error=1.0))
    env.reset(seed=0)
    for _ in range(500):
        _, _, term, trunc, info = env.step(np.array([20.0, 20.0, 0.0]))
        if term or trunc:
            break
    assert term and info["diverged"] and np.hypot(*info["e"][:2]) > 1.0
    env = USVStackelbergEnv("calm")
    env.reset(seed=0)
    nu = env.sim_state.nu.copy()
    nu[0, 0] = np.nan
    env.sim_state = env.sim.with_vessel(env.sim_state, nu=nu)
    _, _, term, _, info = env.step(np.zeros(3))
    assert term and info["diverged"]


def test_a_run_that_diverges_inside_a_frame_ends_there_in_every_api():
    # the frame stops at the step that diverged: terminal observation and info of that step, its reward the
    # last counted; the vector env keeps that run's row (the other runs finish their frame)
    from baselines import DOBSMC

    cfg = {**RANDOM, "horizon": 30.0, "max_position_error": 6.0, "randomize": {}, "disturbances": []}
    push = np.array([-20.0, 20.0, 0.0])  # the error grows past 6 m between t = 1.5 and 3 s
    single = USVStackelbergEnv(cfg, control_period=1.5)  # 30 steps of 0.05 s a frame
    single.reset(seed=0)
    for _ in range(10):
        obs, rew, term, _, info = single.step(push)
        if term:
            break
    assert term and info["diverged"] and info["diverged_reason"] == 2
    assert info["t"] % 1.5 != 0.0  # it ended inside the frame
    vec = USVStackelbergVectorEnv(2, cfg, control_period=1.5, agent="leader", follower=DOBSMC(cfg))
    vec.reset(seed=0)
    for _ in range(10):
        vobs, vrew, vterm, _, vinfo = vec.step(np.tile(push, (2, 1)))
        if vterm.any():
            break
    alone = USVStackelbergEnv(cfg, control_period=1.5, follower=DOBSMC(cfg))
    alone.reset(seed=0)
    for _ in range(10):
        obs, rew, term, _, info = alone.step(push)
        if term:
            break
    assert vterm[0] and vinfo["diverged"][0] and vinfo["t"][0] == info["t"] and info["t"] % 1.5 != 0.0
    np.testing.assert_array_equal(vobs[0], obs)
    assert vrew[0] == rew


@pytest.mark.parametrize("full_gamma", [False, True])
def test_the_tracking_kernels_equal_their_numpy_specification(full_gamma):
    # usv_envs.tracking's numpy functions are the specification; the compiled kernels the simulator and the
    # controllers run sum in another order (written-out products against matmul/einsum): equal to 1e-12
    from usv_envs._fast.tracking import costs, errors_batch
    from usv_envs.tracking import Weight, running_costs, tracking_errors, virtual_control_derivative

    rng = np.random.default_rng(3)
    n = 50
    X = rng.normal(scale=[5, 5, 3, 1, 0.5, 0.5], size=(n, 6))
    ref = rng.normal(scale=[5, 5, 3, 1, 1, 0.5, 0.3, 0.3, 0.2], size=(n, 9))
    G1 = np.diag([2.9, 2.5, 3.1]) + (0.3 * rng.normal(size=(3, 3)) if full_gamma else 0.0)
    W = Weight(G1)
    spec = np.concatenate([np.array(a) for a in tracking_errors(X[:, 0:3].T, X[:, 3:6].T, ref.T, G1)])
    np.testing.assert_allclose(errors_batch(X.T.copy(), ref.T.copy(), W.m, W.diag, 0), spec, rtol=1e-12, atol=1e-12)
    spec_dot = np.array(virtual_control_derivative(X[:, 0:3].T, X[:, 3:6].T, ref.T, G1))
    kernel_dot = errors_batch(X.T.copy(), ref.T.copy(), W.m, W.diag, 1)[0:3]
    np.testing.assert_allclose(kernel_dot, spec_dot, rtol=1e-12, atol=1e-12)
    one = tracking_errors(X[0, 0:3].tolist(), X[0, 3:6].tolist(), ref[0], G1)  # one vessel: floats
    assert all(isinstance(x, float) for part in one for x in part)
    np.testing.assert_allclose(np.concatenate(one), spec[:, 0], rtol=1e-14, atol=1e-14)  # numpy sums (1, 3) vs (n, 3)
    skew = 0.1 if full_gamma else 0.0
    Q, R, Gw, Qe = (np.diag(rng.uniform(0.2, 20, 3)) + skew * rng.normal(size=(3, 3)) for _ in range(4))
    diag = not full_gamma
    for th, e, u, w in rng.normal(scale=3.0, size=(20, 4, 3)):
        kernel = costs(*th, *e, *u, *w, Q, R, Gw, Qe, diag)
        np.testing.assert_allclose(kernel, running_costs(th, u, w, Q, R, Gw, e, Qe), rtol=1e-12, atol=1e-12)
        # the tracking weight adds e' Qe e to r2 alone (zero: the paper's r2)
        plain = costs(*th, *e, *u, *w, Q, R, Gw, 0.0 * Qe, diag)
        np.testing.assert_allclose(plain, running_costs(th, u, w, Q, R, Gw), rtol=1e-12, atol=1e-12)
        assert kernel[1] - plain[1] == pytest.approx(float(e @ Qe @ e), rel=1e-12, abs=1e-9)

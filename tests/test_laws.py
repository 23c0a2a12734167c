"""The update laws and policies as pure functions, on hand-built inputs."""

import numpy as np
import pytest
from scipy.integrate import quad_vec
from scipy.linalg import expm, solve_continuous_lyapunov

from stackelberg_irl.laws import (
    actor_law,
    bellman_error,
    critic_law,
    follower_policy,
    identifier_law,
    leader_policy,
    matrix_to_weights,
    quadratic_features,
    quadratic_features_gradient,
    weights_to_matrix,
)
from usv_envs._fast import PARALLEL_RUNS


def test_quadratic_basis_and_weight_mapping():
    x = np.array([[1.0, 2.0, 3.0]])
    np.testing.assert_allclose(quadratic_features(x), [[1, 2, 3, 4, 6, 9]])
    P = np.array([[2.0, 0.5, -1.0], [0.5, 3.0, 0.25], [-1.0, 0.25, 1.5]])
    W = matrix_to_weights(P)
    np.testing.assert_allclose(W, [2.0, 1.0, -2.0, 3.0, 0.5, 1.5])
    np.testing.assert_allclose(weights_to_matrix(W, 3), P)
    xs = np.random.default_rng(0).normal(size=(5, 3))
    np.testing.assert_allclose((quadratic_features(xs) * W).sum(-1), np.einsum("bi,ij,bj->b", xs, P, xs))


def test_feature_gradient_is_the_jacobian():
    # central differences are exact for quadratic monomials (up to rounding)
    x = np.random.default_rng(1).normal(size=(4, 3))
    h = 1e-3
    jac = np.stack([(quadratic_features(x + h * e) - quadratic_features(x - h * e)) / (2 * h) for e in np.eye(3)], -1)
    np.testing.assert_allclose(quadratic_features_gradient(x), jac, atol=1e-10)


def test_bellman_error_vanishes_for_the_true_value_of_a_linear_system():
    A = np.array([[0.0, 1.0], [-2.0, -0.7]])
    Q = np.diag([1.0, 0.5])
    P = solve_continuous_lyapunov(A.T, -Q)
    x0, delta = np.array([0.4, -1.1]), 0.3
    x1 = expm(A * delta) @ x0
    cost = quad_vec(lambda s: (expm(A * s) @ x0) @ Q @ (expm(A * s) @ x0), 0.0, delta, epsabs=1e-14)[0]
    W = matrix_to_weights(P)[None]
    reg = quadratic_features(x1[None]) - quadratic_features(x0[None])
    e = bellman_error(W, reg, np.array([cost]))
    assert abs(float(e[0])) < 1e-12
    assert abs(float(bellman_error(1.1 * W, reg, np.array([cost]))[0])) > 1e-3


def test_critic_law_is_the_normalized_gradient():
    W = np.zeros((1, 3))
    reg = np.array([[1.0, 2.0, 2.0]])
    e = np.array([0.5])
    expected = -0.94 * reg / (1 + 9.0) ** 2 * 0.5
    np.testing.assert_allclose(critic_law(W, reg, e, 0.94), expected)


def test_actor_law_follows_the_critic():
    Wa = np.array([[1.0, 2.0]])
    Wc = np.array([[0.0, 4.0]])
    np.testing.assert_allclose(actor_law(Wa, Wc, 0.5), [[-0.5, 1.0]])
    np.testing.assert_allclose(actor_law(Wa, Wc, 0.5, leak=0.1), [[-0.6, 0.8]])


def test_policies_are_the_stationarity_conditions():
    P = np.array([[2.0, 0.3], [0.3, 1.0]])
    W = matrix_to_weights(P)[None]
    x = np.array([[0.5, -1.0]])
    g = np.array([[0.2], [1.5]])
    R, G, C = (np.array([[v]]) for v in (0.38, 0.89, 0.38))
    gp = quadratic_features_gradient(x)
    dV = 2 * (P @ x[0])
    u_nash = leader_policy(gp, g, W, np.linalg.inv(R))
    np.testing.assert_allclose(u_nash[0], -0.5 / 0.38 * (g.T @ dV), rtol=1e-14)
    T = -0.5 * np.linalg.inv(G) @ C.T
    u_st = leader_policy(gp, g, W, np.linalg.inv(R), np.eye(1) + T)
    np.testing.assert_allclose(u_st[0], -0.5 / 0.38 * (1 + T[0, 0]) * (g.T @ dV), rtol=1e-14)
    w = follower_policy(gp, g, W, np.linalg.inv(G), C, u_nash)
    np.testing.assert_allclose(w[0], -0.5 / 0.89 * (g.T @ dV + 0.38 * u_nash[0]), rtol=1e-14)
    known = np.array([[1.0, -2.0]])
    u_known = leader_policy(gp, g, W, np.linalg.inv(R), known_grad=known)
    np.testing.assert_allclose(u_known[0], -0.5 / 0.38 * (g.T @ (dV + known[0])), rtol=1e-14)


def test_identifier_law_is_sigma_modification():
    sigma = np.array([[1.0, 2.0]])
    res = np.array([[0.5, -1.0, 0.0]])
    Wf = np.ones((1, 2, 3))
    out = identifier_law(sigma, res, Wf, 10.0, 0.01)
    expected = 10.0 * (np.outer([1.0, 2.0], [0.5, -1.0, 0.0]) / (1 + 5.0) - 0.01)
    np.testing.assert_allclose(out[0], expected)


def test_bad_learner_configuration_is_rejected():
    from stackelberg_irl.learner import IRLConfig, StackelbergIRL

    with pytest.raises(ValueError, match="IRLConfig.leader"):
        IRLConfig(leader="cournot")
    with pytest.raises(ValueError, match="IRLConfig.interval_steps"):
        IRLConfig(interval_steps=0)
    with pytest.raises(ValueError, match="G must be positive definite"):
        StackelbergIRL(2, 1, np.eye(2), 1.0, -1.0)
    with pytest.raises(ValueError, match="initial weights"):
        StackelbergIRL(2, 1, np.eye(2), 1.0, 1.0, leader_weights=np.zeros(4))


def test_the_parallel_sample_kernel_gives_each_run_the_serial_numbers():
    # sample_terms splits many runs over threads (numba.prange); every run must get the numbers of the
    # serial kernel, bit for bit, so a large batch equals its runs alone
    from stackelberg_irl import laws

    rng = np.random.default_rng(3)
    B = PARALLEL_RUNS + 7
    args = (rng.normal(size=(B, 3)), rng.normal(size=(B, 3, 3)), rng.normal(size=(B, 6)), rng.normal(size=(B, 6)),
            rng.normal(size=(B, 3)), True, rng.normal(size=(3, 3)), True, np.eye(3) * 2.6, np.eye(3) * 1.1,
            np.eye(3) * 0.38, np.eye(3) * 20.3, np.eye(3) * 0.38, np.eye(3) * 0.89, rng.normal(size=(B, 3, 3)),
            False)  # fmt: skip
    fast = laws.sample_terms.parallel(*args)
    slow = laws.sample_terms.serial(*args)
    for a, b in zip(fast, slow):
        np.testing.assert_array_equal(a, b)
    one = laws.sample_terms.serial(*(a[5:6] if isinstance(a, np.ndarray) and a.shape[:1] == (B,) else a for a in args))
    for a, b in zip(fast, one):
        np.testing.assert_array_equal(a[5:6], b)


def test_the_parallel_vessel_step_kernel_gives_each_run_the_serial_numbers():
    from stackelberg_irl.usv import IRLController, _vessel_step

    rng = np.random.default_rng(5)
    B, p = PARALLEL_RUNS + 3, 13
    ctrl = IRLController("paper")

    def r(*shape):
        return rng.normal(size=(B, *shape))

    # meas, ref, theta_hat and Wf (updated in place), prev_theta, prev_sigma, prev_drift, prev_tau; S, M, P, gains
    meas, ref, theta_hat, Wf, prev = r(12), r(9), r(3), r(p, 3), (r(3), r(p), r(3), r(3))

    def run(fn, rows, start):
        th, W = theta_hat[rows].copy(), Wf[rows].copy()
        out = fn(meas[rows], ref[rows], th, W, *(a[rows] for a in prev), ctrl.S, ctrl.M, ctrl._P, ctrl._gains, start,
                 True)  # fmt: skip
        return (*out, th, W)

    for start in (False, True):
        fast, slow = run(_vessel_step.parallel, slice(None), start), run(_vessel_step.serial, slice(None), start)
        one = run(_vessel_step.serial, slice(9, 10), start)
        for a, b, c in zip(fast, slow, one):
            np.testing.assert_array_equal(a, b)
            np.testing.assert_array_equal(a[9:10], c)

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


def _sample_args(rng, B):
    """Random inputs of the stackelberg sample kernel with a known part: x, g3, W1a, W2a, kg, A, K, mats."""
    mats = (np.eye(3) * 2.6, np.eye(3) * 1.1, np.eye(3) * 0.38, np.eye(3) * 20.3, np.eye(3) * 0.38, np.eye(3) * 0.89)
    mats = (*mats, np.diag([7.0, 9.0, 3.0]))  # the follower's own state weight (Q1), unlike Q
    r = rng.normal
    return (
        r(size=(B, 3)),
        r(size=(B, 3, 3)),
        r(size=(B, 6)),
        r(size=(B, 6)),
        r(size=(B, 3)),
        r(size=(3, 3)),
        r(size=(B, 3, 3)),
        mats,
    )


def test_the_parallel_sample_kernel_gives_each_run_the_serial_numbers():
    # the sample kernel splits many runs over threads (numba.prange); every run must get the numbers of the
    # serial kernel, bit for bit, so a large batch equals its runs alone
    from stackelberg_irl._fast.laws import learner_kernels

    kernel = learner_kernels("stackelberg", known=True).sample
    B = PARALLEL_RUNS + 7
    args = _sample_args(np.random.default_rng(3), B)
    fast = kernel.parallel(*args)
    slow = kernel.serial(*args)
    for a, b in zip(fast, slow):
        np.testing.assert_array_equal(a, b)
    one = kernel.serial(*(a[5:6] if isinstance(a, np.ndarray) and a.shape[:1] == (B,) else a for a in args))
    for a, b in zip(fast, one):
        np.testing.assert_array_equal(a[5:6], b)


@pytest.mark.parametrize("mode", ["stackelberg", "nash", "commitment"])
@pytest.mark.parametrize("known", [False, True])
def test_the_compiled_learner_kernels_equal_the_readable_laws(mode, known):
    # the kernels the learner runs (stackelberg_irl._fast.laws) against their numpy specification
    # (stackelberg_irl.laws): equal to 1e-12, the loops sum in their own fixed order
    from stackelberg_irl._fast import laws as fast
    from stackelberg_irl.laws import gradient_times, running_costs

    rng = np.random.default_rng(11)
    x, g3, W1a, W2a, kg, A, K, mats = _sample_args(rng, 5)
    Rinv_t, Ginv_t, C, Q, R, G, Q1 = mats
    kernels = fast.learner_kernels(mode, known)
    kg_in = kg if known else fast.NONE2
    A_in = A if mode == "stackelberg" else fast.NONE2
    K_in = K if mode == "commitment" else fast.NONE3
    phi, gp, u, w, r1, r2, gpg, kgg = kernels.sample.serial(x, g3, W1a, W2a, kg_in, A_in, K_in, mats)
    close = dict(rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(phi, quadratic_features(x), **close)
    np.testing.assert_allclose(gp, quadratic_features_gradient(x), **close)
    np.testing.assert_allclose(gpg, np.einsum("bkn,bnm->bkm", gp, g3), **close)
    u_spec = leader_policy(
        gp,
        g3,
        W2a,
        Rinv_t.T,
        A_in if mode == "stackelberg" else None,
        kg if known else None,
        K if mode == "commitment" else None,
        x,
    )
    w_spec = follower_policy(gp, g3, W1a, Ginv_t.T, C, u)
    np.testing.assert_allclose(u, u_spec, **close)
    np.testing.assert_allclose(w, w_spec, **close)
    for a, b in zip((r1, r2), running_costs(x, u, w, Q, R, G, C, Q1)):
        np.testing.assert_allclose(a, b, **close)
    if known:
        np.testing.assert_allclose(kgg, np.einsum("bn,bnm->bm", kg, g3), **close)
    # the policies kernel (acting) gives the sample kernel's numbers bit for bit
    xk = x if mode == "commitment" else fast.NONE2
    pu, pw = kernels.policies(gp, g3, W1a, W2a, kg_in, A_in, K_in, xk, mats)
    np.testing.assert_array_equal(pu, u)
    np.testing.assert_array_equal(pw, w)
    np.testing.assert_allclose(fast.gradient_times(gp, W1a), gradient_times(gp, W1a), **close)
    sigma, res, Wf = rng.normal(size=(5, 13)), rng.normal(size=(5, 3)), rng.normal(size=(5, 13, 3))
    np.testing.assert_allclose(
        fast.identifier(sigma, res, Wf, 200.0, 1e-3), identifier_law(sigma, res, Wf, 200.0, 1e-3), **close
    )


def test_the_interval_integrals_are_the_trapezoid_rule():
    # one step's trapezoid (the compiled accumulate) against the equations written out in numpy
    from stackelberg_irl._fast.laws import NONE2, learner_kernels

    rng = np.random.default_rng(2)
    B, k, m = 4, 6, 3
    ends = [
        (
            rng.normal(size=(B, k, m)),
            rng.normal(size=(B, m)),
            rng.normal(size=B),
            rng.normal(size=B),
            rng.normal(size=(B, m)),
        )
        for _ in range(2)
    ]
    tau, h = rng.normal(size=(B, m)), 0.005
    for known in (False, True):
        corr, r1, r2, kcorr = np.ones((B, k)), np.ones(B), np.ones(B), np.ones(B)
        a, b = ends if known else [(*e[:4], NONE2) for e in ends]
        learner_kernels("nash", known).accumulate(corr, r1, r2, kcorr, a, b, tau, h)
        (ga, pa, r1a, r2a, ka), (gb, pb, r1b, r2b, kb) = ends
        dphi = np.einsum("bkm,bm->bk", ga, tau - pa) + np.einsum("bkm,bm->bk", gb, tau - pb)
        np.testing.assert_allclose(corr, 1 + h * dphi, rtol=1e-12)
        np.testing.assert_allclose(r1, 1 + h * (r1a + r1b), rtol=1e-12)
        np.testing.assert_allclose(r2, 1 + h * (r2a + r2b), rtol=1e-12)
        known_corr = ((tau - pa) * ka).sum(1) + ((tau - pb) * kb).sum(1)
        np.testing.assert_allclose(kcorr, 1 + h * known_corr if known else 1.0, rtol=1e-12)


def test_a_learner_built_without_a_known_part_refuses_one():
    from stackelberg_irl.learner import StackelbergIRL

    x, g = np.ones((1, 2)), np.eye(2)
    plain = StackelbergIRL(2, 2, np.eye(2), 1.0, 1.0)
    with pytest.raises(ValueError, match="known value part"):
        plain.act(x, g, known_grad=np.ones((1, 2)))
    known = StackelbergIRL(2, 2, np.eye(2), 1.0, 1.0, known_part=True)
    with pytest.raises(ValueError, match="known value part"):
        known.act(x, g)
    assert known.act(x, g, known_grad=np.zeros((1, 2)))[0].shape == (1, 2)

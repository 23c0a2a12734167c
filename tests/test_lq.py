"""The LQ game: the model-based solver against known answers, and the model-free learner against it."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.linalg import block_diag, solve_continuous_are

from stackelberg_irl.experiments.lq_learning import learn_lq_commitment, learn_lq_game, learn_lq_games
from stackelberg_irl.lq import (
    NoStabilizingSolution,
    PlayerCost,
    follower_best_response,
    leader_cost,
    paper_costs,
    solve_lq_game,
    solve_lq_game_general,
    velocity_error_linearization,
)
from usv_envs import cybership2

A_TV = np.array([[0.0, 1.0], [-1.0, -0.5]])
B_TV = np.array([[0.0], [1.0]])
TV = dict(Q=np.eye(2), R=1.0, G=4.0, cross=0.6)


def cs2_linearization():
    return velocity_error_linearization(cybership2("skjetne2004"))


def test_linearization_is_minus_m_inverse_times_constant_damping():
    A, B = cs2_linearization()
    M = cybership2().mass_matrix
    D0 = np.array([[0.72253, 0, 0], [0, 0.88965, 7.25], [0, -0.0313, 1.9]])
    np.testing.assert_allclose(A, -np.linalg.solve(M, D0), rtol=1e-12)
    np.testing.assert_allclose(B @ M, np.eye(3), atol=1e-12)


CS2 = dict(Q=20.3, R=0.38, G=0.89)


def rel(a, b):
    return np.linalg.norm(a - b) / np.linalg.norm(b)


def test_solver_reproduces_the_test_vector():
    s = solve_lq_game(A_TV, B_TV, **TV, leader="stackelberg")
    np.testing.assert_allclose(s.P_leader, [[1.64006, 0.45422], [0.45422, 1.14645]], atol=1e-5)
    np.testing.assert_allclose(s.P_follower, [[-1.36320, -0.37409], [-0.37409, -0.63255]], atol=1e-5)
    np.testing.assert_allclose(s.K_leader, [[-0.42015, -1.06046]], atol=1e-5)
    n = solve_lq_game(A_TV, B_TV, **TV, leader="nash")
    np.testing.assert_allclose(n.P_leader, [[1.63613, 0.45391], [0.45391, 1.14074]], atol=1e-5)


@pytest.mark.parametrize("mode", ["stackelberg", "nash"])
def test_solution_satisfies_the_coupled_equations(mode):
    s = solve_lq_game(A_TV, B_TV, **TV, leader=mode)
    R, G, C = np.eye(1), 4 * np.eye(1), 0.6 * np.eye(1)
    T = -0.5 * np.linalg.inv(G) @ C.T
    P1, P2 = s.P_follower, s.P_leader
    Ku = -np.linalg.inv(R) @ ((np.eye(1) + T).T if mode == "stackelberg" else np.eye(1)) @ B_TV.T @ P2
    Kw = T @ Ku - np.linalg.inv(G) @ B_TV.T @ P1
    np.testing.assert_allclose(s.K_leader, Ku, atol=1e-12)
    np.testing.assert_allclose(s.K_follower, Kw, atol=1e-12)
    Ac = A_TV + B_TV @ (Ku + Kw)
    cross = Ku.T @ C @ Kw
    r1 = Ac.T @ P1 + P1 @ Ac + Kw.T @ G @ Kw + 0.5 * (cross + cross.T) - np.eye(2)
    r2 = Ac.T @ P2 + P2 @ Ac + np.eye(2) + Ku.T @ R @ Ku
    assert np.abs(r1).max() < 1e-10 and np.abs(r2).max() < 1e-10
    assert np.all(np.linalg.eigvals(Ac).real < 0)


@pytest.mark.parametrize("mode", ["stackelberg", "nash"])
def test_zero_sum_limit_is_the_h_infinity_riccati_equation(mode):
    Q, R, G = np.eye(2), np.eye(1), 4.0 * np.eye(1)
    z = np.zeros((1, 1))
    s = solve_lq_game_general(A_TV, B_TV, PlayerCost(-Q, -R, G, z), PlayerCost(Q, R, -G, z), mode)
    P = solve_continuous_are(A_TV, np.hstack([B_TV, B_TV]), Q, block_diag(R, -G))
    np.testing.assert_allclose(s.P_leader, P, atol=1e-10)
    np.testing.assert_allclose(s.P_follower, -P, atol=1e-10)
    np.testing.assert_allclose(s.K_follower, np.linalg.inv(G) @ B_TV.T @ P, atol=1e-10)


def test_paper_costs_reduce_to_the_general_form():
    fol, lead = paper_costs(np.eye(2), 1.0, 4.0, 0.6, m=1, n=2)
    np.testing.assert_allclose(fol.Q, -np.eye(2))
    np.testing.assert_allclose(fol.N, [[0.3]])
    np.testing.assert_allclose(lead.G, 0.0)


def test_cybership_linearization_closed_loop_eigenvalues():
    A, B = cs2_linearization()
    nash = np.sort(solve_lq_game(A, B, **CS2, leader="nash").closed_loop_eigenvalues.real)
    stack = np.sort(solve_lq_game(A, B, **CS2, leader="stackelberg").closed_loop_eigenvalues.real)
    np.testing.assert_allclose(nash, [-2.86, -0.32, -0.31], atol=0.01)
    np.testing.assert_allclose(stack, [-2.14, -0.28, -0.23], atol=0.01)


def test_no_stabilizing_solution_is_a_clear_error():
    A = np.array([[1.0, 0.0], [0.0, -1.0]])  # unstable and not controllable from B
    with pytest.raises(NoStabilizingSolution, match="stabilizing|converge"):
        solve_lq_game(A, B_TV, **TV)
    with pytest.raises(ValueError, match="leader must be"):
        solve_lq_game(A_TV, B_TV, **TV, leader="cournot")
    with pytest.raises(ValueError, match="A must be"):
        solve_lq_game(np.eye(3), B_TV, **TV)


@pytest.mark.parametrize("mode", ["stackelberg", "nash"])
@pytest.mark.parametrize("system", ["test_vector", "cybership2"])
def test_model_free_learner_matches_the_solver_within_2_percent(system, mode):
    if system == "test_vector":
        A, B, w = A_TV, B_TV, TV
    else:
        (A, B), w = cs2_linearization(), CS2
    exact = solve_lq_game(A, B, **w, leader=mode)
    learned = learn_lq_game(A, B, **w, leader=mode, seed=0)
    assert rel(learned.P_leader, exact.P_leader) < 0.02
    assert rel(learned.P_follower, exact.P_follower) < 0.02
    assert rel(learned.K_leader, exact.K_leader) < 0.02
    assert np.all(learned.closed_loop_eigenvalues.real < 0)


@pytest.mark.parametrize("discount", [0.5, 2.0])
@pytest.mark.parametrize("critic", ["least_squares", "gradient"])
def test_a_discounted_learner_reaches_the_game_on_the_shifted_drift(discount, critic):
    # V = int exp(-discount (s - t)) r ds: its game is the undiscounted one on A - discount/2 I (Modares and
    # Lewis 2014); the learner runs on the plant's own A and discounts its interval equations
    exact = solve_lq_game(A_TV - 0.5 * discount * np.eye(2), B_TV, **TV)
    plain = solve_lq_game(A_TV, B_TV, **TV)
    options = {"iterations": 60, "k1c": 5.0, "k2c": 5.0} if critic == "gradient" else {}
    learned = learn_lq_game(A_TV, B_TV, **TV, seed=0, discount=discount, critic=critic, **options)
    assert rel(learned.P_leader, exact.P_leader) < (0.02 if critic == "least_squares" else 0.1)
    assert rel(plain.P_leader, exact.P_leader) > 0.1  # the discount matters at these rates


def test_the_papers_gradient_laws_converge_on_the_test_vector():
    exact = solve_lq_game(A_TV, B_TV, **TV)
    learned = learn_lq_game(
        A_TV, B_TV, **TV, critic="gradient", iterations=40, k1c=100.0, k2c=100.0, k1a=5.0, k2a=5.0, noise=3.0
    )
    assert rel(learned.P_leader, exact.P_leader) < 0.02
    assert rel(learned.P_follower, exact.P_follower) < 0.02


def test_runs_in_a_batch_equal_runs_one_at_a_time():
    both = learn_lq_games(A_TV, B_TV, **TV, seeds=(3, 4), iterations=4)
    for seed, sol in zip((3, 4), both):
        alone = learn_lq_game(A_TV, B_TV, **TV, seed=seed, iterations=4)
        np.testing.assert_allclose(sol.P_leader, alone.P_leader, rtol=1e-10, atol=1e-12)
    assert not np.array_equal(both[0].P_leader, both[1].P_leader)


# ---------------------------------------------------------------- commitment (docs/method.md section 3)
def nominal_model():
    return np.zeros((3, 3)), np.linalg.inv(cybership2().mass_matrix)


@pytest.mark.parametrize(
    "system, expected",
    [
        ("test_vector", (2.786504, 2.776872, 2.775059)),
        ("cybership2", (211.779841, 210.365838, 208.4427)),
        ("nominal", (307.461706, 305.822448, 302.249614)),
    ],
)
def test_commitment_is_the_leaders_best_and_reproduces_method_md(system, expected):
    (A, B), w = {
        "test_vector": ((A_TV, B_TV), TV),
        "cybership2": (cs2_linearization(), CS2),
        "nominal": (nominal_model(), CS2),
    }[system]
    costs = {m: np.trace(solve_lq_game(A, B, **w, leader=m).P_leader) for m in ("stackelberg", "nash", "commitment")}
    np.testing.assert_allclose([costs["stackelberg"], costs["nash"], costs["commitment"]], expected, rtol=2e-6)
    assert costs["commitment"] <= costs["nash"] <= costs["stackelberg"]


def test_a_modes_equilibrium_follower_is_the_best_response_to_its_leader():
    # ground truth for the commitment's inner problem: the follower's Riccati equation with u = K x
    for mode in ("nash", "stackelberg"):
        s = solve_lq_game(A_TV, B_TV, **TV, leader=mode)
        follower, leader = paper_costs(**TV, m=1, n=2)
        P1, Kw = follower_best_response(A_TV, B_TV, s.K_leader, follower)
        np.testing.assert_allclose(Kw, s.K_follower, atol=1e-9)
        np.testing.assert_allclose(P1, s.P_follower, atol=1e-9)
        np.testing.assert_allclose(leader_cost(A_TV, B_TV, s.K_leader, Kw, leader), s.P_leader, atol=1e-9)


def test_the_commitment_gain_is_a_stationary_point_of_the_leaders_cost():
    s = solve_lq_game(A_TV, B_TV, **TV, leader="commitment")
    follower, leader = paper_costs(**TV, m=1, n=2)

    def J(K):
        return np.trace(leader_cost(A_TV, B_TV, K, follower_best_response(A_TV, B_TV, K, follower)[1], leader))

    h = 1e-5
    grad = [(J(s.K_leader + h * e) - J(s.K_leader - h * e)) / (2 * h) for e in np.eye(2).reshape(2, 1, 2)]
    np.testing.assert_allclose(grad, 0.0, atol=1e-5)
    assert s.leader == "commitment" and np.all(s.closed_loop_eigenvalues.real < 0)


@settings(max_examples=15, deadline=None)
@given(st.integers(0, 10_000))
def test_commitment_is_never_worse_than_nash_or_feedback_stackelberg_on_random_stable_systems(seed):
    rng = np.random.default_rng(seed)
    n, m = int(rng.integers(2, 4)), int(rng.integers(1, 3))
    X = rng.normal(size=(n, n))
    A = X - (np.max(np.linalg.eigvals(X).real) + rng.uniform(0.2, 2.0)) * np.eye(n)  # Hurwitz
    B = rng.normal(size=(n, m))
    w = dict(Q=np.eye(n) * rng.uniform(0.5, 5), R=rng.uniform(0.5, 2), G=rng.uniform(2, 6), cross=rng.uniform(0, 1))
    costs = {}
    for mode in ("stackelberg", "nash"):
        try:
            costs[mode] = np.trace(solve_lq_game(A, B, **w, leader=mode).P_leader)
        except NoStabilizingSolution:
            pass
    if not costs:
        with pytest.raises(NoStabilizingSolution):
            solve_lq_game(A, B, **w, leader="commitment")
        return
    c = np.trace(solve_lq_game(A, B, **w, leader="commitment").P_leader)
    for mode, v in costs.items():
        assert c <= v * (1 + 1e-12), mode


def test_the_learned_commitment_reaches_the_model_based_one_on_the_test_vector():
    exact = solve_lq_game(A_TV, B_TV, **TV, leader="commitment")
    learned = learn_lq_commitment(A_TV, B_TV, **TV, seed=0)
    assert abs(np.trace(learned.P_leader) / np.trace(exact.P_leader) - 1) < 0.01  # the bound; measured 5e-7
    assert rel(learned.K_leader, exact.K_leader) < 0.01
    nash = np.trace(solve_lq_game(A_TV, B_TV, **TV, leader="nash").P_leader)
    assert np.trace(learned.P_leader) < nash  # the learned gain moved past Nash toward the commitment


def test_commitment_learner_modes_and_errors():
    from stackelberg_irl.learner import IRLConfig, StackelbergIRL

    with pytest.raises(ValueError, match="commitment leader mode only"):
        StackelbergIRL(2, 1, 1.0, 1.0, 4.0, leader_gain=np.zeros((1, 2)))
    lrn = StackelbergIRL(2, 1, 1.0, 1.0, 4.0, config=IRLConfig(leader="commitment"), batch=2)
    with pytest.raises(ValueError, match="leader gain must be finite"):
        lrn.set_leader_gain(np.full((1, 2), np.nan))
    K = np.array([[-0.5, -1.0]])
    lrn.set_leader_gain(K)
    x = np.array([[1.0, 2.0], [0.5, -1.0]])
    u, w = lrn.act(x, B_TV)
    np.testing.assert_allclose(u, x @ K.T, atol=1e-15)  # u = K x
    np.testing.assert_allclose(w, u @ lrn.T.T, atol=1e-15)  # the untrained follower's eq. 11: w = T u
    state = lrn.state_dict()
    np.testing.assert_array_equal(state["K2"], np.stack([K, K]))
    with pytest.raises(ValueError, match="not commitment"):
        StackelbergIRL(2, 1, 1.0, 1.0, 4.0).set_leader_gain(K)
    for bad, match in ((dict(tol=-1.0), "tol"), (dict(trust=0.0), "trust"), (dict(steps=0), "steps")):
        with pytest.raises(ValueError, match=f"learn_lq_commitment.{match}"):
            learn_lq_commitment(A_TV, B_TV, **TV, **bad)


def test_least_squares_safeguards_keep_the_critics_when_the_data_cannot_determine_them():
    # data along one direction of x (no excitation of the cross terms): a window with s_min / s_max below
    # ls_min_excitation leaves both critics as they were; the same data without the check change them
    from stackelberg_irl.learner import IRLConfig, StackelbergIRL

    def run(cfg):
        lrn = StackelbergIRL(2, 1, np.eye(2), 1.0, 4.0, 0.6, cfg, leader_weights=[2.0, 0.0, 2.0])
        start = (lrn.W1c.copy(), lrn.W2c.copy())
        x = np.array([[1.0, 1.0]])
        for _ in range(cfg.interval_steps * cfg.ls_intervals):
            u, w = lrn.act(x, B_TV)
            x1 = x * 0.99  # a state that only shrinks along [1, 1]
            lrn.observe(x, u + w, x1, B_TV)
            x = x1
        return lrn, start

    base = dict(critic="least_squares", interval_steps=2, ls_intervals=5)
    lrn, (W1, W2) = run(IRLConfig(**base, ls_min_excitation=1e-3))
    assert lrn.iterations == 1 and lrn.unexcited == 1
    np.testing.assert_array_equal(lrn.W1c, W1)
    np.testing.assert_array_equal(lrn.W2c, W2)
    lrn, (W1, W2) = run(IRLConfig(**base))
    assert not np.array_equal(lrn.W2c, W2)


def test_definite_values_keep_a_leader_value_of_the_wrong_sign_and_accept_a_follower_value_of_the_right_one():
    from stackelberg_irl.learner import IRLConfig, StackelbergIRL

    cfg = IRLConfig(critic="least_squares", definite_values=True, ls_intervals=6)
    lrn = StackelbergIRL(2, 1, np.eye(2), 1.0, 4.0, 0.6, cfg)
    before = lrn.W2c.copy()
    reg = np.random.default_rng(0).normal(size=(6, 1, 3))  # six intervals' regressors (batch 1, k = 3)
    minus_I = np.array([-1.0, 0.0, -1.0])  # the weights of P = -I
    # rows (regressor, int r1, int r2); each critic solves regressor W = -int r, here exactly W = -I for both
    lrn._ls_rows = [(r, r @ minus_I * -1.0, r @ minus_I * -1.0) for r in reg]
    lrn._least_squares_update()
    np.testing.assert_allclose(lrn.W1c[0], minus_I, atol=1e-9)  # negative definite: a follower value, accepted
    np.testing.assert_array_equal(lrn.W2c, before)  # not positive definite: not a leader value, kept the old one
    assert lrn.rejected == 1


def test_a_run_without_data_keeps_its_critics_in_the_batched_ridge_solve():
    # an all-zero regressor (a state exactly constant over the window) has no ridge weight: that run keeps
    # its previous critics and the other runs of the batch are solved as alone
    from stackelberg_irl.laws import ls_critics
    from stackelberg_irl.learner import IRLConfig, StackelbergIRL

    cfg = IRLConfig(critic="least_squares", ls_ridge=1e-4, ls_intervals=6)
    lrn = StackelbergIRL(2, 1, np.eye(2), 1.0, 4.0, 0.6, cfg, batch=2)
    rng = np.random.default_rng(1)
    reg = np.stack([rng.normal(size=(6, 3)), np.zeros((6, 3))])  # (B, N, k)
    b = rng.normal(size=(2, 6))
    W1, W2, s = ls_critics(reg, b, b, lrn.W1c, lrn.W2c, cfg.ls_ridge)
    np.testing.assert_array_equal(W1[1], lrn.W1c[1])
    np.testing.assert_array_equal(W2[1], lrn.W2c[1])
    alone = StackelbergIRL(2, 1, np.eye(2), 1.0, 4.0, 0.6, cfg, batch=1)
    A1, A2, _ = ls_critics(reg[:1], b[:1], b[:1], alone.W1c, alone.W2c, cfg.ls_ridge)
    np.testing.assert_array_equal(W1[0], A1[0])
    np.testing.assert_array_equal(W2[0], A2[0])

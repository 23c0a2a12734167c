"""The LQ game: the model-based solver against known answers, and the model-free learner against it."""

import numpy as np
import pytest
from scipy.linalg import block_diag, solve_continuous_are

from stackelberg_irl.lq import (
    NoStabilizingSolution,
    PlayerCost,
    learn_lq_game,
    learn_lq_games,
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

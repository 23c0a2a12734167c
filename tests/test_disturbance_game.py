"""The vessel's game with a disturbance state (stackelberg_irl.vessel.disturbance_game) against answers known
independently: the discounted cost of its closed loop integrated as an ODE, the discounted LQR without a
follower, and the canceled game's value where the two games coincide."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import solve_continuous_are

from stackelberg_irl.experiments.lq_learning import learn_lq_games
from stackelberg_irl.laws import matrix_to_weights
from stackelberg_irl.lq import solve_lq_game
from stackelberg_irl.vessel.disturbance_game import N_STATE, disturbance_game, disturbance_game_matrices
from usv_envs import load_scenario


def closed_loop_costs(A, B, Q, sol, sc, discount, q_scale, x0, horizon):
    """``(J2, J1)``: each player's discounted cost from ``x0`` under the equilibrium gains, integrated with
    the undiscounted dynamics ``x_dot = A x + B (v + w)`` and the running costs written out."""
    Kv, Kw = sol.K_leader, sol.K_follower
    R, G = np.asarray(sc.R, float), np.asarray(sc.G, float)

    def rhs(t, z):
        x = z[:N_STATE]
        v, w = Kv @ x, Kw @ x
        r2 = x @ Q @ x + v @ R @ v
        r1 = -(x @ Q @ x) / q_scale + w @ G @ w + v @ R @ w
        decay = np.exp(-discount * t)
        return np.concatenate([A @ x + B @ (v + w), [decay * r2, decay * r1]])

    out = solve_ivp(rhs, (0.0, horizon), np.concatenate([x0, [0.0, 0.0]]), method="DOP853", rtol=1e-11, atol=1e-12)
    assert out.success
    return out.y[N_STATE, -1], out.y[N_STATE + 1, -1]


@pytest.mark.parametrize(
    "leader, q_scale, kin", [("stackelberg", 1.0, True), ("nash", 2.0, True), ("nash", 1.0, False)]
)
def test_the_value_is_the_discounted_cost_of_the_closed_loop(leader, q_scale, kin):
    sc, discount = load_scenario("paper"), 0.2  # e^-(0.2 * 200) = 4e-18: the load's undamped part has died out
    sol = disturbance_game("paper", leader, discount=discount, q_scale=q_scale, kin=kin)
    A, B, Q = disturbance_game_matrices("paper", q_scale=q_scale, kin=kin)
    x0 = np.random.default_rng(3).normal(size=N_STATE) * np.r_[0.3 * np.ones(6), 2.0 * np.ones(6)]
    J2, J1 = closed_loop_costs(A, B, Q, sol, sc, discount, q_scale, x0, horizon=200.0)
    assert x0 @ sol.P_leader @ x0 == pytest.approx(J2, rel=1e-7)
    assert x0 @ sol.P_follower @ x0 == pytest.approx(J1, rel=1e-7)
    assert np.max(sol.closed_loop_eigenvalues.real) == pytest.approx(-discount / 2, abs=1e-9)  # the load's modes


def test_against_a_negligible_follower_the_leaders_gain_is_the_discounted_lqr():
    cfg = load_scenario("paper").config
    weak = {**cfg, "costs": {**cfg["costs"], "G": 1e9}}  # the follower's input costs too much to matter
    discount = 1e-2
    sol = disturbance_game(weak, "nash", discount=discount)
    A, B, Q = disturbance_game_matrices(weak)
    P = solve_continuous_are(A - 0.5 * discount * np.eye(N_STATE), B, Q, 0.38 * np.eye(3))
    lqr = -np.linalg.solve(0.38 * np.eye(3), B.T @ P)
    np.testing.assert_allclose(sol.K_leader, lqr, rtol=1e-5, atol=1e-6 * np.abs(lqr).max())
    np.testing.assert_allclose(sol.P_leader, P, rtol=1e-5, atol=1e-6 * np.abs(P).max())


@pytest.mark.parametrize("leader", ["stackelberg", "nash"])
def test_the_follower_weight_is_the_scenarios_G_scaled(leader):
    # follower_weight multiplies G: the same game as a scenario whose G is that much larger
    cfg = load_scenario("paper").config
    heavier = {**cfg, "costs": {**cfg["costs"], "G": 3.0 * 0.89}}
    scaled = disturbance_game("paper", leader, follower_weight=3.0)
    direct = disturbance_game(heavier, leader)
    np.testing.assert_allclose(scaled.P_leader, direct.P_leader, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(scaled.K_leader, direct.K_leader, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(scaled.P_follower, direct.P_follower, rtol=1e-9, atol=1e-12)
    # and a weaker follower leaves the leader less to fear: its value moves toward the discounted LQR's
    A, B, Q = disturbance_game_matrices("paper")
    lqr = solve_continuous_are(A - 0.5e-2 * np.eye(N_STATE), B, Q, 0.38 * np.eye(3))
    gaps = [
        np.linalg.norm(disturbance_game("paper", leader, follower_weight=k).P_leader - lqr) for k in (1.0, 3.0, 30.0)
    ]
    assert gaps[0] > gaps[1] > gaps[2] > 0


@pytest.mark.parametrize("leader", ["stackelberg", "nash"])
def test_without_the_kinematic_part_its_velocity_block_is_the_canceled_games(leader):
    # kin=False: theta's dynamics are M^-1 (v + w + h), J'e and the load do not act back on what the players
    # steer, so the value's theta block is the canceled game's (A = 0, shifted by the discount)
    discount = 1e-3
    sol = disturbance_game("paper", leader, discount=discount, kin=False)
    sc = load_scenario("paper")
    M = sc.nominal.mass_matrix
    canceled = solve_lq_game(-0.5 * discount * np.eye(3), np.linalg.inv(M), sc.Q, sc.R, sc.G, sc.R, leader)
    np.testing.assert_allclose(sol.P_leader[:3, :3], canceled.P_leader, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(sol.P_follower[:3, :3], canceled.P_follower, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(sol.K_leader[:, :3], canceled.K_leader, rtol=1e-6, atol=1e-9)


def test_the_matrices_are_the_documented_dynamics():
    A, B, Q = disturbance_game_matrices("paper", omega=0.7)
    sc = load_scenario("paper")
    Minv, G1 = np.linalg.inv(sc.nominal.mass_matrix), 2.9 * np.eye(3)
    theta, jte = np.array([0.1, -0.2, 0.05]), np.array([0.3, 0.1, -0.4])
    h, h_dot = np.array([1.0, -2.0, 0.5]), np.array([0.2, 0.0, -0.1])
    x = np.concatenate([theta, jte, np.ravel(np.column_stack([h, h_dot]))])
    dx = A @ x
    np.testing.assert_allclose(dx[:3], G1 @ theta - G1 @ G1 @ jte + Minv @ h, rtol=1e-12)
    np.testing.assert_allclose(dx[3:6], theta - G1 @ jte, rtol=1e-12)
    np.testing.assert_allclose(dx[6::2], h_dot, rtol=1e-12)
    np.testing.assert_allclose(dx[7::2], -(0.7**2) * h, rtol=1e-12)
    np.testing.assert_array_equal(B[:3], Minv)
    assert not B[3:].any() and Q[0, 0] == 20.3 and Q[5, 5] == 1e-9


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"omega": 0.0}, "omega"),
        ({"discount": -1.0}, "discount"),
        ({"q_scale": float("nan")}, "q_scale"),
        ({"follower_weight": 0.0}, "follower_weight"),
    ],
)
def test_bad_settings_are_named(kwargs, field):
    with pytest.raises(ValueError, match=f"^{field} must be a positive number"):
        disturbance_game("paper", **kwargs)


@pytest.mark.parametrize("leader", ["stackelberg", "nash"])
def test_the_irl_learner_learns_the_games_value_model_free(leader):
    # the discounted IRL learner (IRLConfig.discount) on the linear game, from a prior 20x too stiff (a
    # stabilizing start: from zero the follower's best response makes the discounted value infinite) reaches
    # the analytic value; it sees states, B and the applied inputs, never A
    discount, sc = 1e-2, load_scenario("paper")
    exact = disturbance_game("paper", leader, discount=discount)
    prior = disturbance_game("paper", leader, discount=discount, q_scale=20.0)
    A, B, Q = disturbance_game_matrices("paper")
    runs = learn_lq_games(
        A, B, Q, sc.R, sc.G, sc.R, leader, seeds=(0, 1), discount=discount, ls_intervals=200, iterations=15,
        leader_weights=matrix_to_weights(prior.P_leader),
    )  # fmt: skip
    start = np.linalg.norm(prior.P_leader - exact.P_leader) / np.linalg.norm(exact.P_leader)
    for run in runs:
        assert np.linalg.norm(run.P_leader - exact.P_leader) / np.linalg.norm(exact.P_leader) < 1e-3 < start
        assert np.linalg.norm(run.P_follower - exact.P_follower) / np.linalg.norm(exact.P_follower) < 2e-3
        np.testing.assert_allclose(run.K_leader, exact.K_leader, rtol=0, atol=2e-3 * np.abs(exact.K_leader).max())


def test_a_least_squares_window_shorter_than_the_critic_is_refused():
    from stackelberg_irl.learner import IRLConfig, StackelbergIRL

    with pytest.raises(ValueError, match=r"^IRLConfig.ls_intervals must be at least the 78 weights .* got 40$"):
        StackelbergIRL(N_STATE, 3, np.eye(N_STATE), 1.0, 1.0, config=IRLConfig(critic="least_squares", ls_intervals=40))

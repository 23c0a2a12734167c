"""The vessel's leader game with a disturbance state: its matrices and its analytic value.

The learned-feedback split's game (:mod:`.game`) charges only the feedback on ``theta``, treats the
cancellation of the identified disturbance as free and has no disturbance state, so its optimum is not the
vessel's. This game keeps what a J2-optimal causal policy uses (measured by ``scripts/vessel_game_split.py``):
the known drift is cancelled except its linear kinematic part, which stays in the dynamics, and an internal
model of a harmonic load of ``omega`` rad/s per axis is part of the state (adaptive optimal output
regulation: Gao and Jiang, IEEE TAC 61(12), 2016, eqs. 1-3, the exosystem ``v_dot = E v``). On the
linearization, with ``x = [theta, J'e, h_X, h_X_dot, h_Y, h_Y_dot, h_N, h_N_dot]`` (12):

    theta_dot = G1 theta - G1^2 J'e + M^-1 (v + w + h),        (the kinematic part, ``kin``; else 0)
    d/dt J'e  = theta - G1 J'e,
    h_i_ddot  = -omega^2 h_i,

``v`` the leader's input beyond the known part of the force, ``w`` the follower's, both through ``M^-1``
(the nominal mass matrix). The players' running costs are the paper's (eqs. 6-7,
:func:`~stackelberg_irl.lq.paper_costs`): the leader's ``q_scale theta' Q theta + e' Qe e + v' R v``, the
follower's ``-theta' Q theta + w' G w + v' R w`` (``Qe`` the scenario's ``costs.Qe``, 0 by default, in r2 only,
as in the env); every state carries a weight of ``EPS_WEIGHT`` more (the load states are uncontrollable: a weight
of their own would only shift the value). Each player's value is discounted,

    V(x(t)) = int_t^inf exp(-discount (s - t)) r(x(s), v(s), w(s)) ds

(the augmented-state tracking value of Modares and Lewis, Automatica 50(7), 2014, eq. 9), whose equations
are those of the undiscounted game on ``A - discount/2 I`` (their eq. 19 and Theorem 1): the harmonic's
undamped modes make an undiscounted value infinite. :func:`disturbance_game` solves that game by
:func:`~stackelberg_irl.lq.solve_lq_game_general`: the ground truth of a learner of this game.
"""

from __future__ import annotations

import numpy as np

from usv_envs.scenario import load_scenario
from usv_envs.validation import number

from ..lq import LQGameSolution, paper_costs, solve_lq_game_general

__all__ = ["EPS_WEIGHT", "N_STATE", "disturbance_game", "disturbance_game_matrices", "follower_state_weight"]

N_STATE = 12  # theta (3), J'e (3), a harmonic load and its rate per axis (6)
EPS_WEIGHT = 1e-9  # added to every state's weight (the load states' own: they are uncontrollable)


def disturbance_game_matrices(scenario, omega: float = 1.0, q_scale: float = 1.0, kin: bool = True):
    """``(A, B, Q)`` of the game in the module docstring for ``scenario``'s nominal mass matrix, ``gamma1``
    and ``Q``: ``A`` (12, 12), ``B`` (12, 3) shared by both players, ``Q`` (12, 12) the leader's state weight
    (``q_scale`` times the scenario's on ``theta``, the scenario's ``costs.Qe`` on ``J'e``, :data:`EPS_WEIGHT`
    added everywhere)."""
    sc = load_scenario(scenario)
    omega = number("omega", omega, positive=True)
    q_scale = number("q_scale", q_scale, positive=True)
    M = sc.nominal.mass_matrix
    Minv, G1 = np.linalg.inv(M), np.asarray(sc.gamma1, float)
    A = np.zeros((N_STATE, N_STATE))
    if kin:
        A[:3, :3], A[:3, 3:6] = G1, -G1 @ G1
    A[3:6, :3], A[3:6, 3:6] = np.eye(3), -G1
    for i in range(3):  # the load h_i enters axis i's force; (h_i, h_i_dot) is a harmonic oscillator
        A[:3, 6 + 2 * i] = Minv[:, i]
        A[6 + 2 * i, 7 + 2 * i], A[7 + 2 * i, 6 + 2 * i] = 1.0, -(omega**2)
    B = np.zeros((N_STATE, 3))
    B[:3] = Minv
    Q = EPS_WEIGHT * np.eye(N_STATE)
    Q[:3, :3] = q_scale * np.asarray(sc.Q, float)
    Q[3:6, 3:6] += sc.Qe  # costs.Qe on e (|J'e| = |e| in the plane: exact for an isotropic position weight)
    return A, B, Q


def follower_state_weight(scenario, Q: np.ndarray, q_scale: float = 1.0) -> np.ndarray:
    """The follower's state weight ``Q1`` (its r1 charges ``-x' Q1 x``) from the leader's ``Q`` of
    :func:`disturbance_game_matrices`: without ``q_scale`` and without ``costs.Qe`` (the env's r1 is the paper's)."""
    Q1 = np.asarray(Q, float) / q_scale
    Q1[3:6, 3:6] -= load_scenario(scenario).Qe / q_scale
    return Q1


def disturbance_game(
    scenario,
    leader: str = "stackelberg",
    *,
    omega: float = 1.0,
    discount: float = 1e-2,
    q_scale: float = 1.0,
    kin: bool = True,
    follower_weight: float = 1.0,
) -> LQGameSolution:
    """The analytic equilibrium of the discounted game of the module docstring (``leader``: ``stackelberg``,
    ``nash`` or ``commitment``, as :func:`~stackelberg_irl.lq.solve_lq_game`), the scenario's ``R``, ``G`` and
    cross weight ``R``; ``follower_weight`` multiplies the follower's input weight ``G`` (a weaker adversary
    above 1: its reaction to the leader's input, ``T = -G^-1 R / 2``, and its own input shrink with it).
    ``P_leader``, ``P_follower`` (12, 12) are the discounted values ``V = x' P x``; the gains ``v = K_leader x``,
    ``w = K_follower x``; ``closed_loop_eigenvalues`` those of ``A - discount/2 I + B (K_leader + K_follower)``
    (the load's modes at ``-discount/2 +- i omega``). Raises :class:`~stackelberg_irl.lq.NoStabilizingSolution`
    when the game has no stabilizing solution."""
    discount = number("discount", discount, positive=True)
    follower_weight = number("follower_weight", follower_weight, positive=True)
    A, B, Q = disturbance_game_matrices(scenario, omega, q_scale, kin)
    sc = load_scenario(scenario)
    follower, leader_cost = paper_costs(Q, sc.R, sc.G, sc.R, m=3, n=N_STATE)
    Qf = -follower_state_weight(sc, Q, q_scale)
    follower = type(follower)(Q=Qf, R=follower.R, G=follower_weight * follower.G, N=follower.N)
    return solve_lq_game_general(A - 0.5 * discount * np.eye(N_STATE), B, follower, leader_cost, leader)

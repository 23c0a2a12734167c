"""Ground truth for the learner: the linear-quadratic leader-follower game (docs/method.md section 5).

System ``x_dot = A x + B (u + w)`` with leader input ``u`` and follower input ``w``
entering through the same gain. Each player ``i`` pays
``r_i = x' Q_i x + u' R_i u + w' G_i w + 2 u' N_i w``; with linear feedbacks the values
are quadratic, ``V_i = x' P_i x``. The paper's costs (eqs. 6-7, Pi off) are

    follower: r1 = w' G w + u' C w - x' Q x      (Q_1 = -Q, R_1 = 0, G_1 = G, N_1 = C / 2)
    leader:   r2 = x' Q x + u' R u               (Q_2 = Q, R_2 = R, G_2 = 0, N_2 = 0)

with the cross weight ``C`` (default ``R``, as in the paper).

Follower best response (stationarity of its Hamiltonian in ``w``):
``w = T u + Kwx x``, ``T = -G_1^-1 N_1'``, ``Kwx = -G_1^-1 B' P_1``.
Leader: ``stackelberg`` minimizes its Hamiltonian with ``w`` replaced by that reaction,
``u = -H^-1 [(T' G_2 + N_2) Kwx + (I + T)' B' P_2] x``, ``H = R_2 + T' G_2 T + N_2 T + T' N_2'``
(for the paper's costs ``u = -R^-1 (B + B T)' P_2 x``); ``nash`` takes ``w`` as given,
``(R_2 + N_2 T) u = -(N_2 Kwx + B' P_2) x`` (the paper's eq. 15: ``u = -R^-1 B' P_2 x``).
With ``Ku``, ``Kw = T Ku + Kwx`` and ``Ac = A + B (Ku + Kw)``, each ``P_i`` solves
``Ac' P_i + P_i Ac + Q_i + Ku' R_i Ku + Kw' G_i Kw + Ku' N_i Kw + Kw' N_i' Ku = 0``.

``commitment`` (docs/method.md section 3) is the leader-optimal linear feedback commitment: the
leader picks its whole gain ``K`` knowing that the follower best-responds to ``u = K x``
(:func:`follower_best_response`: the follower's Riccati equation with ``u = K x``
substituted, a cross term ``K' N_1``), and minimizes its own cost ``trace(P_2(K))``
(:func:`leader_cost`: ``x0 ~ N(0, I)``, a Lyapunov equation on the resulting closed loop).
That bilevel problem is non-convex in ``K``; it is solved by BFGS from the Nash and the
feedback-Stackelberg gains, keeping the best, so its leader cost is never above either by
construction (each is a feasible commitment whose best response is that mode's follower).

The coupled equations are solved by a damped fixed-point iteration (Lyapunov solves)
from the leader's LQR solution, polished by Newton's method (``scipy.optimize.root``);
the result is checked for small residuals and a Hurwitz ``Ac``, and a clear error is
raised when no stabilizing solution is found.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve_continuous_are, solve_continuous_lyapunov
from scipy.optimize import minimize, root

from usv_envs.model import damping_matrix
from usv_envs.validation import matrix

EQUILIBRIUM_MODES = ("stackelberg", "nash")  # coupled equations (game_gains)
LQ_MODES = (*EQUILIBRIUM_MODES, "commitment")

__all__ = [
    "LQGameSolution",
    "NoStabilizingSolution",
    "PlayerCost",
    "game_gains",
    "follower_best_response",
    "gain_value",
    "leader_cost",
    "paper_costs",
    "solve_lq_game",
    "solve_lq_game_general",
    "velocity_error_linearization",
]


class NoStabilizingSolution(ValueError):
    """The coupled game equations have no stabilizing solution from the tried starts."""


@dataclass(frozen=True)
class PlayerCost:
    """``r = x' Q x + u' R u + w' G w + 2 u' N w`` (``u``: leader input, ``w``: follower input)."""

    Q: np.ndarray
    R: np.ndarray
    G: np.ndarray
    N: np.ndarray


@dataclass(frozen=True)
class LQGameSolution:
    """Equilibrium values ``V = x' P x`` and gains ``u = K_leader x``, ``w = K_follower x``."""

    P_leader: np.ndarray
    P_follower: np.ndarray
    K_leader: np.ndarray
    K_follower: np.ndarray
    closed_loop_eigenvalues: np.ndarray
    leader: str


def paper_costs(Q, R, G, cross=None, m: int | None = None, n: int | None = None) -> tuple[PlayerCost, PlayerCost]:
    """(follower, leader) costs of the paper's eqs. 6-7 with the Pi term off."""
    Qm = matrix("Q", Q, n if n is not None else np.atleast_2d(Q).shape[0])
    m = m if m is not None else np.atleast_2d(R).shape[0]
    Rm = matrix("R", R, m)
    Gm = matrix("G", G, m)
    Cm = Rm if cross is None else matrix("cross", cross, m)
    z = np.zeros((m, m))
    return PlayerCost(-Qm, z, Gm, 0.5 * Cm), PlayerCost(Qm, Rm, z, z)


def game_gains(B, P_follower, P_leader, follower: PlayerCost, leader: PlayerCost, mode: str = "stackelberg"):
    """``(Ku, Kw, T, Kwx)`` of the players' stationarity conditions for given values."""
    if mode not in EQUILIBRIUM_MODES:
        raise ValueError(f"leader must be one of {EQUILIBRIUM_MODES}, got {mode!r}")
    m = B.shape[1]
    G1inv = np.linalg.inv(follower.G)
    T = -G1inv @ follower.N.T
    Kwx = -G1inv @ B.T @ P_follower
    G2, N2, R2 = leader.G, leader.N, leader.R
    if mode == "stackelberg":
        H = R2 + T.T @ G2 @ T + N2 @ T + T.T @ N2.T
        Ku = -np.linalg.solve(H, (T.T @ G2 + N2) @ Kwx + (np.eye(m) + T).T @ B.T @ P_leader)
    else:
        Ku = -np.linalg.solve(R2 + N2 @ T, N2 @ Kwx + B.T @ P_leader)
    Kw = T @ Ku + Kwx
    return Ku, Kw, T, Kwx


def _value_rhs(c: PlayerCost, Ku, Kw):
    X = c.N @ Kw
    return c.Q + Ku.T @ c.R @ Ku + Kw.T @ c.G @ Kw + Ku.T @ X + X.T @ Ku


def _residuals(A, B, P1, P2, follower, leader, mode):
    Ku, Kw, _, _ = game_gains(B, P1, P2, follower, leader, mode)
    Ac = A + B @ (Ku + Kw)
    r1 = Ac.T @ P1 + P1 @ Ac + _value_rhs(follower, Ku, Kw)
    r2 = Ac.T @ P2 + P2 @ Ac + _value_rhs(leader, Ku, Kw)
    return r1, r2, Ac


def _sym_to_vec(P):
    return P[np.triu_indices(P.shape[0])]


def _vec_to_sym(v, n):
    P = np.zeros((n, n))
    P[np.triu_indices(n)] = v
    return P + np.triu(P, 1).T


def solve_lq_game_general(
    A, B, follower: PlayerCost, leader: PlayerCost, mode: str = "stackelberg", tol: float = 1e-10
) -> LQGameSolution:
    """The equilibrium for general quadratic costs (see the module docstring)."""
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    n, m = B.shape
    if A.shape != (n, n):
        raise ValueError(f"A must be {n}x{n} to match B ({n}x{m}), got {A.shape}")
    if mode not in LQ_MODES:
        raise ValueError(f"leader must be one of {LQ_MODES}, got {mode!r}")
    if np.min(np.linalg.eigvalsh(0.5 * (follower.G + follower.G.T))) <= 0:
        raise ValueError("the follower's input weight G must be positive definite (its best response is a minimum)")
    if mode == "commitment":
        return _commitment(A, B, follower, leader)

    # start: the leader's LQR value against no follower, then a damped fixed point
    try:
        P2 = solve_continuous_are(A, B, leader.Q, leader.R) if np.all(np.linalg.eigvalsh(leader.R) > 0) else np.eye(n)
    except (np.linalg.LinAlgError, ValueError):
        P2 = np.eye(n)
    P1 = np.zeros((n, n))
    for alpha in (0.5, 0.2, 0.05):
        Q1, Q2 = P1.copy(), P2.copy()
        ok = True
        for _ in range(2000):
            Ku, Kw, _, _ = game_gains(B, Q1, Q2, follower, leader, mode)
            Ac = A + B @ (Ku + Kw)
            if np.max(np.linalg.eigvals(Ac).real) >= 0:
                ok = False
                break
            N1 = solve_continuous_lyapunov(Ac.T, -_value_rhs(follower, Ku, Kw))
            N2 = solve_continuous_lyapunov(Ac.T, -_value_rhs(leader, Ku, Kw))
            step = max(np.abs(N1 - Q1).max(), np.abs(N2 - Q2).max())
            Q1 = Q1 + alpha * (N1 - Q1)
            Q2 = Q2 + alpha * (N2 - Q2)
            if step < 1e-9:
                break
        if ok:
            P1, P2 = Q1, Q2
            break

    k = n * (n + 1) // 2

    def F(v):
        r1, r2, _ = _residuals(A, B, _vec_to_sym(v[:k], n), _vec_to_sym(v[k:], n), follower, leader, mode)
        return np.concatenate([_sym_to_vec(r1), _sym_to_vec(r2)])

    sol = root(F, np.concatenate([_sym_to_vec(P1), _sym_to_vec(P2)]), method="hybr", tol=1e-14)
    P1, P2 = _vec_to_sym(sol.x[:k], n), _vec_to_sym(sol.x[k:], n)
    r1, r2, Ac = _residuals(A, B, P1, P2, follower, leader, mode)
    eig = np.linalg.eigvals(Ac)
    scale = 1.0 + max(np.abs(P1).max(), np.abs(P2).max())
    if not (np.all(np.isfinite(sol.x)) and max(np.abs(r1).max(), np.abs(r2).max()) < tol * scale * 1e3):
        raise NoStabilizingSolution(f"the {mode} game equations did not converge (residual too large)")
    if np.max(eig.real) >= 0:
        raise NoStabilizingSolution(f"no stabilizing {mode} solution found: closed-loop eigenvalues {eig}")
    Ku, Kw, _, _ = game_gains(B, P1, P2, follower, leader, mode)
    return LQGameSolution(P2, P1, Ku, Kw, eig, mode)


def follower_best_response(A, B, K, follower: PlayerCost) -> tuple[np.ndarray, np.ndarray]:
    """``(P_1, Kw)``: the follower's best response ``w = Kw x`` to the leader's law ``u = K x``.

    With ``u = K x`` substituted the follower solves an LQR problem with a cross term,
    ``min int x' (Q_1 + K' R_1 K) x + w' G_1 w + 2 x' K' N_1 w`` on ``x_dot = (A + B K) x + B w``:
    its stabilizing Riccati solution (``scipy.linalg.solve_continuous_are`` with ``s = K' N_1``).

    Raises:
        NoStabilizingSolution: when the follower's Riccati equation has no stabilizing
            solution for this ``K`` (the follower can destabilize the loop: an infeasible commitment).
    """
    A, B, K = (np.asarray(a, dtype=float) for a in (A, B, K))
    a = A + B @ K
    q = follower.Q + K.T @ follower.R @ K
    S = K.T @ follower.N
    try:
        P1 = solve_continuous_are(a, B, q, follower.G, s=S)
    except (np.linalg.LinAlgError, ValueError) as exc:
        msg = f"the follower's Riccati equation has no stabilizing solution for K: {exc}"
        raise NoStabilizingSolution(msg) from None
    Kw = -np.linalg.solve(follower.G, B.T @ P1 + S.T)
    eig = np.linalg.eigvals(a + B @ Kw)
    if not np.all(np.isfinite(P1)) or np.max(eig.real) >= 0:
        raise NoStabilizingSolution(f"the follower's best response to K does not stabilize the loop: eigenvalues {eig}")
    return 0.5 * (P1 + P1.T), Kw


def leader_cost(A, B, K, Kw, leader: PlayerCost) -> np.ndarray:
    """``P_2``: the leader's value ``x' P_2 x`` of the loop ``u = K x``, ``w = Kw x`` (a Lyapunov
    equation; the loop must be Hurwitz). ``trace(P_2)`` is its expected cost for ``x0 ~ N(0, I)``."""
    A, B, K, Kw = (np.asarray(a, dtype=float) for a in (A, B, K, Kw))
    Ac = A + B @ (K + Kw)
    if np.max(np.linalg.eigvals(Ac).real) >= 0:
        raise NoStabilizingSolution("leader_cost: the closed loop is not Hurwitz")
    P2 = solve_continuous_lyapunov(Ac.T, -_value_rhs(leader, K, Kw))
    return 0.5 * (P2 + P2.T)


def gain_value(A, B, K, follower: PlayerCost, leader: PlayerCost) -> np.ndarray:
    """``P_2`` of the leader's law ``u = K x`` against the follower's best response to it (what a
    commitment to ``K`` costs the leader). Raises :class:`NoStabilizingSolution` when that response
    does not exist."""
    return leader_cost(A, B, K, follower_best_response(A, B, K, follower)[1], leader)


def _commitment_cost(A, B, K, follower, leader) -> float:
    try:
        return float(np.trace(gain_value(A, B, K, follower, leader)))
    except NoStabilizingSolution:
        return np.inf


def _commitment(A, B, follower: PlayerCost, leader: PlayerCost) -> LQGameSolution:
    """The leader-optimal linear commitment (module docstring), from the Nash and feedback-Stackelberg gains."""
    n, m = B.shape
    starts = []
    for mode in EQUILIBRIUM_MODES:
        try:
            starts.append(solve_lq_game_general(A, B, follower, leader, mode).K_leader)
        except NoStabilizingSolution:
            pass
    if not starts:
        raise NoStabilizingSolution(
            "commitment: neither the nash nor the stackelberg game has a stabilizing solution to start from"
        )
    best_K, best = None, np.inf
    for K0 in starts:
        j0 = _commitment_cost(A, B, K0, follower, leader)
        res = minimize(
            lambda k: _commitment_cost(A, B, k.reshape(m, n), follower, leader),
            K0.ravel(),
            method="BFGS",
            options={"gtol": 1e-9 * (1.0 + abs(j0)), "maxiter": 2000},
        )
        for K, j in ((res.x.reshape(m, n), float(res.fun)), (K0, j0)):  # never worse than the start
            if np.isfinite(j) and j < best:
                best_K, best = K, j
    P1, Kw = follower_best_response(A, B, best_K, follower)
    P2 = leader_cost(A, B, best_K, Kw, leader)
    return LQGameSolution(P2, P1, best_K, Kw, np.linalg.eigvals(A + B @ (best_K + Kw)), "commitment")


def solve_lq_game(A, B, Q, R, G, cross=None, leader: str = "stackelberg") -> LQGameSolution:
    """The model-based equilibrium of the paper's game (docs/method.md section 5).

    Args:
        A: drift matrix of ``x_dot = A x + B (u + w)``.
        B: input matrix, shared by both players.
        Q: state weight (a scalar means a multiple of I).
        R: leader-input weight.
        G: follower-input weight.
        cross: the follower's cross weight on ``u' C w`` (default ``R``, as in the paper).
        leader: ``"stackelberg"`` (feedback Stackelberg: anticipates the follower's instantaneous
            reaction), ``"nash"`` (eq. 15) or ``"commitment"`` (the leader-optimal linear feedback
            commitment against the follower's best response; module docstring).

    Raises:
        NoStabilizingSolution: (a ``ValueError``) when no stabilizing solution is found.
    """
    B = np.atleast_2d(np.asarray(B, dtype=float))
    n, m = B.shape
    follower, leader_cost = paper_costs(Q, R, G, cross, m=m, n=n)
    return solve_lq_game_general(A, B, follower, leader_cost, leader)


def velocity_error_linearization(params) -> tuple[np.ndarray, np.ndarray]:
    """``(A, B)`` of a vessel's velocity dynamics linearized at rest: ``A = -M^-1 D0``, ``B = M^-1``,
    with ``D0`` the constant part of the damping (``C(0) = 0``); docs/method.md section 5."""
    M = params.mass_matrix
    D0 = damping_matrix(params, np.zeros(3))
    return -np.linalg.solve(M, D0), np.linalg.inv(M)

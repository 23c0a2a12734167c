"""The LQ game learned model-free: the harness that runs the IRL learner on ``x_dot = A x + B (u + w)``.

:func:`learn_lq_game` (one seed) and :func:`learn_lq_games` (seeds as one batch) learn the equilibrium of
a leader mode; :func:`learn_lq_commitment` the leader-optimal linear commitment (docs/method.md section 3).
The ground truth they are compared with is the model-based solver of :mod:`stackelberg_irl.lq`.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import expm

from usv_envs.validation import number, positive_int

from ..learner import IRLConfig, StackelbergIRL
from ..lq import LQGameSolution

__all__ = ["learn_lq_commitment", "learn_lq_game", "learn_lq_games"]


def _zoh(A: np.ndarray, B: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact discretization ``x+ = Phi x + Gam tau`` for an input held over ``dt``."""
    n, m = B.shape
    blk = np.zeros((n + m, n + m))
    blk[:n, :n] = A
    blk[:n, n:] = B
    E = expm(blk * dt)
    return E[:n, :n], E[:n, n:]


_LAW_OPTIONS = ("k1c", "k1a", "k2c", "k2a", "actor_leak", "pi_coupling", "discount")


def learn_lq_games(
    A,
    B,
    Q,
    R,
    G,
    cross=None,
    leader: str = "stackelberg",
    *,
    seeds=(0,),
    dt: float = 0.01,
    critic: str = "least_squares",
    interval_steps: int = 5,
    ls_intervals: int = 40,
    iterations: int = 15,
    noise: float = 1.0,
    restart_intervals: int = 5,
    tol: float = 1e-9,
    **config,
) -> list[LQGameSolution]:
    """Learn the game model-free, one run per seed, all runs as one batch.

    The harness simulates ``x_dot = A x + B (u + w)`` exactly for inputs held over each
    ``dt`` (``A`` is used here alone); the learner sees the sampled states, ``B`` (the
    input gain of integral RL) and the applied inputs. Every ``restart_intervals``
    intervals the state restarts from a random ``N(0, I)`` and the runs apply ``u + w`` plus probing noise
    (a sum of five sinusoids per input with random frequencies in [0.5, 10] rad/s and
    amplitude ``noise``). The initial policy is zero (stabilizing for a Hurwitz ``A``;
    pass ``leader_weights`` otherwise). With ``critic="gradient"`` the paper's online
    laws run for ``iterations * ls_intervals`` intervals instead. ``leader="commitment"``
    evaluates given leader gains (``leader_gain``, (m, n) or one per seed): the follower
    learns its best response, the leader's critic that gain's cost against it; see
    :func:`learn_lq_commitment` for the leader's own improvement.

    Returns one :class:`LQGameSolution` per seed; ``closed_loop_eigenvalues`` are
    computed by the harness from ``A`` for reporting.
    """
    A = np.asarray(A, dtype=float)
    B = np.atleast_2d(np.asarray(B, dtype=float))
    n, m = B.shape
    seeds = list(seeds)
    nb = len(seeds)
    laws = {k: v for k, v in config.items() if k in _LAW_OPTIONS}
    cfg = IRLConfig(leader=leader, critic=critic, interval_steps=interval_steps, ls_intervals=ls_intervals, **laws)
    extra = set(config) - set(_LAW_OPTIONS) - {"leader_weights", "follower_weights", "leader_gain"}
    if extra:
        raise ValueError(f"learn_lq_game: unknown options {sorted(extra)}")
    initial = {k: config.get(k) for k in ("leader_weights", "follower_weights", "leader_gain")}
    learner = StackelbergIRL(n, m, Q=Q, R=R, G=G, cross=cross, config=cfg, batch=nb, **initial)
    Phi, Gam = _zoh(A, B, dt)
    g = B
    gens = [np.random.default_rng(int(s)) for s in seeds]

    def draw(shape):
        return np.stack([gen.standard_normal(shape) for gen in gens])

    def draw_uniform(shape, lo, hi):
        return np.stack([gen.uniform(lo, hi, shape) for gen in gens])

    steps_per_round = interval_steps * ls_intervals
    restart = interval_steps * restart_intervals
    prev = None
    for _ in range(iterations):
        for k in range(steps_per_round):
            if k % restart == 0:  # a fresh random state every few intervals keeps the data well spread
                x = draw((n,))
                freqs = draw_uniform((5, m), 0.5, 10.0)
                phases = draw_uniform((5, m), 0.0, 2 * np.pi)
                learner.discard_interval()
            u, w = learner.act(x, g)
            probe = noise * np.sin(freqs * (k * dt) + phases).sum(1)
            tau = u + w + probe
            x1 = x @ Phi.T + tau @ Gam.T
            learner.observe(x, tau, x1, g, dt=dt)
            x = x1
        P2, P1 = learner.value_matrices()
        cur = np.concatenate([P2.reshape(nb, -1), P1.reshape(nb, -1)], axis=1)
        if prev is not None and critic == "least_squares":
            if (np.abs(cur - prev).max() / (1.0 + np.abs(cur).max())) < tol:
                break
        prev = cur
    P2, P1 = learner.value_matrices()
    Ku, Kw = learner.linear_gains(g)
    out = []
    for i in range(nb):
        eig = np.linalg.eigvals(A + B @ (Ku[i] + Kw[i]))
        out.append(LQGameSolution(P2[i], P1[i], Ku[i], Kw[i], closed_loop_eigenvalues=eig, leader=leader))
    return out


def learn_lq_game(
    A, B, Q, R, G, cross=None, leader: str = "stackelberg", *, seed: int = 0, **options
) -> LQGameSolution:
    """The game's equilibrium learned model-free by the IRL learner (see :func:`learn_lq_games`)."""
    return learn_lq_games(A, B, Q, R, G, cross, leader, seeds=(seed,), **options)[0]


def learn_lq_commitment(
    A,
    B,
    Q,
    R,
    G,
    cross=None,
    *,
    seed: int = 0,
    steps: int = 40,
    rel_step: float = 1e-3,
    tol: float = 1e-7,
    trust: float = 0.1,
    **options,
) -> LQGameSolution:
    """The leader-optimal linear commitment learned model-free (docs/method.md section 3).

    Two time scales. Inner (fast): for a fixed leader gain ``K`` the follower learns its best
    response by IRL policy iteration and the leader's critic learns ``P_2(K)`` against it
    (:func:`learn_lq_games` with ``leader="commitment"``), so the leader's cost
    ``J(K) = trace(P_2(K))`` is a learned number. Outer (slow): zeroth-order gradient descent on
    ``J`` (central finite differences of the learned cost, step ``rel_step (1 + |K|)`` per entry,
    all ``2 m n`` perturbed gains learned as one batch with common random data), with a
    backtracking line search whose candidate steps (at most ``trust`` times ``|K|``) are also
    learned as one batch. Starts from
    the learned Nash gain (a feasible commitment); a step is taken only when the learned cost
    decreases, so the result is never worse than that start as learned. A gain whose learned
    leader value is not finite and positive definite counts as infeasible (infinite cost). Stops after ``steps``
    outer steps or when no step decreases ``J`` by more than ``tol`` relative.

    Returns an :class:`LQGameSolution` with ``leader="commitment"``: the final gain, the
    follower's learned best response and both learned values.
    """
    A = np.asarray(A, dtype=float)
    B = np.atleast_2d(np.asarray(B, dtype=float))
    n, m = B.shape
    number("learn_lq_commitment.rel_step", rel_step, positive=True)
    number("learn_lq_commitment.trust", trust, positive=True)
    number("learn_lq_commitment.tol", tol, nonneg=True)
    positive_int("learn_lq_commitment.steps", steps)
    K = learn_lq_game(A, B, Q, R, G, cross, "nash", seed=seed, **options).K_leader

    def cost(s: LQGameSolution) -> float:
        # a learned leader value that is not finite and positive definite (Q > 0) marks a gain whose loop the
        # data show unstable or the follower's best response undefined: an infeasible commitment
        P = s.P_leader
        if not (np.all(np.isfinite(P)) and np.all(np.isfinite(s.P_follower))):
            return np.inf
        return float(np.trace(P)) if np.linalg.eigvalsh(0.5 * (P + P.T)).min() > 0 else np.inf

    def learned(Ks):
        with np.errstate(all="ignore"):
            sols = learn_lq_games(
                A, B, Q, R, G, cross, "commitment", seeds=[seed] * len(Ks), leader_gain=np.stack(Ks), **options
            )
        return sols, np.array([cost(s) for s in sols])

    sols, J = learned([K])
    best, J0 = sols[0], J[0]
    for _ in range(steps):
        h = rel_step * (1.0 + np.abs(K).max())
        E = [np.zeros((m, n)) for _ in range(m * n)]
        for i, e in enumerate(E):
            e.flat[i] = h
        _, Jd = learned([K + e for e in E] + [K - e for e in E])
        grad = ((Jd[: m * n] - Jd[m * n :]) / (2 * h)).reshape(m, n)
        if not np.all(np.isfinite(grad)) or np.abs(grad).max() == 0:
            break
        # trial steps, one batch, within a trust region (a step changes K by at most trust * |K|): a learned
        # value is only as good as its data, and far steps can land near the edge of the feasible set
        alphas = trust * np.linalg.norm(K) / np.linalg.norm(grad) * 0.5 ** np.arange(12)
        cand, Jc = learned([K - a * grad for a in alphas])
        i = int(np.argmin(Jc))
        if not Jc[i] < J0 * (1 - tol):
            break
        K, best, J0 = K - alphas[i] * grad, cand[i], Jc[i]
    eig = np.linalg.eigvals(A + B @ (best.K_leader + best.K_follower))
    return LQGameSolution(
        P_leader=best.P_leader,
        P_follower=best.P_follower,
        K_leader=best.K_leader,
        K_follower=best.K_follower,
        closed_loop_eigenvalues=eig,
        leader="commitment",
    )

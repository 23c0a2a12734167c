"""Basis functions and update laws as pure array functions (numpy float64, batch axis first).

Notation: ``B`` independent runs, ``n`` states, ``m`` inputs, ``k = n (n + 1) / 2``
quadratic features. Every function takes and returns arrays and has no state, so
each law can be tested on hand-built inputs. numpy, not torch: nothing here needs autograd
(the networks are linear in their weights). These functions are the specification: the
learner runs their compiled twins in :mod:`stackelberg_irl._fast.laws` (loops in a fixed
order, so every run gets the same numbers whatever the batch size), tested equal to them.

The critic basis is the quadratic monomials ``phi(x) = [x_i x_j, i <= j]`` (the
paper's 6 terms for ``x`` in R^3), so ``V = W' phi(x) = x' P x`` with
``W = [P11, 2 P12, ..., P22, ...]`` (:func:`weights_to_matrix`).
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "actor_law",
    "bellman_error",
    "critic_law",
    "follower_policy",
    "gradient_times",
    "identifier_law",
    "leader_policy",
    "ls_critics",
    "matrix_to_weights",
    "quadratic_features",
    "quadratic_features_gradient",
    "running_costs",
    "weights_to_matrix",
]


_PAIRS: dict[int, tuple] = {}


def _pairs(n: int):
    """``(i, j, eye_i, eye_j)``: the index pairs ``i <= j`` row by row and the rows of I they select."""
    if n not in _PAIRS:
        i, j = np.triu_indices(n)
        eye = np.eye(n)
        _PAIRS[n] = (i, j, eye[i], eye[j])
    return _PAIRS[n]


def quadratic_features(x: np.ndarray) -> np.ndarray:
    """``phi(x)``: (..., n) -> (..., k), the monomials ``x_i x_j`` for ``i <= j`` row by row."""
    x = np.asarray(x, dtype=np.float64)
    i, j, _, _ = _pairs(x.shape[-1])
    return x[..., i] * x[..., j]


def quadratic_features_gradient(x: np.ndarray) -> np.ndarray:
    """``d phi / d x``: (B, n) -> (B, k, n); ``d(x_i x_j)/dx = x_j e_i + x_i e_j``."""
    x = np.asarray(x, dtype=np.float64)
    i, j, eye_i, eye_j = _pairs(x.shape[-1])
    return x[:, j, None] * eye_i + x[:, i, None] * eye_j


def weights_to_matrix(W: np.ndarray, n: int) -> np.ndarray:
    """(..., k) -> (..., n, n) symmetric ``P`` with ``W' phi(x) = x' P x``."""
    W = np.asarray(W, dtype=np.float64)
    i, j, _, _ = _pairs(n)
    P = np.zeros((*W.shape[:-1], n, n))
    half = np.where(i == j, 1.0, 0.5)
    P[..., i, j] = W * half
    P[..., j, i] = W * half
    return P


def matrix_to_weights(P: np.ndarray) -> np.ndarray:
    """(..., n, n) -> (..., k): the inverse of :func:`weights_to_matrix` on symmetric ``P``."""
    P = np.asarray(P, dtype=np.float64)
    i, j, _, _ = _pairs(P.shape[-1])
    return P[..., i, j] * np.where(i == j, 1.0, 2.0)


def gradient_times(grad_phi: np.ndarray, W: np.ndarray) -> np.ndarray:
    """``dphi' W``: (B, k, n) and (B, k) -> (B, n), the gradient of ``W' phi``."""
    return np.einsum("bkn,bk->bn", grad_phi, W)


def bellman_error(W: np.ndarray, regressor: np.ndarray, cost_integral: np.ndarray, known=None) -> np.ndarray:
    """Interval Bellman error (the paper's eqs. 26 and 34, integral form over ``[t - Delta, t]``).

    ``e = W' (phi(t) - phi(t - Delta) - int dphi g (tau - pi)) + int r (+ known)``, where the
    regressor already holds the off-policy correction ``- int dphi g (tau - pi) dt`` (zero when
    the applied input is the target policy). ``known`` is the change of a known part of the value
    over the interval (the leader's decomposition, eq. 31), corrected the same way. No drift
    ``f`` appears: that is what makes the method integral RL. Shapes (B, k), (B, k), (B,).
    """
    e = (W * regressor).sum(-1) + cost_integral
    return e if known is None else e + known


def critic_law(W: np.ndarray, regressor: np.ndarray, error: np.ndarray, gain) -> np.ndarray:
    """Normalized-gradient critic law, the paper's eqs. 29 and 37:
    ``W_dot = -k_c * dPhi / (1 + dPhi' dPhi)^2 * e``. Returns ``W_dot`` (B, k)."""
    norm = 1.0 + (regressor * regressor).sum(-1, keepdims=True)
    return -gain * regressor / (norm * norm) * error[..., None]


def actor_law(Wa: np.ndarray, Wc: np.ndarray, gain, leak=0.0) -> np.ndarray:
    """Actor law ``Wa_dot = -k_a (Wa - Wc) - k_a2 Wa``.

    The paper's eq. 38 is partly illegible; this is the standard actor-follows-critic
    form (Vamvoudakis and Lewis 2010) without the stabilizing D-term, with an optional
    leakage ``k_a2`` (default 0). Returns ``Wa_dot``.
    """
    return -gain * (Wa - Wc) - leak * Wa


def _value_gradient_times_g(grad_phi, g, Wa, known_grad=None) -> np.ndarray:
    """``(dphi' Wa + known_grad)' g`` per run, in row form (B, m); ``g`` (B, n, m) or (n, m)."""
    dV = gradient_times(grad_phi, Wa)
    if known_grad is not None:
        dV = dV + known_grad
    return np.einsum("bn,bnm->bm", dV, np.broadcast_to(g, (grad_phi.shape[0], *np.shape(g)[-2:])))


def follower_policy(grad_phi, g, Wa, G_inv, cross, u, known_grad=None) -> np.ndarray:
    """The follower's response, the paper's eq. 11: ``w = -1/2 G^-1 (g' dV1 + C' u)``.

    ``grad_phi`` (B, k, n), ``g`` (B, n, m) or (n, m), ``Wa`` (B, k), ``G_inv`` and ``cross``
    (m, m), ``u`` (B, m) the leader's input, ``dV1 = dphi' Wa (+ known_grad)``.
    """
    a = _value_gradient_times_g(grad_phi, g, Wa, known_grad) + u @ cross
    return -0.5 * a @ G_inv.T


def leader_policy(grad_phi, g, Wa, R_inv, anticipation=None, known_grad=None, gain=None, x=None) -> np.ndarray:
    """The leader's input from ``dV2 = dphi' Wa (+ known_grad)``.

    ``nash`` (``anticipation=None``): the paper's eq. 15, ``u = -1/2 R^-1 g' dV2``.
    ``stackelberg``: ``u = -1/2 R^-1 (I + T)' g' dV2`` with the follower's reaction slope
    ``T = -1/2 G^-1 C'`` (docs/method.md section 3: eq. 15 omits ``(I + T)'``), ``anticipation = I + T``.
    ``commitment`` (``gain`` (B, m, n) given, with the state ``x``): a direct linear law
    ``u = gain x - 1/2 R^-1 g' known_grad`` (the actor ``Wa`` is not used).
    """
    if gain is not None:
        Wa = np.zeros_like(Wa)
    a = _value_gradient_times_g(grad_phi, g, Wa, known_grad)
    if anticipation is not None:
        a = a @ anticipation
    u = -0.5 * a @ R_inv.T
    return u if gain is None else u + np.einsum("bmn,bn->bm", gain, x)


def running_costs(x, u, w, Q, R, G, C, Q1=None):
    """The paper's costs per run (eqs. 6-7, Pi off): ``r1 = w' G w + u' C w - x' Q1 x`` (follower) and
    ``r2 = x' Q x + u' R u`` (leader); ``x`` (B, n), ``u``, ``w`` (B, m); ``Q1`` the follower's state weight
    (default ``Q``, the paper's). Returns ``(r1, r2)``."""

    def form(a, M, b):
        return np.einsum("bi,ij,bj->b", a, M, b)

    xq = form(x, Q, x)
    x1 = xq if Q1 is None else form(x, Q1, x)
    return form(w, G, w) + form(u, C, w) - x1, xq + form(u, R, u)


def identifier_law(sigma, residual, Wf, gain, leak) -> np.ndarray:
    """Identifier weights ``Wf_dot = Gamma_f [sigma (theta - theta_hat)' / (1 + sigma' sigma) - kappa Wf]``.

    The paper plots this network's weight norm (Fig. 5) but its law is illegible; this
    is the standard sigma-modification law (Ioannou and Sun 1996) with the normalized
    gradient (as in the critic laws), which keeps the adaptation rate bounded when the
    features are large (the paper's initial velocity error is about 8 m/s).
    ``sigma`` (B, p), residual (B, n), ``Wf`` (B, p, n).
    """
    norm = 1.0 + (sigma * sigma).sum(-1)
    return gain * (sigma[:, :, None] * residual[:, None, :] / norm[:, None, None] - leak * Wf)


def monotone(W_new, actor, kept, phi, runs):
    """``IRLConfig.ls_monotone``, policy iteration's own evidence: ``W_new`` (B, k) evaluates the leader's
    ``actor``, which improved on the kept policy ``kept = (value, actor)`` (None before the first evaluation).
    Exact policy iteration never raises the value (Vrabie and Lewis 2009), so a run (of the mask ``runs``)
    whose new value is higher than the kept one on average over the window's interval starts (features
    ``phi`` (B, N, k)) reverts: its critic to the kept value, and (the caller) its actor to the kept actor.
    Returns ``(critics, reverted (B,), kept)``; ``kept`` takes the other runs' new value and actor."""
    if kept is None:
        return W_new, np.zeros(len(W_new), dtype=bool), (W_new.copy(), actor.copy())
    kept_c, kept_a = kept
    worse = np.zeros(len(W_new), dtype=bool)
    rose = (phi[runs] @ W_new[runs][:, :, None]).mean(axis=(1, 2)) > (phi[runs] @ kept_c[runs][:, :, None]).mean(
        axis=(1, 2)
    )
    worse[runs] = rose
    W = W_new.copy()
    W[worse] = kept_c[worse]
    keep = ~worse
    kept_c[keep], kept_a[keep] = W[keep], actor[keep]
    return W, worse, kept


def ls_critics(reg, b1, b2, prev1, prev2, ridge: float):
    """Both critics of every run from its stacked interval equations ``reg W = b`` ((B, N, k), (B, N)):
    least squares, or with ``ridge`` > 0 Tikhonov-regularized toward the previous critics ``prev1``,
    ``prev2`` (B, k), ``min |reg W - b|^2 + lam |W - prev|^2``, ``lam = ridge * s_max^2`` (``s_max`` the
    regressor's largest singular value): directions the data do not excite keep their old value.
    The ridge solves are one stacked LAPACK call over the runs (each run's numbers its own).
    Data that are not finite (a run that blew up) give NaN weights. Returns ``(W1c, W2c, s)``, ``s``
    (B, k) the regressors' singular values, descending (NaN for a run whose data are not finite)."""
    B, _, k = reg.shape
    ok = np.isfinite(reg).all(axis=(1, 2)) & np.isfinite(b1).all(axis=1) & np.isfinite(b2).all(axis=1)
    W1c, W2c, s = np.full((B, k), np.nan), np.full((B, k), np.nan), np.full((B, k), np.nan)
    if not ok.any():
        return W1c, W2c, s
    A, rhs = reg[ok], np.stack([b1[ok], b2[ok]], axis=2)  # (b, N, k), (b, N, 2)
    s[ok] = np.linalg.svd(A, compute_uv=False)
    if ridge == 0.0:
        sol = np.stack([np.linalg.lstsq(a, r, rcond=None)[0] for a, r in zip(A, rhs)])
    else:
        lam = ridge * s[ok, 0] ** 2  # (b,)
        prev = np.stack([prev1[ok], prev2[ok]], axis=2)  # (b, k, 2)
        sol = prev.copy()  # no data at all (an all-zero regressor): the old values
        pos = lam > 0.0
        if pos.any():
            A, rhs, lam = A[pos], rhs[pos], lam[pos]
            At = A.transpose(0, 2, 1)
            normal = At @ A + lam[:, None, None] * np.eye(k)
            sol[pos] = np.linalg.solve(normal, At @ rhs + lam[:, None, None] * prev[pos])
    W1c[ok], W2c[ok] = sol[:, :, 0], sol[:, :, 1]
    return W1c, W2c, s

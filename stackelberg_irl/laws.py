"""Basis functions and update laws as pure array functions (numpy float64, batch axis first).

Notation: ``B`` independent runs, ``n`` states, ``m`` inputs, ``k = n (n + 1) / 2``
quadratic features. Every function takes and returns arrays and has no state, so
each law can be tested on hand-built inputs. numpy, not torch: the laws run once per
simulator step on arrays of a few numbers per run, where a torch call costs 2-15 us of
overhead against numpy's 0.5-2 us (measured; ``README.md``, section Speed), and nothing
here needs autograd (the networks are linear in their weights). Small contractions are
written as broadcast products and sums, which give every run the same numbers whatever
the batch size.

The critic basis is the quadratic monomials ``phi(x) = [x_i x_j, i <= j]`` (the
paper's 6 terms for ``x`` in R^3), so ``V = W' phi(x) = x' P x`` with
``W = [P11, 2 P12, ..., P22, ...]`` (:func:`weights_to_matrix`).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from usv_envs._fast import batch_kernel

__all__ = [
    "actor_law",
    "bellman_error",
    "critic_law",
    "follower_policy",
    "gradient_times",
    "identifier_law",
    "identifier_row",
    "interval_accumulate",
    "leader_policy",
    "matrix_to_weights",
    "quadratic_features",
    "quadratic_features_gradient",
    "row_times",
    "running_costs",
    "sample_terms",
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


@njit(cache=True)
def _features(x):
    B, n = x.shape
    phi = np.empty((B, n * (n + 1) // 2))
    for b in range(B):
        p = 0
        for i in range(n):
            for j in range(i, n):
                phi[b, p] = x[b, i] * x[b, j]
                p += 1
    return phi


@njit(cache=True)
def _features_gradient(x):
    B, n = x.shape
    gp = np.zeros((B, n * (n + 1) // 2, n))
    for b in range(B):
        p = 0
        for i in range(n):
            for j in range(i, n):
                # d(x_i x_j)/dx = x_j e_i + x_i e_j
                gp[b, p, i] += x[b, j]
                gp[b, p, j] += x[b, i]
                p += 1
    return gp


def quadratic_features(x: np.ndarray) -> np.ndarray:
    """``phi(x)``: (B, n) -> (B, k), the monomials ``x_i x_j`` for ``i <= j`` row by row."""
    return _features(np.asarray(x, dtype=np.float64).reshape(-1, np.shape(x)[-1])).reshape(*np.shape(x)[:-1], -1)


def quadratic_features_gradient(x: np.ndarray) -> np.ndarray:
    """``d phi / d x``: (B, n) -> (B, k, n)."""
    return _features_gradient(np.asarray(x, dtype=np.float64))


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


@njit(cache=True)
def gradient_times(grad_phi: np.ndarray, W: np.ndarray) -> np.ndarray:
    """``dphi' W``: (B, k, n) and (B, k) -> (B, n), the gradient of ``W' phi``."""
    B, k, n = grad_phi.shape
    out = np.zeros((B, n))
    for b in range(B):
        for p in range(k):
            w = W[b, p]
            for i in range(n):
                out[b, i] += grad_phi[b, p, i] * w
    return out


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


@njit(cache=True, inline="always")
def row_times(v, M, out):
    """``out = v @ M`` for one row (a fixed order of sums: the same numbers in any batch)."""
    for j in range(M.shape[1]):
        out[j] = 0.0
    for i in range(M.shape[0]):
        for j in range(M.shape[1]):
            out[j] += v[i] * M[i, j]


# The row kernels take whole batch arrays and a row index (not one row's views: making views costs
# more than these 3x3 sums in a compiled loop).


@njit(cache=True)
def _dphi_g_row(gp, g3, kg, has_kg, r, gpg, kgg, o):
    """Run ``r``: ``gpg[o] = dphi g`` (k, m) and ``kgg[o] = kg @ g`` (m,) (``g3`` shared by every run
    when it has one row); the fixed order of sums every policy below uses, so a batch and a run
    alone give the same numbers."""
    _, k, n = gp.shape
    m = g3.shape[2]
    gi = r if g3.shape[0] > 1 else 0
    for p in range(k):
        for j in range(m):
            acc = 0.0
            for i in range(n):
                acc += gp[r, p, i] * g3[gi, i, j]
            gpg[o, p, j] = acc
    if has_kg:
        ki = r if kg.shape[0] > 1 else 0
        for j in range(m):
            acc = 0.0
            for i in range(n):
                acc += kg[ki, i] * g3[gi, i, j]
            kgg[o, j] = acc


@njit(cache=True)
def _policy_row(gpg, o, Wa, r, kgg, has_kg, A, has_A, Rinv_t, u_cross, cross, has_cross, K, x, has_gain, out, a, b):
    """Run ``r``: ``out[r] = -1/2 ((Wa' dphi g + kg g) [@ A] [+ u @ cross]) @ Rinv_t`` (``gpg[o]``,
    ``kgg[o]`` from :func:`_dphi_g_row`; scratch ``a``, ``b``). With ``has_gain`` the actor's term
    ``Wa' dphi g`` is replaced by a direct linear law: ``out[r] = K[r] x[r] - 1/2 (kg g [@ A]) @ Rinv_t``."""
    _, k, m = gpg.shape
    for j in range(m):
        acc = 0.0
        if not has_gain:
            for p in range(k):
                acc += Wa[r, p] * gpg[o, p, j]
        a[j] = acc + kgg[o, j] if has_kg else acc
    if has_A:
        for j in range(m):
            acc = 0.0
            for i in range(m):
                acc += a[i] * A[i, j]
            b[j] = acc
        for j in range(m):
            a[j] = b[j]
    if has_cross:
        for j in range(m):
            acc = 0.0
            for i in range(m):
                acc += u_cross[r, i] * cross[i, j]
            a[j] += acc
    for j in range(m):
        acc = 0.0
        for i in range(m):
            acc += a[i] * Rinv_t[i, j]
        out[r, j] = -0.5 * acc
    if has_gain:
        for j in range(m):
            acc = 0.0
            for i in range(x.shape[1]):
                acc += K[r, j, i] * x[r, i]
            out[r, j] += acc


NONE3 = np.zeros((1, 1, 1))  # placeholders for absent arguments of the compiled kernels
NONE2 = np.zeros((1, 1))


@njit(cache=True)
def _policy(gp, g3, Wa, kg, has_kg, A, has_A, Rinv_t, u_cross, cross, has_cross, K, x, has_gain):
    """:func:`_policy_row` for each run (``g3`` (B, n, m), or (1, n, m) for every run)."""
    B, k, n = gp.shape
    m = g3.shape[2]
    out = np.empty((B, m))
    gpg, kgg, a, b = np.empty((1, k, m)), np.empty((1, m)), np.empty(m), np.empty(m)
    for r in range(B):
        _dphi_g_row(gp, g3, kg, has_kg, r, gpg, kgg, 0)
        _policy_row(gpg, 0, Wa, r, kgg, has_kg, A, has_A, Rinv_t, u_cross, cross, has_cross, K, x, has_gain, out,
                    a, b)  # fmt: skip
    return out


def _g3(g, B):
    """``g`` as (B, n, m), or (1, n, m) shared by every run (a view, no copy)."""
    return g if g.ndim == 3 else g[None]


def follower_policy(grad_phi, g, Wa, G_inv, cross, u, known_grad=None) -> np.ndarray:
    """The follower's response, the paper's eq. 11: ``w = -1/2 G^-1 (g' dV1 + C' u)``.

    ``grad_phi`` (B, k, n), ``g`` (B, n, m) or (n, m), ``Wa`` (B, k), ``G_inv`` and ``cross``
    (m, m), ``u`` (B, m) the leader's input, ``dV1 = dphi' Wa (+ known_grad)``.
    """
    B = grad_phi.shape[0]
    kg = NONE2 if known_grad is None else known_grad
    return _policy(grad_phi, _g3(g, B), Wa, kg, known_grad is not None, NONE2, False, G_inv.T, u, cross, True, NONE3,
                   NONE2, False)  # fmt: skip


def leader_policy(grad_phi, g, Wa, R_inv, anticipation=None, known_grad=None, gain=None, x=None) -> np.ndarray:
    """The leader's input from ``dV2 = dphi' Wa (+ known_grad)``.

    ``nash`` (``anticipation=None``): the paper's eq. 15, ``u = -1/2 R^-1 g' dV2``.
    ``stackelberg``: ``u = -1/2 R^-1 (I + T)' g' dV2`` with the follower's reaction slope
    ``T = -1/2 G^-1 C'`` (method.md section 3: eq. 15 omits ``(I + T)'``).
    ``commitment`` (``gain`` (B, m, n) given, with the state ``x``): a direct linear law
    ``u = gain x - 1/2 R^-1 g' known_grad`` (the actor ``Wa`` is not used).
    """
    B = grad_phi.shape[0]
    kg = NONE2 if known_grad is None else known_grad
    A = NONE2 if anticipation is None else anticipation  # (I + T)' g' dV, in row form
    has_gain = gain is not None
    return _policy(grad_phi, _g3(g, B), Wa, kg, known_grad is not None, A, anticipation is not None, R_inv.T,
                   NONE2, NONE2, False, gain if has_gain else NONE3, x if has_gain else NONE2, has_gain)  # fmt: skip


@njit(cache=True, inline="always")
def _costs_row(x, u, w, r, Q, R, G, C):
    """Run ``r``'s costs (batch arrays and a row index, like the policy rows)."""
    xq, ww, uw, uu = 0.0, 0.0, 0.0, 0.0
    for i in range(x.shape[1]):
        for j in range(x.shape[1]):
            xq += x[r, i] * Q[i, j] * x[r, j]
    for i in range(u.shape[1]):
        for j in range(u.shape[1]):
            ww += w[r, i] * G[i, j] * w[r, j]
            uw += u[r, i] * C[i, j] * w[r, j]
            uu += u[r, i] * R[i, j] * u[r, j]
    return ww + uw - xq, xq + uu


@njit(cache=True)
def running_costs(x, u, w, Q, R, G, C):
    """The paper's costs per run (eqs. 6-7, Pi off): ``r1 = w' G w + u' C w - x' Q x`` (follower) and
    ``r2 = x' Q x + u' R u`` (leader); ``x`` (B, n), ``u``, ``w`` (B, m). Returns ``(r1, r2)``."""
    B = x.shape[0]
    r1, r2 = np.empty(B), np.empty(B)
    for b in range(B):
        r1[b], r2[b] = _costs_row(x, u, w, b, Q, R, G, C)
    return r1, r2


def _sample_terms(x, g3, W1a, W2a, kg, has_kg, A, has_A, Rinv_t, Ginv_t, C, Q, R, G, K, has_gain):
    """Everything the learner needs at one sample, per run, in one pass: ``phi(x)``, ``dphi(x)``, the
    leader's input ``u`` (:func:`leader_policy`; ``K`` its direct gain when ``has_gain``), the
    follower's response ``w`` to it (:func:`follower_policy`), the costs (:func:`running_costs`),
    ``dphi g`` and ``kg @ g``. The runs are independent (``prange``: the parallel build splits them over
    threads, each run's arithmetic unchanged)."""
    B, n = x.shape
    k = n * (n + 1) // 2
    m = g3.shape[2]
    phi = _features(x)
    gp = _features_gradient(x)
    u, w = np.empty((B, m)), np.empty((B, m))
    r1, r2 = np.empty(B), np.empty(B)
    gpg, kgg = np.empty((B, k, m)), np.empty((B, m))
    for rr in prange(B):
        r = np.int64(rr)  # prange's index is unsigned: the helpers' "r if ... else 0" needs one int type
        a, b = np.empty(m), np.empty(m)
        _dphi_g_row(gp, g3, kg, has_kg, r, gpg, kgg, r)
        _policy_row(gpg, r, W2a, r, kgg, has_kg, A, has_A, Rinv_t, u, C, False, K, x, has_gain, u, a, b)
        _policy_row(gpg, r, W1a, r, kgg, False, A, False, Ginv_t, u, C, True, K, x, False, w, a, b)
        r1[r], r2[r] = _costs_row(x, u, w, r, Q, R, G, C)
    return phi, gp, u, w, r1, r2, gpg, kgg


sample_terms = batch_kernel(_sample_terms)


def identifier_law(sigma, residual, Wf, gain, leak) -> np.ndarray:
    """Identifier weights ``Wf_dot = Gamma_f [sigma (theta - theta_hat)' / (1 + sigma' sigma) - kappa Wf]``.

    The paper plots this network's weight norm (Fig. 5) but its law is illegible; this
    is the standard sigma-modification law (Ioannou and Sun 1996) with the normalized
    gradient (as in the critic laws), which keeps the adaptation rate bounded when the
    features are large (the paper's initial velocity error is about 8 m/s).
    ``sigma`` (B, p), residual (B, n), ``Wf`` (B, p, n).
    """
    return _identifier(sigma, residual, Wf, float(gain), float(leak))


@njit(cache=True)
def _identifier(sigma, residual, Wf, gain, leak):
    B, p = sigma.shape
    out = np.empty((B, p, residual.shape[1]))
    for b in range(B):
        identifier_row(sigma[b], residual[b], Wf[b], gain, leak, out[b])
    return out


@njit(cache=True)
def identifier_row(sigma, residual, Wf, gain, leak, out):
    """:func:`identifier_law` for one run into ``out`` (p, n)."""
    norm = 1.0
    for i in range(sigma.shape[0]):
        norm += sigma[i] * sigma[i]
    for i in range(sigma.shape[0]):
        for j in range(residual.shape[0]):
            out[i, j] = gain * (sigma[i] * residual[j] / norm - leak * Wf[i, j])


@njit(cache=True)
def interval_accumulate(corr, r1, r2, kcorr, gpg_a, gpg_b, pi_a, pi_b, tau, r1_a, r1_b, r2_a, r2_b, kg_a, kg_b,
                        has_kg, h):  # fmt: skip
    """One step's trapezoid into an interval's integrals, per run, in place: the off-policy correction
    ``int dphi g (tau - pi)``, the costs ``int r1``, ``int r2`` and the known part's ``int kg (tau - pi)``
    (``h = dt / 2``)."""
    B, k, m = gpg_a.shape
    for b in range(B):
        for p in range(k):
            ca, cb = 0.0, 0.0
            for j in range(m):
                ca += gpg_a[b, p, j] * (tau[b, j] - pi_a[b, j])
                cb += gpg_b[b, p, j] * (tau[b, j] - pi_b[b, j])
            corr[b, p] += h * (ca + cb)
        r1[b] += h * (r1_a[b] + r1_b[b])
        r2[b] += h * (r2_a[b] + r2_b[b])
        if has_kg:
            ka, kb = 0.0, 0.0
            for j in range(m):
                ka += kg_a[b, j] * (tau[b, j] - pi_a[b, j])
                kb += kg_b[b, j] * (tau[b, j] - pi_b[b, j])
            kcorr[b] += h * (ka + kb)

"""The compiled laws of the learner: the same equations as :mod:`stackelberg_irl.laws`, as loops.

Each kernel here is tested equal to its readable numpy specification in :mod:`stackelberg_irl.laws`
(``tests/test_laws.py``: to 1e-12, the sums run in a fixed order of their own). The learner
(:class:`~stackelberg_irl.learner.StackelbergIRL`) calls these, never the specification, so a run's
numbers do not depend on the batch size or the build (serial or parallel).

An optional term (the known part's gradient, the stackelberg anticipation, the commitment gain) is
not a flag per call: :func:`learner_kernels` builds the kernels of one variant once (the learner's
constructor), its options frozen into the compiled code as constants (numba's on-disk cache keys
each variant by those constants). Absent arrays are passed as the placeholders :data:`NONE2` and
:data:`NONE3`, which a variant never reads.

The row kernels take whole batch arrays and a row index (not one row's views: making views costs
more than these 3x3 sums in a compiled loop).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit, prange

from usv_envs._fast import batch_kernel

__all__ = [
    "NONE2",
    "NONE3",
    "LearnerKernels",
    "features",
    "features_gradient",
    "gradient_times",
    "identifier",
    "identifier_row",
    "learner_kernels",
    "policy",
    "running_costs",
    "row_times",
]

NONE3 = np.zeros((1, 1, 1))  # the arrays a variant does not read (its option is off)
NONE2 = np.zeros((1, 1))


@njit(cache=True)
def features(x):
    """``phi(x)``: (B, n) -> (B, k), ``x_i x_j`` for ``i <= j`` row by row."""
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
def features_gradient(x):
    """``d phi / dx``: (B, n) -> (B, k, n)."""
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


@njit(cache=True)
def gradient_times(grad_phi, W):
    """``dphi' W``: (B, k, n) and (B, k) -> (B, n)."""
    B, k, n = grad_phi.shape
    out = np.zeros((B, n))
    for b in range(B):
        for p in range(k):
            w = W[b, p]
            for i in range(n):
                out[b, i] += grad_phi[b, p, i] * w
    return out


@njit(cache=True, inline="always")
def row_times(v, M, out):
    """``out = v @ M`` for one row (a fixed order of sums: the same numbers in any batch)."""
    for j in range(M.shape[1]):
        out[j] = 0.0
    for i in range(M.shape[0]):
        for j in range(M.shape[1]):
            out[j] += v[i] * M[i, j]


@njit(cache=True)
def identifier_row(sigma, residual, Wf, gain, leak, out):
    """The identifier law of one run into ``out`` (p, n): ``gain (sigma residual' / (1 + |sigma|^2) - leak Wf)``."""
    norm = 1.0
    for i in range(sigma.shape[0]):
        norm += sigma[i] * sigma[i]
    for i in range(sigma.shape[0]):
        for j in range(residual.shape[0]):
            out[i, j] = gain * (sigma[i] * residual[j] / norm - leak * Wf[i, j])


@njit(cache=True)
def identifier(sigma, residual, Wf, gain, leak):
    """:func:`identifier_row` for each run: (B, p), (B, n), (B, p, n) -> (B, p, n)."""
    B, p = sigma.shape
    out = np.empty((B, p, residual.shape[1]))
    for b in range(B):
        identifier_row(sigma[b], residual[b], Wf[b], gain, leak, out[b])
    return out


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


@njit(cache=True)
def policy(gp, g3, Wa, kg, has_kg, A, has_A, Rinv_t, u_cross, cross, has_cross, K, x, has_gain):
    """:func:`_policy_row` for each run (``g3`` (B, n, m), or (1, n, m) for every run): the leader's
    input (``has_cross`` off) or the follower's response to ``u_cross`` (``has_cross`` on)."""
    B, k, n = gp.shape
    m = g3.shape[2]
    out = np.empty((B, m))
    gpg, kgg, a, b = np.empty((1, k, m)), np.empty((1, m)), np.empty(m), np.empty(m)
    for r in range(B):
        _dphi_g_row(gp, g3, kg, has_kg, r, gpg, kgg, 0)
        _policy_row(gpg, 0, Wa, r, kgg, has_kg, A, has_A, Rinv_t, u_cross, cross, has_cross, K, x, has_gain, out, a, b)
    return out


@njit(cache=True, inline="always")
def _costs_row(x, u, w, r, Q, R, G, C, Q1):
    """Run ``r``'s costs ``(r1, r2)`` (batch arrays and a row index, like the policy rows); ``Q1`` the follower's
    state weight."""
    xq, x1, ww, uw, uu = 0.0, 0.0, 0.0, 0.0, 0.0
    for i in range(x.shape[1]):
        for j in range(x.shape[1]):
            xq += x[r, i] * Q[i, j] * x[r, j]
            x1 += x[r, i] * Q1[i, j] * x[r, j]
    for i in range(u.shape[1]):
        for j in range(u.shape[1]):
            ww += w[r, i] * G[i, j] * w[r, j]
            uw += u[r, i] * C[i, j] * w[r, j]
            uu += u[r, i] * R[i, j] * u[r, j]
    return ww + uw - x1, xq + uu


@njit(cache=True)
def running_costs(x, u, w, Q, R, G, C, Q1):
    """``(r1, r2)`` per run: ``r1 = w' G w + u' C w - x' Q1 x``, ``r2 = x' Q x + u' R u``."""
    B = x.shape[0]
    r1, r2 = np.empty(B), np.empty(B)
    for b in range(B):
        r1[b], r2[b] = _costs_row(x, u, w, b, Q, R, G, C, Q1)
    return r1, r2


class LearnerKernels(NamedTuple):
    """The compiled kernels of one learner variant (:func:`learner_kernels`).

    - ``sample(x, g3, W1a, W2a, kg, A, K, mats)`` -> ``(phi, dphi, u, w, r1, r2, dphi g, kg g)``, with
      ``mats = (Rinv_t, Ginv_t, C, Q, R, G, Q1)`` (``Q1`` the follower's state weight); ``.serial`` and
      ``.parallel`` builds;
    - ``policies(gp, g3, W1a, W2a, kg, A, K, x, mats)`` -> ``(u, w)``: the leader's input and the
      follower's response;
    - ``accumulate(corr, r1, r2, kcorr, a, b, tau, h)``: one step's trapezoid into an interval's integrals.
    """

    sample: object
    policies: object
    accumulate: object


_KERNELS: dict = {}


def learner_kernels(mode: str, known: bool) -> LearnerKernels:
    """The kernels of the learner's leader ``mode`` ("stackelberg": the leader anticipates the follower
    through ``A``; "nash"; "commitment": the leader's direct gain ``K``) with (``known``) or without a known
    value part's gradient ``kg``, built once per variant."""
    key = (mode, bool(known))
    if key not in _KERNELS:
        _KERNELS[key] = _build(mode == "stackelberg", mode == "commitment", bool(known))
    return _KERNELS[key]


def _build(has_A: bool, has_gain: bool, has_kg: bool) -> LearnerKernels:
    """The kernels of one variant: the options are the closure's constants, which numba compiles in."""

    def sample_terms(x, g3, W1a, W2a, kg, A, K, mats):
        """Everything the learner needs at one sample, per run, in one pass: ``phi(x)``, ``dphi(x)``, the
        leader's input ``u`` (``K`` its direct gain with the commitment leader), the follower's response
        ``w`` to it, the costs, ``dphi g`` and ``kg @ g``. The runs are independent (``prange``: the parallel
        build splits them over threads, each run's arithmetic unchanged)."""
        Rinv_t, Ginv_t, C, Q, R, G, Q1 = mats
        B, n = x.shape
        k = n * (n + 1) // 2
        m = g3.shape[2]
        phi = features(x)
        gp = features_gradient(x)
        u, w = np.empty((B, m)), np.empty((B, m))
        r1, r2 = np.empty(B), np.empty(B)
        gpg, kgg = np.empty((B, k, m)), np.empty((B, m))
        for rr in prange(B):
            r = np.int64(rr)  # prange's index is unsigned: the helpers' "r if ... else 0" needs one int type
            a, b = np.empty(m), np.empty(m)
            _dphi_g_row(gp, g3, kg, has_kg, r, gpg, kgg, r)
            _policy_row(gpg, r, W2a, r, kgg, has_kg, A, has_A, Rinv_t, u, C, False, K, x, has_gain, u, a, b)
            _policy_row(gpg, r, W1a, r, kgg, False, A, False, Ginv_t, u, C, True, K, x, False, w, a, b)
            r1[r], r2[r] = _costs_row(x, u, w, r, Q, R, G, C, Q1)
        return phi, gp, u, w, r1, r2, gpg, kgg

    def policies(gp, g3, W1a, W2a, kg, A, K, x, mats):
        """The leader's input and the follower's response to it, per run (the numbers of ``sample_terms``)."""
        Rinv_t, Ginv_t, C = mats[0], mats[1], mats[2]
        u = policy(gp, g3, W2a, kg, has_kg, A, has_A, Rinv_t, NONE2, NONE2, False, K, x, has_gain)
        w = policy(gp, g3, W1a, NONE2, False, NONE2, False, Ginv_t, u, C, True, NONE3, NONE2, False)
        return u, w

    def accumulate(corr, r1, r2, kcorr, a, b, tau, h):
        """One step's trapezoid into an interval's integrals, per run, in place: the off-policy correction
        ``int dphi g (tau - pi)``, the costs ``int r1``, ``int r2`` and (with a known part) its
        ``int kg (tau - pi)`` (``h = dt / 2``). ``a``, ``b``: the samples at the step's ends, each
        ``(gpg, pi, r1, r2, kgg)``."""
        gpg_a, pi_a, r1_a, r2_a, kg_a = a
        gpg_b, pi_b, r1_b, r2_b, kg_b = b
        B, k, m = gpg_a.shape
        for r in range(B):
            for p in range(k):
                ca, cb = 0.0, 0.0
                for j in range(m):
                    ca += gpg_a[r, p, j] * (tau[r, j] - pi_a[r, j])
                    cb += gpg_b[r, p, j] * (tau[r, j] - pi_b[r, j])
                corr[r, p] += h * (ca + cb)
            r1[r] += h * (r1_a[r] + r1_b[r])
            r2[r] += h * (r2_a[r] + r2_b[r])
            if has_kg:
                ka, kb = 0.0, 0.0
                for j in range(m):
                    ka += kg_a[r, j] * (tau[r, j] - pi_a[r, j])
                    kb += kg_b[r, j] * (tau[r, j] - pi_b[r, j])
                kcorr[r] += h * (ka + kb)

    return LearnerKernels(batch_kernel(sample_terms), njit(cache=True)(policies), njit(cache=True)(accumulate))

"""The tracking maths of :mod:`usv_envs.tracking`, compiled for one vessel's floats (inlined in kernels).

- :func:`errors`: ``e = eta - eta_d`` (heading wrapped to (-pi, pi]),
  ``nu_d = J(psi)' (-Gamma1 e + eta_d_dot)`` (the paper's eq. 4) and ``theta = nu - nu_d``.
- :func:`nu_d_dot`: the virtual control's derivative from the reference's second derivative.
- :func:`costs`: the paper's r1 (follower) and r2 (leader), eqs. 6-7.
- :func:`observation`: the 14 observation components (:data:`usv_envs.tracking.OBS_NAMES`).

``ref`` is a reference's nine components ``(x, y, psi, x', y', psi', x'', y'', psi'')``. A 3x3
weight ``W`` comes with a flag ``diag``: a diagonal weight is applied as ``W_ii a_i`` (no products
with its zeros).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .frames import body_to_earth, earth_to_body, wrap_angle

__all__ = ["apply", "costs", "errors", "errors_batch", "nu_d_dot", "observation"]


@njit(cache=True, inline="always")
def apply(W, diag, a, b, c):
    """``W [a, b, c]`` as three floats."""
    if diag:
        return W[0, 0] * a, W[1, 1] * b, W[2, 2] * c
    return (
        W[0, 0] * a + W[0, 1] * b + W[0, 2] * c,
        W[1, 0] * a + W[1, 1] * b + W[1, 2] * c,
        W[2, 0] * a + W[2, 1] * b + W[2, 2] * c,
    )


@njit(cache=True, inline="always")
def _form(W, x0, x1, x2, y0, y1, y2):
    """``x' W y`` for a full ``W``."""
    p, q, r = apply(W, False, y0, y1, y2)
    return x0 * p + x1 * q + x2 * r


@njit(cache=True, inline="always")
def errors(x, y, psi, u, v, r, ref, G1, g1diag):
    """``(e, nu_d, theta)`` as three 3-tuples; ``ref`` the reference's 9 components, ``G1`` Gamma1."""
    ex = x - ref[0]
    ey = y - ref[1]
    epsi = wrap_angle(psi - ref[2])
    c = math.cos(psi)
    s = math.sin(psi)
    g0, g1, g2 = apply(G1, g1diag, ex, ey, epsi)
    wx, wy, wr = ref[3] - g0, ref[4] - g1, ref[5] - g2  # -Gamma1 e + eta_d_dot
    nud = (*earth_to_body(c, s, wx, wy), wr)  # J(psi)' w
    return (ex, ey, epsi), nud, (u - nud[0], v - nud[1], r - nud[2])


@njit(cache=True, inline="always")
def nu_d_dot(x, y, psi, u, v, r, ref, G1, g1diag):
    """``nu_d_dot = J_dot' w + J' (-Gamma1 e_dot + eta_d_ddot)``, ``w = -Gamma1 e + eta_d_dot``,
    ``e_dot = J nu - eta_d_dot`` (docs/method.md section 2)."""
    e, _, _ = errors(x, y, psi, u, v, r, ref, G1, g1diag)
    c = math.cos(psi)
    s = math.sin(psi)
    g0, g1, g2 = apply(G1, g1diag, e[0], e[1], e[2])
    wx, wy = ref[3] - g0, ref[4] - g1
    vx, vy = body_to_earth(c, s, u, v)
    edx, edy, edp = vx - ref[3], vy - ref[4], r - ref[5]
    h0, h1, h2 = apply(G1, g1diag, edx, edy, edp)
    zx, zy, zr = ref[6] - h0, ref[7] - h1, ref[8] - h2
    # J_dot' w + J' z with J_dot' = r [[-s, c], [-c, -s]] (planar part), summed in this order
    return (r * (-s * wx + c * wy) + c * zx + s * zy, r * (-c * wx - s * wy) - s * zx + c * zy, zr)


@njit(cache=True, inline="always")
def costs(t0, t1, t2, e0, e1, e2, u0, u1, u2, w0, w1, w2, Q, R, G, Qe, diag):
    """``r1 = pi_rd' G pi_rd + pi_rc' R pi_rd - theta' Q theta`` (follower, eq. 6) and
    ``r2 = theta' Q theta + pi_rc' R pi_rc + e' Qe e`` (leader, eq. 7 without the optional Pi term, plus
    the scenario's tracking weight ``costs.Qe``, zero by default); ``diag``: all four weights diagonal."""
    if diag:
        q0, q1, q2 = Q[0, 0], Q[1, 1], Q[2, 2]
        p0, p1, p2 = R[0, 0], R[1, 1], R[2, 2]
        g0, g1, g2 = G[0, 0], G[1, 1], G[2, 2]
        tq = q0 * t0 * t0 + q1 * t1 * t1 + q2 * t2 * t2
        r1 = g0 * w0 * w0 + g1 * w1 * w1 + g2 * w2 * w2 + p0 * u0 * w0 + p1 * u1 * w1 + p2 * u2 * w2 - tq
        eq = Qe[0, 0] * e0 * e0 + Qe[1, 1] * e1 * e1 + Qe[2, 2] * e2 * e2
        return r1, tq + p0 * u0 * u0 + p1 * u1 * u1 + p2 * u2 * u2 + eq
    tq = _form(Q, t0, t1, t2, t0, t1, t2)
    r1 = _form(G, w0, w1, w2, w0, w1, w2) + _form(R, u0, u1, u2, w0, w1, w2) - tq
    return r1, tq + _form(R, u0, u1, u2, u0, u1, u2) + _form(Qe, e0, e1, e2, e0, e1, e2)


@njit(cache=True, inline="always")
def observation(out, e, theta, u, v, r, ref, psi):
    """Write the 14 observation components (:data:`OBS_NAMES`) into ``out``."""
    c = math.cos(psi)
    s = math.sin(psi)
    out[0], out[1], out[2] = e[0], e[1], e[2]
    out[3], out[4], out[5] = theta[0], theta[1], theta[2]
    out[6], out[7], out[8] = u, v, r
    out[9], out[10] = earth_to_body(c, s, ref[3], ref[4])
    out[11] = ref[5]
    out[12], out[13] = c, s


@njit(cache=True)
def errors_batch(X6, REF, G1, g1diag, which):
    """:func:`errors` (``which = 0``: rows e, nu_d, theta) or :func:`nu_d_dot` (``which = 1``: rows 0:3) of
    ``n`` vessels ``X6`` (6, n) at references ``REF`` (9, n): a (9, n) array."""
    n = X6.shape[1]
    out = np.empty((9, n))
    for i in range(n):
        if which == 0:
            e, nud, th = errors(X6[0, i], X6[1, i], X6[2, i], X6[3, i], X6[4, i], X6[5, i], REF[:, i], G1, g1diag)
            for j in range(3):
                out[j, i], out[3 + j, i], out[6 + j, i] = e[j], nud[j], th[j]
        else:
            d = nu_d_dot(X6[0, i], X6[1, i], X6[2, i], X6[3, i], X6[4, i], X6[5, i], REF[:, i], G1, g1diag)
            for j in range(3):
                out[j, i] = d[j]
    return out

"""Tracking maths as pure component-wise functions (one vessel on floats, a batch on arrays).

- :func:`tracking_errors`: ``e = eta - eta_d`` (heading wrapped to (-pi, pi]),
  ``nu_d = J(psi)' (-Gamma1 e + eta_d_dot)`` (the paper's eq. 4) and ``theta = nu - nu_d``.
- :func:`virtual_control_derivative`: ``nu_d_dot`` from the reference's second derivative.
- :func:`running_costs`: the paper's r1 (follower) and r2 (leader), eqs. 6-7.
- :func:`observation_vector`: the 14 observation components (:data:`OBS_NAMES`).

A reference's value at a time is its nine components ``(x, y, psi, x', y', psi', x'',
y'', psi'')`` (:mod:`usv_envs.references`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .frames import body_to_earth, cos_sin, earth_to_body, wrap_angle

__all__ = [
    "OBS_DIM",
    "OBS_NAMES",
    "Mat3",
    "observation_vector",
    "running_costs",
    "tracking_errors",
    "virtual_control_derivative",
]

OBS_NAMES = (
    "e_x", "e_y", "e_psi",
    "theta_u", "theta_v", "theta_r",
    "u", "v", "r",
    "u_ref", "v_ref", "r_ref",
    "cos_psi", "sin_psi",
)  # fmt: skip
OBS_DIM = len(OBS_NAMES)


class Mat3:
    """A constant 3x3 matrix applied to components (floats or arrays), with a fast path when diagonal."""

    def __init__(self, m: np.ndarray) -> None:
        m = np.asarray(m, dtype=float)
        self.diag = bool(np.all(m == np.diag(np.diag(m))))
        self.d = tuple(float(x) for x in np.diag(m))
        self.m = tuple(tuple(float(x) for x in row) for row in m)

    @classmethod
    def of(cls, m) -> Mat3:
        """``m`` itself if it is a :class:`Mat3`, else a new one."""
        return m if isinstance(m, Mat3) else cls(m)

    def apply(self, a, b, c):
        """``M [a, b, c]`` as three components."""
        if self.diag:
            d0, d1, d2 = self.d
            return d0 * a, d1 * b, d2 * c
        (m00, m01, m02), (m10, m11, m12), (m20, m21, m22) = self.m
        return (m00 * a + m01 * b + m02 * c, m10 * a + m11 * b + m12 * c, m20 * a + m21 * b + m22 * c)

    def form(self, x: Sequence, y: Sequence):
        """``x' M y``."""
        p, q, r = self.apply(y[0], y[1], y[2])
        return x[0] * p + x[1] * q + x[2] * r


def tracking_errors(eta: Sequence, nu: Sequence, ref: Sequence, gamma1: Mat3 | np.ndarray):
    """``(e, nu_d, theta)`` as 3-tuples; ``ref`` is a reference's 9 components."""
    g = Mat3.of(gamma1)
    x, y, psi = eta
    ex = x - ref[0]
    ey = y - ref[1]
    epsi = wrap_angle(psi - ref[2])
    c, s = cos_sin(psi)
    g0, g1, g2 = g.apply(ex, ey, epsi)
    wx, wy, wr = ref[3] - g0, ref[4] - g1, ref[5] - g2  # -Gamma1 e + eta_d_dot
    nud = (*earth_to_body(c, s, wx, wy), wr)
    theta = (nu[0] - nud[0], nu[1] - nud[1], nu[2] - nud[2])
    return (ex, ey, epsi), nud, theta


def virtual_control_derivative(eta: Sequence, nu: Sequence, ref: Sequence, gamma1: Mat3 | np.ndarray):
    """``nu_d_dot = J_dot' w + J' (-Gamma1 e_dot + eta_d_ddot)``, ``w = -Gamma1 e + eta_d_dot``,
    ``e_dot = J nu - eta_d_dot`` (method.md section 2)."""
    g = Mat3.of(gamma1)
    (ex, ey, epsi), _, _ = tracking_errors(eta, nu, ref, g)
    u, v, r = nu
    c, s = cos_sin(eta[2])
    g0, g1, g2 = g.apply(ex, ey, epsi)
    wx, wy = ref[3] - g0, ref[4] - g1
    vx, vy = body_to_earth(c, s, u, v)
    h0, h1, h2 = g.apply(vx - ref[3], vy - ref[4], r - ref[5])
    zx, zy, zr = ref[6] - h0, ref[7] - h1, ref[8] - h2
    # J_dot' w + J' z with J_dot' = r [[-s, c], [-c, -s]] (planar part), summed in this order
    return (
        r * (-s * wx + c * wy) + c * zx + s * zy,
        r * (-c * wx - s * wy) - s * zx + c * zy,
        zr,
    )


def running_costs(theta: Sequence, pi_rc: Sequence, pi_rd: Sequence, Q: Mat3, R: Mat3, G: Mat3):
    """``r1 = pi_rd' G pi_rd + pi_rc' R pi_rd - theta' Q theta`` (follower, eq. 6) and
    ``r2 = theta' Q theta + pi_rc' R pi_rc`` (leader, eq. 7, without the optional Pi term)."""
    if Q.diag and R.diag and G.diag:  # the usual case, written out (hot path of every env step)
        q0, q1, q2 = Q.d
        p0, p1, p2 = R.d
        g0, g1, g2 = G.d
        t0, t1, t2 = theta
        u0, u1, u2 = pi_rc
        w0, w1, w2 = pi_rd
        tq = q0 * t0 * t0 + q1 * t1 * t1 + q2 * t2 * t2
        r1 = g0 * w0 * w0 + g1 * w1 * w1 + g2 * w2 * w2 + p0 * u0 * w0 + p1 * u1 * w1 + p2 * u2 * w2 - tq
        return r1, tq + p0 * u0 * u0 + p1 * u1 * u1 + p2 * u2 * u2
    tq = Q.form(theta, theta)
    r1 = G.form(pi_rd, pi_rd) + R.form(pi_rc, pi_rd) - tq
    r2 = tq + R.form(pi_rc, pi_rc)
    return r1, r2


def observation_vector(e, theta, nu, ref, psi) -> list:
    """The 14 observation components (see :data:`OBS_NAMES`)."""
    c, s = cos_sin(psi)
    u_ref, v_ref = earth_to_body(c, s, ref[3], ref[4])
    return [e[0], e[1], e[2], theta[0], theta[1], theta[2], nu[0], nu[1], nu[2], u_ref, v_ref, ref[5], c, s]

"""The vessel model of :mod:`usv_envs.model`, compiled: the derivative and the integrators' kernels.

A vessel's state is a 6-tuple of floats ``s = (x, y, psi, u, v, r)``; what is held over a step is a
5-tuple ``f = (X, Y, N, V_x, V_y)`` (the total body-frame force and the earth-frame current); ``k``
is the coefficient array of :class:`usv_envs.vessel.DynamicsCoefficients`, read through the layout
:data:`COEF`. The equations are those of :func:`usv_envs.model.vessel_derivative` with ``M^-1``
precomputed and the matrix products written out (tested to 1e-12: the order of the operations
differs from the matrix form).

An integrator's kernel ``step(s, f, k, h) -> s`` is one step of its method (:func:`euler_step`,
:func:`rk4_step`; named by :data:`usv_envs.dynamics.INTEGRATORS`); :func:`integrator_kernels` builds
from it the compiled ``integrate`` (``substeps`` steps over ``dt``) and ``vessels`` (``n`` vessels).
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
from numba import njit

from ..vessel import DynamicsCoefficients
from .batch import binding_name, specialize
from .frames import body_to_earth, earth_to_body
from .layout import layout

__all__ = [
    "COEF",
    "coriolis_damping_force",
    "coriolis_damping_terms",
    "derivative",
    "derivatives",
    "euler_step",
    "integrator_kernels",
    "rk4_step",
]

COEF = layout("Coefficients", **dict.fromkeys(DynamicsCoefficients._fields, 1))


@njit(cache=True, inline="always")
def coriolis_damping_terms(u, v, r, ur, vr, k):
    """``c13, c23`` of ``C(nu)`` (absolute velocity) and ``d11, d22, d23, d32, d33`` of ``D(nu_r)``."""
    au = abs(ur)
    av = abs(vr)
    ar = abs(r)
    return (
        -k[COEF.m22] * v - k[COEF.m23] * r,
        k[COEF.m11] * u,
        k[COEF.a0] + k[COEF.a1] * au + k[COEF.a2] * ur * ur,
        k[COEF.b220] + k[COEF.b221] * av + k[COEF.b222] * ar,
        k[COEF.b230] + k[COEF.b231] * av + k[COEF.b232] * ar,
        k[COEF.b320] + k[COEF.b321] * av + k[COEF.b322] * ar,
        k[COEF.b330] + k[COEF.b331] * av + k[COEF.b332] * ar,
    )


@njit(cache=True)
def coriolis_damping_force(u, v, r, k):
    """``C(nu) nu + D(nu) nu`` of a vessel without current (a controller's nominal model), 3 floats."""
    c13, c23, d11, d22, d23, d32, d33 = coriolis_damping_terms(u, v, r, u, v, k)
    return c13 * r + d11 * u, c23 * r + d22 * v + d23 * r, -c13 * u - c23 * v + d32 * v + d33 * r


@njit(cache=True, inline="always")
def derivative(s, f, k):
    """``(eta_dot, nu_dot)`` of one vessel as a 6-tuple (module docstring). A zero current gives
    ``nu_r = nu`` exactly."""
    x, y, psi, u, v, r = s
    X, Y, N, vcx, vcy = f
    c = math.cos(psi)
    sn = math.sin(psi)
    vcu, vcv = earth_to_body(c, sn, vcx, vcy)
    ur = u - vcu  # nu_r = nu - J(psi)' [V_x, V_y, 0]
    vr = v - vcv
    c13, c23, d11, d22, d23, d32, d33 = coriolis_damping_terms(u, v, r, ur, vr, k)
    fx = X - c13 * r - d11 * ur
    fy = Y - c23 * r - d22 * vr - d23 * r
    fn = N + c13 * u + c23 * v - d32 * vr - d33 * r
    xd, yd = body_to_earth(c, sn, u, v)
    return (xd, yd, r, k[COEF.i11] * fx, k[COEF.i22] * fy + k[COEF.i23] * fn, k[COEF.i32] * fy + k[COEF.i33] * fn)


@njit(cache=True)
def derivatives(X6, F5, k):
    """:func:`derivative` of ``n`` vessels: states ``X6`` (6, n) and held inputs ``F5`` (5, n) -> (6, n)."""
    n = X6.shape[1]
    out = np.empty((6, n))
    for i in range(n):
        s = (X6[0, i], X6[1, i], X6[2, i], X6[3, i], X6[4, i], X6[5, i])
        d = derivative(s, (F5[0, i], F5[1, i], F5[2, i], F5[3, i], F5[4, i]), k)
        for j in range(6):
            out[j, i] = d[j]
    return out


@njit(cache=True, inline="always")
def _axpy(s, h, a):
    """``s + h a`` on 6-tuples."""
    return (s[0] + h * a[0], s[1] + h * a[1], s[2] + h * a[2], s[3] + h * a[3], s[4] + h * a[4], s[5] + h * a[5])


@njit(cache=True)
def euler_step(s, f, k, h):
    """One explicit Euler step of ``h``: ``s + h x_dot(s)``."""
    return _axpy(s, h, derivative(s, f, k))


@njit(cache=True)
def rk4_step(s, f, k, h):
    """One classical Runge-Kutta step of ``h``: ``s + h/6 (k1 + 2 (k2 + k3) + k4)``."""
    hh = 0.5 * h
    a = derivative(s, f, k)
    b = derivative(_axpy(s, hh, a), f, k)
    c = derivative(_axpy(s, hh, b), f, k)
    d = derivative(_axpy(s, h, c), f, k)
    slope = (
        a[0] + 2.0 * (b[0] + c[0]) + d[0],
        a[1] + 2.0 * (b[1] + c[1]) + d[1],
        a[2] + 2.0 * (b[2] + c[2]) + d[2],
        a[3] + 2.0 * (b[3] + c[3]) + d[3],
        a[4] + 2.0 * (b[4] + c[4]) + d[4],
        a[5] + 2.0 * (b[5] + c[5]) + d[5],
    )
    return _axpy(s, h / 6.0, slope)


STEP = None  # the one-step kernel, bound per integrator by integrator_kernels (never compiled unbound)


def _integrate(s, f, k, dt, substeps):
    """``s`` advanced by ``dt`` with ``substeps`` steps of ``STEP`` (``f`` held over it)."""
    h = dt / substeps if substeps != 1 else dt
    for _ in range(substeps):
        s = STEP(s, f, k, h)
    return s


INTEGRATE = None  # the bound _integrate, in _vessels' copy


def _vessels(x, tau, current, k, dt, substeps):
    """``n`` vessels ``x`` (n, 6) advanced by ``dt`` under forces ``tau`` (n, 3) and currents (n, 2)
    held over it. Returns the new (n, 6) state."""
    n = x.shape[0]
    out = np.empty((n, 6))
    for i in range(n):
        s = (x[i, 0], x[i, 1], x[i, 2], x[i, 3], x[i, 4], x[i, 5])
        f = (tau[i, 0], tau[i, 1], tau[i, 2], current[i, 0], current[i, 1])
        s = INTEGRATE(s, f, k, dt, substeps)
        for j in range(6):
            out[i, j] = s[j]
    return out


_BUILT: dict = {}


def integrator_kernels(name: str, step) -> SimpleNamespace:
    """The compiled integration built from the one-step kernel ``step`` of integrator ``name`` (once per
    name): ``integrate(s, f, k, dt, substeps) -> s`` (one vessel, tuples) and ``vessels(x, tau, current,
    k, dt, substeps)`` (arrays). Built once per pair (name, kernel): an entry that reuses a name with
    another kernel gets its own build, never the first one's."""
    key = (name, step)
    if key not in _BUILT:
        suffix = f"{name}__{binding_name(step)}"
        integrate = njit(cache=True)(specialize(_integrate, suffix, STEP=step))
        vessels = njit(cache=True)(specialize(_vessels, suffix, INTEGRATE=integrate))
        _BUILT[key] = SimpleNamespace(name=name, step=step, integrate=integrate, vessels=vessels)
    return _BUILT[key]

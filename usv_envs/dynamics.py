"""The vessel's equations of motion and the integrators, as pure functions.

:func:`derivative` is the one copy of the equations, compiled with numba (a plain
Python loop over a vessel's floats made the simulator's step cost about 10 us and a
batch's 200-300 us at small batch sizes, numpy's per-call overhead; compiled, both are
a few microseconds). ``vessel_derivative(t, state, tau, params, current)`` is its
Python face for one vessel (six floats) or a batch (``(6, n)``); :func:`integrate_vessels`
advances ``n`` vessels with the same arithmetic as :func:`integrate` (tested bit for bit).

State ``[x, y, psi, u, v, r]`` (m, m, rad, m/s, m/s, rad/s); ``tau = [X, Y, N]``
(N, N, N m) is the total body-frame generalized force, held constant over a step.
An earth-fixed ocean current ``(V_x, V_y)`` (m/s) enters through the relative
velocity in the damping, ``D(nu_r) nu_r`` with ``nu_r = nu - J(psi)' [V_x, V_y, 0]``
(Fossen 2011, section 10.3; the Coriolis term keeps the absolute velocity, an
approximation that is exact for a current of zero).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numba import njit

from .frames import body_to_earth, earth_to_body
from .vessel import VesselParams

__all__ = [
    "INTEGRATORS",
    "Integrator",
    "derivative",
    "integrate",
    "integrate_one",
    "integrate_vessels",
    "integrator",
    "vessel_derivative",
]

Components = tuple  # six floats, or six arrays of shape (n,)


@njit(cache=True, inline="always")
def coriolis_damping_terms(u, v, r, ur, vr, k):
    """``c13, c23`` of ``C(nu)`` (absolute velocity) and ``d11, d22, d23, d32, d33`` of ``D(nu_r)``."""
    a0, a1, a2 = k[8], k[9], k[10]
    b220, b221, b222, b230, b231, b232 = k[11], k[12], k[13], k[14], k[15], k[16]
    b320, b321, b322, b330, b331, b332 = k[17], k[18], k[19], k[20], k[21], k[22]
    au = abs(ur)
    av = abs(vr)
    ar = abs(r)
    return (
        -k[1] * v - k[2] * r,
        k[0] * u,
        a0 + a1 * au + a2 * ur * ur,
        b220 + b221 * av + b222 * ar,
        b230 + b231 * av + b232 * ar,
        b320 + b321 * av + b322 * ar,
        b330 + b331 * av + b332 * ar,
    )


@njit(cache=True)
def coriolis_damping_force(u, v, r, k):
    """``C(nu) nu + D(nu) nu`` of a vessel without current (a controller's nominal model), 3 floats."""
    c13, c23, d11, d22, d23, d32, d33 = coriolis_damping_terms(u, v, r, u, v, k)
    return c13 * r + d11 * u, c23 * r + d22 * v + d23 * r, -c13 * u - c23 * v + d32 * v + d33 * r


@njit(cache=True, inline="always")
def derivative(x, y, psi, u, v, r, X, Y, N, vcx, vcy, k):
    """The equations for one vessel (floats; ``k`` the coefficient array of
    :class:`usv_envs.vessel.DynamicsCoefficients`): the six derivatives as a tuple.

    The one copy of the equations, compiled (numba); :func:`vessel_derivative` and
    :func:`integrate_vessels` call it. A zero current gives ``nu_r = nu`` exactly.
    """
    c = math.cos(psi)
    s = math.sin(psi)
    vcu, vcv = earth_to_body(c, s, vcx, vcy)
    ur = u - vcu  # nu_r = nu - J(psi)' [V_x, V_y, 0]
    vr = v - vcv
    i11, i22, i23, i32, i33 = k[3], k[4], k[5], k[6], k[7]
    c13, c23, d11, d22, d23, d32, d33 = coriolis_damping_terms(u, v, r, ur, vr, k)
    fx = X - c13 * r - d11 * ur
    fy = Y - c23 * r - d22 * vr - d23 * r
    fn = N + c13 * u + c23 * v - d32 * vr - d33 * r
    xd, yd = body_to_earth(c, s, u, v)
    return (xd, yd, r, i11 * fx, i22 * fy + i23 * fn, i32 * fy + i33 * fn)


@njit(cache=True)
def _derivatives(X6, T3, C2, k):
    n = X6.shape[1]
    out = np.empty((6, n))
    for i in range(n):
        d = derivative(X6[0, i], X6[1, i], X6[2, i], X6[3, i], X6[4, i], X6[5, i], T3[0, i], T3[1, i], T3[2, i],
                       C2[0, i], C2[1, i], k)  # fmt: skip
        for j in range(6):
            out[j, i] = d[j]
    return out


def vessel_derivative(
    t,
    state: Sequence,
    tau: Sequence,
    params: VesselParams,
    current: Sequence | None = None,
) -> Components:
    """d/dt [eta, nu] for ``M nu_dot + C(nu) nu + D(nu_r) nu_r = tau``, ``eta_dot = J(psi) nu``.

    One vessel (six floats in, six floats out) or a batch (six arrays of shape ``(n,)`` or a
    ``(6, n)`` array in, six arrays out), through the compiled :func:`derivative`. ``t`` is
    unused (the model is autonomous; time-varying forces arrive in ``tau``) and kept so the
    signature is the standard ``(t, x, u, params)``.
    """
    k = params.coefficients.array
    if isinstance(state[2], float):
        vcx, vcy = (0.0, 0.0) if current is None else (float(current[0]), float(current[1]))
        return derivative(*(float(a) for a in state), *(float(a) for a in tau), vcx, vcy, k)
    X6 = np.array([np.asarray(a, dtype=float) for a in state])
    n = X6.shape[1]
    T3 = np.array([np.broadcast_to(np.asarray(a, dtype=float), (n,)) for a in tau])
    C2 = (
        np.zeros((2, n))
        if current is None
        else np.array([np.broadcast_to(np.asarray(a, float), (n,)) for a in current])
    )
    return tuple(_derivatives(X6, T3, C2, k))


@njit(cache=True)
def integrate_one(s0, s1, s2, s3, s4, s5, X, Y, N, vcx, vcy, k, dt, substeps, method):
    """One vessel's state ``(s0..s5)`` advanced by ``dt`` under the force ``(X, Y, N)`` and the current
    ``(vcx, vcy)`` held over it: ``substeps`` steps of ``method`` (0: euler, 1: rk4; :data:`INTEGRATORS`),
    the same arithmetic as :func:`integrate` with :func:`vessel_derivative`. Returns the six new floats."""
    h = dt / substeps if substeps != 1 else dt
    hh = 0.5 * h
    h6 = h / 6.0
    for _ in range(substeps):
        a0, a1, a2, a3, a4, a5 = derivative(s0, s1, s2, s3, s4, s5, X, Y, N, vcx, vcy, k)
        if method == 0:
            s0, s1, s2, s3, s4, s5 = s0 + h * a0, s1 + h * a1, s2 + h * a2, s3 + h * a3, s4 + h * a4, s5 + h * a5
            continue
        b0, b1, b2, b3, b4, b5 = derivative(s0 + hh * a0, s1 + hh * a1, s2 + hh * a2, s3 + hh * a3, s4 + hh * a4,
                                            s5 + hh * a5, X, Y, N, vcx, vcy, k)  # fmt: skip
        c0, c1, c2, c3, c4, c5 = derivative(s0 + hh * b0, s1 + hh * b1, s2 + hh * b2, s3 + hh * b3, s4 + hh * b4,
                                            s5 + hh * b5, X, Y, N, vcx, vcy, k)  # fmt: skip
        d0, d1, d2, d3, d4, d5 = derivative(s0 + h * c0, s1 + h * c1, s2 + h * c2, s3 + h * c3, s4 + h * c4,
                                            s5 + h * c5, X, Y, N, vcx, vcy, k)  # fmt: skip
        s0 = s0 + h6 * (a0 + 2.0 * (b0 + c0) + d0)
        s1 = s1 + h6 * (a1 + 2.0 * (b1 + c1) + d1)
        s2 = s2 + h6 * (a2 + 2.0 * (b2 + c2) + d2)
        s3 = s3 + h6 * (a3 + 2.0 * (b3 + c3) + d3)
        s4 = s4 + h6 * (a4 + 2.0 * (b4 + c4) + d4)
        s5 = s5 + h6 * (a5 + 2.0 * (b5 + c5) + d5)
    return s0, s1, s2, s3, s4, s5


@njit(cache=True)
def integrate_vessels(x, tau, current, k, dt, substeps, method):
    """``n`` vessels (``x`` (n, 6)) advanced by ``dt`` under forces ``tau`` (n, 3) and currents (n, 2)
    held over it (:func:`integrate_one` per vessel). Returns the new (n, 6) state."""
    n = x.shape[0]
    out = np.empty((n, 6))
    for i in range(n):
        out[i, 0], out[i, 1], out[i, 2], out[i, 3], out[i, 4], out[i, 5] = integrate_one(
            x[i, 0], x[i, 1], x[i, 2], x[i, 3], x[i, 4], x[i, 5], tau[i, 0], tau[i, 1], tau[i, 2], current[i, 0],
            current[i, 1], k, dt, substeps, method,
        )  # fmt: skip
    return out


def _axpy(s: Sequence, h: float, k: Sequence) -> list:
    """``s + h k`` component-wise (unrolled for the six-component vessel state: 2.5x faster)."""
    if len(s) == 6:
        s0, s1, s2, s3, s4, s5 = s
        k0, k1, k2, k3, k4, k5 = k
        return [s0 + h * k0, s1 + h * k1, s2 + h * k2, s3 + h * k3, s4 + h * k4, s5 + h * k5]
    return [a + h * b for a, b in zip(s, k)]


def _euler(f: Callable, t, s: Sequence, h: float) -> list:
    return _axpy(s, h, f(t, s))


def _rk4(f: Callable, t, s: Sequence, h: float) -> list:
    hh = 0.5 * h
    k1 = f(t, s)
    k2 = f(t + hh, _axpy(s, hh, k1))
    k3 = f(t + hh, _axpy(s, hh, k2))
    k4 = f(t + h, _axpy(s, h, k3))
    return _axpy(s, h / 6.0, _rk4_slope(k1, k2, k3, k4))


def _rk4_slope(k1: Sequence, k2: Sequence, k3: Sequence, k4: Sequence) -> list:
    """``k1 + 2 (k2 + k3) + k4`` component-wise (unrolled for six components)."""
    if len(k1) == 6:
        a0, a1, a2, a3, a4, a5 = k1
        b0, b1, b2, b3, b4, b5 = k2
        c0, c1, c2, c3, c4, c5 = k3
        d0, d1, d2, d3, d4, d5 = k4
        return [
            a0 + 2.0 * (b0 + c0) + d0, a1 + 2.0 * (b1 + c1) + d1, a2 + 2.0 * (b2 + c2) + d2,
            a3 + 2.0 * (b3 + c3) + d3, a4 + 2.0 * (b4 + c4) + d4, a5 + 2.0 * (b5 + c5) + d5,
        ]  # fmt: skip
    return [a + 2.0 * (b + c) + d for a, b, c, d in zip(k1, k2, k3, k4)]


@dataclass(frozen=True)
class Integrator:
    """One explicit one-step method: ``step(f, t, state, h) -> state``; ``code`` selects the same
    method in :func:`integrate_vessels`."""

    name: str
    step: Callable
    order: int
    code: int


INTEGRATORS: dict[str, Integrator] = {
    "euler": Integrator("euler", _euler, 1, 0),
    "rk4": Integrator("rk4", _rk4, 4, 1),
}


def integrator(method: str | Integrator) -> Integrator:
    """The integrator named ``method`` (an :class:`Integrator` is returned as is)."""
    if isinstance(method, Integrator):
        return method
    try:
        return INTEGRATORS[method]
    except (KeyError, TypeError):
        raise ValueError(f"integrator.method must be one of {sorted(INTEGRATORS)}, got {method!r}") from None


def integrate(method: str | Integrator, f: Callable, t, state: Sequence, dt: float, substeps: int = 1) -> list:
    """Advance ``state`` by ``dt`` with ``substeps`` steps of ``method`` (a name or an :class:`Integrator`)."""
    step = integrator(method).step
    if substeps == 1:
        return step(f, t, state, dt)
    h = dt / substeps
    for i in range(substeps):
        state = step(f, t + i * h, state, h)
    return state

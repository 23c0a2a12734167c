"""The vessel's equations of motion and the integrators, as pure functions.

``vessel_derivative(t, state, tau, params, current)`` is the one copy of the
equations. Every environment, the vector env and the baselines call it. It works
on a single vessel (``state`` a sequence of six floats) or on a batch (six arrays
of shape ``(n,)``, or a ``(6, n)`` array): the component axis comes first.

State ``[x, y, psi, u, v, r]`` (m, m, rad, m/s, m/s, rad/s); ``tau = [X, Y, N]``
(N, N, N m) is the total body-frame generalized force, held constant over a step.
An earth-fixed ocean current ``(V_x, V_y)`` (m/s) enters through the relative
velocity in the damping, ``D(nu_r) nu_r`` with ``nu_r = nu - J(psi)' [V_x, V_y, 0]``
(Fossen 2011, section 10.3; the Coriolis term keeps the absolute velocity, an
approximation that is exact for a current of zero).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

from .frames import body_to_earth, cos_sin, earth_to_body
from .vessel import VesselParams

__all__ = ["INTEGRATORS", "Integrator", "integrate", "integrator", "vessel_derivative"]

Components = tuple  # six floats, or six arrays of shape (n,)


def vessel_derivative(
    t,
    state: Sequence,
    tau: Sequence,
    params: VesselParams,
    current: Sequence | None = None,
) -> Components:
    """d/dt [eta, nu] for ``M nu_dot + C(nu) nu + D(nu_r) nu_r = tau``, ``eta_dot = J(psi) nu``.

    ``t`` is unused (the model is autonomous; time-varying forces arrive in ``tau``)
    and kept so the signature is the standard ``(t, x, u, params)``.
    """
    x, y, psi, u, v, r = state
    X, Y, N = tau
    c, s = cos_sin(psi)
    if current is None:
        ur, vr = u, v
    else:
        vcu, vcv = earth_to_body(c, s, *current)
        ur = u - vcu
        vr = v - vcv
    k = params.coefficients
    m11, m22, m23 = k.mass
    i11, i22, i23, i32, i33 = k.inverse_mass
    a0, a1, a2 = k.surge
    (b220, b221, b222), (b230, b231, b232), (b320, b321, b322), (b330, b331, b332) = k.sway_yaw
    c13 = -m22 * v - m23 * r
    c23 = m11 * u
    au = abs(ur)
    av = abs(vr)
    ar = abs(r)
    d11 = a0 + a1 * au + a2 * ur * ur
    d22 = b220 + b221 * av + b222 * ar
    d23 = b230 + b231 * av + b232 * ar
    d32 = b320 + b321 * av + b322 * ar
    d33 = b330 + b331 * av + b332 * ar
    fx = X - c13 * r - d11 * ur
    fy = Y - c23 * r - d22 * vr - d23 * r
    fn = N + c13 * u + c23 * v - d32 * vr - d33 * r
    xd, yd = body_to_earth(c, s, u, v)
    return (
        xd,
        yd,
        r,
        i11 * fx,
        i22 * fy + i23 * fn,
        i32 * fy + i33 * fn,
    )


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
    """One explicit one-step method: ``step(f, t, state, h) -> state``."""

    name: str
    step: Callable
    order: int


INTEGRATORS: dict[str, Integrator] = {
    "euler": Integrator("euler", _euler, 1),
    "rk4": Integrator("rk4", _rk4, 4),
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

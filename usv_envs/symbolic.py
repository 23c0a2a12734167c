"""The vessel model, the tracking errors and the wave force as CasADi expressions, for optimal control.

The same equations as the numpy specification (:mod:`usv_envs.model`, :mod:`usv_envs.tracking`) and the
compiled kernels the simulator runs (:mod:`usv_envs._fast`), written once more on CasADi symbols so an
optimizer can differentiate them exactly (the optimum of an episode,
:mod:`stackelberg_irl.experiments.optimum`; the NMPC baseline, :mod:`baselines.nmpc`). Each function takes
and returns lists of scalar expressions (``casadi.SX`` or ``MX``, or floats), in the order of the kernels'
arithmetic; ``tests/test_symbolic.py`` checks them equal to the kernels to 1e-12 on random states.
The integrators are the specification's own steps (:data:`usv_envs.dynamics.INTEGRATORS`), which work on
any right-hand side, these expressions included.

CasADi (``casadi>=3.6``) is imported on first use: the simulator itself does not need it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from .dynamics import integrate
from .vessel import VesselParams

__all__ = ["casadi", "derivative", "step", "theta", "wave_coefficients", "wave_force"]


def casadi():
    """The ``casadi`` module, or a one-line error naming the missing dependency."""
    try:
        import casadi as ca
    except ImportError as exc:  # pragma: no cover - casadi is a dependency; this names it when absent
        raise ImportError("the optimal-control tools need CasADi: pip install 'casadi>=3.6'") from exc
    return ca


def derivative(x: Sequence, force: Sequence, current: Sequence, p: VesselParams, *, smooth: float = 0.0) -> list:
    """``[eta_dot, nu_dot]`` (6 expressions) of ``M nu_dot + C(nu) nu + D(nu_r) nu_r = force`` with
    ``eta_dot = J(psi) nu`` (:func:`usv_envs.model.vessel_derivative`): ``x`` the 6 state components,
    ``force`` the 3 body-frame forces, ``current`` the earth-frame ``(V_x, V_y)``. ``smooth > 0`` replaces
    the damping's ``|w|`` by ``sqrt(w^2 + smooth^2)`` (a Newton solver cycles on the kink of ``|w|`` at
    ``w = 0``; every damping term multiplies it by a velocity, so the force changes by at most
    ``smooth`` times a coefficient times that velocity)."""
    ca = casadi()
    k = p.coefficients
    _, _, psi, u, v, r = x
    X, Y, N = force
    c, s = ca.cos(psi), ca.sin(psi)
    ur = u - (c * current[0] + s * current[1])  # nu_r = nu - J(psi)' [V_x, V_y, 0]
    vr = v - (-s * current[0] + c * current[1])
    absolute = ca.fabs if not smooth else (lambda w: ca.sqrt(w * w + smooth * smooth))
    au, av, ar = absolute(ur), absolute(vr), absolute(r)
    c13, c23 = -k.m22 * v - k.m23 * r, k.m11 * u
    d11 = k.a0 + k.a1 * au + k.a2 * ur * ur
    d22 = k.b220 + k.b221 * av + k.b222 * ar
    d23 = k.b230 + k.b231 * av + k.b232 * ar
    d32 = k.b320 + k.b321 * av + k.b322 * ar
    d33 = k.b330 + k.b331 * av + k.b332 * ar
    fx = X - c13 * r - d11 * ur
    fy = Y - c23 * r - d22 * vr - d23 * r
    fn = N + c13 * u + c23 * v - d32 * vr - d33 * r
    return [c * u - s * v, s * u + c * v, r, k.i11 * fx, k.i22 * fy + k.i23 * fn, k.i32 * fy + k.i33 * fn]


def step(
    method: str, x: Sequence, force: Sequence, current: Sequence, p: VesselParams, *, dt, substeps=1, smooth=0.0
) -> list:
    """The state one ``dt`` after ``x`` under ``force`` and ``current`` held over it, by the simulator's
    integrator ``method`` with ``substeps`` (:func:`usv_envs.dynamics.integrate`; ``smooth``: :func:`derivative`)."""

    def f(t, s):
        return derivative(s, force, current, p, smooth=smooth)

    return list(integrate(method, f, 0.0, list(x), dt, substeps))


def theta(x: Sequence, ref: Sequence, gamma1) -> tuple[list, list]:
    """``(e, theta)`` (3 expressions each) of state ``x`` at the reference's 9 components ``ref``
    (:func:`usv_envs.tracking.tracking_errors`): ``e = eta - eta_d`` with the heading error wrapped by
    ``atan2(sin, cos)`` (the kernels' wrap to (-pi, pi], smooth), ``theta = nu - J(psi)' (-Gamma1 e +
    eta_d_dot)``. ``gamma1`` a (3, 3) array."""
    ca = casadi()
    d = x[2] - ref[2]
    e = [x[0] - ref[0], x[1] - ref[1], ca.atan2(ca.sin(d), ca.cos(d))]
    w = [ref[3 + i] - sum(float(gamma1[i][j]) * e[j] for j in range(3) if gamma1[i][j] != 0.0) for i in range(3)]
    c, s = ca.cos(x[2]), ca.sin(x[2])
    nud = [c * w[0] + s * w[1], -s * w[0] + c * w[1], w[2]]
    return e, [x[3] - nud[0], x[4] - nud[1], x[5] - nud[2]]


def wave_coefficients(waves, run: int = 0) -> np.ndarray:
    """The drawn wave field of ``waves`` (:class:`usv_envs.disturbances.Waves`, after its reset; run ``run``
    of a batch) as one vector ``[omega, k, phase, c]`` (4 x components; ``c = 2 rho g a Dk``), the
    argument of :func:`wave_force`."""
    parts = (waves.omega, waves.k, waves.phase, waves.rho_g_a_D)
    return np.concatenate([np.asarray(a, dtype=float).reshape(-1, waves.components)[run] for a in parts])


def wave_force(t, x: Sequence, coefficients, *, direction: float, length: float, beam: float) -> list:
    """The Froude-Krylov box-hull force (X, Y, N) of a wave field (:func:`wave_coefficients`: numbers or
    symbols) on a vessel at state ``x`` at time ``t`` (the kernel :func:`usv_envs._fast.waves.wave_force`;
    ``direction`` where the waves travel to, ``length`` and ``beam`` the box hull's)."""
    ca = casadi()
    n = len(coefficients) // 4
    omega, k, phase, c = (coefficients[i * n : (i + 1) * n] for i in range(4))
    hl, hb = 0.5 * length, 0.5 * beam
    chi = direction - x[2]
    cc, sc = ca.cos(chi), ca.sin(chi)
    along = x[0] * math.cos(direction) + x[1] * math.sin(direction)
    X = Y = N = 0.0
    for j in range(n):
        phi = omega[j] * t - k[j] * along + phase[j]
        kx, ky = k[j] * cc, k[j] * sc
        sx, sy = ca.sin(kx * hl), ca.sin(ky * hb)
        X -= c[j] * beam * _sinc(ky * hb) * sx * ca.sin(phi)
        Y -= c[j] * length * _sinc(kx * hl) * sy * ca.sin(phi)
        N += c[j] * (sy * 2.0 * hl * hl * _h(kx * hl) - sx * 2.0 * hb * hb * _h(ky * hb)) * ca.cos(phi)
    return [X, Y, N]


def _sinc(z):
    """``sin z / z``, 1 at 0 (the kernel's branch as a smooth conditional)."""
    ca = casadi()
    return ca.if_else(z == 0.0, 1.0, ca.sin(z) / ca.if_else(z == 0.0, 1.0, z))


def _h(z):
    """``(sin z - z cos z) / z^2``, ``z / 3`` near 0 (the kernel's branch)."""
    ca = casadi()
    small = ca.fabs(z) < 1e-4
    zz = ca.if_else(small, 1.0, z)
    return ca.if_else(small, z / 3.0, (ca.sin(zz) - zz * ca.cos(zz)) / (zz * zz))

"""The Froude-Krylov box-hull wave force of :class:`usv_envs.disturbances.Waves`, compiled."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["wave_force"]


@njit(cache=True, inline="always")
def _h(z):
    """``(sin z - z cos z) / z^2``, smooth at 0 (``~ z/3``)."""
    if abs(z) < 1e-4:
        return z / 3.0
    return (math.sin(z) - z * math.cos(z)) / (z * z)


@njit(cache=True, inline="always")
def _sinc(z):
    """``sin z / z`` (1 at 0)."""
    return 1.0 if z == 0.0 else math.sin(z) / z


@njit(cache=True)
def wave_force(t, x, y, psi, omega, k, phase, c, direction, L, B):
    """The Froude-Krylov box-hull force of every run (see :class:`Waves`): X, Y, N as (n,) arrays;
    ``omega``, ``k``, ``phase``, ``c = 2 rho g a Dk`` (n, components)."""
    n, m = omega.shape
    cb, sb = math.cos(direction), math.sin(direction)
    hl, hb = 0.5 * L, 0.5 * B
    X, Y, N = np.zeros(n), np.zeros(n), np.zeros(n)
    for i in range(n):
        chi = direction - psi[i]
        cc, sc = math.cos(chi), math.sin(chi)
        along = x[i] * cb + y[i] * sb
        for j in range(m):
            phi = omega[i, j] * t[i] - k[i, j] * along + phase[i, j]
            kx, ky = k[i, j] * cc, k[i, j] * sc
            sx, sy = math.sin(kx * hl), math.sin(ky * hb)
            s_phi, c_phi = math.sin(phi), math.cos(phi)
            X[i] -= c[i, j] * B * _sinc(ky * hb) * sx * s_phi
            Y[i] -= c[i, j] * L * _sinc(kx * hl) * sy * s_phi
            N[i] += c[i, j] * (sy * 2.0 * hl * hl * _h(kx * hl) - sx * 2.0 * hb * hb * _h(ky * hb)) * c_phi
    return X, Y, N

"""The vessel model as a reader of Fossen's book expects it: plain numpy, one vessel, matrices.

This module is the specification of the 3-DOF surface-vessel model (surge, sway, yaw); the
compiled kernels the simulator runs (:mod:`usv_envs._fast.dynamics`) are tested against it
(``tests/test_dynamics.py``). State ``x = [eta, nu]`` with ``eta = [x, y, psi]`` (earth frame, m, m,
rad) and ``nu = [u, v, r]`` (body frame, m/s, m/s, rad/s); ``tau = [X, Y, N]`` (N, N, N m)::

    eta_dot = J(psi) nu
    M nu_dot + C(nu) nu + D(nu_r) nu_r = tau,        nu_r = nu - J(psi)' [V_x, V_y, 0]

- ``J(psi)``: the rotation from the body to the earth frame (Fossen 2011, eq. 2.41).
- ``M = M_RB + M_A`` (:attr:`usv_envs.vessel.VesselParams.mass_matrix`).
- ``C(nu)``: skew-symmetric, built from ``M``: ``c13 = -m22 v - m23 r``, ``c23 = m11 u`` with ``m23``
  the mean of ``M``'s off-diagonal pair (Fossen 2011, eq. 6.43 for a port-starboard symmetric vessel).
- ``D(nu)``: the damping structure of Skjetne, Smogeli and Fossen (2004) for CyberShip II
  (docs/method.md section 1): ``d11 = a0 + a1 |u| + a2 u^2``, ``d_ij = b0 + b1 |v| + b2 |r|`` for
  ``ij`` in 22, 23, 32, 33 (its symmetric part need not be definite).
- An earth-fixed ocean current ``(V_x, V_y)`` (m/s) enters through the relative velocity in the
  damping (Fossen 2011, section 10.3); the Coriolis term keeps the absolute velocity (an
  approximation that is exact for a current of zero), and so does the yaw rate in ``D``.

Parameters are :class:`usv_envs.vessel.VesselParams` (another vessel of this class is new numbers,
nothing else).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .vessel import VesselParams

__all__ = ["J", "coriolis_matrix", "damping_matrix", "mass_matrix", "vessel_derivative"]


def J(psi) -> np.ndarray:
    """``J(psi) = [[c, -s, 0], [s, c, 0], [0, 0, 1]]``, ``c, s = cos psi, sin psi``: (3, 3) for a float,
    (n, 3, 3) for an array of headings."""
    psi = np.asarray(psi, dtype=float)
    c, s = np.cos(psi), np.sin(psi)
    R = np.zeros((*psi.shape, 3, 3))
    R[..., 0, 0], R[..., 0, 1], R[..., 1, 0], R[..., 1, 1], R[..., 2, 2] = c, -s, s, c, 1.0
    return R


def mass_matrix(p: VesselParams) -> np.ndarray:
    """``M`` (3, 3), rigid body plus added mass, scaled by ``p.mass_scale`` (a copy)."""
    return p.mass_matrix.copy()


def coriolis_matrix(p: VesselParams, nu) -> np.ndarray:
    """``C(nu)``, skew-symmetric (``c13 = -m22 v - m23 r``, ``c23 = m11 u``): (3, 3) for one ``nu``,
    (n, 3, 3) for ``nu`` of shape (n, 3)."""
    M = p.mass_matrix
    m11, m22, m23 = M[0, 0], M[1, 1], 0.5 * (M[1, 2] + M[2, 1])
    nu = np.asarray(nu, dtype=float)
    u, v, r = nu[..., 0], nu[..., 1], nu[..., 2]
    C = np.zeros((*nu.shape[:-1], 3, 3))
    C[..., 0, 2] = -m22 * v - m23 * r
    C[..., 1, 2] = m11 * u
    C[..., 2, 0] = -C[..., 0, 2]
    C[..., 2, 1] = -C[..., 1, 2]
    return C


def damping_matrix(p: VesselParams, nu) -> np.ndarray:
    """``D(nu)`` of the Skjetne structure, every coefficient scaled by ``p.damping_scale``: (3, 3) for
    one ``nu``, (n, 3, 3) for (n, 3)."""
    k = p.damping_scale
    a0, a1, a2 = (k * c for c in p.damping_surge)
    nu = np.abs(np.asarray(nu, dtype=float))
    u, v, r = nu[..., 0], nu[..., 1], nu[..., 2]
    D = np.zeros((*nu.shape[:-1], 3, 3))
    D[..., 0, 0] = a0 + a1 * u + a2 * u * u
    for (i, j), (b0, b1, b2) in zip(((1, 1), (1, 2), (2, 1), (2, 2)), p.damping_sway_yaw):
        D[..., i, j] = k * b0 + k * b1 * v + k * b2 * r
    return D


def vessel_derivative(t: float, x: Sequence[float], tau: Sequence[float], p: VesselParams, current=None) -> np.ndarray:
    """``x_dot = [J(psi) nu, M^-1 (tau - C(nu) nu - D(nu_r) nu_r)]`` (6,) for one vessel (module docstring);
    ``current`` the earth-frame current ``(V_x, V_y)`` (m/s, none if None). ``t`` is unused (the model is
    autonomous; time-varying forces arrive in ``tau``) and kept for the standard ``(t, x, u, p)``."""
    x = np.asarray(x, dtype=float)
    eta, nu = x[0:3], x[3:6]
    Jpsi = J(float(eta[2]))
    v_c = np.zeros(3) if current is None else np.array([current[0], current[1], 0.0], dtype=float)
    nu_r = nu - Jpsi.T @ v_c  # the current is planar: r_r = r
    force = np.asarray(tau, dtype=float) - coriolis_matrix(p, nu) @ nu - damping_matrix(p, nu_r) @ nu_r
    return np.concatenate([Jpsi @ nu, np.linalg.solve(p.mass_matrix, force)])

"""DOB-SMC compiled: the kernel of :func:`baselines.dob_smc.dob_smc_act` (tested equal to it), also in
the form of a compiled episode's act (:func:`usv_envs.rollout.rollouts`).

The controller's constants are one array ``P`` with the layout :data:`DOB`: ``M``, ``K0 M``, ``Phi``
(3, 3 each), the surface gain ``K``, the switching gain ``eps``, the actuator limits (3 each), the
nominal model's coefficients (:data:`usv_envs._fast.COEF`), ``Gamma1`` (3, 3), ``1 / phi`` and whether
``Gamma1`` is diagonal.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from usv_envs._fast import COEF, coriolis_damping_force, earth_to_body, errors, layout, nu_d_dot

__all__ = ["DOB", "MEM", "act", "episode_act"]

DOB = layout(
    "DOBSMCConstants",
    M=(3, 3),
    K0M=(3, 3),
    Phi=(3, 3),
    K=3,
    eps=3,
    limits=3,
    coefficients=COEF.size,
    gamma1=(3, 3),
    inv_phi=1,
    gamma1_diag=1,
)

MEM = layout("DOBSMCMemory", xi=3, w=3, d_hat=3)  # a run's observer state in a compiled episode


@njit(cache=True)
def act(eta, nu, ref, xi, w, start, P):
    """One DOB-SMC step for ``n`` vessels at poses ``eta``, velocities ``nu`` (n, 3), references ``ref``
    (n, 9) and observer states ``xi``, ``w`` (n, 3): ``(command, d_hat, xi, w)``; ``start`` (n,) bool:
    the runs whose observer starts now (``d_hat = 0``)."""
    n = eta.shape[0]
    M = P[DOB.M : DOB.M_end].reshape(3, 3)
    K0M = P[DOB.K0M : DOB.K0M_end].reshape(3, 3)
    Phi = P[DOB.Phi : DOB.Phi_end].reshape(3, 3)
    Ks, eps, lim = P[DOB.K : DOB.K_end], P[DOB.eps : DOB.eps_end], P[DOB.limits : DOB.limits_end]
    k, G1 = P[DOB.coefficients : DOB.coefficients_end], P[DOB.gamma1 : DOB.gamma1_end].reshape(3, 3)
    inv_phi, g1diag = P[DOB.inv_phi], P[DOB.gamma1_diag] != 0.0
    tau, d_hat, xi1, w1 = np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3))
    for i in range(n):
        x, y, psi, u, v, r = eta[i, 0], eta[i, 1], eta[i, 2], nu[i, 0], nu[i, 1], nu[i, 2]
        k0m_nu = (
            K0M[0, 0] * u + K0M[0, 1] * v + K0M[0, 2] * r,
            K0M[1, 0] * u + K0M[1, 1] * v + K0M[1, 2] * r,
            K0M[2, 0] * u + K0M[2, 1] * v + K0M[2, 2] * r,
        )  # K0 M nu
        for j in range(3):
            if start[i]:
                xi1[i, j] = -k0m_nu[j]  # d_hat(0) = 0
            else:
                phi_xi = Phi[j, 0] * xi[i, 0] + Phi[j, 1] * xi[i, 1] + Phi[j, 2] * xi[i, 2]
                phi_w = Phi[j, 0] * w[i, 0] + Phi[j, 1] * w[i, 1] + Phi[j, 2] * w[i, 2]
                xi1[i, j] = phi_xi + phi_w - w[i, j]
            d_hat[i, j] = xi1[i, j] + k0m_nu[j]
        cd = coriolis_damping_force(u, v, r, k)  # nominal C(nu) nu + D(nu) nu (no current)
        e, _, s = errors(x, y, psi, u, v, r, ref[i], G1, g1diag)
        a = nu_d_dot(x, y, psi, u, v, r, ref[i], G1, g1diag)
        c, sn = math.cos(psi), math.sin(psi)
        jte = (*earth_to_body(c, sn, e[0], e[1]), e[2])  # J(psi)' e
        for j in range(3):
            sat = min(max(s[j] * inv_phi, -1.0), 1.0)
            cmd = cd[j] + (M[j, 0] * a[0] + M[j, 1] * a[1] + M[j, 2] * a[2]) - d_hat[i, j] - jte[j] - Ks[j] * s[j]
            tau[i, j] = cmd - eps[j] * sat
            applied = min(max(tau[i, j], -lim[j]), lim[j])  # what the actuators will deliver
            w1[i, j] = -cd[j] + applied + k0m_nu[j]
    return tau, d_hat, xi1, w1


@njit(cache=True)
def episode_act(eta, nu, ref, memory, start, P):
    """:func:`act` in the form of :func:`usv_envs.rollout.rollouts`' compiled episodes: the observer's
    ``xi``, ``w`` and ``d_hat`` are the per-run memory (n, MEM.size)."""
    xi0, w0 = memory[:, MEM.xi : MEM.xi_end], memory[:, MEM.w : MEM.w_end]
    tau, d_hat, xi, w = act(eta, nu, ref, xi0, w0, start, P)
    out = np.empty_like(memory)
    out[:, MEM.xi : MEM.xi_end], out[:, MEM.w : MEM.w_end], out[:, MEM.d_hat : MEM.d_hat_end] = xi, w, d_hat
    return tau, out

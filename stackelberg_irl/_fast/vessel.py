"""The compiled steps of the IRL vessel controller: the same equations as the readable numpy
specification in :mod:`stackelberg_irl.vessel.identifier` and :mod:`stackelberg_irl.vessel.split`
(tested equal in ``tests/test_irl_usv.py``, to 1e-12: the specification sums in numpy's order).

Each kernel takes one packed array of constants, read through a named layout (:data:`STEP`,
:data:`COMPOSE`; :func:`usv_envs._fast.layout`). The variants of a kernel (the episode's first step,
which has no previous step to learn from; a controller that probes) are separate kernels, chosen
once (:data:`FIRST_STEP` / :data:`NEXT_STEP`, :func:`compose_kernel`), their option a constant of
the compiled code.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from usv_envs._fast import COEF, batch_kernel, coriolis_damping_force, earth_to_body, layout, nu_d_dot
from usv_envs.info import MEASURED

from .laws import identifier_row, row_times

__all__ = ["COMPOSE", "FIRST_STEP", "MEASURED", "NEXT_STEP", "N_FEATURES", "NO_PREVIOUS", "STEP", "compose_kernel"]

N_FEATURES = 13  # sigma(z) = [1, z, z |z|], z = [theta, nu]

# the columns of a step's measured array: usv_envs.info.MEASURED (pose, velocity, tracking error, velocity error)
ME = MEASURED
# the constants of a controller's vessel step: the nominal M, M^-1 and the coefficients of C(nu) + D(nu)
# (usv_envs.vessel.DynamicsCoefficients), the scenario's Gamma1 (and whether it is diagonal), the step, the
# identifier's observer gain, gain and leak, the backstepping split's metric S and gains Gt, Gg, Gh
STEP = layout(
    "VesselStep",
    M=(3, 3),
    Minv=(3, 3),
    S=(3, 3),
    coefficients=COEF.size,
    gamma1=(3, 3),
    gamma1_diag=1,
    dt=1,
    observer_gain=1,
    identifier_gain=1,
    identifier_leak=1,
    gamma_theta=1,
    gamma_gamma=1,
    gamma_h=1,
)
L = STEP
# the constants of the command's composition: M, the follower's reaction slope T, both players' limits, the
# observer gain and the value split's switches (1.0 on, 0.0 off)
COMPOSE = layout(
    "Compose", M=(3, 3), T=(3, 3), limits=3, follower_limits=3, observer_gain=1, backstepping=1, residual_input=1
)
C = COMPOSE
# the previous step's arrays at an episode's first step (FIRST_STEP does not read them)
NO_PREVIOUS = (np.zeros((1, 3)), np.zeros((1, N_FEATURES)), np.zeros((1, 3)), np.zeros((1, 3)))


def _step_kernel(start: bool):
    def vessel_step(meas, ref, theta_hat, Wf, prev_theta, prev_sigma, prev_drift, prev_tau, P):
        """Per run, the controller's model-based work of one step (the specification:
        :func:`stackelberg_irl.vessel.split.known_part` after
        :func:`stackelberg_irl.vessel.identifier.identifier_step`), from ``meas`` (n, 12): ``eta``, ``nu``,
        ``e``, ``theta`` as the env reports them, and ``ref`` (n, 9): the reference and its two derivatives.

        1. The known drift ``-M^-1 (C + D_nom) nu - nu_d_dot`` of the velocity error, ``J(psi)' e`` and the
           identifier's features ``sigma = [1, z, z |z|]``, ``z = [theta, nu]``.
        2. The identifier's step (state estimate and the sigma-modification law on the previous step's
           data; not at the episode's first step), then the known part of V2 with the new estimate:
           ``kg = 2 S inner``, ``inner = Gt theta + Gg J'e + Gh f_hat``, and
           ``kv = theta' S (Gt theta + 2 Gg J'e + 2 Gh f_hat)``, ``f_hat = drift + Wf' sigma``; the
           learned-feedback split's cancellation ``u_known = -M (Gg J'e + Gh f_hat)`` and ``u_f = -M f_hat``.

        ``P``: the constants (:data:`STEP`). Updates ``theta_hat`` and ``Wf`` in place; returns
        ``(drift, sigma, kg, kv, u_known, u_f)``."""
        n = meas.shape[0]
        p = N_FEATURES
        Minv, M, S = (
            P[L.Minv : L.Minv_end].reshape(3, 3),
            P[L.M : L.M_end].reshape(3, 3),
            P[L.S : L.S_end].reshape(3, 3),
        )
        k, G1 = P[L.coefficients : L.coefficients_end], P[L.gamma1 : L.gamma1_end].reshape(3, 3)
        g1diag, dt, K = P[L.gamma1_diag] != 0.0, P[L.dt], P[L.observer_gain]
        gain, leak = P[L.identifier_gain], P[L.identifier_leak]
        gt, gg, gh = P[L.gamma_theta], P[L.gamma_gamma], P[L.gamma_h]
        drift, sigma = np.empty((n, 3)), np.empty((n, p))
        kg, kv, uk, uf = np.empty((n, 3)), np.empty(n), np.empty((n, 3)), np.empty((n, 3))
        for bb in prange(n):
            b = np.int64(bb)
            dW = np.empty((p, 3))
            jte, resid, est, f_hat, inner, v = (
                np.empty(3),
                np.empty(3),
                np.empty(3),
                np.empty(3),
                np.empty(3),
                np.empty(3),
            )
            eta, nu, e, th = (
                meas[b, ME.eta : ME.eta_end],
                meas[b, ME.nu : ME.nu_end],
                meas[b, ME.e : ME.e_end],
                meas[b, ME.theta : ME.theta_end],
            )
            x, y, psi, u, vv, r = eta[0], eta[1], eta[2], nu[0], nu[1], nu[2]
            a = nu_d_dot(x, y, psi, u, vv, r, ref[b], G1, g1diag)
            cd = coriolis_damping_force(u, vv, r, k)
            for j in range(3):
                drift[b, j] = -(Minv[j, 0] * cd[0] + Minv[j, 1] * cd[1] + Minv[j, 2] * cd[2]) - a[j]
            cs, sn = math.cos(psi), math.sin(psi)
            jte[0], jte[1] = earth_to_body(cs, sn, e[0], e[1])
            jte[2] = e[2]
            sigma[b, 0] = 1.0
            z = (th[0], th[1], th[2], u, vv, r)
            for j in range(6):
                sigma[b, 1 + j] = z[j]
                sigma[b, 7 + j] = z[j] * abs(z[j])
            if start:
                theta_hat[b] = th
            else:
                for j in range(3):
                    resid[j] = prev_theta[b, j] - theta_hat[b, j]
                row_times(prev_sigma[b], Wf[b], est)
                for j in range(3):
                    mt = Minv[j, 0] * prev_tau[b, 0] + Minv[j, 1] * prev_tau[b, 1] + Minv[j, 2] * prev_tau[b, 2]
                    theta_hat[b, j] += dt * (prev_drift[b, j] + est[j] + mt + K * resid[j])
                if gain != 0.0:  # an identifier gain of 0 freezes the identifier
                    identifier_row(prev_sigma[b], resid, Wf[b], gain, leak, dW)
                    for i in range(p):
                        for j in range(3):
                            Wf[b, i, j] += dt * dW[i, j]
            row_times(sigma[b], Wf[b], f_hat)
            for j in range(3):
                f_hat[j] += drift[b, j]
                inner[j] = gt * th[j] + gg * jte[j] + gh * f_hat[j]
                v[j] = gt * th[j] + 2 * gg * jte[j] + 2 * gh * f_hat[j]
            acc = 0.0
            for j in range(3):
                kg[b, j] = 2.0 * (S[j, 0] * inner[0] + S[j, 1] * inner[1] + S[j, 2] * inner[2])
                acc += th[j] * (S[j, 0] * v[0] + S[j, 1] * v[1] + S[j, 2] * v[2])
                resid[j] = gg * jte[j] + gh * f_hat[j]
            kv[b] = acc
            for j in range(3):
                uk[b, j] = -(M[j, 0] * resid[0] + M[j, 1] * resid[1] + M[j, 2] * resid[2])
                uf[b, j] = -(M[j, 0] * f_hat[0] + M[j, 1] * f_hat[1] + M[j, 2] * f_hat[2])
        return drift, sigma, kg, kv, uk, uf

    return batch_kernel(vessel_step)


FIRST_STEP = _step_kernel(True)  # the episode's first step: theta_hat starts at theta, nothing is learned
NEXT_STEP = _step_kernel(False)


def compose_kernel(probing: bool):
    """The compiled command composition, with (``probing``) or without the probing signal."""
    return _COMPOSE[bool(probing)]


def _compose_kernel(probing: bool):
    def compose(v, w_v, u_known, u_f, theta, theta_hat, probe, P):
        """Per run, from the learner's leader input ``v`` and its follower's answer ``w_v``: the command
        ``tau`` (``v``, or ``u_known + v`` with the learned-feedback split, plus the probing signal
        ``probe``), the force the actuators deliver (``tau`` saturated), the learner's input held over the
        step and the follower's response to that input within its limits (the specification:
        :func:`stackelberg_irl.vessel.split.compose`). ``P``: the constants (:data:`COMPOSE`)."""
        n = v.shape[0]
        M, T = P[C.M : C.M_end].reshape(3, 3), P[C.T : C.T_end].reshape(3, 3)
        lim, flim, K = P[C.limits : C.limits_end], P[C.follower_limits : C.follower_limits_end], P[C.observer_gain]
        backstepping, residual = P[C.backstepping] != 0.0, P[C.residual_input] != 0.0
        tau, applied, tl, fol = np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3))
        r, d = np.empty(3), np.empty(3)
        for b in range(n):
            for j in range(3):
                c = v[b, j] if backstepping else u_known[b, j] + v[b, j]
                if probing:
                    c += probe[b, j]
                tau[b, j] = c
                applied[b, j] = min(max(c, -lim[j]), lim[j])
                r[j] = K * (theta[b, j] - theta_hat[b, j])
            for j in range(3):
                x = applied[b, j]
                if not backstepping:
                    x -= u_f[b, j]
                    if residual:
                        x += M[j, 0] * r[0] + M[j, 1] * r[1] + M[j, 2] * r[2]
                tl[b, j] = x
                d[j] = x - v[b, j]
            for j in range(3):
                w = w_v[b, j] + (T[j, 0] * d[0] + T[j, 1] * d[1] + T[j, 2] * d[2])
                fol[b, j] = min(max(w, -flim[j]), flim[j])
        return tau, applied, tl, fol

    return njit(cache=True)(compose)


_COMPOSE = {False: _compose_kernel(False), True: _compose_kernel(True)}

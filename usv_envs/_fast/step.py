"""The simulator's step, compiled: the record's layout, the constants' layout and the kernels.

:data:`REC` names the columns of one run's record (a row of :attr:`usv_envs.simulator.SimState.data`,
written by the kernel in one piece); :data:`SIM` the slots of the simulator's constants ``P``.
:func:`step_kernel` builds the step of :meth:`usv_envs.simulator.Simulator.step` for one integrator
(from its compiled ``integrate``): saturate the players' forces (the leader's then through its
thrusters' lag and slew-rate limit), the running costs at the start of the step, the integration with
the disturbance force and current held over it, then the tracking errors at the new time, true and as
measured (:func:`observe_row`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .batch import batch_kernel, binding_name, specialize
from .dynamics import COEF
from .layout import layout
from .tracking import costs, errors, observation

__all__ = ["GRID", "REC", "REF", "SIM", "observe", "observe_row", "step_kernel"]

# a reference's value at a time: its pose, velocity and acceleration (earth frame)
REF = layout("Reference", eta=3, eta_dot=3, eta_ddot=3)
# a row of the time grid (usv_envs.timegrid.TimeGrid): t, the reference, the time-only disturbance force
GRID = layout("GridRow", t=1, ref=REF.size, force=3)

# one run's record: the state, the tracking errors, the forces of the step that led here, the costs,
# the flags, the observation and what the players measure (see SimState)
REC = layout(
    "Record",
    eta=3,
    nu=3,
    e=3,
    nu_d=3,
    theta=3,
    tau=3,
    tau_follower=3,
    tau_env=3,
    r1=1,
    r2=1,
    leader_saturated=3,
    follower_saturated=3,
    diverged=1,
    obs=14,
    tau_command=3,
    eta_meas=3,
    nu_meas=3,
    e_meas=3,
    theta_meas=3,
    diverged_reason=1,
)
# the simulator's constants: the vessel's coefficients, the players' limits (leader, follower), the
# weights Q, R, G, Qe and Gamma1 with their all-diagonal flags, dt and substeps, the squared position error
# that ends a run, sensors on (1/0), actuator dynamics on (1/0), the thruster lag's step factor
# 1 - exp(-dt / T) (1: none) and the slew-rate limits per axis (inf: none)
SIM = layout(
    "SimConstants",
    coefficients=COEF.size,
    limits=(2, 3),
    weights=(4, 3, 3),
    gamma1=(3, 3),
    weights_diag=1,
    gamma1_diag=1,
    dt=1,
    substeps=1,
    max_err2=1,
    sensing=1,
    lag=1,
    alpha=1,
    rate=3,
)


@njit(cache=True)
def observe_row(D, i, ref, meas, P):
    """Tracking errors, divergence and observation of run ``i``'s state ``D[i, eta:nu_end]`` at its reference
    ``ref[i]`` (9 components); with sensors on, the measured state is the state plus ``meas[i]`` (6; bias
    plus noise), and its tracking errors and the observation are the measured ones."""
    G1 = P[SIM.gamma1 : SIM.gamma1_end].reshape(3, 3)
    g1diag, sense = P[SIM.gamma1_diag] != 0.0, P[SIM.sensing] != 0.0
    x0, x1, x2, x3, x4, x5 = D[i, 0], D[i, 1], D[i, 2], D[i, 3], D[i, 4], D[i, 5]
    ei, ni, ti = errors(x0, x1, x2, x3, x4, x5, ref[i], G1, g1diag)
    for j in range(3):
        D[i, REC.e + j], D[i, REC.nu_d + j], D[i, REC.theta + j] = ei[j], ni[j], ti[j]
    total = x0 + x1 + x2 + x3 + x4 + x5
    far = ei[0] * ei[0] + ei[1] * ei[1] > P[SIM.max_err2]
    reason = 1.0 if not math.isfinite(total) else (2.0 if far else 0.0)
    if sense:
        m0, m1, m2 = x0 + meas[i, 0], x1 + meas[i, 1], x2 + meas[i, 2]
        m3, m4, m5 = x3 + meas[i, 3], x4 + meas[i, 4], x5 + meas[i, 5]
        ei, ni, ti = errors(m0, m1, m2, m3, m4, m5, ref[i], G1, g1diag)
        x0, x1, x2, x3, x4, x5 = m0, m1, m2, m3, m4, m5
    D[i, REC.eta_meas], D[i, REC.eta_meas + 1], D[i, REC.eta_meas + 2] = x0, x1, x2
    D[i, REC.nu_meas], D[i, REC.nu_meas + 1], D[i, REC.nu_meas + 2] = x3, x4, x5
    for j in range(3):
        D[i, REC.e_meas + j], D[i, REC.theta_meas + j] = ei[j], ti[j]
    observation(D[i, REC.obs : REC.obs_end], ei, ti, x3, x4, x5, ref[i], x2)
    if reason == 0.0:  # no silent NaN: a non-finite observation (e.g. a NaN reference) ends the run too
        acc = 0.0
        for j in range(REC.obs, REC.obs_end):
            acc += D[i, j]
        if not math.isfinite(acc):
            reason = 3.0
    D[i, REC.diverged] = reason != 0.0
    D[i, REC.diverged_reason] = reason


@njit(cache=True)
def observe(D, ref, meas, P):
    """:func:`observe_row` for every run of the records ``D`` (n, REC.size), in place."""
    for i in range(D.shape[0]):
        observe_row(D, i, ref, meas, P)


@njit(cache=True)
def _saturate_row(a, lim, D, col, flag, i):
    """Run ``i``'s ``a[i]`` saturated at ``lim`` into ``D[i, col:col+3]``, the flags into ``D[i, flag:flag+3]``."""
    for j in range(3):
        v, m = a[i, j], lim[j]
        sat = v > m or v < -m
        D[i, flag + j] = sat
        D[i, col + j] = (m if v > 0 else -m) if sat else v


INTEGRATE = None  # the integrator's compiled integrate(s, f, k, dt, substeps), bound by step_kernel


def _step_runs(D0, lead, fol, tau_env, cur, ref1, meas, P):
    """One step of ``n`` vessels from the records ``D0`` (n, REC.size) under the leader's and the
    follower's forces ``lead``, ``fol`` (n, 3), the disturbance force ``tau_env`` (n, 3) and the current
    ``cur`` (n, 2) held over it; ``ref1`` (n, 9) the reference at the new time, ``meas`` (n, 6) the
    sensors' bias plus noise then, ``P`` the constants (:data:`SIM`). Returns the new records."""
    n = D0.shape[0]
    k = P[SIM.coefficients : SIM.coefficients_end]
    lims = P[SIM.limits : SIM.limits_end].reshape(2, 3)
    W = P[SIM.weights : SIM.weights_end].reshape(4, 3, 3)
    wdiag, lag, alpha = P[SIM.weights_diag] != 0.0, P[SIM.lag] != 0.0, P[SIM.alpha]
    dt, substeps = P[SIM.dt], int(P[SIM.substeps])
    D = np.empty((n, REC.size))
    for ii in prange(n):
        i = np.int64(ii)
        _saturate_row(lead, lims[0], D, REC.tau, REC.leader_saturated, i)
        if lag:
            for j in range(3):
                f0 = D0[i, REC.tau + j]
                df = alpha * (D[i, REC.tau + j] - f0)
                dmax = P[SIM.rate + j] * dt
                if df > dmax or df < -dmax:
                    df = dmax if df > 0 else -dmax
                    D[i, REC.leader_saturated + j] = 1.0
                D[i, REC.tau + j] = f0 + df
        _saturate_row(fol, lims[1], D, REC.tau_follower, REC.follower_saturated, i)
        for j in range(3):
            D[i, REC.tau_command + j] = lead[i, j]  # the leader's command before the actuators saturate it
        th, e = REC.theta, REC.e
        a, b = REC.tau, REC.tau_follower
        D[i, REC.r1], D[i, REC.r2] = costs(
            D0[i, th],
            D0[i, th + 1],
            D0[i, th + 2],
            D0[i, e],
            D0[i, e + 1],
            D0[i, e + 2],
            D[i, a],
            D[i, a + 1],
            D[i, a + 2],
            D[i, b],
            D[i, b + 1],
            D[i, b + 2],
            W[0],
            W[1],
            W[2],
            W[3],
            wdiag,
        )
        for j in range(3):
            D[i, REC.tau_env + j] = tau_env[i, j]
        s = (D0[i, 0], D0[i, 1], D0[i, 2], D0[i, 3], D0[i, 4], D0[i, 5])
        f = (
            D[i, a] + D[i, b] + tau_env[i, 0],
            D[i, a + 1] + D[i, b + 1] + tau_env[i, 1],
            D[i, a + 2] + D[i, b + 2] + tau_env[i, 2],
            cur[i, 0],
            cur[i, 1],
        )
        s = INTEGRATE(s, f, k, dt, substeps)
        for j in range(6):
            D[i, REC.eta + j] = s[j]
        observe_row(D, i, ref1, meas, P)
        if D[i, REC.diverged_reason] == 0.0 and not math.isfinite(D[i, REC.r1] + D[i, REC.r2]):
            D[i, REC.diverged], D[i, REC.diverged_reason] = 1.0, 4.0  # no silent NaN in the rewards either
    return D


_KERNELS: dict = {}


def step_kernel(kernels):
    """The batch kernel (:func:`usv_envs._fast.batch_kernel`: ``.serial``, ``.parallel``) of the step with
    the integrator ``kernels`` (:func:`usv_envs._fast.dynamics.integrator_kernels`), built once per
    integrator (name and kernel): ``kernel(D0, lead, fol, tau_env, cur, ref1, meas, P) -> D``."""
    key = (kernels.name, kernels.step)
    if key not in _KERNELS:
        suffix = f"{kernels.name}__{binding_name(kernels.step)}"
        _KERNELS[key] = batch_kernel(specialize(_step_runs, suffix, INTEGRATE=kernels.integrate))
    return _KERNELS[key]


def new_records(x: np.ndarray, old: np.ndarray | None = None, keep: np.ndarray | None = None) -> np.ndarray:
    """Records (n, REC.size) of vessels at ``x`` (n, 6: eta, nu), zero elsewhere; the runs ``keep`` (n,
    bool) take the forces, costs, flags and command of their ``old`` record (a batch's runs that go on
    while others restart). The tracking errors and observation are :func:`observe`'s to fill."""
    D = np.zeros((x.shape[0], REC.size))
    D[:, REC.eta : REC.nu_end] = x
    if old is not None:
        D[keep, REC.tau : REC.diverged] = old[keep, REC.tau : REC.diverged]  # tau .. follower_saturated
        D[keep, REC.tau_command : REC.tau_command_end] = old[keep, REC.tau_command : REC.tau_command_end]
    return D

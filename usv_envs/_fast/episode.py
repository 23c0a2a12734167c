"""A whole episode in compiled code: a controller's compiled act and the simulator's step in turn.

What :func:`usv_envs.rollout.rollouts` runs for a controller that offers a compiled act (the protocol
is documented there): the same calls in the same order as the rollout's Python loop, so the same
numbers (tested), without the per-step Python. :func:`replay_kernel`: the controller's compiled act alone
over recorded inputs, in one compiled loop (what :mod:`usv_envs.compute_time` times).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .batch import binding_name, specialize
from .step import GRID, REC

__all__ = ["episode_kernel", "replay_kernel"]

STEP = None  # the simulator's serial step kernel, bound by episode_kernel
ACT = None  # the controller's act(eta, nu, ref, memory, start, P) -> (tau, memory), bound by episode_kernel


def _episode(D, rows, P_sim, P, memory, steps, cols):
    """An episode of ``n`` vessels from the records ``D`` (n, REC.size): the grid ``rows`` (steps + 1, 13:
    t, the reference's nine components, the time-only force), the simulator's constants ``P_sim``, the
    controller's ``P`` and its per-run ``memory`` (n, m) at the start. Returns the recorded columns
    ``cols`` of every step, each run's length and alive flag, the controller's memory and the first step
    (or -1) at which a live run's command was not finite."""
    n = D.shape[0]
    out = np.zeros((steps + 1, n, cols.shape[0]))
    for c in range(cols.shape[0]):
        out[0, :, c] = D[:, cols[c]]
    length = np.full(n, steps)
    alive = np.ones(n, np.bool_)
    zeros, cur, meas = np.zeros((n, 3)), np.zeros((n, 2)), np.zeros((n, 6))
    REF0, REF1, ENV = np.empty((n, 9)), np.empty((n, 9)), np.empty((n, 3))
    first, later = np.ones(n, np.bool_), np.zeros(n, np.bool_)
    for k in range(steps):
        for i in range(n):
            REF0[i], ENV[i] = rows[k, GRID.ref : GRID.ref_end], rows[k, GRID.force : GRID.force_end]
            REF1[i] = rows[k + 1, GRID.ref : GRID.ref_end]
        eta, nu = D[:, REC.eta : REC.eta_end], D[:, REC.nu : REC.nu_end]
        tau, memory = ACT(eta, nu, REF0, memory, first if k == 0 else later, P)
        for i in range(n):
            if not alive[i]:
                tau[i] = 0.0
            elif not (math.isfinite(tau[i, 0]) and math.isfinite(tau[i, 1]) and math.isfinite(tau[i, 2])):
                return out, length, alive, memory, k
        D = STEP(D, tau, zeros, ENV, cur, REF1, meas, P_sim)
        for c in range(cols.shape[0]):
            out[k + 1, :, c] = D[:, cols[c]]
        any_alive = False
        for i in range(n):
            if alive[i] and D[i, REC.diverged] != 0.0:
                length[i] = k + 1
                alive[i] = False
            any_alive = any_alive or alive[i]
        if not any_alive:
            break
    return out, length, alive, memory, -1


_BUILT: dict = {}


def episode_kernel(step, act):
    """:func:`_episode` compiled with the simulator's batch step kernel ``step`` (its serial build) and the
    controller's compiled ``act``, once per pair (keyed on the functions themselves, and named by their
    modules and qualified names, so two controllers whose kernels share a short name stay apart)."""
    key = (step, act)
    if key not in _BUILT:
        suffix = binding_name(step, act)
        _BUILT[key] = njit(cache=True)(specialize(_episode, suffix, STEP=step.serial, ACT=act))
    return _BUILT[key]


def _replay(eta, nu, ref, P, memory):
    """The controller's act alone over ``T`` recorded steps of ``n`` vessels: poses ``eta``, velocities ``nu``
    (T, n, 3) and references ``ref`` (T, n, 9), from ``memory`` (n, m; the episode's first step at ``k = 0``),
    in the order of an episode. Returns the final memory and the sum of the commands (so that no command
    is dead code to the compiler)."""
    n = eta.shape[1]
    first, later = np.ones(n, np.bool_), np.zeros(n, np.bool_)
    total = 0.0
    for k in range(eta.shape[0]):
        tau, memory = ACT(eta[k], nu[k], ref[k], memory, first if k == 0 else later, P)
        for i in range(n):
            total += tau[i, 0] + tau[i, 1] + tau[i, 2]
    return memory, total


_REPLAYS: dict = {}


def replay_kernel(act):
    """:func:`_replay` compiled with the controller's compiled ``act``, once per act (named as in
    :func:`episode_kernel`)."""
    if act not in _REPLAYS:
        _REPLAYS[act] = njit(cache=True)(specialize(_replay, binding_name(act), ACT=act))
    return _REPLAYS[act]

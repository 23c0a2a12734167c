"""The simulator every environment shares: a state value and ``step(state, tau_leader, tau_follower)``.

In the spirit of Brax's ``step(state, action) -> state``: a :class:`SimState` is an
immutable value (a ``NamedTuple``) and :meth:`Simulator.step` returns the next one
without touching its argument. A :class:`Simulator` holds what does not change during
an episode (vessel parameters, integrator, limits, cost weights, the time grid of
the reference) and the scenario's disturbance processes. Those are the one stateful
part: a Gauss-Markov gust or current has a per-run noise stream that advances once
per step (like reading the next sample of a recorded signal), so stepping the same
state twice gives the same vessel motion only for deterministic disturbances.

One step (:meth:`Simulator.step`): saturate the players' forces at the scenario's
limits (the one place anything is clipped, and it is reported), add the scenario's
disturbance force, evaluate the running costs at the start of the step, integrate
with :func:`usv_envs.dynamics.integrate_vessels` (forces held over the step), then compute
the tracking errors at the new time and flag divergence.

The step is one compiled kernel (numba) over the runs: ``batch=None`` (one vessel) is
the case ``n = 1`` of the same code, so one env and a batch give the same numbers bit
for bit. The Gymnasium env, the PettingZoo env and the vector envs are thin shells around it.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import NamedTuple

import numpy as np
from numba import njit

from .dynamics import integrate_vessels, integrator
from .scenario import Scenario
from .timegrid import TimeGrid
from .tracking import OBS_DIM, Weight, costs, errors, observation

__all__ = ["INFO_KEYS", "OBS_DIM", "SimState", "Simulator"]

PiTerm = Callable[[Sequence, Sequence, Sequence], object]


class SimState(NamedTuple):
    """The simulated world at one instant, for ``n`` vessels (``n = 1`` for a single-vessel env).

    Arrays have a leading run axis. ``tau``, ``tau_follower``, ``tau_env`` are the forces that
    acted over the step that led here (zeros after a reset); ``r1``, ``r2`` the running
    costs at that step's start; ``obs`` the observation (:data:`usv_envs.tracking.OBS_NAMES`).
    """

    k: np.ndarray  # (n,) steps since reset
    t: np.ndarray  # (n,) s
    eta: np.ndarray  # (n, 3) x, y, psi (m, m, rad)
    nu: np.ndarray  # (n, 3) u, v, r (m/s, m/s, rad/s)
    ref: np.ndarray  # (n, 9) the reference's nine components at t
    e: np.ndarray  # (n, 3) eta - eta_d (heading wrapped)
    nu_d: np.ndarray  # (n, 3) virtual control J' (-Gamma1 e + eta_d_dot)
    theta: np.ndarray  # (n, 3) nu - nu_d
    tau: np.ndarray  # (n, 3) applied (saturated) leader force
    tau_follower: np.ndarray  # (n, 3) applied follower force
    tau_env: np.ndarray  # (n, 3) the scenario's disturbance force
    current: np.ndarray  # (n, 2) earth-frame current velocity (m/s)
    r1: np.ndarray  # (n,)
    r2: np.ndarray  # (n,)
    leader_saturated: np.ndarray  # (n, 3) bool
    follower_saturated: np.ndarray  # (n, 3) bool
    diverged: np.ndarray  # (n,) bool
    time_force: np.ndarray  # (n, 3) the time-only disturbance force at t (tabulated)
    obs: np.ndarray  # (n, 14)


INFO_KEYS = (
    "t", "eta", "nu", "eta_ref", "eta_ref_dot", "eta_ref_ddot", "e", "theta", "tau", "tau_follower",
    "tau_env", "current", "r1", "r2", "leader_saturated", "follower_saturated", "diverged",
)  # fmt: skip


@njit(cache=True)
def _observe(x, ref, G1, g1diag, max_err2, e, nud, theta, div, obs):
    """Tracking errors, divergence and observation of the states ``x`` (n, 6) at references ``ref`` (n, 9)."""
    for i in range(x.shape[0]):
        x0, x1, x2, x3, x4, x5 = x[i, 0], x[i, 1], x[i, 2], x[i, 3], x[i, 4], x[i, 5]
        ei, ni, ti = errors(x0, x1, x2, x3, x4, x5, ref[i], G1, g1diag)
        for j in range(3):
            e[i, j], nud[i, j], theta[i, j] = ei[j], ni[j], ti[j]
        total = x0 + x1 + x2 + x3 + x4 + x5
        div[i] = not math.isfinite(total) or ei[0] * ei[0] + ei[1] * ei[1] > max_err2
        observation(obs[i], ei, ti, x3, x4, x5, ref[i], x2)


@njit(cache=True)
def _saturate(a, lim, out, sat):
    for i in range(a.shape[0]):
        for j in range(3):
            v, m = a[i, j], lim[j]
            sat[i, j] = v > m or v < -m
            out[i, j] = (m if v > 0 else -m) if sat[i, j] else v


# the constants of a simulator, packed in one float64 array P (fewer kernel arguments, one signature)
_K, _LIM, _W, _G1 = slice(0, 23), slice(23, 29), slice(29, 56), slice(56, 65)
_WDIAG, _G1DIAG, _DT, _SUBSTEPS, _METHOD, _MAXERR2, _NP = 65, 66, 67, 68, 69, 70, 71


@njit(cache=True)
def _step(x, lead, fol, tau_env, cur, theta0, ref1, P):
    """One step of ``n`` vessels; returns the arrays of the next :class:`SimState` (see :meth:`Simulator.step`)."""
    n = x.shape[0]
    k = P[_K]
    lims = P[_LIM].reshape(2, 3)
    W = P[_W].reshape(3, 3, 3)
    G1 = P[_G1].reshape(3, 3)
    wdiag, g1diag = P[_WDIAG] != 0.0, P[_G1DIAG] != 0.0
    pi_rc, pi_rd = np.empty((n, 3)), np.empty((n, 3))
    lsat, fsat = np.empty((n, 3), np.bool_), np.empty((n, 3), np.bool_)
    _saturate(lead, lims[0], pi_rc, lsat)
    _saturate(fol, lims[1], pi_rd, fsat)
    r1, r2 = np.empty(n), np.empty(n)
    tau = np.empty((n, 3))
    for i in range(n):
        r1[i], r2[i] = costs(theta0[i, 0], theta0[i, 1], theta0[i, 2], pi_rc[i, 0], pi_rc[i, 1], pi_rc[i, 2],
                             pi_rd[i, 0], pi_rd[i, 1], pi_rd[i, 2], W[0], W[1], W[2], wdiag)  # fmt: skip
        for j in range(3):
            tau[i, j] = pi_rc[i, j] + pi_rd[i, j] + tau_env[i, j]
    x1 = integrate_vessels(x, tau, cur, k, P[_DT], int(P[_SUBSTEPS]), int(P[_METHOD]))
    e, nud, theta = np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3))
    div, obs = np.empty(n, np.bool_), np.empty((n, 14))
    _observe(x1, ref1, G1, g1diag, P[_MAXERR2], e, nud, theta, div, obs)
    return x1, pi_rc, pi_rd, lsat, fsat, r1, r2, e, nud, theta, div, obs


class Simulator:
    """The static part of a scenario's simulation and its disturbance processes (module docstring)."""

    def __init__(self, scenario: Scenario, batch: int | None = None, pi_term: PiTerm | None = None) -> None:
        self.scenario = sc = scenario
        self.batch = batch
        self.n = n = 1 if batch is None else batch
        self.pi_term = pi_term
        self.params = sc.vessel
        self.dt = sc.dt
        self.integrator = integrator(sc.integrator)
        self.substeps = sc.substeps
        self._k = sc.vessel.coefficients.array
        weights = [Weight(w) for w in (sc.Q, sc.R, sc.G)]
        self._W = np.array([w.m for w in weights])
        self._wdiag = all(w.diag for w in weights)
        g1 = Weight(sc.gamma1)
        self._G1, self._g1diag = g1.m, g1.diag
        self.act_limits = tuple(float(x) for x in sc.actuator_limits)
        self.fol_limits = tuple(float(x) for x in sc.follower_limits)
        self._max_err2 = math.inf if sc.max_position_error is None else sc.max_position_error**2
        self._P = np.zeros(_NP)
        self._P[_K] = self._k
        self._P[_LIM] = np.array([self.act_limits, self.fol_limits]).ravel()
        self._P[_W] = self._W.ravel()
        self._P[_G1] = self._G1.ravel()
        self._P[[_WDIAG, _G1DIAG, _DT, _SUBSTEPS, _METHOD, _MAXERR2]] = (
            self._wdiag,
            self._g1diag,
            self.dt,
            self.substeps,
            self.integrator.code,
            self._max_err2,
        )
        self.disturbances = sc.build_disturbances(n)
        time_only = [d for d in self.disturbances if d.time_only]
        self._forces = [d for d in self.disturbances if d.provides_force and not d.time_only]
        self.grid = TimeGrid(sc.reference, time_only, sc.dt, scalar_rows=False)
        currents = [d for d in self.disturbances if d.current() is not None]
        if len(currents) > 1:
            raise ValueError("scenario.disturbances: at most one 'current' entry is allowed")
        self._current = currents[0] if currents else None
        self._zeros3 = np.zeros((n, 3))  # no force (the kernels only read it)
        self._no_saturation = np.zeros((n, 3), bool)
        self._no_saturation.setflags(write=False)  # shared by every state: read-only

    # ------------------------------------------------------------------ reset
    def _initial_state(self, rng: np.random.Generator) -> list[float]:
        sc = self.scenario
        x0 = list(sc.eta0) + list(sc.nu0)
        spread = list(sc.spread_eta) + list(sc.spread_nu)
        if any(spread):
            x0 = [float(a + w * rng.uniform(-1.0, 1.0)) if w > 0 else a for a, w in zip(x0, spread)]
        return x0

    def reset(
        self,
        rng: np.random.Generator | Sequence[np.random.Generator],
        indices: Sequence[int] | None = None,
        state: SimState | None = None,
    ) -> SimState:
        """The state of new episodes. One vessel (``batch=None``): ``rng`` is its generator. A batch:
        ``rng`` is a list of per-run generators indexed like the batch, ``indices`` the runs to restart
        (all if None) and ``state`` the state the other runs keep.

        Draw order per run: the initial-state spread, then each disturbance in order.
        """
        if self.batch is None:
            rng, indices, state = [rng], None, None
        idx = list(range(self.n)) if indices is None else list(indices)
        if state is None and len(idx) != self.n:
            raise ValueError("Simulator.reset: restarting some runs of a batch needs the current state")
        if state is None:
            x, k = np.zeros((self.n, 6)), np.zeros(self.n, dtype=np.int64)
        else:
            x, k = np.concatenate([state.eta, state.nu], axis=1), state.k.copy()
        for i in idx:
            x[i] = self._initial_state(rng[i])
            for d in self.disturbances:
                d.reset(rng[i], i)
            k[i] = 0
        z, free = self._zeros3, self._no_saturation
        if state is None:
            return self._state(k, x, z, z, z, np.zeros(self.n), np.zeros(self.n), free, free)
        keep = np.ones(self.n, bool)
        keep[idx] = False
        kept = keep[:, None]
        return self._state(
            k, x, np.where(kept, state.tau, 0.0), np.where(kept, state.tau_follower, 0.0),
            np.where(kept, state.tau_env, 0.0), np.where(keep, state.r1, 0.0), np.where(keep, state.r2, 0.0),
            state.leader_saturated & kept, state.follower_saturated & kept,
        )  # fmt: skip

    def _grid(self, k):
        """``(t, ref (n, 9), time_force (n, 3))`` at steps ``k``, as contiguous arrays."""
        g = self.grid
        k0 = int(k[0])
        if self.n == 1 and k0 < g.columns.shape[1]:
            row = g.columns_t[k0 : k0 + 1]  # (1, 13)
        else:
            row = np.ascontiguousarray(g.batch(k).T)
        return row[:, 0], row[:, 1:10], row[:, 10:13]

    def _current_now(self) -> np.ndarray:
        if self._current is None:
            return np.zeros((self.n, 2))
        vx, vy = self._current.current()
        return np.stack([np.broadcast_to(vx, (self.n,)), np.broadcast_to(vy, (self.n,))], axis=1)

    def _state(self, k, x, tau, tau_f, tau_env, r1, r2, lsat, fsat) -> SimState:
        """The state at steps ``k`` of vessel states ``x`` (n, 6) after the given step (a reset's zeros)."""
        n = self.n
        t, ref, time_force = self._grid(k)
        e, nud, theta, div, obs = (
            np.empty((n, 3)),
            np.empty((n, 3)),
            np.empty((n, 3)),
            np.empty(n, bool),
            np.empty((n, 14)),
        )
        _observe(x, ref, self._G1, self._g1diag, self._max_err2, e, nud, theta, div, obs)
        return SimState(k, t, x[:, :3], x[:, 3:], ref, e, nud, theta, tau, tau_f, tau_env, self._current_now(), r1,
                        r2, lsat, fsat, div, time_force, obs)  # fmt: skip

    def disturbance_force(self, state: SimState) -> np.ndarray:
        """The scenario's disturbance force at ``state`` (n, 3), held over the next step."""
        F = state.time_force
        if self._forces:
            F = F.copy()
            eta, nu = tuple(state.eta.T), tuple(state.nu.T)
            for d in self._forces:
                fx, fy, fn = d.force(state.t, eta, nu)
                F[:, 0] += fx
                F[:, 1] += fy
                F[:, 2] += fn
        return F

    def step(self, state: SimState, leader, follower) -> SimState:
        """The state one ``dt`` after ``state`` with the players' forces ((n, 3) arrays, or (3,) for one
        vessel), both saturated at their limits; ``None`` for either player means no force from it."""
        lead = self._zeros3 if leader is None else np.asarray(leader, dtype=np.float64).reshape(self.n, 3)
        fol = self._zeros3 if follower is None else np.asarray(follower, dtype=np.float64).reshape(self.n, 3)
        tau_env = self.disturbance_force(state)
        k = state.k + 1
        t, ref, time_force = self._grid(k)
        x1, pi_rc, pi_rd, lsat, fsat, r1, r2, e, nud, theta, div, obs = _step(
            np.concatenate([state.eta, state.nu], axis=1), lead, fol, tau_env, state.current, state.theta, ref, self._P
        )
        if self.pi_term is not None:
            r2 = r2 + self.pi_term(tuple(state.theta.T), tuple(pi_rc.T), tuple(pi_rd.T))
        for d in self.disturbances:
            d.advance()
        return SimState(k, t, x1[:, :3], x1[:, 3:], ref, e, nud, theta, pi_rc, pi_rd, tau_env, self._current_now(),
                        r1, r2, lsat, fsat, div, time_force, obs)  # fmt: skip

    # ------------------------------------------------------------------ views
    def observation(self, s: SimState) -> np.ndarray:
        """The observation: (14,) for one vessel, (n, 14) for a batch."""
        return s.obs[0].copy() if self.batch is None else s.obs

    def observation_and_info(self, s: SimState) -> tuple[np.ndarray, dict]:
        return self.observation(s), self.info(s)

    def info(self, s: SimState) -> dict:
        """The per-step info: arrays with a leading batch axis, or one vessel's values."""
        d = {
            "t": s.t, "eta": s.eta, "nu": s.nu, "eta_ref": s.ref[:, 0:3], "eta_ref_dot": s.ref[:, 3:6],
            "eta_ref_ddot": s.ref[:, 6:9], "e": s.e, "theta": s.theta, "tau": s.tau, "tau_follower": s.tau_follower,
            "tau_env": s.tau_env, "current": s.current, "r1": s.r1, "r2": s.r2,
            "leader_saturated": s.leader_saturated, "follower_saturated": s.follower_saturated, "diverged": s.diverged,
        }  # fmt: skip
        if self.batch is None:
            d = {key: value[0] for key, value in d.items()}
            d["t"], d["r1"], d["r2"], d["diverged"] = float(d["t"]), float(d["r1"]), float(d["r2"]), bool(d["diverged"])
            return {key: value.copy() if isinstance(value, np.ndarray) else value for key, value in d.items()}
        return {key: np.ascontiguousarray(value) for key, value in d.items()}

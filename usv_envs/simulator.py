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
with :func:`usv_envs.dynamics.integrate` (forces held over the step), then compute
the tracking errors at the new time and flag divergence.

The same code runs one vessel (``batch=None``: components are Python floats) or
``batch`` vessels (components are arrays of shape ``(batch,)``). The Gymnasium env,
the PettingZoo env and the vector envs are thin shells around it.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from typing import Any, NamedTuple

import numpy as np

from .actions import clip, clip_batch
from .dynamics import integrate, integrator, vessel_derivative
from .scenario import Scenario
from .timegrid import TimeGrid
from .tracking import OBS_DIM, Mat3, observation_vector, running_costs, tracking_errors

__all__ = ["INFO_KEYS", "OBS_DIM", "SimState", "Simulator"]

PiTerm = Callable[[Sequence, Sequence, Sequence], object]


class SimState(NamedTuple):
    """The simulated world at one instant; components are floats (one vessel) or (n,) arrays.

    ``tau``, ``tau_follower``, ``tau_env`` are the forces that acted over the step that led
    here (zeros after a reset); ``r1``, ``r2`` the running costs at that step's start.
    """

    k: Any  # steps since reset (int, or (n,) int array)
    t: Any  # s
    eta: tuple  # x, y, psi (m, m, rad)
    nu: tuple  # u, v, r (m/s, m/s, rad/s)
    ref: tuple  # the reference's nine components at t
    e: tuple  # eta - eta_d (heading wrapped)
    nu_d: tuple  # virtual control J' (-Gamma1 e + eta_d_dot)
    theta: tuple  # nu - nu_d
    tau: tuple  # applied (saturated) leader force
    tau_follower: tuple  # applied follower force
    tau_env: tuple  # the scenario's disturbance force
    current: tuple  # earth-frame current velocity (m/s)
    r1: Any
    r2: Any
    leader_saturated: Any  # 3 bools, or (n, 3)
    follower_saturated: Any
    diverged: Any  # bool, or (n,)
    time_force: tuple  # the time-only disturbance force at t (tabulated)


INFO_KEYS = (
    "t", "eta", "nu", "eta_ref", "eta_ref_dot", "eta_ref_ddot", "e", "theta", "tau", "tau_follower",
    "tau_env", "current", "r1", "r2", "leader_saturated", "follower_saturated", "diverged",
)  # fmt: skip

_SAT_PATTERNS = {bits: np.array(bits, dtype=bool) for bits in itertools.product((False, True), repeat=6)}


class Simulator:
    """The static part of a scenario's simulation and its disturbance processes (module docstring)."""

    def __init__(self, scenario: Scenario, batch: int | None = None, pi_term: PiTerm | None = None) -> None:
        self.scenario = sc = scenario
        self.batch = batch
        self.pi_term = pi_term
        self.params = sc.vessel
        self.dt = sc.dt
        self.integrator = integrator(sc.integrator)
        self.substeps = sc.substeps
        self.Q, self.R, self.G = Mat3(sc.Q), Mat3(sc.R), Mat3(sc.G)
        self.gamma1 = Mat3(sc.gamma1)
        self.act_limits = tuple(float(x) for x in sc.actuator_limits)
        self.fol_limits = tuple(float(x) for x in sc.follower_limits)
        self.max_err2 = None if sc.max_position_error is None else sc.max_position_error**2
        self.disturbances = sc.build_disturbances(batch)
        time_only = [d for d in self.disturbances if d.time_only]
        self._forces = [d for d in self.disturbances if d.provides_force and not d.time_only]
        self.grid = TimeGrid(sc.reference, time_only, sc.dt, scalar_rows=batch is None)
        currents = [d for d in self.disturbances if d.current() is not None]
        if len(currents) > 1:
            raise ValueError("scenario.disturbances: at most one 'current' entry is allowed")
        self._current = currents[0] if currents else None
        single = batch is None
        z = 0.0 if single else np.zeros(batch)
        self._zero = z
        self._no_force = (z, z, z)
        if single:
            self._no_saturation = (False, False, False)
        else:
            self._no_saturation = np.zeros((batch, 3), bool)
            self._no_saturation.setflags(write=False)  # shared by every state: read-only
        self._clip = clip if single else clip_batch
        self._row = self.grid.row if single else self.grid.batch
        self.info = self._info_single if single else self._info_batch
        self.observation = self._observation_single if single else self._observation_batch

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
        """The state of new episodes. One vessel: ``rng`` is its generator. A batch: ``rng`` is a list
        of per-run generators indexed like the batch, ``indices`` the runs to restart (all if None) and
        ``state`` the state the other runs keep.

        Draw order per run: the initial-state spread, then each disturbance in order.
        """
        z = self._zero
        if self.batch is None:
            x = self._initial_state(rng)
            for d in self.disturbances:
                d.reset(rng)
            none, free = self._no_force, self._no_saturation
            return self._observe(0, x, none, none, none, z, z, free, free)
        idx = list(range(self.batch)) if indices is None else list(indices)
        if state is None and len(idx) != self.batch:
            raise ValueError("Simulator.reset: restarting some runs of a batch needs the current state")
        if state is None:
            x = np.zeros((6, self.batch))
            k = np.zeros(self.batch, dtype=np.int64)
        else:
            x = np.array([*state.eta, *state.nu])  # (6, n) copy
            k = state.k.copy()
        for i in idx:
            x[:, i] = self._initial_state(rng[i])
            for d in self.disturbances:
                d.reset(rng[i], i)
            k[i] = 0
        if state is None:
            return self._observe(k, list(x), self._no_force, self._no_force, self._no_force, z, z,
                                 self._no_saturation, self._no_saturation)  # fmt: skip
        keep = np.ones(self.batch, bool)
        keep[idx] = False
        tau, tau_f, tau_env = (tuple(np.where(keep, c, 0.0) for c in v) for v in (state.tau, state.tau_follower,
                                                                                    state.tau_env))  # fmt: skip
        return self._observe(k, list(x), tau, tau_f, tau_env, np.where(keep, state.r1, 0.0),
                             np.where(keep, state.r2, 0.0), state.leader_saturated & keep[:, None],
                             state.follower_saturated & keep[:, None])  # fmt: skip

    # ------------------------------------------------------------------ step
    def _observe(self, k, x, tau, tau_f, tau_env, r1, r2, lsat, fsat) -> SimState:
        """The state at step ``k`` with vessel state ``x`` (6 components) after the given step."""
        row = self._row(k)
        ref = row[1:10]
        eta, nu = tuple(x[:3]), tuple(x[3:])
        e, nu_d, theta = tracking_errors(eta, nu, ref, self.gamma1)
        current = self._current.current() if self._current is not None else (self._zero, self._zero)
        return SimState(k, row[0], eta, nu, ref, e, nu_d, theta, tau, tau_f, tau_env, current, r1, r2, lsat, fsat,
                        self._diverged(x, e), row[10:13])  # fmt: skip

    def _diverged(self, x, e):
        total = x[0] + x[1] + x[2] + x[3] + x[4] + x[5]
        e2 = e[0] * e[0] + e[1] * e[1]
        if self.batch is None:
            return not math.isfinite(total) or (self.max_err2 is not None and e2 > self.max_err2)
        bad = ~np.isfinite(total)
        if self.max_err2 is not None:
            bad |= e2 > self.max_err2
        return bad

    def disturbance_force(self, state: SimState):
        """The scenario's disturbance force at ``state`` (held over the next step)."""
        X, Y, N = state.time_force
        for d in self._forces:
            fx, fy, fn = d.force(state.t, state.eta, state.nu)
            X, Y, N = X + fx, Y + fy, N + fn
        return X, Y, N

    def step(self, state: SimState, leader: Sequence | None, follower: Sequence | None) -> SimState:
        """The state one ``dt`` after ``state`` with the players' forces (3 floats, or (n, 3) arrays),
        both saturated at their limits; ``None`` for either player means no force from it."""
        if leader is None:
            pi_rc, lsat = self._no_force, self._no_saturation
        else:
            pi_rc, lsat = self._clip(leader, self.act_limits)
        if follower is None:  # no follower: skip clipping zeros (the batch's hot path)
            pi_rd, fsat = self._no_force, self._no_saturation
        else:
            pi_rd, fsat = self._clip(follower, self.fol_limits)
        tau_env = self.disturbance_force(state)
        r1, r2 = running_costs(state.theta, pi_rc, pi_rd, self.Q, self.R, self.G)
        if self.pi_term is not None:
            r2 = r2 + self.pi_term(state.theta, pi_rc, pi_rd)
        tau = (pi_rc[0] + pi_rd[0] + tau_env[0], pi_rc[1] + pi_rd[1] + tau_env[1], pi_rc[2] + pi_rd[2] + tau_env[2])
        params = self.params
        current = state.current if self._current is not None else None

        def f(t, s):
            return vessel_derivative(t, s, tau, params, current)

        x = integrate(self.integrator, f, state.t, [*state.eta, *state.nu], self.dt, self.substeps)
        for d in self.disturbances:
            d.advance()
        return self._observe(state.k + 1, x, pi_rc, pi_rd, tau_env, r1, r2, lsat, fsat)

    # ------------------------------------------------------------------ views
    def _observation_single(self, s: SimState) -> np.ndarray:
        return np.array(observation_vector(s.e, s.theta, s.nu, s.ref, s.eta[2]))

    def _observation_batch(self, s: SimState) -> np.ndarray:
        return np.stack(observation_vector(s.e, s.theta, s.nu, s.ref, s.eta[2]), axis=1)

    def observation_and_info(self, s: SimState) -> tuple[np.ndarray, dict]:
        """Both at once; for one vessel they are views of one fresh array (one allocation)."""
        if self.batch is not None:
            return self._observation_batch(s), self._info_batch(s)
        return self._info_single(s, observation_vector(s.e, s.theta, s.nu, s.ref, s.eta[2]))

    def _info_single(self, s: SimState, obs_components: list | None = None):
        """The per-step info of one vessel (arrays); with ``obs_components`` returns ``(obs, info)``
        built from one array."""
        extra = obs_components or ()
        flat = np.array(
            [*s.eta, *s.nu, *s.ref, *s.e, *s.theta, *s.tau, *s.tau_follower, *s.tau_env, *s.current, *extra]
        )
        sat = _SAT_PATTERNS[(*s.leader_saturated, *s.follower_saturated)].copy()
        info = {
            "t": s.t,
            "eta": flat[0:3],
            "nu": flat[3:6],
            "eta_ref": flat[6:9],
            "eta_ref_dot": flat[9:12],
            "eta_ref_ddot": flat[12:15],
            "e": flat[15:18],
            "theta": flat[18:21],
            "tau": flat[21:24],
            "tau_follower": flat[24:27],
            "tau_env": flat[27:30],
            "current": flat[30:32],
            "r1": s.r1,
            "r2": s.r2,
            "leader_saturated": sat[0:3],
            "follower_saturated": sat[3:6],
            "diverged": s.diverged,
        }
        return info if obs_components is None else (flat[32:], info)

    def _info_batch(self, s: SimState) -> dict:
        """The per-step info of a batch: arrays with a leading batch axis."""
        z = self._zero
        flat = np.empty((32, self.batch))
        comps = (*s.eta, *s.nu, *s.ref, *s.e, *s.theta, *s.tau, *s.tau_follower, *s.tau_env, *s.current)
        for i, c in enumerate(comps):
            flat[i] = c  # broadcasts floats (e.g. a constant reference heading)
        flat = flat.T
        return {
            "t": np.asarray(s.t + z, dtype=float),
            "eta": flat[:, 0:3],
            "nu": flat[:, 3:6],
            "eta_ref": flat[:, 6:9],
            "eta_ref_dot": flat[:, 9:12],
            "eta_ref_ddot": flat[:, 12:15],
            "e": flat[:, 15:18],
            "theta": flat[:, 18:21],
            "tau": flat[:, 21:24],
            "tau_follower": flat[:, 24:27],
            "tau_env": flat[:, 27:30],
            "current": flat[:, 30:32],
            "r1": np.asarray(s.r1 + z, dtype=float),
            "r2": np.asarray(s.r2 + z, dtype=float),
            "leader_saturated": np.asarray(s.leader_saturated),
            "follower_saturated": np.asarray(s.follower_saturated),
            "diverged": np.asarray(s.diverged),
        }

"""The simulator every environment shares: a state value and ``step(state, tau_leader, tau_follower)``.

In the spirit of Brax's ``step(state, action) -> state``: a :class:`SimState` is an immutable value (a
``NamedTuple``) and :meth:`Simulator.step` returns the next one without touching its argument or anything
else. A :class:`Simulator` holds what does not change during an episode (vessel parameters, integrator,
limits, cost weights, the time grid of the reference, the disturbances' parameters, drawn at reset); the state
carries everything that moves, the disturbance processes (a Gauss-Markov gust or current) and the sensors'
noise stream included (:mod:`usv_envs.noise`), so stepping a copy of a state twice gives the same numbers.

One step (:meth:`Simulator.step`): saturate the players' forces at the scenario's
limits (the one place anything is clipped, and it is reported), add the scenario's
disturbance force, evaluate the running costs at the start of the step, integrate with the scenario's
integrator's compiled kernel (:data:`usv_envs.dynamics.INTEGRATORS`; forces held over the step), then
compute the tracking errors at the new time and flag divergence.

The step is one compiled kernel (numba) over the runs: ``batch=None`` (one vessel) is the case ``n = 1`` of
the same code, so one env and a batch give the same numbers bit for bit (from
:data:`usv_envs._fast.PARALLEL_RUNS` runs up its parallel build splits the runs over threads, each run's
arithmetic unchanged). The Gymnasium env, the PettingZoo env and the vector envs are thin shells around it.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import NamedTuple

import numpy as np

from ._fast import PARALLEL_RUNS
from ._fast.step import GRID, REC, REF, SIM, new_records, observe, step_kernel
from .disturbances import Disturbance
from .dynamics import integrator
from .noise import NormalStream, StreamState, run_generator
from .scenario import Scenario
from .timegrid import TimeGrid
from .tracking import OBS_DIM, Weight
from .validation import optional_callable

__all__ = [
    "COLUMNS",
    "INFO_GETTERS",
    "INFO_KEYS",
    "RUN_FIELDS",
    "OBS_DIM",
    "DIVERGED_REASONS",
    "SCALARS",
    "WIDTH",
    "SimState",
    "Simulator",
]


PiTerm = Callable[[Sequence, Sequence, Sequence], object]


# Columns of SimState.data, the packed per-run record the kernel writes in one piece (its layout REC)
COLUMNS = {name: (getattr(REC, name), getattr(REC, name) + math.prod(shape)) for name, shape in REC.SHAPES.items()}
# why a run diverged (the code in the "diverged_reason" column and the info's "diverged_reason")
DIVERGED_REASONS = (
    "",
    "non-finite state",
    "position error beyond max_position_error",
    "non-finite observation",
    "non-finite running cost",
)
WIDTH = REC.size
_R = {name: REF.slot(name) for name in REF.SHAPES}  # the reference's blocks in SimState.ref
_REF, _FORCE = GRID.slot("ref"), GRID.slot("force")  # the blocks of a time-grid row
# the fields of SimState that hold one row per run (the others: the processes' and the noise's states)
RUN_FIELDS = ("k", "t", "data", "ref", "current", "time_force")
_FLAGS = ("leader_saturated", "follower_saturated", "diverged")
DIVERGED = REC.diverged  # the divergence flag's column


def _column(name: str):
    a, b = COLUMNS[name]
    if name in _FLAGS:
        return property(lambda self: self.data[:, a] != 0.0 if b == a + 1 else self.data[:, a:b] != 0.0)
    return property(lambda self: self.data[:, a] if b == a + 1 else self.data[:, a:b])


class SimState(NamedTuple):
    """The simulated world at one instant, for ``n`` vessels (``n = 1`` for a single-vessel env).

    ``data`` (n, :data:`WIDTH`) holds each run's record in one row (the kernel writes it in one
    piece and a rollout copies it in one piece); the named views below read it:
    ``eta``, ``nu`` (n, 3), ``e``, ``nu_d``, ``theta``, ``tau`` (applied leader force),
    ``tau_follower``, ``tau_env`` (n, 3; the forces that acted over the step that led here,
    zeros after a reset), ``r1``, ``r2`` (n,; the running costs at that step's start),
    ``leader_saturated``, ``follower_saturated`` (n, 3 bool), ``diverged`` (n,) and ``obs``
    (n, 14; :data:`usv_envs.tracking.OBS_NAMES`), ``tau_command`` (the leader's command before the
    actuators). What the players measure (the scenario's ``sensors``; equal to the truth without them):
    ``eta_meas``, ``nu_meas``, ``e_meas``, ``theta_meas`` (n, 3), and ``obs`` is computed from them.
    The costs, the divergence flag and the true views above use the true state. ``processes``, ``noise``
    and ``meas`` are what moves besides the vessel: the disturbances' process states, the sensors' noise
    stream and the measurement's offset from the truth (:mod:`usv_envs.noise`), so a state is the whole
    world and :meth:`Simulator.step` a pure function of it.
    """

    k: np.ndarray  # (n,) steps since reset
    t: np.ndarray  # (n,) s
    data: np.ndarray  # (n, WIDTH) the packed record (see COLUMNS)
    ref: np.ndarray  # (n, 9) the reference's nine components at t
    current: np.ndarray  # (n, 2) earth-frame current velocity (m/s)
    time_force: np.ndarray  # (n, 3) the time-only disturbance force at t (tabulated)
    processes: tuple = ()  # each disturbance's process state (None for one without), usv_envs.noise
    noise: StreamState | None = None  # the sensors' noise stream (None without sensor noise)
    meas: np.ndarray | None = None  # (n, 6) the sensors' bias plus noise at t (what is added to the truth)

    eta = _column("eta")
    nu = _column("nu")
    e = _column("e")
    nu_d = _column("nu_d")
    theta = _column("theta")
    tau = _column("tau")
    tau_follower = _column("tau_follower")
    tau_env = _column("tau_env")
    r1 = _column("r1")
    r2 = _column("r2")
    leader_saturated = _column("leader_saturated")
    follower_saturated = _column("follower_saturated")
    diverged = _column("diverged")
    obs = _column("obs")
    tau_command = _column("tau_command")
    eta_meas = _column("eta_meas")
    nu_meas = _column("nu_meas")
    e_meas = _column("e_meas")
    theta_meas = _column("theta_meas")
    diverged_reason = _column("diverged_reason")


# the info of a state: key -> its value for every run (a leading batch axis). The players' info:
# pose, velocity and tracking errors as measured (the scenario's sensors)
INFO_GETTERS = {
    "t": lambda s: s.t,
    "eta": lambda s: s.eta_meas,
    "nu": lambda s: s.nu_meas,
    "eta_ref": lambda s: s.ref[:, _R["eta"]],
    "eta_ref_dot": lambda s: s.ref[:, _R["eta_dot"]],
    "eta_ref_ddot": lambda s: s.ref[:, _R["eta_ddot"]],
    "e": lambda s: s.e_meas,
    "theta": lambda s: s.theta_meas,
    "tau": lambda s: s.tau,
    "tau_follower": lambda s: s.tau_follower,
    "tau_env": lambda s: s.tau_env,
    "current": lambda s: s.current,
    "r1": lambda s: s.r1,
    "r2": lambda s: s.r2,
    "leader_saturated": lambda s: s.leader_saturated,
    "follower_saturated": lambda s: s.follower_saturated,
    "diverged": lambda s: s.diverged,
    "diverged_reason": lambda s: s.diverged_reason.astype(np.int64),
}
INFO_KEYS = tuple(INFO_GETTERS)
# the blocks of one vessel's record its info views
_M = {k: REC.slot(k) for k in ("eta_meas", "nu_meas", "e_meas", "theta_meas", "tau", "tau_follower", "tau_env", "obs")}
_FLAG_BLOCK = slice(REC.leader_saturated, REC.diverged + 1)
# one vessel's scalar info values
SCALARS = {"t": float, "r1": float, "r2": float, "diverged": bool, "diverged_reason": int}


class Simulator:
    """The static part of a scenario's simulation and its disturbance processes (module docstring)."""

    def __init__(self, scenario: Scenario, batch: int | None = None, pi_term: PiTerm | None = None) -> None:
        self.scenario = sc = scenario
        self.batch = batch
        self.n = n = 1 if batch is None else batch
        self.pi_term = optional_callable("pi_term", pi_term, "pi_term(theta, pi_rc, pi_rd)")
        self.params = sc.vessel
        self.dt = sc.dt
        self.integrator = integrator(sc.integrator)
        self.substeps = sc.substeps
        weights = [Weight(w) for w in (sc.Q, sc.R, sc.G, sc.Qe)]
        self.act_limits = tuple(float(x) for x in sc.actuator_limits)
        self.fol_limits = tuple(float(x) for x in sc.follower_limits)
        max_err2 = math.inf if sc.max_position_error is None else sc.max_position_error**2
        lag = sc.thruster_time_constant
        self._P = SIM.pack(
            coefficients=sc.vessel.coefficients.array,
            limits=[self.act_limits, self.fol_limits],
            weights=[w.m for w in weights],
            gamma1=Weight(sc.gamma1).m,
            weights_diag=all(w.diag for w in weights),
            gamma1_diag=Weight(sc.gamma1).diag,
            dt=self.dt,
            substeps=self.substeps,
            max_err2=max_err2,
            sensing=sc.sensing,
            lag=sc.actuator_dynamics,
            alpha=1.0 - math.exp(-self.dt / lag) if lag else 1.0,
            rate=np.full(3, math.inf) if sc.rate_limits is None else sc.rate_limits,
        )
        self.disturbances = sc.build_disturbances(n)
        time_only = [d for d in self.disturbances if d.time_only]
        self._forces = [(j, d) for j, d in enumerate(self.disturbances) if d.provides_force and not d.time_only]
        # whether any disturbance has a process that moves (the others' states are passed on as they are)
        self._advancing = any(type(d).advance is not Disturbance.advance for d in self.disturbances)
        self.grid = TimeGrid(sc.reference, time_only, sc.dt)
        currents = [d for d in self.disturbances if d.provides_current]
        if len(currents) > 1:
            raise ValueError("scenario.disturbances: at most one 'current' entry is allowed")
        self._current = currents[0] if currents else None
        self._current_index = self.disturbances.index(self._current) if currents else None
        self._zeros3 = np.zeros((n, 3))  # no force (the kernels only read it)
        self._kernel = self._build(n)  # MissingKernelError for an integrator without a compiled kernel
        self._no_current = np.zeros((n, 2))
        self._offset = np.zeros(n, dtype=np.int64)  # per run: steps of the exogenous signals' time offset
        self._scale = np.ones(n)  # per run: the disturbance forces' scale
        # the sensors: per run, the measurement's offset from the truth (bias + noise) at the current step
        self._bias, self._noise_std = np.array(sc.sensor_bias), np.array(sc.sensor_noise)
        self._meas0 = np.tile(self._bias, (n, 1))  # without noise, what every state measures
        self._noise = NormalStream(6, n) if any(sc.sensor_noise) else None

    @property
    def _step(self):
        """The step's batch kernel for this scenario's integrator (built once per integrator)."""
        return step_kernel(self.integrator.compiled())

    def _build(self, n: int):
        return self._step.parallel if n >= PARALLEL_RUNS else self._step.serial  # the batch kernel's build for n

    def __getstate__(self) -> dict:  # the compiled kernel is rebuilt, not pickled
        return {k: v for k, v in self.__dict__.items() if k != "_kernel"}

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._kernel = self._build(self.n)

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

        Draw order per run: the initial-state spread, the time offset and the disturbance scale
        (each only when the scenario's ``randomize`` asks for it), then each disturbance in order, then
        the seed of the sensors' noise stream (only with sensor noise).
        """
        if self.batch is None:
            rng, indices, state = [rng], None, None
        idx = list(range(self.n)) if indices is None else list(indices)
        if state is None and len(idx) != self.n:
            raise ValueError("Simulator.reset: restarting some runs of a batch needs the current state")
        draws, gens = [{} for _ in self.disturbances], {}
        if state is None:
            x, k = np.zeros((self.n, 6)), np.zeros(self.n, dtype=np.int64)
        else:
            x, k = np.concatenate([state.eta, state.nu], axis=1), state.k.copy()
        sc = self.scenario
        for i in idx:
            x[i] = self._initial_state(rng[i])
            if sc.time_offset_steps:
                self._offset[i] = rng[i].integers(0, sc.time_offset_steps + 1)
            if sc.disturbance_scale:
                self._scale[i] = rng[i].uniform(1.0 - sc.disturbance_scale, 1.0 + sc.disturbance_scale)
            for j, d in enumerate(self.disturbances):
                draws[j][None if self.batch is None else i] = d.reset(rng[i], i)
            if self._noise is not None:
                gens[i] = run_generator(rng[i])
            k[i] = 0
        old = state if state is not None else SimState(*(None,) * 6, self._initial_processes(), None, self._meas0)
        processes = tuple(d.restart(p, dr) for d, p, dr in zip(self.disturbances, old.processes, draws))
        noise, meas = None, self._meas0
        if self._noise is not None:  # the restarted runs' first measurement; the others keep theirs
            noise, first = self._noise.start(self._noise.initial() if state is None else state.noise, gens, read=True)
            meas = old.meas.copy()
            meas[idx] = self._bias + self._noise_std * first
        keep = np.ones(self.n, bool)
        keep[idx] = False
        # the runs that go on keep their last step's forces, costs and flags
        D = new_records(x, None if state is None else state.data, keep)
        t, ref, time_force = self._grid(k)
        observe(D, ref, meas, self._P)
        return SimState(k, t, D, ref, self._current_now(processes), time_force, processes, noise, meas)

    def _initial_processes(self) -> tuple:
        return tuple(d.initial_state() for d in self.disturbances)

    def time_offset(self, run: int = 0) -> float:
        """Run ``run``'s time offset of the exogenous signals (s; ``randomize.time_offset``, drawn at reset)."""
        return float(self._offset[run]) * self.dt

    def disturbance_scale(self, run: int = 0) -> float:
        """Run ``run``'s factor on every disturbance force (``randomize.disturbance_scale``; 1 without it)."""
        return float(self._scale[run]) if self.scenario.disturbance_scale else 1.0

    def _grid(self, k):
        """``(t, ref (n, 9), time_force (n, 3))`` at steps ``k``, as contiguous arrays: the reference and
        the time-only force at each run's ``k + offset``, scaled by its disturbance scale (``randomize``)."""
        g = self.grid
        sc = self.scenario
        if self.n == 1:  # one vessel: the same numbers by scalar operations (fewer small-array calls)
            k0 = int(k[0])
            kk0 = k0 + int(self._offset[0])
            if kk0 < g.columns_t.shape[0]:
                row = g.columns_t[kk0 : kk0 + 1].copy()  # (1, 13), a copy: states must not share the cache
                if sc.time_offset_steps:
                    row[0, GRID.t] = k0 * self.dt  # the episode's own time
                if sc.disturbance_scale:
                    row[0, _FORCE] *= self._scale[0]
                return row[:, GRID.t], row[:, _REF], row[:, _FORCE]
        kk = k + self._offset if sc.time_offset_steps else k
        if sc.time_offset_steps and int(kk.max()) < g.columns.shape[1]:
            row = g.columns_t[kk]  # (n, 13): one gathered row per run (a copy)
        else:
            row = np.ascontiguousarray(g.batch(kk).T)
        if sc.time_offset_steps:
            row[:, GRID.t] = k * self.dt  # the episode's own time
        if sc.disturbance_scale:
            row[:, _FORCE] *= self._scale[:, None]
        return row[:, GRID.t], row[:, _REF], row[:, _FORCE]

    def _current_now(self, processes: tuple) -> np.ndarray:
        if self._current is None:
            return self._no_current
        vx, vy = self._current.current(processes[self._current_index])
        return np.stack([np.broadcast_to(vx, (self.n,)), np.broadcast_to(vy, (self.n,))], axis=1)

    def compiled_inputs(self, steps: int):
        """``(step, P, rows)`` for a compiled episode (the protocol of :mod:`usv_envs.rollout`): the step's
        batch kernel (:func:`usv_envs._fast.step_kernel`; its ``.serial`` build is what a compiled loop
        calls), its constants and the time grid's rows ``(steps + 1, GRID.size)`` from step 0 (``t``, the
        reference's nine components, the time-only disturbance force). None when the episode needs Python
        between steps: a disturbance force or a current that is not a function of time alone, a Pi term,
        or sensors (the players then measure something other than the state the compiled loop reads)."""
        if self._forces or self._current is not None or self.pi_term is not None or self.scenario.sensing:
            return None
        if np.ptp(self._offset) or np.ptp(self._scale):  # the runs see different exogenous signals
            return None
        k = np.arange(steps + 1)
        return self._step, self._P, self._grid_rows(k)

    def _grid_rows(self, k: np.ndarray) -> np.ndarray:
        """The grid rows ``(len(k), 13)`` that every run of this batch sees (one offset and scale)."""
        sc = self.scenario
        rows = np.ascontiguousarray(self.grid.batch(k + self._offset[0]).T)
        if sc.time_offset_steps:
            rows[:, GRID.t] = k * self.dt
        if sc.disturbance_scale:
            rows[:, _FORCE] *= self._scale[0]
        return rows

    def with_vessel(self, state: SimState, eta=None, nu=None) -> SimState:
        """A copy of ``state`` with the vessel's pose and/or velocity replaced and the tracking errors,
        divergence flag and observation recomputed for them."""
        D = state.data.copy()
        if eta is not None:
            D[:, REC.slot("eta")] = eta
        if nu is not None:
            D[:, REC.slot("nu")] = nu
        observe(D, state.ref, state.meas, self._P)
        return state._replace(data=D)

    def disturbance_force(self, state: SimState) -> np.ndarray:
        """The scenario's disturbance force at ``state`` (n, 3), held over the next step."""
        F = state.time_force  # already scaled (randomize.disturbance_scale)
        if self._forces:
            F = F.copy()
            eta, nu = tuple(state.eta.T), tuple(state.nu.T)
            s = self._scale if self.scenario.disturbance_scale else 1.0
            for j, d in self._forces:
                fx, fy, fn = d.force(state.t, eta, nu, state.processes[j])
                F[:, 0] += s * fx
                F[:, 1] += s * fy
                F[:, 2] += s * fn
        return F

    def step(self, state: SimState, leader, follower) -> SimState:
        """The state one ``dt`` after ``state`` with the players' forces ((n, 3) arrays, or (3,) for one
        vessel), both saturated at their limits; ``None`` for either player means no force from it."""
        lead = self._zeros3 if leader is None else np.asarray(leader, dtype=np.float64).reshape(self.n, 3)
        fol = self._zeros3 if follower is None else np.asarray(follower, dtype=np.float64).reshape(self.n, 3)
        tau_env = self.disturbance_force(state)
        k = state.k + 1
        t, ref, time_force = self._grid(k)
        noise, meas = state.noise, state.meas
        if noise is not None:  # the sensors' noise at the new step
            w, noise = self._noise.next(noise)
            meas = self._bias + self._noise_std * w
        D = self._kernel(state.data, lead, fol, tau_env, state.current, ref, meas, self._P)
        if self.pi_term is not None:  # components as floats for one vessel, (n,) arrays for a batch
            new = SimState(k, t, D, ref, state.current, time_force)
            parts = [tuple(a.T) for a in (state.theta, new.tau, new.tau_follower)]
            if self.batch is None:
                parts = [tuple(float(c[0]) for c in p) for p in parts]
            D[:, REC.r2] += self.pi_term(*parts)
        processes = state.processes
        if self._advancing:
            processes = tuple(d.advance(p) for d, p in zip(self.disturbances, processes))
        return SimState(k, t, D, ref, self._current_now(processes), time_force, processes, noise, meas)

    # ------------------------------------------------------------------ views
    def observation(self, s: SimState) -> np.ndarray:
        """The observation: (14,) for one vessel, (n, 14) for a batch."""
        return s.obs[0].copy() if self.batch is None else s.obs

    def observation_and_info(self, s: SimState) -> tuple[np.ndarray, dict]:
        if self.batch is None:
            return self._info_single(s)
        return self.observation(s), self.info(s)

    def info(self, s: SimState) -> dict:
        """The per-step info: arrays with a leading batch axis (views of the state, which no later step
        changes), or one vessel's values (views of one fresh copy of its row)."""
        if self.batch is None:
            return self._info_single(s)[1]
        return {key: get(s) for key, get in INFO_GETTERS.items()}

    def _info_single(self, s: SimState) -> tuple[np.ndarray, dict]:
        """``(obs, info)`` of one vessel: the values of :data:`INFO_GETTERS` for run 0 (floats for
        :data:`SCALARS`), built from one copy of the row (tested equal)."""
        d = s.data[0].copy()  # one allocation: the observation and the info are views of it
        sat = d[_FLAG_BLOCK] != 0.0  # the three flag blocks are adjacent
        r = s.ref[0].copy()
        info = {
            "t": float(s.t[0]),
            "eta": d[_M["eta_meas"]],
            "nu": d[_M["nu_meas"]],
            "eta_ref": r[_R["eta"]],
            "eta_ref_dot": r[_R["eta_dot"]],
            "eta_ref_ddot": r[_R["eta_ddot"]],
            "e": d[_M["e_meas"]],
            "theta": d[_M["theta_meas"]],
            "tau": d[_M["tau"]],
            "tau_follower": d[_M["tau_follower"]],
            "tau_env": d[_M["tau_env"]],
            "current": s.current[0].copy(),
            "r1": float(d[REC.r1]),
            "r2": float(d[REC.r2]),
            "leader_saturated": sat[0:3],
            "follower_saturated": sat[3:6],
            "diverged": bool(sat[6]),
            "diverged_reason": int(d[REC.diverged_reason]),
        }
        return d[_M["obs"]], info

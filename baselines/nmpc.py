"""Nonlinear model-predictive control: a receding horizon on the nominal model with a predicting disturbance
observer (``nmpc``), and the same controller with the true model and the known future (``nmpc-oracle``).

Every control period (``interval``, 0.1 s: ``m`` simulation steps, the command held) the controller
minimizes the scenario's leader cost over a horizon of ``N`` intervals, summed at every simulation step as
the simulator sums J2: ``sum dt (theta' Q theta + tau' R tau)`` over the horizon, within the actuator
limits. The prediction (:mod:`baselines._nmpc_model`) runs the simulator's own integrator on

- ``nmpc``: the scenario's nominal model (``scenario.nominal``, what model-based controllers are told)
  plus the lumped disturbance predicted by the observer (:class:`baselines._nmpc_solve.Observer`:
  everything the nominal model misses, the plant's damping and the external force, as a bias plus a
  sinusoid, or a held value or a ramp), and the reference extrapolated from its value, rate and
  acceleration now (what a controller sees; the reference's formula and the episode's time offset are
  not told to it);
- ``nmpc-oracle``: the true plant (``scenario.vessel``), the future disturbance force and reference of the
  simulator's time grid (:class:`usv_envs.timegrid.TimeGrid`). Only time-only disturbances have a future
  that is a function of time, so a scenario with another disturbance or with randomization (a drawn time
  offset or force scale) is refused (:class:`OracleUnavailable`).

The optimization is a real-time iteration (Diehl 2005, the acados scheme): from the last solution shifted
by one interval, ``iterations`` Gauss-Newton steps, each a rollout with its sensitivities (compiled C) and
a condensed box-constrained QP (DAQP, or projected Newton where CasADi lacks it:
:func:`baselines._nmpc_solve.gauss_newton_step`); the first solve of an episode takes ``first_iterations``.
Each run of a batch is its own problem, solved in turn. :attr:`NMPC.updates` counts the solves since
:meth:`NMPC.reset` (:mod:`usv_envs.compute_time`: ``compute_ms_per_update`` is one solve).

Safeguards: the predicted disturbance is clipped at ``PREDICTION_BOUND`` actuator limits per axis (a
harmonic model at a low ``omega`` can let its bias and its sinusoid drift apart while their sum follows the
measurement, and their extrapolation overflow the rollout), and a solve whose prediction is not finite
keeps the last plan (counted in :attr:`NMPC.failed`).

What the causal ``nmpc`` is told: the nominal model, the costs, the limits, and its settings. The harmonic
model's ``omega`` is a setting like the other controllers' gains, chosen by the same configuration sweep
(``usv-stackelberg sweep nmpc``, the budget of ``sweep dob-smc`` and ``sweep irl``: 32 configurations on
``paper`` seeds 1000-1002, objective J2; ``baselines/hyperparams/nmpc_space.yml`` searches it over
0.3-3 rad/s), not the scenario's disturbance frequency read from its configuration.

The thrusters' lag (``realistic``) is not modeled: its effect is part of what the observer estimates.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import asdict, dataclass, fields
from pathlib import Path

import numpy as np

from usv_envs.files import atomic_write_text, check_format, load_json
from usv_envs.info import measured
from usv_envs.scenario import Scenario, load_scenario
from usv_envs.timegrid import TimeGrid
from usv_envs.validation import check_keys, choice, number

from ._nmpc_model import PARAM, PARAMS, rollout_function
from ._nmpc_solve import MODELS, Observer, dense_qp, gauss_newton_step, nominal_forces

__all__ = ["NMPC", "ORACLE_SETTINGS", "NMPCSettings", "OracleUnavailable"]

FORMAT = "usv-stackelberg/nmpc"
FORMAT_VERSION = 1
PREDICTION_BOUND = 5.0  # the predicted disturbance is clipped at this many actuator limits, per axis


class OracleUnavailable(ValueError):
    """The scenario's future disturbance is not a function of time (``nmpc-oracle`` cannot know it)."""


@dataclass(frozen=True)
class NMPCSettings:
    """The controller's knobs (module docstring). The defaults of ``horizon``, ``disturbance_model`` and
    ``observer_bandwidth`` are the best of ``usv-stackelberg sweep nmpc --samples 32 --objective J2
    --workers 1`` on ``paper`` (``studies/nmpc_paper_J2``; ``omega`` is not read by the ramp model); what they
    give on the other scenarios, where they do not carry over, is in docs/guides/baselines.md."""

    horizon: float = 2.0  # s, the prediction horizon (a multiple of interval)
    interval: float = 0.1  # s, the control period (a multiple of the scenario's dt)
    disturbance_model: str = "ramp"  # constant | ramp | harmonic (baselines._nmpc_solve)
    observer_bandwidth: float = 8.527992858727515  # 1/s, radius of the observer's poles
    omega: float = 1.0  # rad/s, the harmonic model's frequency
    iterations: int = 1  # Gauss-Newton steps per update (1: the real-time iteration)
    first_iterations: int = 10  # Gauss-Newton steps of an episode's first update
    integration_steps: int | None = None  # integrator steps per interval (None: one per simulation step)

    def __post_init__(self) -> None:
        for name in ("horizon", "interval", "observer_bandwidth", "omega"):
            object.__setattr__(self, name, number(f"NMPCSettings.{name}", getattr(self, name), positive=True))
        object.__setattr__(
            self, "disturbance_model", choice("NMPCSettings.disturbance_model", self.disturbance_model, MODELS)
        )
        for name in ("iterations", "first_iterations"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
                raise ValueError(f"NMPCSettings.{name} must be a positive integer, got {v!r}")
            object.__setattr__(self, name, int(v))
        v = self.integration_steps
        if v is not None and (isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1):
            raise ValueError(f"NMPCSettings.integration_steps must be a positive integer or None, got {v!r}")


# nmpc-oracle's default: a 3 s horizon (with the true model and future, a longer horizon only helps; on the
# paper's exact experiment, seed 0: J2 3785.8 at 3 s, 3968.5 at 2 s, against the optimum's 3761.7)
ORACLE_SETTINGS = NMPCSettings(horizon=3.0)


def _multiple(field: str, value: float, unit: float, what: str) -> int:
    k = round(value / unit)
    if k < 1 or not math.isclose(k * unit, value, rel_tol=1e-9, abs_tol=1e-12):
        raise ValueError(f"NMPCSettings.{field} must be a positive multiple of {what} = {unit} s, got {value!r}")
    return int(k)


class NMPC:
    """The NMPC leader: ``reset()``, ``act(obs, info) -> tau``, ``save``/``load`` (module docstring).

    Args:
        scenario: a scenario (name, path, dict or object): its nominal model (the true plant with
            ``oracle``), costs, ``dt``, integrator and actuator limits.
        settings: :class:`NMPCSettings` (default: the tuned defaults; with ``oracle``, :data:`ORACLE_SETTINGS`).
        oracle: the ``nmpc-oracle`` variant (true model, known future); :class:`OracleUnavailable` for a
            scenario whose future disturbance is not a function of time.
        compiled: the prediction as compiled C (None: when a C compiler is found).
    """

    def __init__(self, scenario="paper", settings: NMPCSettings | None = None, *, oracle=False, compiled=None):
        self.scenario = sc = load_scenario(scenario)
        self.oracle = bool(oracle)
        self.settings = s = settings or (ORACLE_SETTINGS if self.oracle else NMPCSettings())
        self.name = "nmpc-oracle" if self.oracle else "nmpc"
        self.m = _multiple("interval", s.interval, sc.dt, "the scenario's dt")
        self.N = _multiple("horizon", s.horizon, s.interval, "the interval")
        self.model = sc.vessel if self.oracle else sc.nominal
        self.M = self.model.mass_matrix
        self.R = np.asarray(sc.R, float)
        self.rho = sc.dt * self.m
        self.limits = np.asarray(sc.actuator_limits, float)
        self._grid = self._oracle_grid() if self.oracle else None  # refused before anything is compiled
        self.G = rollout_function(
            sc, self.model, intervals=self.N, steps=self.m, integration_steps=s.integration_steps, compiled=compiled
        )
        self.qp = dense_qp(3 * self.N)
        self.offsets = np.arange(self.N * self.m) * sc.dt  # the horizon's steps, from the update
        self.observer = Observer(s.disturbance_model, bandwidth=s.observer_bandwidth, omega=s.omega, dt=sc.dt)
        self._phi = self.observer.transitions(self.offsets)
        self.solve_ms: list[float] = []  # the time of every solve since reset (one run's control update)
        self.reset()

    def _oracle_grid(self) -> np.ndarray:
        sc = self.scenario
        ds = sc.build_disturbances(None)
        other = sorted({getattr(d, "type_name", type(d).__name__) for d in ds if not d.time_only})
        if other or sc.time_offset_steps or sc.disturbance_scale:
            why = f"disturbances {other}" if other else "randomize.time_offset / disturbance_scale"
            raise OracleUnavailable(
                f"nmpc-oracle knows the future only of time-only disturbances without randomization "
                f"(scenario {sc.name!r}: {why})"
            )
        grid = TimeGrid(sc.reference, [d for d in ds if d.time_only], sc.dt)
        return grid.compute(np.arange(sc.horizon_steps + self.N * self.m + 1)).T  # (k, 13)

    def reset(self) -> None:
        """Forget the episodes: the next ``act`` starts the observers and the solutions afresh."""
        self.U: np.ndarray | None = None  # (n, N, 3) the last solutions
        self.k: np.ndarray | None = None  # (n,) steps since each run's start
        self._u: np.ndarray | None = None  # (n, 3) the observer's input over the last step
        self._restart: np.ndarray | None = None
        self.command: np.ndarray | None = None
        self.updates = 0  # solves since reset (usv_envs.compute_time: compute_ms_per_update is one solve)
        self.failed = 0  # solves whose prediction was not finite (the last plan kept)
        self.solve_ms = []

    def reset_runs(self, indices) -> None:
        """Restart runs ``indices`` of the current batch at the next ``act`` (a vector env's autoreset)."""
        if self.k is None:
            return
        idx = np.asarray(indices, dtype=np.intp)
        if idx.size and (idx.min() < 0 or idx.max() >= self.k.shape[0]):
            raise ValueError(f"NMPC.reset_runs: runs {idx.tolist()} outside the batch of {self.k.shape[0]}")
        if self._restart is None:
            self._restart = np.zeros(self.k.shape[0], dtype=bool)
        self._restart[idx] = True

    def act(self, obs: np.ndarray, info) -> np.ndarray:
        """The commanded force for the state(s) in ``info``: (3,) for one vessel, (n, 3) for a batch."""
        meas, ref, single = measured(info)
        n = meas.shape[0]
        eta, nu = meas[:, 0:3], meas[:, 3:6]
        q = nu @ self.M.T
        if self.k is not None and self.k.shape[0] != n:
            raise ValueError(f"NMPC.act: {n} vessels, but this episode started with {self.k.shape[0]}; call reset()")
        if self.k is None:
            self.k, self.U, self.command = np.zeros(n, np.int64), np.zeros((n, self.N, 3)), np.zeros((n, 3))
            self.observer.start(q)
            fresh = np.ones(n, bool)
        else:
            self.observer.update(q, self._u)
            fresh = np.zeros(n, bool) if self._restart is None else self._restart
            if fresh.any():
                self.observer.start(q, fresh)
                self.k[fresh], self.U[fresh] = 0, 0.0
        self._restart = None
        t = np.asarray(info["t"], dtype=float).reshape(n)
        for i in np.flatnonzero(self.k % self.m == 0):
            start = time.perf_counter()
            x0 = np.concatenate([eta[i], nu[i]])
            self.command[i] = self._solve(i, x0, ref[i], t[i], first=bool(self.k[i] == 0))
            self.solve_ms.append(1e3 * (time.perf_counter() - start))
            self.updates += 1
        self.k += 1
        applied = np.clip(self.command, -self.limits, self.limits)
        self._u = applied - nominal_forces(self.model.coefficients, nu)
        out = self.command.copy()
        return out[0] if single else out

    def _parameters(self, i: int, ref: np.ndarray, t: float) -> np.ndarray:
        """The horizon's per-step parameters (N, PARAMS m) of run ``i``: the reference and the force."""
        if self.oracle:
            k0 = int(round(t / self.scenario.dt))
            rows = self._grid[k0 : k0 + self.N * self.m]
            p = rows[:, 1:]  # the grid's columns after t: the reference, the force (PARAM's order)
        else:
            s = self.offsets[:, None]
            pos, vel, acc = ref[0:3], ref[3:6], ref[6:9]
            p = np.empty((self.offsets.size, PARAMS))
            p[:, 0:3] = pos + s * vel + 0.5 * s * s * acc
            p[:, 3:6] = vel + s * acc
            p[:, 6:9] = acc
            bound = PREDICTION_BOUND * self.limits
            p[:, PARAM.force : PARAM.force_end] = np.clip(self._phi @ self.observer.z[i, :, 1:].T, -bound, bound)
        return p.reshape(self.N, self.m * PARAMS)

    def _solve(self, i: int, x0: np.ndarray, ref: np.ndarray, t: float, first: bool) -> np.ndarray:
        P = self._parameters(i, ref, t)
        U = self.U[i]
        if not first:
            U = np.concatenate([U[1:], U[-1:]])
        for _ in range(self.settings.first_iterations if first else self.settings.iterations):
            H, g, _ = self.G(x0, U, P)
            if not (np.isfinite(H).all() and np.isfinite(g).all()):
                self.failed += 1  # the prediction overflowed: keep the last plan
                break
            U = gauss_newton_step(U, H, g, self.limits, self.qp)
        self.U[i] = U
        return U[0]

    # ------------------------------------------------------------------ persistence
    def save(self, path: str | Path) -> None:
        """Write the settings, the variant and the scenario as JSON, atomically."""
        payload = {
            "format": FORMAT,
            "version": FORMAT_VERSION,
            "scenario": self.scenario.config,
            "oracle": self.oracle,
            "settings": asdict(self.settings),
        }
        atomic_write_text(path, json.dumps(payload, indent=2))

    @classmethod
    def load(cls, path: str | Path, scenario=None, *, compiled=None) -> NMPC:
        """Read a file written by :meth:`save`; ``scenario`` runs the settings on another scenario
        (``compiled`` as for the constructor)."""
        what = "NMPC controller"
        payload = check_format(load_json(path, what), path, FORMAT, FORMAT_VERSION, what)
        try:
            known = {f.name for f in fields(NMPCSettings)}
            settings = NMPCSettings(**check_keys(f"{path}: settings", payload.get("settings"), known))
        except (TypeError, ValueError) as err:
            raise ValueError(f"{path}: invalid NMPC settings ({err})") from None
        sc = payload["scenario"] if scenario is None else scenario
        sc = sc if isinstance(sc, Scenario) else load_scenario(sc)
        return cls(sc, settings, oracle=bool(payload.get("oracle")), compiled=compiled)

"""Environmental disturbances: body-frame forces (sinusoid, waves, gusts) and a current.

Each disturbance is a small stateful object built from a config dict by
:func:`make_disturbance` (unknown keys are errors). It runs for one vessel
(``batch=None``: floats in, floats out) or for a batch of ``n`` vessels (arrays of
shape ``(n,)``), with the same code. Interface:

- ``reset(rng, index=None)``: draw run ``index``'s randomness from the environment's generator
  ``rng`` (wave phases are kept by the disturbance, constant over the episode; a Gauss-Markov
  process returns its run's draws, for :meth:`~Disturbance.restart`).
- ``initial_state()``, ``restart(state, draws) -> state``: the process's state (a value the
  simulator's state carries; None for a disturbance without one) before any reset, and with the
  runs of ``draws`` (index -> what ``reset`` returned) restarted.
- ``force(t, eta, nu, state) -> (X, Y, N)`` (N, N, N m, body frame) or ``None`` for a
  disturbance that is not a force (the current).
- ``current(state) -> (V_x, V_y)`` earth-frame current velocity (m/s) or ``None``.
- ``advance(state) -> state``: the process one environment step ``dt`` later; the state it was
  given is left as it was (:mod:`usv_envs.noise`).

Forces are evaluated at the start of each step and held over it, like the control
forces, so the force reported in ``info["tau_env"]`` is exactly what entered the
dynamics. The current acts through the relative velocity in the damping (see
:mod:`usv_envs.dynamics`).

Gauss-Markov processes (:class:`usv_envs.noise.GaussMarkov`) use the exact discretization of the
Ornstein-Uhlenbeck equation, started from the stationary distribution; each run's noise comes from
its own generator, seeded from ``rng`` at reset, so a batch of runs draws exactly the numbers the
same runs draw one at a time.
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Mapping
from typing import Any

import numpy as np
from scipy import integrate as _integrate

from ._fast.waves import wave_force
from .frames import ops_for
from .noise import GaussMarkov
from .validation import check_keys, choice, number, positive_int, vector
from .vessel import VesselParams

__all__ = [
    "DISTURBANCES",
    "Current",
    "Disturbance",
    "Gusts",
    "SinusoidForce",
    "Waves",
    "make_disturbance",
    "spectrum_density",
]

MAX_WAVE_COMPONENTS = 10_000  # a bound on the per-step work of a wave field
GRAVITY = 9.81  # m/s^2
WATER_DENSITY = 1025.0  # kg/m^3


def _vec3(name: str, value: Any, owner: str, nonneg: bool = False) -> np.ndarray:
    return np.array(vector(f"disturbances[{owner}].{name}", value, 3, nonneg=nonneg, scalar_ok=True))


def _scalar(name: str, value: Any, owner: str, positive: bool = False, nonneg: bool = False) -> float:
    return number(f"disturbances[{owner}].{name}", value, positive, nonneg)


class Disturbance:
    """Base class (see the module docstring for the interface)."""

    type_name = "base"
    provides_force = False
    provides_current = False
    time_only = False  # True: the force depends on t alone (tabulated by the core)

    def __init__(self, batch: int | None, dt: float) -> None:
        self.batch = batch
        self.dt = dt

    def reset(self, rng: np.random.Generator, index: int | None = None):
        """Draw run ``index``'s randomness from ``rng``; what a process's :meth:`restart` needs (or None)."""

    def initial_state(self):
        """The process's state before any reset (None: no process)."""

    def restart(self, state, draws: dict):
        """``state`` with the runs of ``draws`` (index -> :meth:`reset`'s value) restarted."""
        return state

    def start(self, rng: np.random.Generator, index: int | None = None, state=None):
        """:meth:`reset` then :meth:`restart` of one run (from :meth:`initial_state` when ``state`` is None)."""
        draw = self.reset(rng, index)
        return self.restart(self.initial_state() if state is None else state, {index: draw})

    def force(self, t, eta, nu, state=None):
        """Body-frame force ``(X, Y, N)`` at the start of the step, or ``None``."""
        return None

    def current(self, state=None):
        """Earth-frame current velocity ``(V_x, V_y)``, or ``None``."""
        return None

    def advance(self, state):
        """The process's state one step ``dt`` later (a new value)."""
        return state


class SinusoidForce(Disturbance):
    """Per axis ``bias + amplitude * sin(omega * t + phase)`` (N, N, N m; rad/s; rad).

    The paper's disturbance is three of these: ``d1 = -7.5 sin t``, ``d3 = -3 sin t``
    (reconstructed; the OCR reads ``-3t``) and ``d2 = 5.2 sin t cos 0.1t``, written
    as ``2.6 sin(1.1 t) + 2.6 sin(0.9 t)``.
    """

    type_name = "sinusoid"
    provides_force = True
    time_only = True

    def __init__(self, batch, dt, *, amplitude=0.0, omega=1.0, phase=0.0, bias=0.0, vessel=None):
        super().__init__(batch, dt)
        o = self.type_name
        self.amplitude = _vec3("amplitude", amplitude, o)
        self.omega = _vec3("omega", omega, o)
        self.phase = _vec3("phase", phase, o)
        self.bias = _vec3("bias", bias, o)
        self._bias = tuple(float(b) for b in self.bias)
        self._terms = [
            (i, float(self.amplitude[i]), float(self.omega[i]), float(self.phase[i]))
            for i in range(3)
            if self.amplitude[i] != 0.0
        ]

    def force(self, t, eta, nu, state=None):
        sin = ops_for(t).sin
        z = 0.0 * t
        out = [self._bias[0] + z, self._bias[1] + z, self._bias[2] + z]
        for i, a, w, p in self._terms:
            out[i] = out[i] + a * sin(w * t + p)
        return out


def spectrum_density(omega, spectrum: str, hs: float, tp: float, gamma: float = 3.3) -> np.ndarray:
    """One-sided wave spectrum ``S(omega)`` (m^2 s/rad), normalized so ``m0 = hs^2 / 16``.

    ``pm``: Pierson-Moskowitz (Bretschneider form, modal frequency ``2 pi / tp``);
    ``jonswap``: the same times the peak enhancement ``gamma^exp(-(w - wp)^2 / (2 s^2 wp^2))``,
    ``s = 0.07`` below the peak and ``0.09`` above, renormalized numerically to ``m0``.
    """
    return (
        _spectrum_shape(np.asarray(omega, dtype=float), spectrum, tp, gamma)
        * (hs**2 / 16.0)
        / _shape_m0(spectrum, tp, gamma)
    )


def _spectrum_shape(w, spectrum, tp, gamma):
    wp = 2.0 * math.pi / tp
    w = np.maximum(w, 1e-12)
    base = w**-5 * np.exp(-1.25 * (wp / w) ** 4)
    if spectrum == "pm":
        return base
    sigma = np.where(w <= wp, 0.07, 0.09)
    return base * gamma ** np.exp(-((w - wp) ** 2) / (2.0 * sigma**2 * wp**2))


def _shape_m0(spectrum, tp, gamma):
    wp = 2.0 * math.pi / tp
    if spectrum == "pm":  # closed form: integral of w^-5 exp(-1.25 wp^4 w^-4) = 1 / (5 wp^4)
        return 1.0 / (5.0 * wp**4)
    f = lambda w: float(_spectrum_shape(np.array(w), spectrum, tp, gamma))  # noqa: E731
    lo, _ = _integrate.quad(f, 1e-3 * wp, wp, limit=200)
    hi, _ = _integrate.quad(f, wp, np.inf, limit=200)
    return lo + hi


class Waves(Disturbance):
    """First-order wave forces from a sea spectrum, long-crested, deep water.

    Elevation at earth point ``(x, y)``: ``zeta = sum_i a_i cos(Phi_i)``,
    ``Phi_i = w_i t - k_i (x cos beta + y sin beta) + phi_i``, ``a_i = sqrt(2 S(w_i) dw)``,
    ``k_i = w_i^2 / g``. Frequencies: ``components`` equal bins over
    ``[omega_range[0], omega_range[1]] * 2 pi / tp``, one frequency drawn uniformly in
    each bin and one phase uniformly in ``[0, 2 pi)``, all from the seed.

    Force model (documented, scaled to the vessel): the Froude-Krylov force of the
    undisturbed wave pressure ``p = rho g a e^{kz} cos(...)`` on a box hull of the
    vessel's length ``L``, beam ``B`` and draft ``T`` (diffraction and radiation
    neglected). With the wave direction relative to the bow ``chi = beta - psi``,
    ``kx = k cos chi``, ``ky = k sin chi``, ``Dk = (1 - e^{-kT}) / k``::

        X = -2 rho g a Dk B sinc(ky B/2) sin(kx L/2) sin(Phi)
        Y = -2 rho g a Dk L sinc(kx L/2) sin(ky B/2) sin(Phi)
        N =  2 rho g a Dk [sin(ky B/2) I(kx, L/2) - sin(kx L/2) I(ky, B/2)] cos(Phi)

    with ``I(k, l) = 2 l^2 (sin z - z cos z) / z^2``, ``z = k l``, and ``Phi`` taken at
    the vessel's origin. ``direction`` ``beta`` is where the waves travel to (rad,
    earth frame).
    """

    type_name = "waves"
    provides_force = True

    def __init__(
        self,
        batch,
        dt,
        *,
        vessel: VesselParams,
        spectrum="jonswap",
        hs=0.04,
        tp=1.2,
        direction=0.0,
        components=50,
        gamma=3.3,
        omega_range=(0.5, 5.0),
    ):
        super().__init__(batch, dt)
        o = self.type_name
        self.spectrum = choice("disturbances[waves].spectrum", spectrum, ("jonswap", "pm"))
        self.hs = _scalar("hs", hs, o, nonneg=True)
        self.tp = _scalar("tp", tp, o, positive=True)
        self.direction = _scalar("direction", direction, o)
        self.gamma = _scalar("gamma", gamma, o, positive=True)
        self.components = positive_int("disturbances[waves].components", components)
        if self.components > MAX_WAVE_COMPONENTS:  # the per-step work grows with it
            raise ValueError(f"disturbances[waves].components must be at most {MAX_WAVE_COMPONENTS}, got {components}")
        lo, hi = vector(f"disturbances[{o}].omega_range", omega_range, 2, positive=True)
        if hi <= lo:
            raise ValueError(f"disturbances[waves].omega_range must be increasing, got {omega_range!r}")
        wp = 2.0 * math.pi / self.tp
        self.omega_lo, self.d_omega = lo * wp, (hi - lo) * wp / components
        self.L, self.B, self.T = vessel.length, vessel.beam, vessel.draft
        shape = (components,) if batch is None else (batch, components)
        self.omega = np.zeros(shape)
        self.phase = np.zeros(shape)
        self._set_coefficients()
        self._cb, self._sb = math.cos(self.direction), math.sin(self.direction)

    def _set_coefficients(self) -> None:
        w = self.omega
        self.amp = np.sqrt(2.0 * spectrum_density(w, self.spectrum, self.hs, self.tp, self.gamma) * self.d_omega)
        self.k = w * w / GRAVITY
        with np.errstate(divide="ignore", invalid="ignore"):
            self.depth_factor = np.where(
                self.k > 0, -np.expm1(-self.k * self.T) / np.where(self.k > 0, self.k, 1), self.T
            )
        self.rho_g_a_D = 2.0 * WATER_DENSITY * GRAVITY * self.amp * self.depth_factor

    def reset(self, rng, index=None):
        n = self.components
        phase = rng.uniform(0.0, 2.0 * math.pi, size=n)
        jitter = rng.uniform(0.0, 1.0, size=n)
        omega = self.omega_lo + (np.arange(n) + jitter) * self.d_omega
        if self.batch is None:
            self.omega, self.phase = omega, phase
        else:
            self.omega[index], self.phase[index] = omega, phase
        self._set_coefficients()

    def _phase(self, t, x, y):
        t, x, y = (np.asarray(a, dtype=float)[..., None] for a in (t, x, y))
        return self.omega * t - self.k * (x * self._cb + y * self._sb) + self.phase

    def elevation(self, t, x=0.0, y=0.0):
        """Wave elevation ``zeta`` (m) at time ``t`` and earth point ``(x, y)``."""
        return np.sum(self.amp * np.cos(self._phase(t, x, y)), axis=-1)

    def force(self, t, eta, nu, state=None):
        n = 1 if self.batch is None else self.batch
        t, x, y, psi = (np.broadcast_to(np.asarray(a, dtype=np.float64), (n,)) for a in (t, *eta))
        coef = [
            np.asarray(a, dtype=np.float64).reshape(n, -1) for a in (self.omega, self.k, self.phase, self.rho_g_a_D)
        ]
        X, Y, N = wave_force(t, x, y, psi, *coef, self.direction, self.L, self.B)  # compiled (see Speed)
        if self.batch is None:
            return float(X[0]), float(Y[0]), float(N[0])
        return X, Y, N


class Gusts(Disturbance):
    """Gauss-Markov wind force and moment (body frame): ``mean`` (N, N, N m), ``intensity``
    (standard deviation, same units) and correlation ``time_constant`` (s)."""

    type_name = "gusts"
    provides_force = True

    def __init__(self, batch, dt, *, mean=0.0, intensity=1.0, time_constant=5.0, vessel=None):
        super().__init__(batch, dt)
        o = self.type_name
        self.mean = _vec3("mean", mean, o)
        self.intensity = _vec3("intensity", intensity, o, nonneg=True)
        self.time_constant = _scalar("time_constant", time_constant, o, positive=True)
        self.process = GaussMarkov(self.mean, self.intensity, self.time_constant, dt, batch)

    def reset(self, rng, index=None):
        return self.process.draw(rng)

    def initial_state(self):
        return self.process.initial()

    def restart(self, state, draws):
        return self.process.restart(state, draws)

    def force(self, t, eta, nu, state=None):
        x = state.x
        if self.batch is None:
            return float(x[0]), float(x[1]), float(x[2])
        return x[:, 0], x[:, 1], x[:, 2]

    def advance(self, state):
        return self.process.advance(state)


class Current(Disturbance):
    """Earth-fixed ocean current of ``speed`` (m/s) toward ``direction`` (rad), with optional
    Gauss-Markov variation of speed and direction (``speed_sigma``, ``direction_sigma``,
    ``time_constant``). It is not a force: it enters the damping as relative velocity."""

    type_name = "current"
    provides_current = True

    def __init__(
        self,
        batch,
        dt,
        *,
        speed=0.1,
        direction=0.0,
        speed_sigma=0.0,
        direction_sigma=0.0,
        time_constant=30.0,
        vessel=None,
    ):
        super().__init__(batch, dt)
        o = self.type_name
        self.speed = _scalar("speed", speed, o)
        self.direction = _scalar("direction", direction, o)
        self.speed_sigma = _scalar("speed_sigma", speed_sigma, o, nonneg=True)
        self.direction_sigma = _scalar("direction_sigma", direction_sigma, o, nonneg=True)
        self.time_constant = _scalar("time_constant", time_constant, o, positive=True)
        self.varying = self.speed_sigma > 0 or self.direction_sigma > 0
        self.process = GaussMarkov(
            [self.speed, self.direction], [self.speed_sigma, self.direction_sigma], self.time_constant, dt, batch
        )
        self._steady = self._velocity(self.process.initial().x)  # the velocity without variation

    def _velocity(self, x):
        if self.batch is None:
            s, d = float(x[0]), float(x[1])
            return s * math.cos(d), s * math.sin(d)
        s, d = x[:, 0], x[:, 1]
        return s * np.cos(d), s * np.sin(d)

    def reset(self, rng, index=None):
        return self.process.draw(rng) if self.varying else None

    def initial_state(self):
        return self.process.initial() if self.varying else None

    def restart(self, state, draws):
        return self.process.restart(state, draws) if self.varying else state

    def current(self, state=None):
        return self._velocity(state.x) if self.varying else self._steady

    def advance(self, state):
        return self.process.advance(state) if self.varying else state


DISTURBANCES: dict[str, type[Disturbance]] = {cls.type_name: cls for cls in (SinusoidForce, Waves, Gusts, Current)}


def disturbance_keys(kind: str) -> set[str]:
    """The config keys a disturbance type accepts (besides ``type``)."""
    sig = inspect.signature(DISTURBANCES[kind].__init__)
    return {p.name for p in sig.parameters.values() if p.kind is p.KEYWORD_ONLY and p.name != "vessel"}


def make_disturbance(
    config: Mapping[str, Any], vessel: VesselParams, batch: int | None = None, dt: float = 0.01
) -> Disturbance:
    """Build one disturbance from ``{type: ..., **params}``; unknown types or keys are errors."""
    if not isinstance(config, Mapping) or "type" not in config:
        raise ValueError(f"each entry of disturbances must be a mapping with a 'type' key, got {config!r}")
    cfg = dict(config)
    kind = choice("disturbances[].type", cfg.pop("type"), DISTURBANCES)
    cfg = check_keys(f"disturbances[{kind}]", cfg, disturbance_keys(kind))
    return DISTURBANCES[kind](batch, dt, vessel=vessel, **cfg)

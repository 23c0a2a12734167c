"""The vessel's integrators and the compiled model's Python face.

The equations are written once, as a specification, in :mod:`usv_envs.model`; their compiled form
(:mod:`usv_envs._fast.dynamics`, tested against it) is what the simulator runs.
``vessel_derivative(t, state, tau, params, current)`` here is that compiled form's Python face for
one vessel (six floats) or a batch (``(6, n)``), and :data:`INTEGRATORS` names each explicit one-step
method twice: its Python ``step`` (the specification, for any right-hand side) and its compiled
``kernel`` (the vessel's, tested bit for bit against ``step`` with :func:`vessel_derivative`). The
simulator builds its step from the entry's kernel; an entry without one is refused
(:class:`MissingKernelError`), never replaced by another method.

State ``[x, y, psi, u, v, r]`` (m, m, rad, m/s, m/s, rad/s); ``tau = [X, Y, N]``
(N, N, N m) is the total body-frame generalized force, held constant over a step.
An earth-fixed ocean current ``(V_x, V_y)`` (m/s) enters through the relative
velocity in the damping (:mod:`usv_envs.model`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from ._fast.dynamics import derivative, derivatives, euler_step, integrator_kernels, rk4_step
from .vessel import VesselParams

__all__ = [
    "INTEGRATORS",
    "Integrator",
    "MissingKernelError",
    "integrate",
    "integrate_vessels",
    "integrator",
    "vessel_derivative",
]

Components = tuple  # six floats, or six arrays of shape (n,)


def vessel_derivative(
    t,
    state: Sequence,
    tau: Sequence,
    params: VesselParams,
    current: Sequence | None = None,
) -> Components:
    """d/dt [eta, nu] for ``M nu_dot + C(nu) nu + D(nu_r) nu_r = tau``, ``eta_dot = J(psi) nu``.

    One vessel (six floats in, six floats out) or a batch (six arrays of shape ``(n,)`` or a
    ``(6, n)`` array in, six arrays out), through the compiled model (equal to
    :func:`usv_envs.model.vessel_derivative` to 1e-12, tested). ``t`` is unused (the model is
    autonomous; time-varying forces arrive in ``tau``) and kept so the signature is the standard
    ``(t, x, u, params)``.
    """
    k = params.coefficients.array
    if isinstance(state[2], float):
        vcx, vcy = (0.0, 0.0) if current is None else (float(current[0]), float(current[1]))
        return derivative(tuple(float(a) for a in state), (*(float(a) for a in tau), vcx, vcy), k)
    X6 = np.array([np.asarray(a, dtype=float) for a in state])
    n = X6.shape[1]
    held = list(tau) + ([0.0, 0.0] if current is None else list(current))
    F5 = np.array([np.broadcast_to(np.asarray(a, dtype=float), (n,)) for a in held])
    return tuple(derivatives(X6, F5, k))


def _axpy(s: Sequence, h: float, k: Sequence) -> list:
    """``s + h k`` component-wise (unrolled for the six-component vessel state: 2.5x faster)."""
    if len(s) == 6:
        s0, s1, s2, s3, s4, s5 = s
        k0, k1, k2, k3, k4, k5 = k
        return [s0 + h * k0, s1 + h * k1, s2 + h * k2, s3 + h * k3, s4 + h * k4, s5 + h * k5]
    return [a + h * b for a, b in zip(s, k)]


def _euler(f: Callable, t, s: Sequence, h: float) -> list:
    return _axpy(s, h, f(t, s))


def _rk4(f: Callable, t, s: Sequence, h: float) -> list:
    hh = 0.5 * h
    k1 = f(t, s)
    k2 = f(t + hh, _axpy(s, hh, k1))
    k3 = f(t + hh, _axpy(s, hh, k2))
    k4 = f(t + h, _axpy(s, h, k3))
    return _axpy(s, h / 6.0, _rk4_slope(k1, k2, k3, k4))


def _rk4_slope(k1: Sequence, k2: Sequence, k3: Sequence, k4: Sequence) -> list:
    """``k1 + 2 (k2 + k3) + k4`` component-wise (unrolled for six components)."""
    if len(k1) == 6:
        a0, a1, a2, a3, a4, a5 = k1
        b0, b1, b2, b3, b4, b5 = k2
        c0, c1, c2, c3, c4, c5 = k3
        d0, d1, d2, d3, d4, d5 = k4
        return [
            a0 + 2.0 * (b0 + c0) + d0,
            a1 + 2.0 * (b1 + c1) + d1,
            a2 + 2.0 * (b2 + c2) + d2,
            a3 + 2.0 * (b3 + c3) + d3,
            a4 + 2.0 * (b4 + c4) + d4,
            a5 + 2.0 * (b5 + c5) + d5,
        ]
    return [a + 2.0 * (b + c) + d for a, b, c, d in zip(k1, k2, k3, k4)]


class MissingKernelError(ValueError):
    """An integrator without a compiled kernel was asked for the simulator's compiled integration."""


@dataclass(frozen=True)
class Integrator:
    """One explicit one-step method: ``step(f, t, state, h) -> state`` (Python, the specification) and
    ``kernel(s, f, k, h) -> s``, the same method compiled for the vessel (:mod:`usv_envs._fast.dynamics`;
    None: not compiled, so the simulator refuses it)."""

    name: str
    step: Callable
    order: int
    kernel: Callable | None = None

    def compiled(self):
        """The compiled integration built from :attr:`kernel` (``integrate`` and ``vessels``, see
        :func:`usv_envs._fast.dynamics.integrator_kernels`); :class:`MissingKernelError` without one."""
        if self.kernel is None:
            raise MissingKernelError(
                f"integrator {self.name!r} has no compiled kernel: the simulator cannot run it (give the "
                "INTEGRATORS entry a kernel(s, f, k, h), see usv_envs._fast.dynamics)"
            )
        return integrator_kernels(self.name, self.kernel)


INTEGRATORS: dict[str, Integrator] = {
    "euler": Integrator("euler", _euler, 1, euler_step),
    "rk4": Integrator("rk4", _rk4, 4, rk4_step),
}


def integrator(method: str | Integrator) -> Integrator:
    """The integrator named ``method`` (an :class:`Integrator` is returned as is)."""
    if isinstance(method, Integrator):
        return method
    try:
        return INTEGRATORS[method]
    except (KeyError, TypeError):
        raise ValueError(f"integrator.method must be one of {sorted(INTEGRATORS)}, got {method!r}") from None


def integrate(method: str | Integrator, f: Callable, t, state: Sequence, dt: float, substeps: int = 1) -> list:
    """Advance ``state`` by ``dt`` with ``substeps`` steps of ``method`` (a name or an :class:`Integrator`)."""
    step = integrator(method).step
    if substeps == 1:
        return step(f, t, state, dt)
    h = dt / substeps
    for i in range(substeps):
        state = step(f, t + i * h, state, h)
    return state


def integrate_vessels(
    method: str | Integrator,
    x: np.ndarray,
    tau: np.ndarray,
    current: np.ndarray,
    params: VesselParams,
    *,
    dt,
    substeps=1,
) -> np.ndarray:
    """``n`` vessels ``x`` (n, 6) advanced by ``dt`` under forces ``tau`` (n, 3) and currents ``current``
    (n, 2) held over it, by the compiled kernel of ``method`` (what the simulator's step runs)."""
    kernels = integrator(method).compiled()
    return kernels.vessels(
        np.asarray(x, float),
        np.asarray(tau, float),
        np.asarray(current, float),
        params.coefficients.array,
        float(dt),
        int(substeps),
    )

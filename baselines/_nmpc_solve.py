"""The NMPC's numerics: the disturbance observer, the condensed Gauss-Newton step and its box-constrained QP.

Disturbance observer (:class:`Observer`). In momentum coordinates ``q = M nu`` the nominal model with a
lumped disturbance ``d`` (everything the nominal model misses: the plant's other damping, the external
force) is ``q_dot = tau - n(nu) + d``, ``n(nu) = C(nu) nu + D_nom(nu) nu``, one axis per component (the
coupling sits in ``M``). ``d`` is the output of an exosystem per axis:

- ``constant``: ``d_dot = 0`` (the estimate held over the horizon);
- ``ramp``: ``d_ddot = 0`` (``d`` and its rate, extrapolated linearly);
- ``harmonic``: ``d = c + a``, ``c_dot = 0``, ``a_ddot = -omega^2 a`` (a bias and a sinusoid of frequency
  ``omega``; predicted as ``c + a cos(omega s) + a_dot / omega sin(omega s)``).

The augmented system ``(q, z)`` is linear with the input ``tau - n(nu)`` held over a step; its exact
discretization and a Luenberger gain placing the observer's poles on a Butterworth pattern of radius
``bandwidth`` (1/s) give one linear update per simulation step (measured ``q``), the same gain on every
axis. The prediction of ``d`` at the horizon's steps is ``Phi z`` with ``Phi`` the exosystem's output
transition, tabulated once.

The Gauss-Newton step (:func:`gauss_newton_step`, the acados real-time iteration's Newton step in condensed
form) minimizes the cost's condensed Gauss-Newton model ``1/2 dU' H dU + g' dU``
(:func:`baselines._nmpc_model.rollout_function`) within the actuator limits: by DAQP (:func:`dense_qp`),
or where CasADi lacks it by projected Newton (:func:`box_qp`, Bertsekas 1982).
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import cho_factor, cho_solve, expm

__all__ = ["MODELS", "Observer", "box_qp", "dense_qp", "gauss_newton_step", "nominal_forces"]

MODELS = ("constant", "ramp", "harmonic")


def _exosystem(model: str, omega: float) -> np.ndarray:
    """The exosystem's matrix (state z, output its first component)."""
    if model == "constant":
        return np.zeros((1, 1))
    if model == "ramp":
        return np.array([[0.0, 1.0], [0.0, 0.0]])
    if model == "harmonic":
        if not omega > 0:
            raise ValueError(f"nmpc: omega must be positive for the harmonic disturbance model, got {omega!r}")
        # z = (c, a, a_dot): d = c + a
        return np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -omega * omega, 0.0]])
    raise ValueError(f"nmpc: disturbance_model must be one of {list(MODELS)}, got {model!r}")


def _output(model: str) -> np.ndarray:
    return np.array([1.0, 1.0, 0.0]) if model == "harmonic" else np.eye(_exosystem(model, 1.0).shape[0])[0]


def nominal_forces(k, nu: np.ndarray) -> np.ndarray:
    """``n(nu) = C(nu) nu + D_nom(nu) nu`` (n, 3) of the nominal coefficients ``k`` (the terms of
    :func:`usv_envs.symbolic.derivative` with no current), for velocities ``nu`` (n, 3)."""
    u, v, r = nu[:, 0], nu[:, 1], nu[:, 2]
    au, av, ar = np.abs(u), np.abs(v), np.abs(r)
    c13, c23 = -k.m22 * v - k.m23 * r, k.m11 * u
    d11 = k.a0 + k.a1 * au + k.a2 * u * u
    d22 = k.b220 + k.b221 * av + k.b222 * ar
    d23 = k.b230 + k.b231 * av + k.b232 * ar
    d32 = k.b320 + k.b321 * av + k.b322 * ar
    d33 = k.b330 + k.b331 * av + k.b332 * ar
    return np.stack([c13 * r + d11 * u, c23 * r + d22 * v + d23 * r, -c13 * u - c23 * v + d32 * v + d33 * r], axis=1)


def _ackermann(A: np.ndarray, poles: np.ndarray) -> np.ndarray:
    """The gain ``L`` placing the eigenvalues of ``A - L c'`` (``c`` the first unit vector) at ``poles``
    (Ackermann's formula for the dual system)."""
    n = A.shape[0]
    c = np.eye(n)[0]
    obs = np.array([c @ np.linalg.matrix_power(A, i) for i in range(n)])  # observability matrix
    coeffs = np.real(np.poly(poles))  # conjugate pairs: real coefficients
    pA = sum(a * np.linalg.matrix_power(A, n - i) for i, a in enumerate(coeffs))
    return pA @ np.linalg.solve(obs, np.eye(n)[-1])


class Observer:
    """The lumped-disturbance observer (module docstring) for a batch: ``start(q)``, ``update(q, u)`` once
    per simulation step, ``predict(offsets)``. ``q`` the measured momentum ``M nu`` (n, 3), ``u`` the input
    ``tau - n(nu)`` held over the step that led to it."""

    def __init__(self, model: str, *, bandwidth: float, omega: float, dt: float) -> None:
        if not bandwidth > 0:
            raise ValueError(f"nmpc: observer_bandwidth must be positive, got {bandwidth!r}")
        self.model, self.omega, self.dt = model, float(omega), float(dt)
        E = _exosystem(model, omega)
        nz = E.shape[0]
        A = np.zeros((nz + 1, nz + 1))
        A[0, 1:] = _output(model)
        A[1:, 1:] = E
        self.Ad = expm(A * dt)
        self.Bd = np.zeros(nz + 1)
        self.Bd[0] = dt  # q is the integral of the input, which nothing else sees
        n = nz + 1
        poles = bandwidth * np.exp(1j * np.pi * (2 * np.arange(n) + n + 1) / (2 * n))  # Butterworth
        self.L = _ackermann(self.Ad, np.exp(poles * dt))
        self.E = E
        self.z: np.ndarray | None = None  # (n, 3, nz + 1)

    def start(self, q: np.ndarray, runs=None) -> None:
        """Start the runs ``runs`` (all if None) at ``q`` with no disturbance."""
        if self.z is None or runs is None:
            self.z = np.zeros((q.shape[0], 3, self.Ad.shape[0]))
            runs = slice(None)
        self.z[runs] = 0.0
        self.z[runs, :, 0] = q[runs]

    def update(self, q: np.ndarray, u: np.ndarray) -> None:
        """One simulation step: predict with the input ``u`` (n, 3) held, correct with the measured ``q``."""
        z = self.z @ self.Ad.T + u[:, :, None] * self.Bd
        self.z = z + (q - z[:, :, 0])[:, :, None] * self.L

    def transitions(self, offsets: np.ndarray) -> np.ndarray:
        """``Phi`` (len(offsets), nz): the disturbance ``offsets`` seconds ahead is ``Phi @ z``."""
        out = _output(self.model)
        return np.array([out @ expm(self.E * s) for s in np.asarray(offsets, float)])

    @property
    def d_hat(self) -> np.ndarray:
        """The disturbance estimate now (n, 3)."""
        return self.z[:, :, 1:] @ _output(self.model)


def box_qp(H: np.ndarray, g: np.ndarray, lo: np.ndarray, hi: np.ndarray, *, max_iter: int = 50, tol: float = 1e-9):
    """``argmin 1/2 d' H d + g' d`` over ``lo <= d <= hi`` (``H`` positive definite) by projected Newton with
    an Armijo search along the projection arc; returns ``(d, iterations)``."""
    d = np.clip(np.zeros_like(g), lo, hi)
    scale = tol * max(1.0, float(np.abs(g).max()))
    for it in range(1, max_iter + 1):
        grad = H @ d + g
        binding = ((d <= lo) & (grad > 0)) | ((d >= hi) & (grad < 0))
        free = ~binding
        if not free.any() or np.abs(grad[free]).max() <= scale:
            return d, it - 1
        p = np.zeros_like(d)
        p[free] = -np.linalg.solve(H[np.ix_(free, free)], grad[free])
        f0 = 0.5 * d @ H @ d + g @ d
        alpha = 1.0
        while True:
            trial = np.clip(d + alpha * p, lo, hi)
            step = d - trial
            if 0.5 * trial @ H @ trial + g @ trial <= f0 - 1e-4 * (grad @ step) or alpha < 1e-10:
                break
            alpha *= 0.5
        d = trial
    return d, max_iter


def dense_qp(n: int):
    """A box-constrained dense QP solver ``qp(H, g, lo, hi) -> d`` of ``n`` variables: DAQP (Arnstrom, Bemporad
    and Axehill 2022, a dual active-set method shipped with CasADi), or None where CasADi lacks it (then
    :func:`box_qp`)."""
    from usv_envs.symbolic import casadi

    ca = casadi()
    if not ca.has_conic("daqp"):
        return None
    solver = ca.conic("nmpc_qp", "daqp", {"h": ca.Sparsity.dense(n, n), "a": ca.Sparsity(0, n)}, {"print_time": False})

    def qp(H, g, lo, hi):
        out = solver(h=H, g=g, lbx=lo, ubx=hi)
        if not solver.stats()["success"]:
            raise RuntimeError(f"nmpc: the QP solver failed ({solver.stats().get('return_status')})")
        return out["x"].full().ravel()

    return qp


def gauss_newton_step(U: np.ndarray, H: np.ndarray, g: np.ndarray, limits: np.ndarray, qp=None):
    """The new commands ``U + dU`` (N, 3) of one Gauss-Newton step: ``dU`` minimizes the condensed model
    ``1/2 dU' H dU + g' dU`` (:func:`baselines._nmpc_model.rollout_function`) within the limits; ``qp`` a
    :func:`dense_qp` solver (None: :func:`box_qp`). The unconstrained minimizer (a Cholesky solve) is the
    QP's solution when it is within the limits (the QP is convex), so the solver is called only when a
    limit binds (most updates of a settled episode need no QP: a DAQP call costs about 2 ms at 90 commands,
    mostly CasADi's argument conversion)."""
    u = U.ravel()
    lim = np.tile(limits, U.shape[0])
    lo, hi = -lim - u, lim - u
    Hs = 0.5 * (H + H.T)
    try:
        d = cho_solve(cho_factor(Hs), -g)
        if np.all(d >= lo) and np.all(d <= hi):
            return (u + d).reshape(U.shape)
    except np.linalg.LinAlgError:
        pass  # not positive definite to working precision: the QP solver decides
    d = box_qp(Hs, g, lo, hi)[0] if qp is None else qp(H, g, lo, hi)
    return (u + d).reshape(U.shape)

"""Tracking maths: the observation's names and frames, weights, and the numpy specification of the kernels.

The compiled forms (:mod:`usv_envs._fast.tracking`, for one vessel's floats; the simulator and the
controllers' kernels call them):

- :func:`errors`: ``e = eta - eta_d`` (heading wrapped to (-pi, pi]),
  ``nu_d = J(psi)' (-Gamma1 e + eta_d_dot)`` (the paper's eq. 4) and ``theta = nu - nu_d``.
- :func:`nu_d_dot`: the virtual control's derivative from the reference's second derivative.
- :func:`costs`: the paper's r1 (follower) and r2 (leader), eqs. 6-7.
- :func:`observation`: the 14 observation components (:data:`OBS_NAMES`);
  :func:`body_frame_observation` maps them to the heading-invariant layout :data:`OBS_NAMES_BODY`
  (the envs' ``obs_frame="body"``).

A reference's value at a time is its nine components ``(x, y, psi, x', y', psi', x'',
y'', psi'')`` (:mod:`usv_envs.references`). A 3x3 weight ``W`` comes with a flag ``diag``:
a diagonal weight is applied as ``W_ii a_i`` (no products with its zeros), as before
compilation, so every number is what the component-wise Python gave. :func:`tracking_errors`,
:func:`virtual_control_derivative` and :func:`running_costs` are the readable numpy specifications
of those kernels (floats, or arrays of shape ``(n,)``; tested equal to them to 1e-12).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .model import J

__all__ = [
    "OBS_DIM",
    "OBS_FRAMES",
    "OBS_NAMES",
    "OBS_NAMES_BODY",
    "Weight",
    "body_frame_observation",
    "running_costs",
    "tracking_errors",
    "virtual_control_derivative",
]

OBS_NAMES = (
    "e_x", "e_y", "e_psi",
    "theta_u", "theta_v", "theta_r",
    "u", "v", "r",
    "u_ref", "v_ref", "r_ref",
    "cos_psi", "sin_psi",
)  # fmt: skip
OBS_DIM = len(OBS_NAMES)
OBS_FRAMES = ("world", "body")  # the envs' obs_frame: the layout above, or body_frame_observation's
OBS_NAMES_BODY = (
    "e_surge", "e_sway", "e_psi",
    "theta_u", "theta_v", "theta_r",
    "u", "v", "r",
    "u_ref", "v_ref", "r_ref",
    "cos_e_psi", "sin_e_psi",
)  # fmt: skip
_EX, _EY, _EPSI, _COS, _SIN = (OBS_NAMES.index(k) for k in ("e_x", "e_y", "e_psi", "cos_psi", "sin_psi"))


def body_frame_observation(obs) -> np.ndarray:
    """The heading-invariant form of observations ``obs`` (shape ``(..., 14)``, :data:`OBS_NAMES`):
    the position error in the body frame, ``J(psi)' [e_x, e_y]`` (components 0-1), and
    ``cos e_psi, sin e_psi`` (12-13) in place of the absolute heading; the others (heading error, body
    velocities, their errors, the reference's body velocity) are kept. :data:`OBS_NAMES_BODY` names
    them. Every component is then independent of the vessel's absolute pose, so a policy need not
    learn the rotation itself; that loses nothing where the disturbances act in the body frame
    (``paper``, ``calm``, ``gusts``, ``realistic``), but waves from a fixed direction and an
    earth-frame current make the dynamics depend on the absolute heading, which this layout drops.
    A new float64 array."""
    obs = np.asarray(obs, dtype=np.float64)
    if obs.ndim < 1 or obs.shape[-1] != OBS_DIM:
        raise ValueError(f"body_frame_observation: expected observations of shape (..., {OBS_DIM}), got {obs.shape}")
    out = obs.copy()
    c, s = obs[..., _COS], obs[..., _SIN]
    ex, ey = obs[..., _EX], obs[..., _EY]
    out[..., _EX], out[..., _EY] = c * ex + s * ey, c * ey - s * ex  # earth_to_body, on arrays
    out[..., _COS], out[..., _SIN] = np.cos(obs[..., _EPSI]), np.sin(obs[..., _EPSI])
    return out


class Weight:
    """A constant 3x3 matrix as the kernels take it: ``m`` (3, 3) float64 and ``diag``."""

    def __init__(self, m) -> None:
        self.m = np.ascontiguousarray(np.asarray(m, dtype=np.float64))
        self.diag = bool(np.all(self.m == np.diag(np.diag(self.m))))

    @classmethod
    def of(cls, m) -> Weight:
        return m if isinstance(m, Weight) else cls(m)


def _columns(parts, n: int | None = None) -> np.ndarray:
    """Components (floats, or arrays of shape (n,)) as an (n, k) array."""
    cols = [np.asarray(a, dtype=np.float64).ravel() for a in parts]
    n = max(c.size for c in cols) if n is None else n
    return np.stack([np.broadcast_to(c, (n,)) for c in cols], axis=1)


def _gamma(m) -> np.ndarray:
    m = m.m if isinstance(m, Weight) else np.asarray(m, dtype=np.float64)
    return np.diag(m) if m.ndim == 1 else m


def _errors(eta, nu, ref, gamma1):
    """``(e, nu_d, theta, J(psi), Gamma1, eta_d_dot, eta_d_ddot, nu)`` as (n, 3) / (n, 3, 3) arrays."""
    E, V = _columns(eta), _columns(nu)
    Rf = _columns(ref, len(E))
    eta_d, eta_d_dot, eta_d_ddot = Rf[:, 0:3], Rf[:, 3:6], Rf[:, 6:9]
    G1 = _gamma(gamma1)
    e = E - eta_d
    e[:, 2] = np.pi - (np.pi - e[:, 2]) % (2.0 * np.pi)  # the heading error wrapped to (-pi, pi]
    Jpsi = J(E[:, 2])
    nu_d = np.einsum("nji,nj->ni", Jpsi, eta_d_dot - e @ G1.T)  # J(psi)' (-Gamma1 e + eta_d_dot), eq. 4
    return e, nu_d, V - nu_d, Jpsi, G1, eta_d_dot, eta_d_ddot, V


def _faces(single: bool, *arrays):
    """(n, 3) arrays as 3-tuples of floats (one vessel) or of (n,) arrays."""
    out = tuple(tuple(float(x) for x in a[0]) if single else tuple(a.T) for a in arrays)
    return out if len(out) > 1 else out[0]


def tracking_errors(eta: Sequence, nu: Sequence, ref: Sequence, gamma1):
    """``(e, nu_d, theta)`` as 3-tuples (floats, or arrays of shape (n,)); ``ref`` a reference's 9 components:
    ``e = eta - eta_d`` (heading wrapped to (-pi, pi]), ``nu_d = J(psi)' (-Gamma1 e + eta_d_dot)`` (the
    paper's eq. 4), ``theta = nu - nu_d``. Plain numpy: the specification of the compiled
    :func:`usv_envs._fast.tracking.errors` (tested equal to 1e-12)."""
    e, nu_d, theta, *_ = _errors(eta, nu, ref, gamma1)
    return _faces(np.ndim(eta[0]) == 0, e, nu_d, theta)


def virtual_control_derivative(eta: Sequence, nu: Sequence, ref: Sequence, gamma1):
    """``nu_d_dot = J_dot(psi)' w + J(psi)' (-Gamma1 e_dot + eta_d_ddot)`` with ``w = -Gamma1 e + eta_d_dot``
    and ``e_dot = J(psi) nu - eta_d_dot`` (docs/method.md section 2), as a 3-tuple (floats, or arrays of shape
    (n,)). Plain numpy: the specification of the compiled :func:`usv_envs._fast.tracking.nu_d_dot`."""
    e, _, _, Jpsi, G1, eta_d_dot, eta_d_ddot, V = _errors(eta, nu, ref, gamma1)
    c, s = Jpsi[:, 0, 0], Jpsi[:, 1, 0]
    J_dot = np.zeros_like(Jpsi)  # d/dt J(psi) = r [[-s, -c, 0], [c, -s, 0], [0, 0, 0]]
    J_dot[:, 0, 0], J_dot[:, 0, 1], J_dot[:, 1, 0], J_dot[:, 1, 1] = -s, -c, c, -s
    J_dot *= V[:, 2, None, None]
    w = eta_d_dot - e @ G1.T
    e_dot = np.einsum("nij,nj->ni", Jpsi, V) - eta_d_dot
    z = eta_d_ddot - e_dot @ G1.T
    out = np.einsum("nji,nj->ni", J_dot, w) + np.einsum("nji,nj->ni", Jpsi, z)
    return _faces(np.ndim(eta[0]) == 0, out)


def running_costs(theta: Sequence, pi_rc: Sequence, pi_rd: Sequence, Q, R, G, e: Sequence | None = None, Qe=None):
    """``(r1, r2)`` for one vessel (floats): ``r1 = pi_rd' G pi_rd + pi_rc' R pi_rd - theta' Q theta``
    (the follower's, eq. 6) and ``r2 = theta' Q theta + pi_rc' R pi_rc + e' Qe e`` (the leader's, eq. 7,
    without the optional Pi term, plus the tracking weight ``Qe`` on the tracking error ``e`` when given).
    Plain numpy: the specification of the compiled :func:`usv_envs._fast.tracking.costs`."""
    th, u, w = (np.asarray(a, dtype=np.float64) for a in (theta, pi_rc, pi_rd))
    Qm, Rm, Gm = (_gamma(m) for m in (Q, R, G))
    tq = float(th @ Qm @ th)
    eq = 0.0
    if Qe is not None:
        if e is None:
            raise ValueError("running_costs: Qe weights the tracking error e, which was not given")
        ev = np.asarray(e, dtype=np.float64)
        eq = float(ev @ _gamma(Qe) @ ev)
    return float(w @ Gm @ w + u @ Rm @ w) - tq, tq + float(u @ Rm @ u) + eq

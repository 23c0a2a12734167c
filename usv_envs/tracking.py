"""Tracking maths: the observation's names and frames, weights, and the Python faces of the kernels.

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
:func:`virtual_control_derivative` and :func:`running_costs` are the Python faces (floats,
or arrays of shape ``(n,)``).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ._fast.tracking import costs, errors_batch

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


def _batch(eta, nu, ref, gamma1, which):
    W = Weight.of(gamma1)
    X6 = np.array([np.asarray(a, dtype=float) for a in (*eta, *nu)]).reshape(6, -1)
    n = X6.shape[1]
    REF = np.array([np.broadcast_to(np.asarray(a, dtype=float), (n,)) for a in ref])
    return errors_batch(X6, REF, W.m, W.diag, which)


def tracking_errors(eta: Sequence, nu: Sequence, ref: Sequence, gamma1):
    """``(e, nu_d, theta)`` as 3-tuples (floats, or arrays of shape (n,)); ``ref`` a reference's 9 components."""
    out = _batch(eta, nu, ref, gamma1, 0)
    if np.ndim(eta[0]) == 0:
        out = out[:, 0].tolist()
    return tuple(out[0:3]), tuple(out[3:6]), tuple(out[6:9])


def virtual_control_derivative(eta: Sequence, nu: Sequence, ref: Sequence, gamma1):
    """``nu_d_dot`` (see :func:`nu_d_dot`) as a 3-tuple (floats, or arrays of shape (n,))."""
    out = _batch(eta, nu, ref, gamma1, 1)
    return tuple(out[0:3, 0].tolist()) if np.ndim(eta[0]) == 0 else tuple(out[0:3])


def running_costs(theta: Sequence, pi_rc: Sequence, pi_rd: Sequence, Q, R, G):
    """``(r1, r2)`` of :func:`costs` for one vessel (floats)."""
    Qw, Rw, Gw = Weight.of(Q), Weight.of(R), Weight.of(G)
    args = [float(a) for a in (*theta, *pi_rc, *pi_rd)]
    return costs(*args, Qw.m, Rw.m, Gw.m, Qw.diag and Rw.diag and Gw.diag)

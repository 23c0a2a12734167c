"""The identifier of the IRL vessel controller (docs/method.md section 4), as readable numpy.

The paper calls ``F(nu)`` known, and ``nu_d_dot`` is computable from the state and the reference, so the
drift of the velocity error ``theta`` is estimated as ``f_hat = F_nom(nu) - nu_d_dot + D_hat``, with a
network ``D_hat = Wf' sigma(z)`` for the lumped unknown (unmodeled damping and external disturbance):

    theta_hat_dot = f_hat + g tau + K (theta - theta_hat),     g = M^-1 (nominal model)
    Wf_dot = Gamma_f [sigma (theta - theta_hat)' / (1 + sigma' sigma) - kappa Wf]

(:func:`~stackelberg_irl.laws.identifier_law`), ``sigma(z) = [1, z, z |z|]``, ``z = [theta, nu]``, both
integrated by Euler steps of the env's ``dt``. These functions are the specification; the controller runs
the compiled step of :mod:`stackelberg_irl._fast.vessel`, tested equal to them.
"""

from __future__ import annotations

import numpy as np

from usv_envs.model import coriolis_matrix, damping_matrix
from usv_envs.tracking import virtual_control_derivative
from usv_envs.vessel import VesselParams

from .._fast.vessel import MEASURED, N_FEATURES
from ..laws import identifier_law

__all__ = ["N_FEATURES", "identifier_features", "identifier_step", "known_drift"]


def identifier_features(theta: np.ndarray, nu: np.ndarray) -> np.ndarray:
    """``sigma(z) = [1, z, z |z|]``, ``z = [theta, nu]``: (B, 3), (B, 3) -> (B, 13)."""
    z = np.concatenate([theta, nu], axis=1)
    return np.concatenate([np.ones((z.shape[0], 1)), z, z * np.abs(z)], axis=1)


def known_drift(meas: np.ndarray, ref: np.ndarray, model: VesselParams, gamma1) -> np.ndarray:
    """The known drift of the velocity error, ``-M^-1 (C(nu) + D(nu)) nu - nu_d_dot`` (the nominal model
    ``model``; ``nu_d_dot`` with the scenario's Gamma1): ``meas`` (B, 12) (``eta``, ``nu``, ``e``,
    ``theta``), ``ref`` (B, 9) (the reference and its two derivatives) -> (B, 3)."""
    eta, nu = meas[:, MEASURED.slot("eta")], meas[:, MEASURED.slot("nu")]
    force = np.einsum("bij,bj->bi", coriolis_matrix(model, nu) + damping_matrix(model, nu), nu)
    a = np.stack(virtual_control_derivative(eta.T, nu.T, ref.T, gamma1), axis=1)
    return -np.linalg.solve(model.mass_matrix, force.T).T - a


def identifier_step(theta_hat, Wf, previous, *, Minv, dt, observer_gain, gain, leak):
    """One Euler step of the identifier on the previous step's data ``previous = (theta, sigma, drift,
    tau)`` (each (B, ...): the measured ``theta``, its features, the known drift and the applied force):
    returns ``(theta_hat, Wf)`` after the step; ``gain = 0`` leaves ``Wf`` as it is."""
    theta, sigma, drift, tau = previous
    residual = theta - theta_hat
    estimate = np.einsum("bp,bpj->bj", sigma, Wf)
    theta_hat = theta_hat + dt * (drift + estimate + tau @ Minv.T + observer_gain * residual)
    if gain != 0.0:
        Wf = Wf + dt * identifier_law(sigma, residual, Wf, gain=gain, leak=leak)
    return theta_hat, Wf

"""The leader's value decomposition on the vessel (eq. 31) and the command it gives, as readable numpy.

``V2 = Gt theta' S theta + 2 Gg theta' S J' e + 2 Gh theta' S f_hat + E`` (the backstepping split; the
learned-feedback split keeps only the cancellation ``u_known = -M (Gg J'e + Gh f_hat)``). These functions
are the specification; the controller runs the compiled kernels of :mod:`stackelberg_irl._fast.vessel`,
tested equal to them.
"""

from __future__ import annotations

import numpy as np

from .._fast.vessel import MEASURED

__all__ = ["compose", "known_part"]


def _jte(meas: np.ndarray) -> np.ndarray:
    """``J(psi)' e`` (B, 3): the position error in the body frame and the heading error."""
    psi, e = meas[:, MEASURED.slot("eta")][:, 2], meas[:, MEASURED.slot("e")]
    c, s = np.cos(psi), np.sin(psi)
    return np.stack([c * e[:, 0] + s * e[:, 1], -s * e[:, 0] + c * e[:, 1], e[:, 2]], axis=1)


def known_part(meas, f_hat, *, S, M, gamma_theta, gamma_gamma, gamma_h):
    """The known part of the leader's value and the cancellations, per run, from ``meas`` (B, 12) and the
    identified drift ``f_hat`` (B, 3): ``kg = 2 S inner`` (its gradient in ``theta``),
    ``inner = Gt theta + Gg J'e + Gh f_hat``, ``kv = theta' S (Gt theta + 2 Gg J'e + 2 Gh f_hat)``, the
    learned-feedback split's ``u_known = -M (Gg J'e + Gh f_hat)`` and ``u_f = -M f_hat``. Returns
    ``(kg, kv, u_known, u_f)``."""
    theta, jte = meas[:, MEASURED.slot("theta")], _jte(meas)
    inner = gamma_theta * theta + gamma_gamma * jte + gamma_h * f_hat
    kg = 2.0 * inner @ S.T
    kv = np.einsum("bi,ij,bj->b", theta, S, gamma_theta * theta + 2 * gamma_gamma * jte + 2 * gamma_h * f_hat)
    u_known = -(gamma_gamma * jte + gamma_h * f_hat) @ M.T
    return kg, kv, u_known, -f_hat @ M.T


def compose(v, w_v, u_known, u_f, theta, theta_hat, probe=None, *, P: dict):
    """The command from the learner's leader input ``v`` and its follower's answer ``w_v`` (each (B, 3)).

    - ``tau = v`` (backstepping) or ``u_known + v`` (learned feedback), plus ``probe`` when given;
    - ``applied = clip(tau, -limits, limits)``, the force the actuators deliver;
    - the learner's input ``tau_learner``: ``applied`` (backstepping), or what was applied beyond the
      cancellation of ``f_hat``, ``applied - u_f``, plus with ``residual_input`` the identifier observer's
      residual ``M K (theta - theta_hat)``;
    - the follower's response to that input, ``w = clip(w_v + (tau_learner - v) T', follower_limits)``
      (eq. 11 is affine in the leader's input with slope ``T``).

    ``P``: ``M``, ``T``, ``limits``, ``follower_limits``, ``observer_gain``, ``backstepping`` and
    ``residual_input`` (the fields of :data:`stackelberg_irl._fast.vessel.COMPOSE`). Returns
    ``(tau, applied, tau_learner, follower)``."""
    tau = v if P["backstepping"] else u_known + v
    if probe is not None:
        tau = tau + probe
    applied = np.clip(tau, -P["limits"], P["limits"])
    learner_input = applied
    if not P["backstepping"]:
        learner_input = applied - u_f
        if P["residual_input"]:
            learner_input = learner_input + (P["observer_gain"] * (theta - theta_hat)) @ P["M"].T
    follower = np.clip(w_v + (learner_input - v) @ P["T"].T, -P["follower_limits"], P["follower_limits"])
    return tau, applied, learner_input, follower

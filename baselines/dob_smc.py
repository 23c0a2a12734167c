"""Disturbance observer + sliding-mode control (the paper's comparison, method.md section 6).

Built on the scenario's *nominal* model (``scenario.nominal``: M, C, D_nom), never on
the true plant, so unmodeled dynamics are a deliberate mismatch the observer must
absorb. With ``w = -C(nu) nu - D_nom(nu) nu + tau + K0 M nu``:

    observer (Chen 2000):  xi_dot = -K0 xi - K0 w,     d_hat = xi + K0 M nu
    virtual control:       nu_d = J(psi)' (-Gamma1 e + eta_d_dot),  s = theta = nu - nu_d
    control:               tau = C nu + D_nom nu + M nu_d_dot - d_hat - J' e - K s - eps sat(s / phi)

``d_hat`` follows ``d_hat_dot = K0 (d - d_hat)`` for the lumped disturbance ``d``
(everything the nominal model misses). The observer is discretized exactly for
inputs held over a step (``xi+ = Phi xi + (Phi - I) w``, ``Phi = expm(-K0 dt)``) and
started at ``xi(0) = -K0 M nu(0)`` so ``d_hat(0) = 0`` (otherwise the first command
is a spike of about 130 N on the paper scenario). The observer is fed the force the
actuators deliver (the command saturated at the scenario's limits); the command itself
goes to the environment, which saturates it and reports the saturation.

References:
    W.-H. Chen, D. J. Ballance, P. J. Gawthrop, J. O'Reilly, "A nonlinear disturbance
    observer for robotic manipulators", IEEE Trans. Ind. Electron. 47(4), 2000.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, fields
from pathlib import Path

import numpy as np
from scipy.linalg import expm

from usv_envs.files import atomic_write_text, check_format, load_json
from usv_envs.frames import rotation
from usv_envs.scenario import Scenario, load_scenario
from usv_envs.tracking import tracking_errors, virtual_control_derivative
from usv_envs.validation import check_keys, number, vector
from usv_envs.vessel import coriolis_matrix, damping_matrix

__all__ = ["DOBSMC", "DOBSMCGains"]

FORMAT = "usv-stackelberg/dob-smc"
FORMAT_VERSION = 1


@dataclass(frozen=True)
class DOBSMCGains:
    """Diagonal gains. Defaults: the ones method.md section 6 reports working on CyberShip II."""

    gamma1: tuple[float, float, float] = (0.5, 0.5, 0.5)  # virtual-control gain Gamma1 (1/s)
    K: tuple[float, float, float] = (2.0, 2.0, 1.0)  # surface gain (N s/m, N s/m, N m s)
    eps: tuple[float, float, float] = (0.3, 0.3, 0.1)  # switching gain (N, N, N m)
    phi: float = 0.05  # boundary-layer width of sat(s / phi)
    K0: tuple[float, float, float] = (10.0, 10.0, 10.0)  # observer bandwidth (1/s)

    def __post_init__(self) -> None:
        for name in ("gamma1", "K", "eps", "K0"):
            value = vector(f"DOBSMCGains.{name}", getattr(self, name), nonneg=True, scalar_ok=True)
            object.__setattr__(self, name, value)
        object.__setattr__(self, "phi", number("DOBSMCGains.phi", self.phi, positive=True))


class DOBSMC:
    """The DOB-SMC leader: ``reset()``, ``act(obs, info) -> tau``, ``save``/``load``.

    Args:
        scenario: a scenario (name, path, dict or object); its nominal model, ``dt``,
            reference and actuator limits are used.
        gains: :class:`DOBSMCGains`.
    """

    name = "dob-smc"

    def __init__(self, scenario: str | Scenario | dict = "paper", gains: DOBSMCGains | None = None) -> None:
        self.scenario = load_scenario(scenario)
        self.gains = gains or DOBSMCGains()
        g = self.gains
        self.model = self.scenario.nominal
        self.M = self.model.mass_matrix
        self.K0 = np.diag(g.K0)
        self.gamma1 = np.diag(g.gamma1)
        self.K = np.array(g.K)
        self.eps = np.array(g.eps)
        self.limits = np.array(self.scenario.actuator_limits)
        self.Phi = expm(-self.K0 * self.scenario.dt)
        self._K0M = self.K0 @ self.M
        self.reset()

    def reset(self) -> None:
        """Forget the observer state; the next ``act`` starts it with ``d_hat = 0``."""
        self.xi: np.ndarray | None = None
        self._w: np.ndarray | None = None
        self.d_hat = np.zeros(3)

    def act(self, obs: np.ndarray, info: dict) -> np.ndarray:
        """The commanded force for the state in ``info`` (keys ``eta``, ``nu``, ``eta_ref*``)."""
        eta = np.asarray(info["eta"], dtype=float)
        nu = np.asarray(info["nu"], dtype=float)
        ref = (*info["eta_ref"], *info["eta_ref_dot"], *info["eta_ref_ddot"])
        if self.xi is None:
            self.xi = -self._K0M @ nu
        else:
            self.xi = self.Phi @ self.xi + (self.Phi - np.eye(3)) @ self._w
        self.d_hat = self.xi + self._K0M @ nu
        C = coriolis_matrix(self.model, nu)
        D = damping_matrix(self.model, nu)
        e, nu_d, theta = tracking_errors(eta, nu, ref, self.gamma1)
        e = np.array(e)
        s = np.array(theta)
        nu_d_dot = np.array(virtual_control_derivative(eta, nu, ref, self.gamma1))
        J = rotation(float(eta[2]))
        tau = (
            C @ nu + D @ nu + self.M @ nu_d_dot - self.d_hat - J.T @ e - self.K * s
            - self.eps * np.clip(s / self.gains.phi, -1.0, 1.0)
        )  # fmt: skip
        applied = np.clip(tau, -self.limits, self.limits)  # what the actuators will deliver
        self._w = -C @ nu - D @ nu + applied + self._K0M @ nu
        return tau  # the command; the env saturates it and reports the saturation

    # ------------------------------------------------------------------ persistence
    def save(self, path: str | Path) -> None:
        """Write the gains and the scenario name as JSON, atomically."""
        payload = {
            "format": FORMAT, "version": FORMAT_VERSION, "scenario": self.scenario.config, "gains": asdict(self.gains)
        }  # fmt: skip
        atomic_write_text(path, json.dumps(payload, indent=2))

    @classmethod
    def load(cls, path: str | Path, scenario=None) -> DOBSMC:
        """Read a file written by :meth:`save`; a foreign or corrupt file is a clear error.
        ``scenario`` runs the gains on another scenario (its nominal model and limits)."""
        what = "DOB-SMC controller"
        payload = check_format(load_json(path, what), path, FORMAT, FORMAT_VERSION, what)
        try:
            known = {f.name for f in fields(DOBSMCGains)}
            gains = DOBSMCGains(**check_keys(f"{path}: gains", payload.get("gains"), known))
        except (TypeError, ValueError) as err:
            raise ValueError(f"{path}: invalid DOB-SMC gains ({err})") from None
        return cls(payload["scenario"] if scenario is None else scenario, gains)

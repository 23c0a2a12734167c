"""Disturbance observer + sliding-mode control (the paper's comparison, docs/method.md section 6).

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
from usv_envs.model import J, coriolis_matrix, damping_matrix
from usv_envs.rollout import CompiledAct
from usv_envs.scenario import Scenario, load_scenario
from usv_envs.tracking import Weight, tracking_errors, virtual_control_derivative
from usv_envs.validation import check_keys, number, vector

from ._fast.dob_smc import DOB, MEM, episode_act
from ._fast.dob_smc import act as act_kernel

__all__ = ["DOBSMC", "DOBSMCGains", "dob_smc_act"]

FORMAT = "usv-stackelberg/dob-smc"
FORMAT_VERSION = 1


@dataclass(frozen=True)
class DOBSMCGains:
    """Diagonal gains. The field defaults are the ones docs/method.md section 6 reports working on
    CyberShip II (:meth:`paper`, the ``dob-smc-paper`` preset); :class:`DOBSMC` defaults to
    :meth:`matched`, the IRL loop's gains."""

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

    @classmethod
    def paper(cls) -> DOBSMCGains:
        """docs/method.md section 6's gains: Gamma1 = 0.5, K = (2, 2, 1), eps = (0.3, 0.3, 0.1), phi = 0.05,
        K0 = 10 (settles the paper scenario in about 25 s)."""
        return cls()

    @classmethod
    def matched(
        cls,
        scenario="paper",
        theta_gain: float = 2.2,
        observer_gain: float = 10.0,
        gamma1=None,
        eps_scale: float = 1.0,
        phi: float = 0.05,
    ) -> DOBSMCGains:
        """The IRL loop's gains on ``scenario``: the scenario's Gamma1 (the IRL controller's virtual
        control), the surface gain ``K = theta_gain * diag(M)`` of the nominal mass matrix (the paper's
        Gamma_theta = 2.2 of the backstepping law, ``-Gamma_theta M theta``), and the observer bandwidth of
        the IRL identifier's state observer (10 1/s); ``eps`` and ``phi`` as in :meth:`paper`.
        The other arguments move away from the match (what ``usv-stackelberg sweep dob-smc`` searches):
        ``gamma1`` (a number, or 3) instead of the scenario's, ``eps = eps_scale * (0.3, 0.3, 0.1)``, ``phi``."""
        sc = load_scenario(scenario)
        theta_gain = number("DOBSMCGains.matched.theta_gain", theta_gain, positive=True)
        observer_gain = number("DOBSMCGains.matched.observer_gain", observer_gain, positive=True)
        eps_scale = number("DOBSMCGains.matched.eps_scale", eps_scale, nonneg=True)
        if gamma1 is None:
            g1 = tuple(np.diag(sc.gamma1))
        else:
            g1 = vector("DOBSMCGains.matched.gamma1", gamma1, positive=True, scalar_ok=True)
        K = tuple(theta_gain * np.diag(sc.nominal.mass_matrix))
        return cls(gamma1=g1, K=K, K0=(observer_gain,) * 3, eps=tuple(eps_scale * np.array(cls.eps)), phi=phi)


def dob_smc_act(law: DOBSMC, eta, nu, ref, xi, w, start: bool):
    """The specification of one DOB-SMC step for one vessel, in numpy (the module docstring's equations;
    :func:`baselines._fast.dob_smc.act` is its compiled form, tested equal to 1e-12: the matrix products
    sum in another order). ``law`` supplies the gains and the nominal model; ``eta``, ``nu`` (3,), ``ref``
    the reference's nine components, ``xi``, ``w`` (3,) the observer's state and the last step's input
    (ignored when ``start``, the observer starting now with ``d_hat = 0``). Returns ``(tau, d_hat, xi, w)``."""
    eta, nu = np.asarray(eta, dtype=float), np.asarray(nu, dtype=float)
    ref = [float(c) for c in ref]
    k0m_nu = law.K0 @ law.M @ nu
    xi = -k0m_nu if start else law.Phi @ xi + law.Phi @ w - w  # xi+ = Phi xi + (Phi - I) w
    d_hat = xi + k0m_nu
    m = law.model
    cd = coriolis_matrix(m, nu) @ nu + damping_matrix(m, nu) @ nu  # C(nu) nu + D_nom(nu) nu
    e, _, s = (np.array(a) for a in tracking_errors(eta.tolist(), nu.tolist(), ref, law.gamma1))
    nu_d_dot = np.array(virtual_control_derivative(eta.tolist(), nu.tolist(), ref, law.gamma1))
    g = law.gains
    sat = np.clip(s / g.phi, -1.0, 1.0)
    tau = cd + law.M @ nu_d_dot - d_hat - J(eta[2]).T @ e - law.K * s - law.eps * sat
    applied = np.clip(tau, -law.limits, law.limits)  # what the actuators will deliver
    w = -cd + applied + k0m_nu  # the observer's input over the next step
    return tau, d_hat, xi, w


class DOBSMC:
    """The DOB-SMC leader: ``reset()``, ``act(obs, info) -> tau``, ``save``/``load``.

    Args:
        scenario: a scenario (name, path, dict or object); its nominal model, ``dt``,
            reference and actuator limits are used.
        gains: :class:`DOBSMCGains` (default: :meth:`DOBSMCGains.matched` for this scenario; docs/method.md's
            gains are :meth:`DOBSMCGains.paper`).
        compiled: ``act`` through the compiled kernel (the default), or through the numpy specification
            :func:`dob_smc_act` (the same numbers to 1e-12; slower).
    """

    name = "dob-smc"

    def __init__(
        self, scenario: str | Scenario | dict = "paper", gains: DOBSMCGains | None = None, compiled: bool = True
    ) -> None:
        self.scenario = load_scenario(scenario)
        self.gains = gains or DOBSMCGains.matched(self.scenario)
        g = self.gains
        self.model = self.scenario.nominal
        self.M = self.model.mass_matrix
        self.K0 = np.diag(g.K0)
        self.gamma1 = np.diag(g.gamma1)
        self.K = np.array(g.K)
        self.eps = np.array(g.eps)
        self.limits = np.array(self.scenario.actuator_limits)
        self.Phi = expm(-self.K0 * self.scenario.dt)
        g1 = Weight(self.gamma1)
        self._P = DOB.pack(
            M=self.M,
            K0M=self.K0 @ self.M,
            Phi=self.Phi,
            K=self.K,
            eps=self.eps,
            limits=self.limits,
            coefficients=self.model.coefficients.array,
            gamma1=g1.m,
            inv_phi=1.0 / g.phi,
            gamma1_diag=g1.diag,
        )
        self.compiled = compiled
        self.reset()

    def reset(self) -> None:
        """Forget the observer states; the next ``act`` starts them with ``d_hat = 0`` and fixes the batch size."""
        self.xi: np.ndarray | None = None
        self._w: np.ndarray | None = None
        self._restart: np.ndarray | None = None  # runs whose observer restarts at the next act (reset_runs)
        self.d_hat = np.zeros(3)

    def reset_runs(self, indices) -> None:
        """Restart the observers of runs ``indices`` of the current batch at the next ``act`` (a vector
        env's autoreset); the other runs go on. Before the first ``act`` every run starts anyway."""
        if self.xi is None:
            return
        idx = np.asarray(indices, dtype=np.intp)
        if idx.size and (idx.min() < 0 or idx.max() >= self.xi.shape[0]):
            raise ValueError(f"DOBSMC.reset_runs: runs {idx.tolist()} outside the batch of {self.xi.shape[0]}")
        if self._restart is None:
            self._restart = np.zeros(self.xi.shape[0], dtype=bool)
        self._restart[idx] = True

    def act(self, obs: np.ndarray, info: dict) -> np.ndarray:
        """The commanded force for the state(s) in ``info`` (keys ``eta``, ``nu``, ``eta_ref*``): (3,) for
        one vessel, (n, 3) for the batched info of a vector env."""
        eta = np.asarray(info["eta"], dtype=np.float64)
        single = eta.ndim == 1
        eta = eta.reshape(-1, 3)
        n = eta.shape[0]
        nu = np.asarray(info["nu"], dtype=np.float64).reshape(n, 3)
        keys = ("eta_ref", "eta_ref_dot", "eta_ref_ddot")
        ref = np.concatenate([np.asarray(info[k], dtype=np.float64).reshape(n, 3) for k in keys], axis=1)
        start = self.xi is None
        if not start and self.xi.shape[0] != n:
            raise ValueError(f"DOBSMC.act: {n} vessels, but this episode started with {self.xi.shape[0]}; call reset()")
        xi, w = (np.zeros((n, 3)), np.zeros((n, 3))) if start else (self.xi, self._w)
        first = np.full(n, start) if self._restart is None or start else self._restart
        self._restart = None
        if self.compiled:
            tau, d_hat, self.xi, self._w = act_kernel(eta, nu, ref, xi, w, first, self._P)
        else:
            rows = [dob_smc_act(self, eta[i], nu[i], ref[i], xi[i], w[i], bool(first[i])) for i in range(n)]
            tau, d_hat, self.xi, self._w = (np.array(a) for a in zip(*rows))
        self.d_hat = d_hat[0] if single else d_hat
        return tau[0] if single else tau  # the command; the env saturates it and reports the saturation

    def compiled_act(self, single: bool = False) -> CompiledAct | None:
        """The act as a compiled kernel, for :func:`usv_envs.rollout.rollouts`' compiled
        episodes (the protocol of :mod:`usv_envs.rollout`); None in the middle of an episode (after an
        ``act`` since :meth:`reset`). ``single``: the episode leaves one vessel's view (as ``act`` on one
        vessel's info does)."""
        if self.xi is not None:
            return None

        def finish(memory: np.ndarray) -> None:
            self.xi, self._w, d_hat = (memory[:, MEM.slot(name)].copy() for name in ("xi", "w", "d_hat"))
            self.d_hat = d_hat[0] if single else d_hat

        return CompiledAct(episode_act, self._P, MEM.size, finish)

    # ------------------------------------------------------------------ persistence
    def save(self, path: str | Path) -> None:
        """Write the gains and the scenario name as JSON, atomically."""
        payload = {
            "format": FORMAT,
            "version": FORMAT_VERSION,
            "scenario": self.scenario.config,
            "gains": asdict(self.gains),
        }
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

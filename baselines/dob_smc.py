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
import math
from dataclasses import asdict, dataclass, fields
from pathlib import Path

import numpy as np
from numba import njit
from scipy.linalg import expm

from usv_envs.dynamics import coriolis_damping_force
from usv_envs.files import atomic_write_text, check_format, load_json
from usv_envs.frames import earth_to_body
from usv_envs.scenario import Scenario, load_scenario
from usv_envs.simulator import DIVERGED, ETA, NU, step_kernel
from usv_envs.tracking import Weight, errors, nu_d_dot
from usv_envs.validation import check_keys, number, vector

__all__ = ["DOBSMC", "DOBSMCGains"]

FORMAT = "usv-stackelberg/dob-smc"
FORMAT_VERSION = 1


@dataclass(frozen=True)
class DOBSMCGains:
    """Diagonal gains. The field defaults are the ones method.md section 6 reports working on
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
        """method.md section 6's gains: Gamma1 = 0.5, K = (2, 2, 1), eps = (0.3, 0.3, 0.1), phi = 0.05,
        K0 = 10 (settles the paper scenario in about 25 s)."""
        return cls()

    @classmethod
    def matched(cls, scenario="paper", theta_gain: float = 2.2, observer_gain: float = 10.0, gamma1=None,
                eps_scale: float = 1.0, phi: float = 0.05) -> DOBSMCGains:  # fmt: skip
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
        g1 = tuple(np.diag(sc.gamma1)) if gamma1 is None else vector("DOBSMCGains.matched.gamma1", gamma1,
                                                                        positive=True, scalar_ok=True)  # fmt: skip
        return cls(gamma1=g1, K=tuple(theta_gain * np.diag(sc.nominal.mass_matrix)), K0=(observer_gain,) * 3,
                   eps=tuple(eps_scale * np.array(cls.eps)), phi=phi)  # fmt: skip


# P: M (0:9), K0 M (9:18), Phi (18:27), K (27:30), eps (30:33), limits (33:36), nominal coefficients (36:59),
# Gamma1 (59:68), 1/phi, Gamma1 diagonal (ints, not slices: numba freezes int globals as constants)
_INV_PHI, _G1DIAG, _NP = 68, 69, 70


@njit(cache=True)
def _act(eta, nu, r0, r1, r2, xi, w, start, P):
    """One DOB-SMC step for ``n`` vessels: ``(command, d_hat, xi, w)`` (see the module docstring); ``start``
    (n,) bool: the runs whose observer starts now (``d_hat = 0``)."""
    n = eta.shape[0]
    M, K0M, Phi = P[0:9].reshape(3, 3), P[9:18].reshape(3, 3), P[18:27].reshape(3, 3)
    Ks, eps, lim, k, G1 = P[27:30], P[30:33], P[33:36], P[36:59], P[59:68].reshape(3, 3)
    inv_phi, g1diag = P[_INV_PHI], P[_G1DIAG] != 0.0
    tau, d_hat, xi1, w1 = np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3))
    ref = np.empty(9)
    for i in range(n):
        x, y, psi, u, v, r = eta[i, 0], eta[i, 1], eta[i, 2], nu[i, 0], nu[i, 1], nu[i, 2]
        ref[0:3], ref[3:6], ref[6:9] = r0[i], r1[i], r2[i]
        k0m_nu = (K0M[0, 0] * u + K0M[0, 1] * v + K0M[0, 2] * r, K0M[1, 0] * u + K0M[1, 1] * v + K0M[1, 2] * r,
                  K0M[2, 0] * u + K0M[2, 1] * v + K0M[2, 2] * r)  # K0 M nu  # fmt: skip
        for j in range(3):
            if start[i]:
                xi1[i, j] = -k0m_nu[j]  # d_hat(0) = 0
            else:
                xi1[i, j] = (Phi[j, 0] * xi[i, 0] + Phi[j, 1] * xi[i, 1] + Phi[j, 2] * xi[i, 2]
                             + (Phi[j, 0] * w[i, 0] + Phi[j, 1] * w[i, 1] + Phi[j, 2] * w[i, 2]) - w[i, j])  # fmt: skip
            d_hat[i, j] = xi1[i, j] + k0m_nu[j]
        # nominal C(nu) nu and D(nu) nu (no current)
        cd = coriolis_damping_force(u, v, r, k)
        e, _, s = errors(x, y, psi, u, v, r, ref, G1, g1diag)
        a = nu_d_dot(x, y, psi, u, v, r, ref, G1, g1diag)
        c, sn = math.cos(psi), math.sin(psi)
        jte = (*earth_to_body(c, sn, e[0], e[1]), e[2])  # J(psi)' e
        for j in range(3):
            sat = min(max(s[j] * inv_phi, -1.0), 1.0)
            cmd = cd[j] + (M[j, 0] * a[0] + M[j, 1] * a[1] + M[j, 2] * a[2]) - d_hat[i, j] - jte[j] - Ks[j] * s[j]
            tau[i, j] = cmd - eps[j] * sat
            applied = min(max(tau[i, j], -lim[j]), lim[j])  # what the actuators will deliver
            w1[i, j] = -cd[j] + applied + k0m_nu[j]
    return tau, d_hat, xi1, w1


@njit(cache=True)
def _episode(D, rows, P_sim, P, steps, cols):
    """A whole episode of ``n`` vessels in compiled code: DOB-SMC (:func:`_act`) and the simulator
    (:func:`usv_envs.simulator.step_kernel`) in turn, the same calls in the same order as a rollout's
    Python loop. Returns the recorded columns ``cols`` of every step, each run's length and alive flag,
    the observer state and the first step (or -1) at which a live run's command was not finite."""
    n = D.shape[0]
    out = np.zeros((steps + 1, n, cols.shape[0]))
    for c in range(cols.shape[0]):
        out[0, :, c] = D[:, cols[c]]
    length = np.full(n, steps)
    alive = np.ones(n, np.bool_)
    xi, w, d_hat = np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 3))
    zeros, cur, meas = np.zeros((n, 3)), np.zeros((n, 2)), np.zeros((n, 6))
    R0, R1, R2, REF1, ENV = np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 9)), np.empty((n, 3))
    first, later = np.ones(n, np.bool_), np.zeros(n, np.bool_)
    for k in range(steps):
        for i in range(n):
            R0[i], R1[i], R2[i], ENV[i] = rows[k, 1:4], rows[k, 4:7], rows[k, 7:10], rows[k, 10:13]
            REF1[i] = rows[k + 1, 1:10]
        tau, d_hat, xi, w = _act(D[:, ETA : ETA + 3], D[:, NU : NU + 3], R0, R1, R2, xi, w, first if k == 0 else later,
                                 P)  # fmt: skip
        for i in range(n):
            if not alive[i]:
                tau[i] = 0.0
            elif not (math.isfinite(tau[i, 0]) and math.isfinite(tau[i, 1]) and math.isfinite(tau[i, 2])):
                return out, length, alive, xi, w, d_hat, k
        D = step_kernel(D, tau, zeros, ENV, cur, REF1, meas, P_sim)
        for c in range(cols.shape[0]):
            out[k + 1, :, c] = D[:, cols[c]]
        any_alive = False
        for i in range(n):
            if alive[i] and D[i, DIVERGED] != 0.0:
                length[i] = k + 1
                alive[i] = False
            any_alive = any_alive or alive[i]
        if not any_alive:
            break
    return out, length, alive, xi, w, d_hat, -1


class DOBSMC:
    """The DOB-SMC leader: ``reset()``, ``act(obs, info) -> tau``, ``save``/``load``.

    Args:
        scenario: a scenario (name, path, dict or object); its nominal model, ``dt``,
            reference and actuator limits are used.
        gains: :class:`DOBSMCGains` (default: :meth:`DOBSMCGains.matched` for this scenario; method.md's
            gains are :meth:`DOBSMCGains.paper`).
    """

    name = "dob-smc"

    def __init__(self, scenario: str | Scenario | dict = "paper", gains: DOBSMCGains | None = None) -> None:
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
        self._K0M = self.K0 @ self.M
        g1 = Weight(self.gamma1)
        P = np.zeros(_NP)
        P[0:9], P[9:18], P[18:27] = self.M.ravel(), self._K0M.ravel(), self.Phi.ravel()
        P[27:30], P[30:33], P[33:36], P[36:59], P[59:68] = (
            self.K,
            self.eps,
            self.limits,
            self.model.coefficients.array,
            g1.m.ravel(),
        )
        P[_INV_PHI], P[_G1DIAG] = 1.0 / g.phi, g1.diag
        self._P = P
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
        ref = [np.asarray(info[k], dtype=np.float64).reshape(n, 3) for k in ("eta_ref", "eta_ref_dot", "eta_ref_ddot")]
        start = self.xi is None
        if not start and self.xi.shape[0] != n:
            raise ValueError(f"DOBSMC.act: {n} vessels, but this episode started with {self.xi.shape[0]}; call reset()")
        xi, w = (np.zeros((n, 3)), np.zeros((n, 3))) if start else (self.xi, self._w)
        first = np.full(n, start) if self._restart is None or start else self._restart
        self._restart = None
        tau, d_hat, self.xi, self._w = _act(eta, nu, *ref, xi, w, first, self._P)
        self.d_hat = d_hat[0] if single else d_hat
        return tau[0] if single else tau  # the command; the env saturates it and reports the saturation

    def episode(self, sim, state, steps: int, cols, single: bool = False):
        """The rollout of ``steps`` steps from ``state`` in one compiled loop, when ``sim`` allows it
        (:meth:`usv_envs.simulator.Simulator.compiled_inputs`), else None: ``(recorded columns
        (steps + 1, n, len(cols)), lengths, alive, grid rows)``, the numbers of the step-by-step loop.
        Starts this controller's episode (after :meth:`reset`); ``single``: one vessel's view (as ``act``
        on one vessel's info leaves it)."""
        inputs = sim.compiled_inputs(steps) if self.xi is None else None
        if inputs is None:
            return None
        P_sim, rows = inputs
        out, length, alive, self.xi, self._w, d_hat, bad = _episode(state.data, rows, P_sim, self._P, steps,
                                                                    np.asarray(cols, dtype=np.int64))  # fmt: skip
        self.d_hat = d_hat[0] if single else d_hat
        if bad >= 0:
            raise ValueError(f"DOBSMC.episode: the command at step {bad} is not finite")
        return out, length, alive, rows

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

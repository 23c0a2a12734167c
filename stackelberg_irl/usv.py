"""The IRL Stackelberg controller for the vessel (method.md sections 2-4 and 7).

The learner of :mod:`stackelberg_irl.learner` runs on the velocity-error system
``theta_dot = f + g (pi_rc + pi_rd)`` with ``g = M^-1`` of the scenario's nominal model.
Per environment step (:meth:`IRLController.act`):

1. **Identifier** for the unknown part of ``f`` (method.md section 4). The paper calls
   ``F(nu)`` known, and ``nu_d_dot`` is computable from the state and the reference, so
   ``f_hat = F_nom(nu) - nu_d_dot + D_hat`` with a network ``D_hat = Wf' sigma(z)`` for the
   lumped unknown (unmodeled damping and external disturbance):
   ``theta_hat_dot = f_hat + g tau + K (theta - theta_hat)`` and the sigma-modification law
   :func:`~stackelberg_irl.laws.identifier_law`; ``sigma(z) = [1, z, z |z|]``, ``z = [theta, nu]``.
2. **Leader value decomposition** (eq. 31): ``V2 = Gt theta' S theta + 2 Gg theta' S J' e
   + 2 Gh theta' S f_hat + E`` with ``E = W2' phi(theta)`` learned. ``S`` is chosen so that
   the known part's input is exactly ``-g^-1 (Gt theta + Gg J' e + Gh f_hat)`` in both
   leader modes, ``S = g'^-1 A^-1 R g^-1`` with ``A = (I + T)'`` (stackelberg) or ``I`` (nash):
   a backstepping law that cancels the identified dynamics and the ``e``-``theta`` coupling
   (``V = e'e/2 + theta'theta/2`` decreases). ``Gt = 2.2`` is the paper's; ``Gg = Gh = 1``
   and this metric ``S`` are reconstructed (illegible in the OCR).
3. **Players**: the leader acts (:func:`~stackelberg_irl.laws.leader_policy` with the known
   gradient), the follower responds (eq. 11). The follower is the learner's model of the
   worst-case disturbance; the plant receives the leader's force and the scenario's real
   disturbances. The IRL correction treats the unapplied follower as off-policy data.
   :attr:`IRLController.last_follower` is the follower's response to the force the leader
   actually applied, within the scenario's ``follower_limits`` (plotted as pi_rd).
4. **Learning** online with the paper's gains (eqs. 29, 37, 38) over intervals of
   ``interval_steps`` steps, leader-first alternating updates.

The controller implements the project's interface: ``reset()``, ``act(obs, info)``,
``save(path)``, ``load(path)``; ``learning=False`` freezes the actor and critic weights
(a pre-trained controller), ``True`` keeps learning (warm start after :meth:`load`). The
identifier adapts in both cases: it is an estimator of time-varying disturbances, not a
policy (``identifier_gain=0`` freezes it too).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path

import numpy as np
import torch

from usv_envs.files import atomic_write, check_format, load_torch
from usv_envs.frames import cos_sin, earth_to_body
from usv_envs.scenario import Scenario, load_scenario
from usv_envs.tracking import virtual_control_derivative
from usv_envs.validation import check_keys, number
from usv_envs.vessel import coriolis_matrix, damping_matrix

from .laws import identifier_law
from .learner import DTYPE, IRLConfig, StackelbergIRL

__all__ = ["IRLController", "USVIRLConfig"]

FORMAT = "usv-stackelberg/irl-controller"
FORMAT_VERSION = 2  # 2: the learner settings nested under config["learner"]
N_FEATURES = 13  # sigma(z) = [1, z, z |z|], z = [theta, nu]


@dataclass(frozen=True)
class USVIRLConfig:
    """Settings of the vessel controller. The learner's own settings (leader mode, critic law, gains,
    interval) are one :class:`~stackelberg_irl.learner.IRLConfig`, defined there once."""

    learner: IRLConfig = IRLConfig()  # the paper's gains k1c, k1a, k2c, k2a; Delta = 10 dt
    gamma_theta: float = 2.2  # Gamma_theta, the paper's
    gamma_gamma: float = 1.0  # Gamma_gamma (reconstructed)
    gamma_h: float = 1.0  # Gamma_h (reconstructed)
    identifier_gain: float = 200.0  # Gamma_f (of the normalized law)
    identifier_leak: float = 1e-3  # kappa
    observer_gain: float = 10.0  # K of the identifier's state estimate (1/s)
    probing: float = 0.0  # amplitude (N) of a sum of sinusoids added to the leader's force
    probing_seed: int = 0
    learning: bool = True  # False: actor and critic weights frozen (the identifier keeps adapting)

    def __post_init__(self) -> None:
        if not isinstance(self.learner, IRLConfig):
            raise ValueError(f"USVIRLConfig.learner must be an IRLConfig, got {type(self.learner).__name__}")
        for name in ("gamma_theta", "gamma_gamma", "gamma_h", "identifier_gain", "identifier_leak", "observer_gain",
                     "probing"):  # fmt: skip
            number(f"USVIRLConfig.{name}", getattr(self, name), nonneg=True)
        if not isinstance(self.learning, bool):
            raise ValueError(f"USVIRLConfig.learning must be true or false, got {self.learning!r}")

    def to_dict(self) -> dict:
        """Plain values (the learner's settings nested under ``learner``)."""
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> USVIRLConfig:
        """The inverse of :meth:`to_dict`; unknown keys are errors naming them."""
        d = check_keys("USVIRLConfig", data, {f.name for f in fields(cls)})
        learner = check_keys("USVIRLConfig.learner", d.pop("learner", {}), {f.name for f in fields(IRLConfig)})
        return cls(learner=IRLConfig(**learner), **d)


def _features(theta: np.ndarray, nu: np.ndarray) -> np.ndarray:
    z = np.concatenate([theta, nu])
    return np.concatenate([[1.0], z, z * np.abs(z)])


class IRLController:
    """The online IRL Stackelberg leader for one vessel (see the module docstring).

    Args:
        scenario: name, path, dict or :class:`Scenario` (nominal model, weights, dt, limits).
        config: :class:`USVIRLConfig`.
        record: keep per-step histories (weights, identifier norm, both players' inputs)
            in :attr:`history` for plots.
    """

    name = "irl"

    def __init__(self, scenario: str | Scenario | dict = "paper", config: USVIRLConfig | None = None, record=False):
        self.scenario = sc = load_scenario(scenario)
        self.config = cfg = config or USVIRLConfig()
        self.record = record
        self.model = sc.nominal
        M = self.model.mass_matrix
        self.M = M
        self.Minv = np.linalg.inv(M)
        self.dt = sc.dt
        self.limits = np.array(sc.actuator_limits)
        self.follower_limits = np.array(sc.follower_limits)
        self.learner = StackelbergIRL(3, 3, sc.Q, sc.R, sc.G, sc.R, cfg.learner, batch=1)
        self.g = torch.as_tensor(self.Minv, dtype=DTYPE)
        ant = np.eye(3) if cfg.learner.leader == "nash" else (np.eye(3) + self.learner.T.numpy()).T
        S = M.T @ np.linalg.solve(ant, sc.R) @ M
        self.S = 0.5 * (S + S.T)
        self.Wf = np.zeros((N_FEATURES, 3))
        self._initial = (self.learner.state_dict(), self.Wf.copy())
        rng = np.random.default_rng(cfg.probing_seed)
        self._probe_w = rng.uniform(0.5, 5.0, size=(4, 3))
        self._probe_p = rng.uniform(0.0, 2 * np.pi, size=(4, 3))
        self.reset()

    # ------------------------------------------------------------------ interface
    def reset(self) -> None:
        """Start an episode from the weights this controller started with (or was loaded with)."""
        state, Wf = self._initial
        self.learner.load_state_dict(state)
        self.Wf = Wf.copy()
        self._prev = None
        self.theta_hat = None
        self.last_follower = np.zeros(3)
        self.history: dict[str, list] = {k: [] for k in ("t", "W1c", "W1a", "W2c", "W2a", "Wf_norm", "pi_rc", "pi_rd")}

    def act(self, obs, info: dict) -> np.ndarray:
        """The leader's force for the state in ``info``; learns from the last step first."""
        cfg = self.config
        t = float(info["t"])
        eta, nu = np.asarray(info["eta"], float), np.asarray(info["nu"], float)
        e, theta = np.asarray(info["e"], float), np.asarray(info["theta"], float)
        ref = (*info["eta_ref"], *info["eta_ref_dot"], *info["eta_ref_ddot"])
        C = coriolis_matrix(self.model, nu)
        D = damping_matrix(self.model, nu)
        known_drift = -self.Minv @ ((C + D) @ nu) - np.array(
            virtual_control_derivative(eta, nu, ref, self.scenario.gamma1)
        )
        sigma = _features(theta, nu)
        if self._prev is None:
            self.theta_hat = theta.copy()
        else:
            p = self._prev
            resid = p["theta"] - self.theta_hat
            self.theta_hat = self.theta_hat + self.dt * (
                p["known_drift"] + p["sigma"] @ self.Wf + self.Minv @ p["tau"] + cfg.observer_gain * resid
            )
            if cfg.identifier_gain:
                dW = identifier_law(
                    torch.as_tensor(p["sigma"][None]), torch.as_tensor(resid[None]), torch.as_tensor(self.Wf[None]),
                    cfg.identifier_gain, cfg.identifier_leak,
                )[0].numpy()  # fmt: skip
                self.Wf = self.Wf + self.dt * dW
        f_hat = known_drift + sigma @ self.Wf
        c, s = cos_sin(float(eta[2]))
        Jt_e = np.array([*earth_to_body(c, s, e[0], e[1]), e[2]])
        inner = cfg.gamma_theta * theta + cfg.gamma_gamma * Jt_e + cfg.gamma_h * f_hat
        known_grad = 2.0 * self.S @ inner
        known_value = theta @ self.S @ (cfg.gamma_theta * theta + 2 * cfg.gamma_gamma * Jt_e + 2 * cfg.gamma_h * f_hat)
        x = torch.as_tensor(theta[None], dtype=DTYPE)
        kg = torch.as_tensor(known_grad[None], dtype=DTYPE)
        kv = torch.as_tensor([known_value], dtype=DTYPE)
        if cfg.learning and self._prev is not None:
            p = self._prev
            self.learner.observe(p["x"], p["tau_t"], x, self.g, dt=self.dt, known0=(p["kv"], p["kg"]), known1=(kv, kg))
        u, _ = self.learner.act(x, self.g, kg)
        tau = u[0].numpy()
        if cfg.probing:
            tau = tau + cfg.probing * np.sin(self._probe_w * t + self._probe_p).sum(0)
        applied = np.clip(tau, -self.limits, self.limits)  # what the actuators will deliver
        # the follower's response to what the leader really applies, within its budget
        w = self.learner.follower_response(x, self.g, torch.as_tensor(applied[None], dtype=DTYPE))[0].numpy()
        self.last_follower = np.clip(w, -self.follower_limits, self.follower_limits)
        self._prev = {
            "theta": theta, "sigma": sigma, "known_drift": known_drift, "tau": applied, "x": x,
            "tau_t": torch.as_tensor(applied[None], dtype=DTYPE), "kv": kv, "kg": kg,
        }  # fmt: skip
        if self.record:
            h = self.history
            h["t"].append(t)
            for name in ("W1c", "W1a", "W2c", "W2a"):
                h[name].append(getattr(self.learner, name)[0].numpy().copy())
            h["Wf_norm"].append(float(np.linalg.norm(self.Wf)))
            h["pi_rc"].append(applied.copy())
            h["pi_rd"].append(self.last_follower.copy())
        return tau  # the command; the env saturates it and reports the saturation

    def end_episode(self) -> None:
        """Keep what was learned as the starting point of the next :meth:`reset` (training)."""
        self._initial = (self.learner.state_dict(), self.Wf.copy())

    # ------------------------------------------------------------------ persistence
    def state(self) -> dict:
        """Everything :meth:`load` needs, as tensors and plain values (``weights_only`` safe)."""
        weights, Wf = self._initial
        return {
            "format": FORMAT,
            "version": FORMAT_VERSION,
            "config": self.config.to_dict(),
            "scenario": self.scenario.config,
            "weights": {k: (v.clone() if isinstance(v, torch.Tensor) else v) for k, v in weights.items()},
            "identifier": torch.as_tensor(Wf, dtype=DTYPE),
        }

    def save(self, path: str | Path, extra: dict | None = None) -> None:
        """Write the starting weights of the next episode atomically (``torch.save``)."""
        payload = self.state()
        if extra:
            payload["extra"] = extra
        atomic_torch_save(payload, path)

    @classmethod
    def load(cls, path: str | Path, learning: bool | None = None, record: bool = False, scenario=None) -> IRLController:
        """Read a file written by :meth:`save` (``weights_only=True``); ``learning`` overrides
        the saved setting (False: frozen pre-trained controller, True: warm start);
        ``scenario`` runs the weights on another scenario (its nominal model and limits)."""
        payload = read_checkpoint(path)
        try:
            cfg = USVIRLConfig.from_dict(payload["config"])
            if learning is not None:
                cfg = replace(cfg, learning=learning)
            sc = payload["scenario"] if scenario is None else scenario
            ctrl = cls(sc, cfg, record=record)
            ctrl.learner.load_state_dict(payload["weights"])
            Wf = payload["identifier"]
            if not isinstance(Wf, torch.Tensor) or Wf.shape != (N_FEATURES, 3):
                raise ValueError(f"identifier weights must have shape ({N_FEATURES}, 3)")
            ctrl.Wf = Wf.numpy().copy()
        except (KeyError, TypeError, ValueError) as err:
            raise ValueError(f"{path}: invalid IRL controller file ({err})") from None
        ctrl._initial = (ctrl.learner.state_dict(), ctrl.Wf.copy())
        ctrl.reset()
        return ctrl


def atomic_torch_save(payload: dict, path: str | Path) -> None:
    """``torch.save`` to a temporary file in the same folder, then rename over ``path``."""
    atomic_write(path, lambda tmp: torch.save(payload, tmp))


_LEARNER_KEYS = ("leader", "interval_steps", "k1c", "k1a", "k2c", "k2a", "pi_coupling")


def read_checkpoint(path: str | Path) -> dict:
    """The payload of an IRL controller file, checked (``weights_only`` load, format and version).
    Version 1 files (flat learner settings) are read by nesting them under ``learner``."""
    payload = load_torch(path)
    if isinstance(payload, dict) and payload.get("format") == FORMAT and payload.get("version") == 1:
        flat = dict(payload.get("config") or {})
        learner = {k: flat.pop(k) for k in _LEARNER_KEYS if k in flat}
        payload = {**payload, "version": FORMAT_VERSION, "config": {**flat, "learner": learner}}
    return check_format(payload, path, FORMAT, FORMAT_VERSION)

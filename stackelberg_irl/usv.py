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
2. **Leader value decomposition** (eq. 31, ``USVIRLConfig.value_split``):

   - ``"learned-feedback"`` (the default; method.md section 4, "How to split V2"): the known
     part cancels what is structurally known, ``u_known = -M (Gg J'e + Gh f_hat)`` (the
     identified dynamics and the ``e``-``theta`` coupling), and the whole feedback on
     ``theta`` comes from the learned critic and actor, ``v = -1/2 R^-1 A g' dphi' W2a``. The
     learner sees the canceled system: its input is what was applied beyond the cancellation
     of ``f_hat`` (``-M J'e`` is then an input it sees, corrected off-policy) plus the part of
     ``f`` the identifier has not absorbed yet, as its observer estimates it,
     ``M K (theta - theta_hat)`` (``residual_input``; without it the exogenous, time-varying
     residual biases the interval Bellman equations: 30 training episodes with 1 N probing drove
     the value error to 1.5 on ``paper`` and 19.9 on ``calm``, against 0.10 and 0.87 with it;
     ``scripts/bench_irl_vessel.py``). So after cancellation
     ``theta_dot ~ g (v + w)`` (``A = 0``) and its value is the analytic game of
     :func:`canceled_game` (the ground truth, :func:`value_error`). The learner starts from a
     weak stabilizing prior, ``v = -prior_gain M theta`` (``prior_gain = 0.5`` 1/s: a 2 s
     velocity-error time constant), as its initial actor and critic weights. The commitment
     leader (``learner.leader = "commitment"``) applies a direct gain ``v = K theta`` starting
     from the commitment gain of :func:`canceled_game` (the same model the cancellation uses),
     with its critics evaluating it online; its gain is not improved online on the vessel
     (:func:`stackelberg_irl.lq.learn_lq_commitment` is the model-free improvement, for the
     linear-quadratic game).
   - ``"backstepping"`` (the 0.2 default): ``V2 = Gt theta' S theta + 2 Gg theta' S J' e +
     2 Gh theta' S f_hat + E`` with the metric ``S = g'^-1 A^-1 R g^-1`` chosen so that the
     known part's input is exactly the backstepping law ``-M (Gt theta + Gg J'e + Gh f_hat)``
     (``Gt = 2.2``, the paper's) and only a residual ``E = W2' phi(theta)`` is learned: a valid
     controller in which the learning supplies about 1 % of the command.

   ``Gg = Gh = 1`` and both metrics are reconstructed (illegible in the OCR).
3. **Players**: the leader acts (:func:`~stackelberg_irl.laws.leader_policy`), the follower
   responds (eq. 11). The follower is the learner's model of the worst-case disturbance; the
   plant receives the leader's force and the scenario's real disturbances. The IRL correction
   treats the unapplied follower as off-policy data. :attr:`IRLController.last_follower` is the
   follower's response to the leader's input as the learner sees it, within the scenario's
   ``follower_limits`` (plotted as pi_rd).
4. **Learning** online over intervals of ``interval_steps`` steps, follower first, then the
   leader. The vessel's default is least-squares policy iteration (Vrabie and Lewis 2009) over
   ``ls_intervals`` intervals, made to converge and stay converged on one trajectory without
   persistent excitation: the critics' least squares are Tikhonov-regularized toward the
   previous critic (``ls_ridge``, relative to the data's largest singular value squared:
   directions the data do not excite keep their value instead of drifting), and a critic
   update of the wrong sign is rejected (``definite_values``: with ``Q > 0`` the leader's value
   of a stabilizing policy is positive definite, and the follower's value of any response at
   least as good as none is negative definite, so such an update keeps the previous value; a
   projection onto the admissible set), and a window whose regressor does not excite every basis
   direction (``ls_min_excitation``, a ratio of singular values) leaves both critics as they were.
   The paper's normalized-gradient laws (eqs. 29, 37, 38) remain available (``critic="gradient"``,
   with ``actor_leak``). Excitation (``probing``, a sum of four
   sinusoids per axis, off by default) acts only while learning; the off-policy correction
   removes its bias; ``train irl --probing`` uses it in training episodes.

The controller implements the project's interface: ``reset()``, ``act(obs, info)``,
``save(path)``, ``load(path)``; ``learning=False`` freezes the actor and critic weights
(a pre-trained controller, or with the initial weights the ``irl-no-learning`` ablation),
``True`` keeps learning (warm start after :meth:`load`). The
identifier adapts in both cases: it is an estimator of time-varying disturbances, not a
policy (``identifier_gain=0`` freezes it too).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path

import numpy as np
import torch
from numba import njit, prange

from usv_envs._fast import PARALLEL_RUNS, batch_kernel, coriolis_damping_force, earth_to_body, nu_d_dot
from usv_envs.files import (
    check_format,
    check_sealed_bytes,
    load_torch_bytes,
    one_line,
    read_model_bytes,
    save_sealed_torch,
    verify,
)
from usv_envs.info import measured
from usv_envs.scenario import Scenario, load_scenario
from usv_envs.tracking import Weight
from usv_envs.validation import check_keys, choice, matrix, number

from .laws import NONE2, identifier_row, matrix_to_weights, row_times, weights_to_matrix
from .learner import IRLConfig, StackelbergIRL
from .lq import NoStabilizingSolution, gain_value, leader_cost, paper_costs, solve_lq_game

__all__ = ["IRLController", "USVIRLConfig", "canceled_game", "value_error"]

FORMAT = "usv-stackelberg/irl-controller"
# 2: the learner settings nested under config["learner"]; 3: value_split (2 and 1: backstepping); 4: an integrity
# record (checksum of the content, library versions), verified on load (1-3 load unverified, with a warning)
FORMAT_VERSION = 4
N_FEATURES = 13  # sigma(z) = [1, z, z |z|], z = [theta, nu]
VALUE_SPLITS = ("learned-feedback", "backstepping")


@dataclass(frozen=True)
class USVIRLConfig:
    """Settings of the vessel controller. The learner's own settings (leader mode, critic law, gains,
    interval) are one :class:`~stackelberg_irl.learner.IRLConfig`, defined there once."""

    # least-squares policy iteration, regularized and sign-checked (module docstring, step 4)
    learner: IRLConfig = IRLConfig(critic="least_squares", ls_ridge=1e-4, definite_values=True, ls_min_excitation=2e-4)
    value_split: str = "learned-feedback"  # or "backstepping" (module docstring, step 2)
    prior_gain: float = 0.5  # learned-feedback: the initial policy's theta gain, v = -prior_gain M theta (1/s)
    residual_input: bool = True  # learned-feedback: the identifier's observer residual M K (theta - theta_hat) is
    # part of the learner's input (module docstring, step 2)
    gamma_theta: float = 2.2  # Gamma_theta, the paper's (the backstepping split's theta gain)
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
        for name in ("learning", "residual_input"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"USVIRLConfig.{name} must be true or false, got {getattr(self, name)!r}")
        choice("USVIRLConfig.value_split", self.value_split, VALUE_SPLITS)
        number("USVIRLConfig.prior_gain", self.prior_gain, nonneg=True)
        if self.value_split == "learned-feedback":
            if self.prior_gain <= 0:
                raise ValueError(f"USVIRLConfig.prior_gain must be > 0 with value_split 'learned-feedback' (the "
                                 f"initial policy v = -prior_gain M theta must stabilize the canceled system), got "
                                 f"{self.prior_gain!r}")  # fmt: skip
        else:
            if self.learner.leader == "commitment":
                raise ValueError("USVIRLConfig: the commitment leader needs value_split 'learned-feedback' (its "
                                 "gain acts on theta; the backstepping split has no learned feedback to commit "
                                 "to)")  # fmt: skip

    def to_dict(self) -> dict:
        """Plain values (the learner's settings nested under ``learner``)."""
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> USVIRLConfig:
        """The inverse of :meth:`to_dict`; unknown keys are errors naming them."""
        d = check_keys("USVIRLConfig", data, {f.name for f in fields(cls)})
        learner = check_keys("USVIRLConfig.learner", d.pop("learner", {}), {f.name for f in fields(IRLConfig)})
        return cls(learner=IRLConfig(**learner), **d)


def _vessel_step_runs(meas, ref, theta_hat, Wf, prev_theta, prev_sigma, prev_drift, prev_tau, S, M, P, c, start,
                      adapt):  # fmt: skip
    """Per run, the controller's model-based work of one step, from ``meas`` (n, 12): ``eta``, ``nu``,
    ``e``, ``theta`` as the env reports them, and ``ref`` (n, 9): the reference and its two derivatives.

    1. The known drift ``-M^-1 (C + D_nom) nu - nu_d_dot`` of the velocity error (nominal model,
       ``nu_d_dot`` with the scenario's Gamma1), ``J(psi)' e`` and the identifier's features
       ``sigma = [1, z, z |z|]``, ``z = [theta, nu]``.
    2. The identifier's step (state estimate and the sigma-modification law on the previous step's
       data, skipped at the episode's first step), then the known part of V2 with the new estimate:
       ``kg = 2 S inner``, ``inner = Gt theta + Gg J'e + Gh f_hat``, and
       ``kv = theta' S (Gt theta + 2 Gg J'e + 2 Gh f_hat)``, ``f_hat = drift + Wf' sigma``; the
       learned-feedback split's cancellation ``u_known = -M (Gg J'e + Gh f_hat)`` and ``u_f = -M f_hat``
       (what the learner's input is measured from).

    ``P``: M^-1 (0:9), nominal coefficients (9:32), Gamma1 (32:41), Gamma1 diagonal (41). ``c``: dt,
    observer gain, identifier gain, identifier leak, Gt, Gg, Gh. Updates ``theta_hat`` and ``Wf`` in
    place; returns ``(drift, sigma, kg, kv, u_known, u_f)``."""
    n = meas.shape[0]
    p = N_FEATURES
    Minv, k, G1, g1diag = P[0:9].reshape(3, 3), P[9:32], P[32:41].reshape(3, 3), P[41] != 0.0
    dt, K, gain, leak, gt, gg, gh = c[0], c[1], c[2], c[3], c[4], c[5], c[6]
    drift, sigma = np.empty((n, 3)), np.empty((n, p))
    kg, kv, uk, uf = np.empty((n, 3)), np.empty(n), np.empty((n, 3)), np.empty((n, 3))
    for bb in prange(n):
        b = np.int64(bb)
        dW = np.empty((p, 3))
        jte, resid, est, f_hat, inner, v = np.empty(3), np.empty(3), np.empty(3), np.empty(3), np.empty(3), np.empty(3)
        x, y, psi, u, vv, r = meas[b, 0], meas[b, 1], meas[b, 2], meas[b, 3], meas[b, 4], meas[b, 5]
        th = meas[b, 9:12]
        a = nu_d_dot(x, y, psi, u, vv, r, ref[b], G1, g1diag)
        cd = coriolis_damping_force(u, vv, r, k)
        for j in range(3):
            drift[b, j] = -(Minv[j, 0] * cd[0] + Minv[j, 1] * cd[1] + Minv[j, 2] * cd[2]) - a[j]
        cs, sn = math.cos(psi), math.sin(psi)
        jte[0], jte[1] = earth_to_body(cs, sn, meas[b, 6], meas[b, 7])
        jte[2] = meas[b, 8]
        sigma[b, 0] = 1.0
        z = (th[0], th[1], th[2], u, vv, r)
        for j in range(6):
            sigma[b, 1 + j] = z[j]
            sigma[b, 7 + j] = z[j] * abs(z[j])
        if start:
            theta_hat[b] = th
        else:
            for j in range(3):
                resid[j] = prev_theta[b, j] - theta_hat[b, j]
            row_times(prev_sigma[b], Wf[b], est)
            for j in range(3):
                mt = Minv[j, 0] * prev_tau[b, 0] + Minv[j, 1] * prev_tau[b, 1] + Minv[j, 2] * prev_tau[b, 2]
                theta_hat[b, j] += dt * (prev_drift[b, j] + est[j] + mt + K * resid[j])
            if adapt:
                identifier_row(prev_sigma[b], resid, Wf[b], gain, leak, dW)
                for i in range(p):
                    for j in range(3):
                        Wf[b, i, j] += dt * dW[i, j]
        row_times(sigma[b], Wf[b], f_hat)
        for j in range(3):
            f_hat[j] += drift[b, j]
            inner[j] = gt * th[j] + gg * jte[j] + gh * f_hat[j]
            v[j] = gt * th[j] + 2 * gg * jte[j] + 2 * gh * f_hat[j]
        acc = 0.0
        for j in range(3):
            kg[b, j] = 2.0 * (S[j, 0] * inner[0] + S[j, 1] * inner[1] + S[j, 2] * inner[2])
            acc += th[j] * (S[j, 0] * v[0] + S[j, 1] * v[1] + S[j, 2] * v[2])
            resid[j] = gg * jte[j] + gh * f_hat[j]
        kv[b] = acc
        for j in range(3):
            uk[b, j] = -(M[j, 0] * resid[0] + M[j, 1] * resid[1] + M[j, 2] * resid[2])
            uf[b, j] = -(M[j, 0] * f_hat[0] + M[j, 1] * f_hat[1] + M[j, 2] * f_hat[2])
    return drift, sigma, kg, kv, uk, uf


_vessel_step = batch_kernel(_vessel_step_runs)
# the previous step's arrays at an episode's first step (the kernel does not read them then)
_MOVED = ("W1c", "W1a", "W2c", "W2a", "K2")  # what end_episode moves toward the episode's end (the weights)
_NO_PREV = {"theta": np.zeros((1, 3)), "sigma": np.zeros((1, N_FEATURES)), "known_drift": np.zeros((1, 3)),
            "tau": np.zeros((1, 3))}  # fmt: skip


@njit(cache=True)
def _compose(v, w_v, u_known, u_f, theta, theta_hat, probe, has_probe, P, backstepping, residual):
    """Per run, from the learner's leader input ``v`` and its follower's answer ``w_v``: the command ``tau``
    (``v``, or ``u_known + v`` with the learned-feedback split, plus probing), the force the actuators
    deliver (``tau`` saturated), the learner's input held over the step (the applied force, or with the
    learned-feedback split what was applied beyond the cancellation of ``f_hat`` plus, with ``residual``,
    the identifier observer's residual ``M K (theta - theta_hat)``) and the follower's response to that
    input within its limits (eq. 11 is affine in the leader's input with slope ``T``:
    ``w = w_v + (tau_learner - v) T'``; exactly ``w_v`` where nothing was added or clipped).
    ``P``: M (0:9), T (9:18), limits (18:21), follower limits (21:24), observer gain (24)."""
    n = v.shape[0]
    M, T, lim, flim, K = P[0:9].reshape(3, 3), P[9:18].reshape(3, 3), P[18:21], P[21:24], P[24]
    tau, applied, tl, fol = np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3))
    r, d = np.empty(3), np.empty(3)
    for b in range(n):
        for j in range(3):
            c = v[b, j] if backstepping else u_known[b, j] + v[b, j]
            if has_probe:
                c += probe[b, j]
            tau[b, j] = c
            applied[b, j] = min(max(c, -lim[j]), lim[j])
            r[j] = K * (theta[b, j] - theta_hat[b, j])
        for j in range(3):
            x = applied[b, j]
            if not backstepping:
                x -= u_f[b, j]
                if residual:
                    x += M[j, 0] * r[0] + M[j, 1] * r[1] + M[j, 2] * r[2]
            tl[b, j] = x
            d[j] = x - v[b, j]
        for j in range(3):
            w = w_v[b, j] + (T[j, 0] * d[0] + T[j, 1] * d[1] + T[j, 2] * d[2])
            fol[b, j] = min(max(w, -flim[j]), flim[j])
    return tau, applied, tl, fol


class IRLController:
    """The online IRL Stackelberg leader for one vessel (see the module docstring).

    Args:
        scenario: name, path, dict or :class:`Scenario` (nominal model, weights, dt, limits).
        config: :class:`USVIRLConfig`.
        record: keep per-step histories (weights, identifier norm, both players' inputs)
            in :attr:`history` for plots.
        leader_gain: the commitment leader's starting gain on theta, (3, 3) (default: the
            commitment gain of :func:`canceled_game`).
    """

    name = "irl"

    def __init__(self, scenario: str | Scenario | dict = "paper", config: USVIRLConfig | None = None, record=False,
                 leader_gain=None):  # fmt: skip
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
        self.g = self.Minv
        self.split = cfg.value_split
        if leader_gain is not None and cfg.learner.leader != "commitment":
            raise ValueError("IRLController: leader_gain is for the commitment leader mode only")
        if leader_gain is None:
            self._leader_init = self._initial_leader()
        else:
            self._leader_init = {"leader_gain": leader_gain,
                                 "leader_weights": matrix_to_weights(_gain_value(sc, leader_gain))}  # fmt: skip
        self.learner = self._learner(1)
        ant = np.eye(3) if cfg.learner.leader != "stackelberg" else (np.eye(3) + self.learner.T).T
        S = M.T @ np.linalg.solve(ant, sc.R) @ M
        self.S = 0.5 * (S + S.T)  # the backstepping split's metric
        g1 = Weight(sc.gamma1)
        self._P = np.concatenate([self.Minv.ravel(), self.model.coefficients.array, g1.m.ravel(), [g1.diag]])
        self._gains = np.array([self.dt, cfg.observer_gain, cfg.identifier_gain, cfg.identifier_leak, cfg.gamma_theta,
                                cfg.gamma_gamma, cfg.gamma_h], dtype=np.float64)  # fmt: skip
        self._compose_P = np.concatenate([M.ravel(), self.learner.T.ravel(), self.limits, self.follower_limits,
                                          [cfg.observer_gain]]).astype(np.float64)  # fmt: skip
        self.Wf = np.zeros((1, N_FEATURES, 3))
        self._initial = (self.learner.state_dict(), self.Wf.copy())
        rng = np.random.default_rng(cfg.probing_seed)
        self._probe_w = rng.uniform(0.5, 5.0, size=(4, 3))
        self._probe_p = rng.uniform(0.0, 2 * np.pi, size=(4, 3))
        self.reset()

    def _initial_leader(self) -> dict:
        """The leader's starting point. Backstepping split: zero weights (the known part is the whole
        law). Learned-feedback split: the prior ``v = -prior_gain M theta`` as the actor's (and critic's)
        weights, ``P0 = prior_gain M A^-1 R M`` with ``A = (I + T)'`` (stackelberg) or ``I`` (nash), so
        that ``-1/2 R^-1 A g' dV`` is that law; the commitment leader starts from the commitment gain
        of the nominal canceled game (``A = 0``, ``B = g``: the model the controller already uses)."""
        cfg, sc, M = self.config, self.scenario, self.M
        if self.split == "backstepping":
            return {}
        mode = cfg.learner.leader
        if mode == "commitment":
            K = canceled_game(sc, "commitment").K_leader
            return {"leader_gain": K, "leader_weights": matrix_to_weights(_gain_value(sc, K))}
        R, G = matrix("R", sc.R, 3), matrix("G", sc.G, 3)
        ant = np.eye(3) if mode == "nash" else (np.eye(3) - 0.5 * np.linalg.solve(G, R.T)).T  # (I + T)
        P0 = cfg.prior_gain * M @ np.linalg.solve(ant, R) @ M
        return {"leader_weights": matrix_to_weights(0.5 * (P0 + P0.T))}

    def _learner(self, batch: int) -> StackelbergIRL:
        sc = self.scenario
        return StackelbergIRL(3, 3, sc.Q, sc.R, sc.G, sc.R, self.config.learner, batch=batch, **self._leader_init)

    # ------------------------------------------------------------------ interface
    def reset(self) -> None:
        """Start episodes from the weights this controller started with (or was loaded with); the next
        :meth:`act` fixes the number of runs (each starts from those weights)."""
        self._n = None
        self._prev = None
        self.theta_hat = None
        self.last_follower = np.zeros(3)
        keys = ("t", "W1c", "W1a", "W2c", "W2a", "Wf_norm", "pi_rc", "pi_rd", "tau_learner")
        self.history: dict[str, list] = {k: [] for k in keys}

    def _start(self, n: int) -> None:
        state, Wf = self._initial
        if self.learner.batch != n:
            self.learner = self._learner(n)
        self.learner.load_state_dict({k: np.repeat(v, n, axis=0) if isinstance(v, np.ndarray) else v
                                      for k, v in state.items()})  # fmt: skip
        self.Wf = np.repeat(Wf, n, axis=0)
        self._n = n
        self._kernel = _vessel_step.parallel if n >= PARALLEL_RUNS else _vessel_step.serial  # chosen once per episode

    def act(self, obs, info: dict) -> np.ndarray:
        """The leader's force for the state(s) in ``info`` ((3,) for one vessel, (n, 3) for the batched
        info of a vector env); learns from the last step first. Runs are independent."""
        cfg = self.config
        meas, ref, single = measured(info)
        n = meas.shape[0]
        if self._n is None:
            self._start(n)
        elif n != self._n:
            raise ValueError(f"IRLController.act: {n} vessels, but this episode started with {self._n}; call reset()")
        theta = meas[:, 9:12].copy()
        start = self._prev is None
        if start:
            self.theta_hat = np.empty((n, 3))
        p = self._prev or _NO_PREV
        known_drift, sigma, kg, kv, u_known, u_f = self._kernel(
            meas, ref, self.theta_hat, self.Wf, p["theta"], p["sigma"], p["known_drift"], p["tau"], self.S, self.M,
            self._P, self._gains, start, bool(cfg.identifier_gain),
        )  # fmt: skip
        backstepping = self.split == "backstepping"
        kgrad = kg if backstepping else None  # the learned-feedback split gives the learner the canceled system
        sampled = None
        if cfg.learning and self._prev is not None:
            p = self._prev
            known = ((p["kv"], p["kg"]), (kv, kg)) if backstepping else (None, None)
            self.learner.observe(p["theta"], p["tau_learner"], theta, self.g, dt=self.dt, known0=known[0],
                                 known1=known[1])  # fmt: skip
            sampled = self.learner.last_sample_policies()  # the policies at (theta, kg), if still current
        v, w_v, _ = sampled if sampled is not None else self.learner.act_with_gradient(theta, self.g, kgrad)
        probe = NONE2
        if cfg.probing and cfg.learning:  # exploration is part of learning: a frozen controller does not probe
            t = np.asarray(info["t"], dtype=np.float64).reshape(n, 1, 1)
            probe = cfg.probing * np.sin(self._probe_w * t + self._probe_p).sum(1)
        tau, applied, tau_learner, follower = _compose(
            v, w_v, u_known, u_f, theta, self.theta_hat, probe, probe is not NONE2, self._compose_P, backstepping,
            cfg.residual_input,
        )  # fmt: skip
        self.last_follower = follower[0] if single else follower
        self._prev = {"theta": theta, "sigma": sigma, "known_drift": known_drift, "tau": applied, "kv": kv, "kg": kg,
                      "tau_learner": tau_learner}  # fmt: skip
        if self.record:
            h = self.history
            h["t"].append(float(np.asarray(info["t"]).reshape(-1)[0]))
            for name in ("W1c", "W1a", "W2c", "W2a"):
                h[name].append(getattr(self.learner, name)[0].copy())
            h["Wf_norm"].append(float(np.linalg.norm(self.Wf[0])))
            h["pi_rc"].append(applied[0].copy())
            h["tau_learner"].append(tau_learner[0].copy())  # the leader's input as the learner sees it
            h["pi_rd"].append(follower[0].copy())
        return tau[0] if single else tau  # the command; the env saturates it and reports the saturation

    def end_episode(self, step: float = 1.0) -> None:
        """Keep what was learned as the starting point of the next :meth:`reset` (training, one run): the
        episode's final weights (``step = 1``), or the episode's starting weights moved the fraction ``step``
        of the way to them (``0 < step <= 1``; ``step = 1/(k+1)`` after episode ``k`` makes each start the
        running mean of the episodes' final weights, ``train irl --average``). Critics, actors, the
        commitment gain and the identifier are moved alike; a convex combination of definite values
        stays definite."""
        number("IRLController.end_episode step", step, positive=True)
        if step > 1:
            raise ValueError(f"IRLController.end_episode: step must be in (0, 1], got {step!r}")
        if self._n not in (None, 1):
            raise ValueError(f"IRLController.end_episode: the episode ran {self._n} runs; training keeps one")
        if self._n is None:
            return
        end, Wf = self.learner.state_dict(), self.Wf.copy()
        if step != 1.0:
            start, Wf0 = self._initial
            end = {k: start[k] + step * (v - start[k]) if k in _MOVED else v for k, v in end.items()}
            Wf = Wf0 + step * (Wf - Wf0)
        self._initial = (end, Wf)

    # ------------------------------------------------------------------ persistence
    def state(self) -> dict:
        """Everything :meth:`load` needs, as tensors and plain values (``weights_only`` safe)."""
        weights, Wf = self._initial
        return {
            "format": FORMAT,
            "version": FORMAT_VERSION,
            "config": self.config.to_dict(),
            "scenario": self.scenario.config,
            "weights": {
                k: (torch.from_numpy(v.copy()) if isinstance(v, np.ndarray) else v) for k, v in weights.items()
            },
            "identifier": torch.from_numpy(Wf[0].copy()),
        }

    def save(self, path: str | Path, extra: dict | None = None) -> None:
        """Write the starting weights of the next episode atomically (``torch.save``), with a checksum of
        the content and the library versions (:func:`usv_envs.files.seal`; non-finite weights are refused)."""
        payload = self.state()
        if extra:
            payload["extra"] = extra
        save_sealed_torch(payload, path)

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
            weights = {}
            for k, v in payload["weights"].items():
                if isinstance(v, torch.Tensor):
                    if v.dtype != torch.float64:
                        raise ValueError(f"weights {k}: expected float64, got {v.dtype}")
                    v = v.numpy().copy()
                weights[k] = v
            ctrl.learner.load_state_dict(weights)
            Wf = payload["identifier"]
            if not isinstance(Wf, torch.Tensor) or Wf.shape != (N_FEATURES, 3) or Wf.dtype != torch.float64:
                raise ValueError(f"identifier weights must be float64 of shape ({N_FEATURES}, 3)")
            ctrl.Wf = Wf.numpy()[None].copy()
        except Exception as err:  # any malformed content (a legacy file is not checksummed) is one named error
            raise ValueError(f"{path}: invalid IRL controller file ({type(err).__name__}: {one_line(err)})") from None
        ctrl._initial = (ctrl.learner.state_dict(), ctrl.Wf.copy())
        ctrl.reset()
        return ctrl


def canceled_game(scenario, leader: str = "stackelberg"):
    """The analytic game of the learned-feedback split (method.md section 4): after the cancellation
    the velocity-error system is ``theta_dot ~ g (v + w)``, ``A = 0``, ``B = g = M^-1`` of the
    scenario's nominal model, with the scenario's weights (cross weight ``R``). Returns the
    :class:`~stackelberg_irl.lq.LQGameSolution` of that leader mode: the ground truth of what the
    online learner reaches on the vessel."""
    sc = load_scenario(scenario)
    M = sc.nominal.mass_matrix
    key = (M.tobytes(), sc.Q.tobytes(), sc.R.tobytes(), sc.G.tobytes(), leader)
    if key not in _CANCELED:  # the commitment's search takes about a second: once per model and weights
        _CANCELED[key] = solve_lq_game(np.zeros((3, 3)), np.linalg.inv(M), sc.Q, sc.R, sc.G, sc.R, leader)
    return _CANCELED[key]


_CANCELED: dict = {}


def _gain_value(scenario, K) -> np.ndarray:
    """``P2`` of the leader's gain ``v = K theta`` in the canceled game against the follower's best response,
    or, for a gain the follower's best response could destabilize (no stabilizing Riccati solution), against
    no follower (``w = 0``)."""
    sc = load_scenario(scenario)
    g = np.linalg.inv(sc.nominal.mass_matrix)
    follower, leader = paper_costs(sc.Q, sc.R, sc.G, sc.R, m=3, n=3)
    A = np.zeros((3, 3))
    try:
        return gain_value(A, g, K, follower, leader)
    except NoStabilizingSolution:
        return leader_cost(A, g, K, np.zeros((3, 3)), leader)


def value_error(ctrl: IRLController) -> np.ndarray:
    """Per run, the relative Frobenius error of the leader's learned value ``P2`` (``W2c`` through
    method.md's ``W -> P`` convention) against its analytic value in :func:`canceled_game`: the game's
    ``P_leader`` of the leader mode, or for the commitment leader the value of the gain it applies
    against the follower's best response."""
    if ctrl.split != "learned-feedback":
        raise ValueError("value_error: the backstepping split learns a residual on top of its known part, not the "
                         "value of the canceled game; use value_split='learned-feedback'")  # fmt: skip
    P2 = weights_to_matrix(ctrl.learner.W2c, 3)
    if ctrl.learner.commitment:
        exact = np.stack([_gain_value(ctrl.scenario, K) for K in ctrl.learner.K2])
    else:
        exact = canceled_game(ctrl.scenario, ctrl.config.learner.leader).P_leader[None]
    return np.linalg.norm(P2 - exact, axis=(1, 2)) / np.linalg.norm(exact, axis=(1, 2))


_LEARNER_KEYS = ("leader", "interval_steps", "k1c", "k1a", "k2c", "k2a", "pi_coupling")


def read_checkpoint(path: str | Path) -> dict:
    """The payload of an IRL controller file, checked: a ``weights_only`` load, the format and version, the
    checksum (version 4; :func:`usv_envs.files.verify`) and finite weights. Files of versions 1-3 (before
    the checksum) load with a warning. Version 1 files (flat learner settings) are read by nesting them
    under ``learner``; versions 1 and 2 (before the value split was a setting) ran the backstepping split
    with the gradient critic, which their missing keys are given."""
    raw = read_model_bytes(path)
    payload = load_torch_bytes(raw, path)
    if isinstance(payload, dict) and payload.get("format") == FORMAT:
        version = payload.get("version")
        if version in (1, 2, 3):
            verify(payload, path, legacy=True)
            payload = {**payload, "version": FORMAT_VERSION}
        elif version == FORMAT_VERSION:
            check_sealed_bytes(payload, raw, path)  # the checksum, finite weights, and the file's exact bytes
        if version in (1, 2):
            cfg = dict(payload.get("config") or {})
            if version == 1:
                cfg["learner"] = {k: cfg.pop(k) for k in _LEARNER_KEYS if k in cfg}
            if isinstance(cfg.get("learner"), dict):
                cfg["learner"] = {"critic": "gradient", **cfg["learner"]}
            cfg.setdefault("value_split", "backstepping")
            payload = {**payload, "config": cfg}
    return check_format(payload, path, FORMAT, FORMAT_VERSION)

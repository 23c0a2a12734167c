"""The IRL Stackelberg controller for the vessel (docs/method.md sections 2-4 and 7).

The learner of :mod:`stackelberg_irl.learner` runs on the velocity-error system
``theta_dot = f + g (pi_rc + pi_rd)`` with ``g = M^-1`` of the scenario's nominal model.
Per environment step (:meth:`IRLController.act`):

1. **Identifier** for the unknown part of ``f`` (docs/method.md section 4). The paper calls
   ``F(nu)`` known, and ``nu_d_dot`` is computable from the state and the reference, so
   ``f_hat = F_nom(nu) - nu_d_dot + D_hat`` with a network ``D_hat = Wf' sigma(z)`` for the
   lumped unknown (unmodeled damping and external disturbance):
   ``theta_hat_dot = f_hat + g tau + K (theta - theta_hat)`` and the sigma-modification law
   :func:`~stackelberg_irl.laws.identifier_law`; ``sigma(z) = [1, z, z |z|]``, ``z = [theta, nu]``.
2. **Leader value decomposition** (eq. 31, ``USVIRLConfig.value_split``):

   - ``"learned-feedback"`` (the default; docs/method.md section 4, "How to split V2"): the known
     part cancels what is structurally known, ``u_known = -M (Gg J'e + Gh f_hat)`` (the
     identified dynamics and the ``e``-``theta`` coupling), and the whole feedback on
     ``theta`` comes from the learned critic and actor, ``v = -1/2 R^-1 A g' dphi' W2a``. The
     learner sees the canceled system: its input is what was applied beyond the cancellation
     of ``f_hat`` (``-M J'e`` is then an input it sees, corrected off-policy) plus the part of
     ``f`` the identifier has not absorbed yet, as its observer estimates it,
     ``M K (theta - theta_hat)`` (``residual_input``; without it the exogenous, time-varying
     residual biases the interval Bellman equations: 30 training episodes with 1 N probing drove
     the value error to 1.5 on ``paper`` and 19.9 on ``calm``, against 0.10 and 0.87 with it;
     ``usv-stackelberg study irl-vessel``). So after cancellation
     ``theta_dot ~ g (v + w)`` (``A = 0``) and its value is the analytic game of
     :func:`canceled_game` (the ground truth, :func:`value_error`). The learner starts from a
     weak stabilizing prior, ``v = -prior_gain M theta`` (``prior_gain = 0.5`` 1/s: a 2 s
     velocity-error time constant), as its initial actor and critic weights. The commitment
     leader (``learner.leader = "commitment"``) applies a direct gain ``v = K theta`` starting
     from the commitment gain of :func:`canceled_game` (the same model the cancellation uses),
     with its critics evaluating it online; its gain is not improved online on the vessel
     (:func:`stackelberg_irl.experiments.lq_learning.learn_lq_commitment` is the model-free improvement, for the
     linear-quadratic game).
   - ``"backstepping"`` (the 0.2 default): ``V2 = Gt theta' S theta + 2 Gg theta' S J' e +
     2 Gh theta' S f_hat + E`` with the metric ``S = g'^-1 A^-1 R g^-1`` chosen so that the
     known part's input is exactly the backstepping law ``-M (Gt theta + Gg J'e + Gh f_hat)``
     (``Gt = 2.2``, the paper's) and only a residual ``E = W2' phi(theta)`` is learned: a valid
     controller in which the learning supplies about 1 % of the command.

   - ``"disturbance"`` (:mod:`~stackelberg_irl.vessel.disturbance_split`): the vessel's own game, with r2 on the
     whole force beyond the known drift's cancellation and a load state (a constant and a harmonic load per
     axis, estimated by an observer that replaces the identifier): the learner learns the (theta, J'e) block of
     :func:`~stackelberg_irl.vessel.disturbance_game.disturbance_game`, the load feedforward is that game's
     analytic one, and a cancelling law acts until it stays inside the actuator limits.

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
``True`` keeps learning (warm start after :meth:`load`). :attr:`IRLController.updates` counts the control
updates since :meth:`reset` (:mod:`usv_envs.compute_time`): while learning, the act calls whose learning
step updated the weights, with the action of that step (least squares: the critics' solve, once every
``ls_intervals`` intervals; the gradient laws: every interval's close), when frozen every act call. The
identifier adapts in both cases: it is an estimator of time-varying disturbances, not a
policy (``identifier_gain=0`` freezes it too).
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import torch

from usv_envs._fast import PARALLEL_RUNS
from usv_envs.files import save_sealed_torch
from usv_envs.info import measured
from usv_envs.reading import named_errors
from usv_envs.scenario import Scenario, load_scenario
from usv_envs.tracking import Weight
from usv_envs.validation import matrix, number

from .._fast.vessel import COMPOSE, FIRST_STEP, MEASURED, NEXT_STEP, NO_PREVIOUS, STEP, compose_kernel
from ..laws import matrix_to_weights
from ..learner import StackelbergIRL
from .checkpoint import FORMAT, FORMAT_VERSION, read_checkpoint, read_weights
from .config import DISTURBANCE_ADDED, USVIRLConfig
from .disturbance_split import N_LEARNED, DisturbanceSplit
from .game import canceled_gain_value, canceled_game
from .identifier import N_FEATURES

__all__ = ["IRLController"]

_MOVED = ("W1c", "W1a", "W2c", "W2a", "K2")  # what end_episode moves toward the episode's end (the weights)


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

    def __init__(
        self,
        scenario: str | Scenario | dict = "paper",
        config: USVIRLConfig | None = None,
        record=False,
        leader_gain=None,
    ):
        self.scenario = sc = load_scenario(scenario)
        if sc.tracking_weight and (config or USVIRLConfig()).value_split != "disturbance":
            raise ValueError(
                f"IRLController: scenario {sc.name!r} sets costs.Qe (a weight on the position error in r2), which "
                "the leader games of this value split do not contain (their state is theta alone): it would learn one "
                "cost and be scored on another; use value_split 'disturbance' (its game holds J'e), or set costs.Qe "
                "to 0"
            )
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
        self.disturbance = DisturbanceSplit(sc, cfg) if self.split == "disturbance" else None
        if leader_gain is not None and cfg.learner.leader != "commitment":
            raise ValueError("IRLController: leader_gain is for the commitment leader mode only")
        if leader_gain is None:
            self._leader_init = self._initial_leader()
        else:
            weights = matrix_to_weights(canceled_gain_value(sc, leader_gain))
            self._leader_init = {"leader_gain": leader_gain, "leader_weights": weights}
        self.learner = self._learner(1)
        ant = np.eye(3) if cfg.learner.leader != "stackelberg" else (np.eye(3) + self.learner.T).T
        S = M.T @ np.linalg.solve(ant, sc.R) @ M
        self.S = 0.5 * (S + S.T)  # the backstepping split's metric
        g1 = Weight(sc.gamma1)
        self._step_P = STEP.pack(
            M=M,
            Minv=self.Minv,
            S=self.S,
            coefficients=self.model.coefficients.array,
            gamma1=g1.m,
            gamma1_diag=float(g1.diag),
            dt=self.dt,
            observer_gain=cfg.observer_gain,
            identifier_gain=cfg.identifier_gain,
            identifier_leak=cfg.identifier_leak,
            gamma_theta=cfg.gamma_theta,
            gamma_gamma=cfg.gamma_gamma,
            gamma_h=cfg.gamma_h,
        )
        self._compose_P = COMPOSE.pack(
            M=M,
            T=self.learner.T,
            limits=self.limits,
            follower_limits=self.follower_limits,
            observer_gain=cfg.observer_gain,
            backstepping=float(self.split == "backstepping"),
            residual_input=float(cfg.residual_input),
        )
        self._probing = bool(cfg.probing and cfg.learning)  # exploration is part of learning: a frozen one does not
        self._compose = compose_kernel(self._probing)  # the variant is chosen once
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
        if self.disturbance is not None:  # the game's equilibrium for a stiffer Q (disturbance_split)
            return {k: self.disturbance.learner_args[k] for k in ("leader_weights", "follower_weights")}
        mode = cfg.learner.leader
        if mode == "commitment":
            K = canceled_game(sc, "commitment").K_leader
            return {"leader_gain": K, "leader_weights": matrix_to_weights(canceled_gain_value(sc, K))}
        R, G = matrix("R", sc.R, 3), matrix("G", sc.G, 3)
        ant = np.eye(3) if mode == "nash" else (np.eye(3) - 0.5 * np.linalg.solve(G, R.T)).T  # (I + T)
        P0 = cfg.prior_gain * M @ np.linalg.solve(ant, R) @ M
        return {"leader_weights": matrix_to_weights(0.5 * (P0 + P0.T))}

    def _learner(self, batch: int) -> StackelbergIRL:
        sc = self.scenario
        if self.disturbance is not None:  # its (theta, J'e) game, in the learner's units
            a, c = self.disturbance.learner_args, self.config.learner
            kw = {"Q_follower": a["Q_follower"], **self._leader_init}
            return StackelbergIRL(N_LEARNED, 3, Q=a["Q"], R=sc.R, G=a["G"], cross=sc.R, config=c, batch=batch, **kw)
        return StackelbergIRL(
            3,
            3,
            Q=sc.Q,
            R=sc.R,
            G=sc.G,
            cross=sc.R,
            config=self.config.learner,
            batch=batch,
            known_part=self.split == "backstepping",
            **self._leader_init,
        )

    # ------------------------------------------------------------------ interface
    def reset(self) -> None:
        """Start episodes from the weights this controller started with (or was loaded with); the next
        :meth:`act` fixes the number of runs (each starts from those weights)."""
        self._n = None
        self._prev = None
        self.theta_hat = None
        self.last_follower = np.zeros(3)
        self.updates = 0
        keys = ("t", "W1c", "W1a", "W2c", "W2a", "Wf_norm", "pi_rc", "pi_rd", "tau_learner")
        self.history: dict[str, list] = {k: [] for k in keys}

    def _start(self, n: int) -> None:
        state, Wf = self._initial
        if self.learner.batch != n:
            self.learner = self._learner(n)
        self.learner.load_state_dict(
            {k: np.repeat(v, n, axis=0) if isinstance(v, np.ndarray) else v for k, v in state.items()}
        )
        self.Wf = np.repeat(Wf, n, axis=0)
        self._n = n
        if self.disturbance is not None:
            self.disturbance.start(n)
        build = "parallel" if n >= PARALLEL_RUNS else "serial"  # chosen once per episode
        self._first_step, self._next_step = getattr(FIRST_STEP, build), getattr(NEXT_STEP, build)

    def act(self, obs, info: dict) -> np.ndarray:
        """The leader's force for the state(s) in ``info`` ((3,) for one vessel, (n, 3) for the batched
        info of a vector env); learns from the last step first. Runs are independent.

        The model-based work runs as compiled kernels (:mod:`stackelberg_irl._fast.vessel`), each tested
        equal to its numpy specification: the identifier's step and the known drift
        (:func:`~stackelberg_irl.vessel.identifier.identifier_step`,
        :func:`~stackelberg_irl.vessel.identifier.known_drift`), the known part of the value
        (:func:`~stackelberg_irl.vessel.split.known_part`) and the command
        (:func:`~stackelberg_irl.vessel.split.compose`)."""
        meas, ref, single = measured(info)
        n = meas.shape[0]
        if self._n is None:
            self._start(n)
        elif n != self._n:
            raise ValueError(f"IRLController.act: {n} vessels, but this episode started with {self._n}; call reset()")
        if self.disturbance is not None:
            return self._act_disturbance(meas, ref, single, info)
        cfg = self.config
        theta = meas[:, MEASURED.slot("theta")].copy()
        if self._prev is None:  # the episode's first step: the identifier's estimate starts at theta
            self.theta_hat = np.empty((n, 3))
            step = self._first_step(meas, ref, self.theta_hat, self.Wf, *NO_PREVIOUS, self._step_P)
        else:
            p = self._prev
            previous = (p["theta"], p["sigma"], p["known_drift"], p["tau"])
            step = self._next_step(meas, ref, self.theta_hat, self.Wf, *previous, self._step_P)
        known_drift, sigma, kg, kv, u_known, u_f = step
        backstepping = self.split == "backstepping"
        kgrad = kg if backstepping else None  # the learned-feedback split gives the learner the canceled system
        sampled = None
        learned = False  # whether this step updated the weights (the learning step)
        if cfg.learning and self._prev is not None:
            p = self._prev
            known = ((p["kv"], p["kg"]), (kv, kg)) if backstepping else (None, None)
            solves = self.learner.iterations
            closed = self.learner.observe(
                p["theta"], p["tau_learner"], theta, self.g, dt=self.dt, known0=known[0], known1=known[1]
            )
            learned = closed if cfg.learner.critic == "gradient" else self.learner.iterations != solves
            sampled = self.learner.last_sample_policies()  # the policies at (theta, kg), if still current
        v, w_v, _ = sampled if sampled is not None else self.learner.act_with_gradient(theta, self.g, kgrad)
        probe = self._probe(info, n) if self._probing else v  # v: not read by the kernel without probing
        tau, applied, tau_learner, follower = self._compose(
            v, w_v, u_known, u_f, theta, self.theta_hat, probe, self._compose_P
        )
        self.updates += int(learned or not cfg.learning)  # a learning step with its action, or a frozen one's action
        self._prev = {"theta": theta, "sigma": sigma, "known_drift": known_drift, "tau": applied, "kv": kv, "kg": kg}
        self._prev["tau_learner"] = tau_learner
        self._record(info, applied, tau_learner, follower, single)
        return tau[0] if single else tau  # the command; the env saturates it and reports the saturation

    def _probe(self, info: dict, n: int) -> np.ndarray:
        """The probing signal at the step's time, (n, 3): a sum of four sinusoids per axis."""
        t = np.asarray(info["t"], dtype=np.float64).reshape(n, 1, 1)
        return self.config.probing * np.sin(self._probe_w * t + self._probe_p).sum(1)

    def _record(self, info, applied, tau_learner, follower, single: bool) -> None:
        self.last_follower = follower[0] if single else follower
        if self.record:
            h = self.history
            h["t"].append(float(np.asarray(info["t"]).reshape(-1)[0]))
            for name in ("W1c", "W1a", "W2c", "W2a"):
                h[name].append(getattr(self.learner, name)[0].copy())
            h["Wf_norm"].append(float(np.linalg.norm(self.Wf[0])))
            h["pi_rc"].append(applied[0].copy())
            h["tau_learner"].append(tau_learner[0].copy())  # the leader's input as the learner sees it
            h["pi_rd"].append(follower[0].copy())

    def _act_disturbance(self, meas, ref, single: bool, info: dict) -> np.ndarray:
        """:meth:`act` of the disturbance split (:mod:`~stackelberg_irl.vessel.disturbance_split`): the load
        observer and the switch, the learner on ``(theta, J'e)`` (a run's windows before it settled left out)."""
        cfg, ds, n = self.config, self.disturbance, meas.shape[0]
        st = ds.state(meas, ref, np.broadcast_to(np.asarray(info["t"], dtype=np.float64).reshape(-1), (n,)))
        sampled, learned = None, False
        if cfg.learning and self._prev is not None:
            p, solves, before = self._prev, self.learner.iterations, self.learner.state_dict()
            self.learner.exclude(~(p["settled"] & p["quiet"] & ~ds.gated))
            ds.noisy += int((p["settled"] & ~p["quiet"]).sum())
            self.learner.observe(p["s"], p["tau_learner"], st["s"], ds.g, dt=self.dt)
            learned = self.learner.iterations != solves
            if learned:  # a solved run whose new leader is not admissible keeps the weights it had before the solve
                bad = self.learner.solved & ~ds.admissible(self.learner.linear_gains(ds.g)[0])
                ds.refused += int(bad.sum())
                for k in ("W1c", "W1a", "W2c", "W2a"):
                    getattr(self.learner, k)[bad] = before[k][bad]
            sampled = self.learner.last_sample_policies()
        v, w, _ = sampled if sampled is not None else self.learner.act_with_gradient(st["s"], ds.g)
        tau, applied, tau_learner = ds.command(st, v, self._probe(info, n) if self._probing else None)
        follower = np.clip(w + (tau_learner - v) @ self.learner.T.T, -self.follower_limits, self.follower_limits)
        self.updates += int(learned or not cfg.learning)
        self._prev = {"s": st["s"], "settled": st["settled"], "quiet": st["quiet"], "tau_learner": tau_learner}
        self._record(info, applied, tau_learner, follower, single)
        return tau[0] if single else tau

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
        """Read a file written by :meth:`save` (:func:`~stackelberg_irl.vessel.checkpoint.read_checkpoint`:
        bounded, ``weights_only=True``, verified; an older version is refused, naming ``usv-stackelberg
        upgrade-model``); ``learning`` overrides the saved setting (False: frozen pre-trained controller,
        True: warm start); ``scenario`` runs the weights on another scenario (its nominal model and limits)."""
        return cls._from_payload(read_checkpoint(path), path, learning, record, scenario)

    @classmethod
    def _from_payload(cls, payload: dict, path, learning=None, record=False, scenario=None) -> IRLController:
        """:meth:`_from_state` with any malformed content as one ``ValueError`` naming ``path``."""
        with named_errors(path, "IRL controller file"):
            load_scenario(payload.get("scenario"))  # the saved scenario, checked even when another one runs
            return cls._from_state(payload, learning, record, scenario)

    @classmethod
    def _from_state(cls, payload: dict, learning: bool | None, record: bool, scenario) -> IRLController:
        config = payload["config"]
        dist = config.get("disturbance") if isinstance(config, dict) else None
        if isinstance(dist, dict) and dist and config.get("value_split") == "disturbance":  # settings added since a
            config = {**config, "disturbance": {**DISTURBANCE_ADDED, **dist}}  # file was written: off, as trained
        cfg = USVIRLConfig.from_dict(config)
        if learning is not None:
            cfg = replace(cfg, learning=learning)
        sc = payload["scenario"] if scenario is None else scenario
        ctrl = cls(sc, cfg, record=record)
        weights, ctrl.Wf = read_weights(payload)
        ctrl.learner.load_state_dict(weights)
        ctrl._initial = (ctrl.learner.state_dict(), ctrl.Wf.copy())
        ctrl.reset()
        return ctrl

    def copy(self, learning: bool | None = None) -> IRLController:
        """A new controller that starts episodes from this one's starting weights (what :meth:`save` would
        write), with its settings (``learning`` overrides the setting); the two share nothing."""
        return type(self)._from_state(self.state(), learning, False, self.scenario)

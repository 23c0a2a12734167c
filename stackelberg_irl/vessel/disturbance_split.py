"""The disturbance split (``value_split="disturbance"``): the leader learns the vessel's game with a load state.

The learned-feedback split's game charges only the feedback on ``theta`` and treats the cancellation of the
identified disturbance as free, so its optimum costs the vessel more J2 than its prior (docs/findings.md). This
split plays the game of :mod:`stackelberg_irl.vessel.disturbance_game` instead: the running cost is r2 on the whole
force beyond the known drift's cancellation, and the state holds what a J2-optimal causal policy uses, the load
and its rate. Per run and step:

1. **Load observer** (adaptive optimal output regulation's internal model: Gao and Jiang, IEEE TAC 61(12), 2016,
   eqs. 1-3): per axis, on ``M theta``, the states ``(M theta, c, h, h_dot)`` of a constant load ``c`` and a harmonic
   load ``h`` of ``load_frequency`` rad/s, fed with the applied force and the nominal model's known drift ``f_known``
   (:func:`~stackelberg_irl.vessel.identifier.known_drift`), poles ``-observer_bandwidth (1, 1.1, 1.2, 1.3)``,
   one Euler step of ``dt`` per control step (from the previous estimate, corrected by the newest measurement).
   The neural identifier of the other splits is not used (its ``Wf`` stays zero). **The load's frequency**
   (``adaptive_frequency``, on by default): each run's model starts at ``load_frequency`` and, from
   ``frequency_window`` s on, follows the dominant frequency of the observer's load estimate ``c_hat + h``
   (:class:`~stackelberg_irl.vessel.load_frequency.LoadFrequencyEstimator`) whenever the estimate differs from the
   model by more than ``frequency_tolerance``; the estimate is snapped to a log grid of ratio
   ``1 + frequency_tolerance / 2`` (:meth:`DisturbanceSplit._adapt`), and the
   observer (its ``h_dot`` rescaled to keep the harmonic's phase and amplitude) and the feedforward ``K_ff`` are the
   game's at the new frequency (:meth:`DisturbanceSplit.model`). The learned block does not depend on the
   frequency (below), so the learner is not touched.
2. **Command** ``tau = base + v`` with ``base = -M f_known - c_hat + M (G1 theta - G1^2 J'e)`` (the known drift
   cancelled but its linear kinematic part, which is in the game's dynamics) and

       v = K_fb s + K_ff [h_X, h_X_dot, h_Y, h_Y_dot, h_N, h_N_dot],     s = [theta, J'e],

   ``K_fb`` the learner's leader (on ``s / state_scale``), ``K_ff`` the load columns of the game's analytic
   equilibrium leader at the run's load frequency (the load states are uncontrollable, so the game's (theta, J'e)
   block, what the learner learns, does not depend on them; the feedforward is the analytic answer to the load its
   observer estimates).
   **Hybrid start**: until the cancelling law ``-M f_known - c_hat - h - M (switch_stiffness theta + J'e)`` has stayed
   inside the actuator limits for ``switch_hold`` s, it acts (the game's linear law through the saturated
   transient costs about twice the optimum there: ``scripts/vessel_game_split.py --switch none``); then the game's
   law, for the rest of the episode.
3. **Learning** (docs/method.md section 4's least-squares IRL, discounted: Modares and Lewis, Automatica 50(7),
   2014, eqs. 9, 19 and 23): the learner's state is ``s / state_scale`` (6), its input ``v_applied + h_hat`` (the
   force beyond the base, and the estimated harmonic load, which enters ``theta_dot`` through ``M^-1`` as the input
   does), its input gain ``[M^-1; 0] / state_scale``, its costs the game's (the leader's ``q_scale theta' Q theta +
   e' Qe e + v' R v``; the follower's input weight ``follower_weight G`` and state weight the scenario's ``Q``: the
   game's r1). Its off-policy correction removes the feedforward's and the probing's part of the input. A run's
   data enter only from ``settle`` s after its switch (:meth:`StackelbergIRL.exclude` leaves the windows before out:
   the transient is far from the linear game). Probing (``USVIRLConfig.probing``) acts on the game's law while
   learning, from the switch on. **Noise gate** (``noise_gate``): sensor noise in the learner's state biases its
   least squares (errors in variables: on ``realistic`` learning online cost 1.8 % J2 and 9 % position RMSE after
   30 s over the frozen prior, and without its thruster lag doubled that RMSE; ``scripts/noise_gate.py``), so a
   run's data are left out of a window while the noise's power in any component of its state exceeds
   ``noise_gate`` times that component's power (:meth:`DisturbanceSplit._quiet`), and a run the gate has closed on
   at a settled step learns no more and stops probing for the rest of the episode. The default 1e-3 lies between
   the noise-free scenarios' largest ratio at a settled step (6e-6) and ``realistic``'s median (3e-3); a window is
   left out when any of its steps passes the gate, which on ``realistic`` leaves out every window.
4. **Admissible updates**: a solve whose new leader would not stabilize the game's nominal (theta, J'e) loop with a
   decay rate of at least ``stability_margin`` (the real parts of ``A_ss + B_s K`` below ``-stability_margin``;
   the nominal model only refuses, it computes nothing) leaves that run's weights as they were before the solve
   (:meth:`DisturbanceSplit.admissible`): an accept-or-revert test, as ``definite_values`` is for the canceled
   game. Without it a weakly excited window can make the within-episode learning diverge
   (docs/findings.md).

The ground truth is the analytic (theta, J'e) block of :func:`~stackelberg_irl.vessel.disturbance_game.
disturbance_game` (:meth:`DisturbanceSplit.exact_value`, :func:`stackelberg_irl.vessel.value_error`). The learner
starts from the game's equilibrium for ``Q`` times ``prior_q_scale`` (a stiffer, stabilizing law).
"""

from __future__ import annotations

import numpy as np
from scipy.signal import place_poles

from usv_envs.info import MEASURED

from ..laws import matrix_to_weights, weights_to_matrix
from .disturbance_game import disturbance_game, disturbance_game_matrices, follower_state_weight
from .identifier import known_drift
from .load_frequency import LoadFrequencyEstimator

__all__ = ["N_LEARNED", "DisturbanceSplit", "analytic_leader", "load_observer"]

N_LEARNED = 6  # the learner's state: theta, J'e
OBSERVER_POLES = (1.0, 1.1, 1.2, 1.3)  # times -observer_bandwidth


def load_observer(omega: float, bandwidth: float) -> tuple[np.ndarray, np.ndarray]:
    """``(Ao, L)``: one axis's observer of ``(M theta, c, h, h_dot)``, ``z_dot = Ao z + L (M theta - z_0) + e_0 u``
    (``u`` the applied force plus the known drift times ``M``), its poles ``-bandwidth OBSERVER_POLES``
    (``scipy.signal.place_poles`` on the dual system)."""
    Ao = np.array([[0.0, 1.0, 1.0, 0.0], [0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0], [0.0, 0.0, -(omega**2), 0.0]])
    poles = -bandwidth * np.asarray(OBSERVER_POLES)
    L = place_poles(Ao.T, np.array([[1.0], [0.0], [0.0], [0.0]]), poles).gain_matrix.T[:, 0]
    return Ao, L


class DisturbanceSplit:
    """The disturbance split of one controller (see the module docstring): the game, its gains, the learner's
    units, and per episode the load observer and the switch of each run."""

    def __init__(self, scenario, config) -> None:
        cfg, d = config, config.disturbance
        Qe = scenario.Qe
        if Qe[0, 0] != Qe[1, 1] or Qe[0, 1] != 0 or Qe[0, 2] != 0 or Qe[1, 2] != 0:
            raise ValueError(
                "IRLController: value_split 'disturbance' needs scenario.costs.Qe isotropic in the plane (equal x and y"
                " weights, no xy or position-heading cross terms: its game writes e' Qe e as (J'e)' Qe J'e), got "
                f"{Qe.tolist()}"
            )
        self.sc, self.d = scenario, d
        M = scenario.nominal.mass_matrix
        self.M, self.G1 = M, np.asarray(scenario.gamma1, float)
        self.limits, self.dt = np.asarray(scenario.actuator_limits, float), scenario.dt
        kw = {"omega": d.load_frequency, "discount": cfg.learner.discount, "follower_weight": d.follower_weight}
        leader, self._game_kw = cfg.learner.leader, {**kw, "q_scale": d.q_scale}
        self.game_leader = leader
        self.game = disturbance_game(scenario, leader, q_scale=d.q_scale, **kw)
        prior = disturbance_game(scenario, leader, q_scale=d.prior_q_scale, **kw)
        K_ff = self.game.K_leader[:, N_LEARNED:]  # at load_frequency; other frequencies' by model()
        self._models = {d.load_frequency: (K_ff, *load_observer(d.load_frequency, d.observer_bandwidth))}
        A, B, Q = disturbance_game_matrices(scenario, d.load_frequency, d.q_scale)
        self.scale = np.asarray(d.state_scale, float)
        S, n = np.diag(self.scale), N_LEARNED
        self.g = B[:n] / self.scale[:, None]  # the learner's input gain in its units
        self.A_s, self.B_s = A[:n, :n], B[:n]  # the nominal (theta, J'e) loop (admissible)
        self.refused = 0  # solves refused by admissible() (summed over runs)
        self.learner_args = {
            "Q": S @ Q[:n, :n] @ S,
            "Q_follower": S @ follower_state_weight(scenario, Q, d.q_scale)[:n, :n] @ S,  # the game's r1
            "G": d.follower_weight * np.asarray(scenario.G, float),
            "leader_weights": matrix_to_weights(S @ prior.P_leader[:n, :n] @ S),
            "follower_weights": matrix_to_weights(S @ prior.P_follower[:n, :n] @ S),
        }
        self._noise_alpha = 1.0 / (cfg.learner.ls_intervals * cfg.learner.interval_steps)  # averages over a window
        self.noisy = 0  # settled steps at which the noise gate was closed (summed over runs)
        self.frequency = None
        if d.adaptive_frequency:
            if d.frequency_window < self.dt or d.frequency_range[1] >= np.pi / self.dt:
                raise ValueError(
                    f"IRLController: DisturbanceConfig.frequency_window ({d.frequency_window} s) must be at least the "
                    f"scenario's dt ({self.dt} s) and frequency_range's upper end ({d.frequency_range[1]} rad/s) "
                    f"below its Nyquist rate ({np.pi / self.dt:.6g} rad/s)"
                )
            self.frequency = LoadFrequencyEstimator(*d.frequency_range, self.dt, d.frequency_window)
        self.start(0)

    def exact_value(self) -> np.ndarray:
        """The analytic leader value of the learned block, ``P`` (6, 6) with ``V = s' P s`` (the ground truth)."""
        return self.game.P_leader[:N_LEARNED, :N_LEARNED]

    def learned_value(self, W2c: np.ndarray) -> np.ndarray:
        """The learner's leader critic ``W2c`` (B, 21) as ``P`` (B, 6, 6) in ``s``'s units."""
        inv = 1.0 / self.scale
        return inv[:, None] * weights_to_matrix(W2c, N_LEARNED) * inv[None, :]

    def admissible(self, Ku: np.ndarray) -> np.ndarray:
        """Per run, whether the leader gain ``Ku`` (B, 3, 6) on the learner's state makes the nominal loop
        ``A_ss + B_s K`` (``K = Ku / state_scale``) decay at least at ``stability_margin``."""
        K = Ku / self.scale
        ok = np.isfinite(K).all(axis=(1, 2))  # a run whose data blew up has no admissible gain
        rates = np.full(len(K), np.inf)
        rates[ok] = np.linalg.eigvals(self.A_s + self.B_s @ K[ok]).real.max(axis=1)
        return rates <= -self.d.stability_margin

    def model(self, omega: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(K_ff, Ao, L)`` of a load model of ``omega`` rad/s: the game's load feedforward (3, 6) and the
        observer (:func:`load_observer`), solved once per frequency."""
        if omega not in self._models:
            kw = {**self._game_kw, "omega": omega}
            K = disturbance_game(self.sc, self.game_leader, **kw).K_leader[:, N_LEARNED:]
            self._models[omega] = (K, *load_observer(omega, self.d.observer_bandwidth))
        return self._models[omega]

    def _set_frequency(self, rows: np.ndarray, omegas: np.ndarray) -> None:
        """Runs ``rows`` take load models of ``omegas``; their observers keep the harmonic's phase and amplitude
        (``h_dot`` scaled by the ratio of the frequencies: ``h = a sin(phi)``, ``h_dot = a omega cos(phi)``)."""
        for i, w in zip(rows, omegas, strict=True):
            if self.z is not None:
                self.z[i, :, 3] *= w / self.omega[i]
            self.omega[i] = w
            self.K_run[i], self.Ao_run[i], self.L_run[i] = self.model(float(w))

    def _adapt(self, load: np.ndarray, t: np.ndarray) -> None:
        """The filter bank's step on the observer's load estimate; a run whose estimate has moved more than
        ``frequency_tolerance`` from its model (from ``frequency_window`` s on) takes the estimate snapped to the
        log grid ``frequency_range[0] (1 + frequency_tolerance / 2)^k``, capped at ``frequency_range[1]`` (each grid
        frequency's game is solved once, when a run first needs it)."""
        self.frequency.update(load)
        est = self.frequency.estimate()
        moved = (t >= self.d.frequency_window) & (np.abs(est - self.omega) > self.d.frequency_tolerance * self.omega)
        if moved.any():
            lo, step = self.d.frequency_range[0], np.log1p(0.5 * self.d.frequency_tolerance)
            snapped = lo * np.exp(np.round(np.log(est[moved] / lo) / step) * step)
            self._set_frequency(np.nonzero(moved)[0], np.minimum(snapped, self.d.frequency_range[1]))

    def start(self, n: int) -> None:
        """A new episode of ``n`` runs: observers unset, every run on the cancelling law and its load model at
        ``load_frequency``."""
        self.z = None
        self.omega = np.full(n, self.d.load_frequency)
        K, Ao, L = self.model(self.d.load_frequency)
        self.K_run, self.Ao_run, self.L_run = (np.repeat(a[None], n, axis=0) for a in (K, Ao, L))
        if self.frequency is not None:
            self.frequency.reset(n)
        self.u_in = np.zeros((n, 3))
        self._s1 = self._s2 = None  # the learner's state one and two steps back (the noise gate)
        self.noise_power, self.state_power = np.zeros((n, N_LEARNED)), np.zeros((n, N_LEARNED))
        self.game_on = np.zeros(n, dtype=bool)
        self.gated = np.zeros(n, dtype=bool)  # the noise gate has closed at one of the run's settled steps
        self.inside_since = np.full(n, np.nan)
        self.t_switch = np.full(n, np.nan)

    def _loads(self, q: np.ndarray) -> np.ndarray:
        """The observer's state (B, 3, 4) after its Euler step on ``q = M theta``."""
        if self.z is None:
            self.z = np.zeros((q.shape[0], 3, 4))
            self.z[:, :, 0] = q
        else:
            # per run its own model; elementwise products and sums keep each run's numbers those it has alone
            dz = (self.z[:, :, None, :] * self.Ao_run[:, None]).sum(axis=-1)
            dz += (q - self.z[:, :, 0])[:, :, None] * self.L_run[:, None]
            dz[:, :, 0] += self.u_in
            self.z = self.z + self.dt * dz
        return self.z

    def _quiet(self, s: np.ndarray) -> np.ndarray:
        """Per run, whether the sensor noise's power in each component of the learner's state ``s`` (B, 6) is at
        most ``noise_gate`` times that component's power, both first-order averages with a least-squares window's
        time constant, from the episode's start (so the first settled windows' state power still holds some of the
        start's transient). The noise's power is estimated from second differences: white noise ``n`` has
        ``var(n_k - 2 n_(k-1) + n_(k-2)) = 6 var(n)``, a smooth signal's second differences are ``O(dt^2)``
        (the difference-based variance estimate, Gasser, Sroka and Jennen-Steinmetz, Biometrika 73(3), 1986)."""
        a = self._noise_alpha
        self.state_power += a * (s**2 - self.state_power)
        if self._s2 is not None:
            self.noise_power += a * ((s - 2.0 * self._s1 + self._s2) ** 2 / 6.0 - self.noise_power)
        self._s2, self._s1 = self._s1, s
        return np.all(self.noise_power <= self.d.noise_gate * self.state_power, axis=1)

    def state(self, meas: np.ndarray, ref: np.ndarray, t: np.ndarray) -> dict:
        """The step's quantities per run: ``s`` (B, 6) in the learner's units, the load state ``x_load`` (B, 6), the
        base force, the known drift times ``M``, the cancelling law, the harmonic estimate ``h``; the switch is
        updated (``settled``: the run is on the game's law since at least ``settle`` s)."""
        theta = meas[:, MEASURED.slot("theta")]
        e, psi = meas[:, MEASURED.slot("e")], meas[:, MEASURED.slot("eta")][:, 2]
        c, s = np.cos(psi), np.sin(psi)
        jte = np.stack([c * e[:, 0] + s * e[:, 1], -s * e[:, 0] + c * e[:, 1], e[:, 2]], axis=1)
        z = self._loads(theta @ self.M.T)
        c_hat, h = z[:, :, 1], z[:, :, 2]
        if self.d.adaptive_frequency:
            self._adapt(c_hat + h, t)
        drift = known_drift(meas, ref, self.sc.nominal, self.G1) @ self.M.T  # M f_known
        base = -drift - c_hat + (theta @ self.G1.T - jte @ (self.G1 @ self.G1).T) @ self.M.T
        cancel = -drift - c_hat - h - (self.d.switch_stiffness * theta + jte) @ self.M.T
        off = ~self.game_on
        inside = np.all(np.abs(cancel) <= self.limits, axis=1)
        self.inside_since = np.where(inside, np.where(np.isnan(self.inside_since), t, self.inside_since), np.nan)
        switch = off & inside & (t - self.inside_since >= self.d.switch_hold)
        self.t_switch = np.where(switch, t, self.t_switch)
        self.game_on = self.game_on | switch
        settled = self.game_on & (t >= self.t_switch + self.d.settle)
        s_state = np.concatenate([theta, jte], axis=1) / self.scale
        x_load = z[:, :, 2:].reshape(-1, 6)  # (h_X, h_X_dot, h_Y, h_Y_dot, h_N, h_N_dot)
        quiet = self._quiet(s_state) if self.d.noise_gate > 0 else np.ones(len(s_state), dtype=bool)
        self.gated |= settled & ~quiet
        return {"s": s_state, "x_load": x_load, "base": base, "drift": drift, "cancel": cancel, "h": h,
                "settled": settled, "quiet": quiet}  # fmt: skip

    def command(self, st: dict, v_fb: np.ndarray, probe) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(tau, applied, learner_input)`` from the learner's feedback ``v_fb`` (B, 3) and ``probe`` ((B, 3) or
        None: added to the game's law only); records the observer's input for the next step."""
        v = v_fb + (self.K_run * st["x_load"][:, None, :]).sum(axis=-1)
        if probe is not None:  # on the game's law, until the noise gate has closed on a run (it learns no more)
            v = v + np.where((self.game_on & ~self.gated)[:, None], probe, 0.0)
        on = self.game_on[:, None]
        tau = np.where(on, st["base"] + v, st["cancel"])
        applied = np.clip(tau, -self.limits, self.limits)
        self.u_in = applied + st["drift"]
        return tau, applied, applied - st["base"] + st["h"]


def analytic_leader(ctrl):
    """``ctrl`` (an :class:`~stackelberg_irl.vessel.IRLController` of this split) with its leader's critic and actor
    set to its game's analytic (theta, J'e) block, as the weights its episodes start from (the ground truth as a
    controller: value error 0). Returns ``ctrl``."""
    ds, state = ctrl.disturbance, ctrl.learner.state_dict()
    S = np.diag(ds.scale)
    W = np.repeat(matrix_to_weights(S @ ds.exact_value() @ S)[None], ctrl.learner.batch, axis=0)
    state["W2c"], state["W2a"] = W.copy(), W.copy()
    ctrl.learner.load_state_dict(state)
    ctrl._initial = (ctrl.learner.state_dict(), ctrl.Wf.copy())
    ctrl.reset()
    return ctrl

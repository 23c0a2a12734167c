"""A causal law from a vessel game with a disturbance state that reaches the issue-22 target (J2 <= 4137).

A probe for the leader game of issue 22 (model-based: the law is the game's LQ optimum, not learned), the
successor of ``scripts/vessel_game_probe.py``. The force is a base that the game does not decide plus the
game's input ``v``:

    tau = base + v,   base = -M f_known - c_hat [+ M (G1 theta - G1^2 J'e)  with --kin],   v = -K x,
    x = [theta, J'e, h_X, h_X_dot, h_Y, h_Y_dot, h_N, h_N_dot],

``f_known`` the identifier's known drift (``stackelberg_irl.vessel.identifier.known_drift``, the nominal
model), ``c_hat`` an estimated constant load and ``h`` an estimated ``--omega`` rad/s harmonic load per axis.
With ``--kin`` the drift's linear kinematic part stays in the game's dynamics instead of being cancelled:

    theta_dot = [G1 theta - G1^2 J'e] + M^-1 (v + h),   d/dt J'e = theta - G1 J'e,   h_ddot = -omega^2 h,

cost ``q-scale Q |theta|^2 + v' R v`` (the scenario's ``Q`` and ``R``), discounted by ``--discount`` (1/s),
``K`` from ``scipy.linalg.solve_continuous_are`` on ``A - discount/2 I``. ``c_hat`` and ``h`` come from a
per-axis observer on ``M theta`` (states ``(M theta, c, h, h_dot)``, poles ``-bw (1, 1.1, 1.2, 1.3)``, fed
with the applied force and the known drift), or with ``--disturbance perfect`` (not causal) ``h`` is the
scenario's sinusoid and its rate. ``--switch sat`` (the hybrid): until the cancelling law ``tau = -M f_known
- c_hat - h - M (stiff theta + J'e)`` has stayed inside the actuator limits for ``--hold`` s, it acts; the
game's law then takes over (the game's linear law through the saturated transient costs about twice the
optimum there). ``--switch T``: at ``T`` s; none: the game's law throughout.

On the paper's exact experiment (seed 0; J2* = 3761.7 by ``usv-stackelberg optimum --scenario paper
--no-randomize``) the defaults give J2 = 3997.4 (0-10 / 10-30 / 30-100 s: 3061 / 195 / 742), position RMSE
after 30 s 0.099 m. In-sample: the law's settings were chosen on this episode. With the scenario's own
``Q`` (``--q-scale 1``) 4215.5; cancelling the known drift fully (``--no-kin``) 4529.1; without the hybrid
(``--switch none``) 7083.9, the transient costing 6148 in 0-10 s; with the disturbance known exactly
(``--disturbance perfect``, not causal) 4047.4: the observer's load includes the plant's damping beyond the
nominal model's, which this game leaves out. The equilibrium leader of the same game against the scenario's
follower (``--gain stackelberg``, weight G = 0.89; the gain a learner of the game converges to) is more
cautious and costs more on this episode: 4251.0 (``--q-scale 1``: 4577.3), ``--gain nash`` 4361.7 (4699.1),
position RMSE after 30 s 0.14-0.18 m: against the paper's follower weight the issue's target (4137) is out of
reach of this game's equilibrium leader. A weaker follower (``--follower-weight``, multiplying G) makes the
leader bolder: with ``--q-scale 2`` (and 1), weight 3 gives 4031.7 (4275.0), 10 gives 4004.4 (4226.7), 100
gives 3998.0 (4216.4), position RMSE after 30 s 0.108, 0.102, 0.100 m (0.148, 0.145, 0.144 m): from weight 3
the equilibrium leader meets the target, at the price of a game against a follower a third as strong.

    python scripts/vessel_game_split.py --json results/vessel_game_split.json
    python scripts/vessel_game_split.py --q-scale 1 --json F    # and --no-kin, --switch none, --disturbance perfect
    python scripts/vessel_game_split.py --gain stackelberg --q-scale 2 1 --json F    # and --gain nash
    python scripts/vessel_game_split.py --gain stackelberg --q-scale 2 1 --follower-weight 3 --json F
"""

from __future__ import annotations

import argparse
import json

import numpy as np
from scipy.linalg import solve_continuous_are
from scipy.signal import place_poles
from vessel_game_probe import windows, write_report

from stackelberg_irl.vessel.disturbance_game import disturbance_game, disturbance_game_matrices
from stackelberg_irl.vessel.identifier import known_drift
from usv_envs.info import MEASURED, measured
from usv_envs.scenario import load_scenario


def game_gain(sc, omega: float, discount: float, q_scale: float, kin: bool) -> np.ndarray:
    """``K`` (3, 12) of the game in the module docstring (its LQ optimum against no follower, discounted):
    the matrices of :func:`stackelberg_irl.vessel.disturbance_game.disturbance_game_matrices`."""
    A, B, Q = disturbance_game_matrices(sc, omega, q_scale, kin)
    R = np.asarray(sc.R, float)
    P = solve_continuous_are(A - 0.5 * discount * np.eye(len(A)), B, Q, R)
    return np.linalg.solve(R, B.T @ P)


class SplitLaw:
    """The law of the module docstring, for one vessel (``act`` on one observation and info)."""

    name = "vessel-game-split"

    def __init__(self, sc, K, *, omega: float, bandwidth: float, kin: bool, perfect: bool, switch, hold, stiff):
        self.sc, self.K, self.kin, self.perfect = sc, K, kin, perfect
        self.switch, self.hold, self.stiff = switch, hold, stiff
        self.M, self.G1 = sc.nominal.mass_matrix, np.asarray(sc.gamma1, float)
        self.limits = np.asarray(sc.actuator_limits, float)
        self.Ao = np.array([[0, 1, 1, 0], [0, 0, 0, 0], [0, 0, 0, 1], [0, 0, -(omega**2), 0.0]])
        poles = -bandwidth * np.array([1.0, 1.1, 1.2, 1.3])
        self.L = place_poles(self.Ao.T, np.array([[1.0], [0], [0], [0]]), poles).gain_matrix.T[:, 0]
        self.terms = []  # --disturbance perfect: the scenario's time-only sinusoids (axis, amplitude, omega, phase)
        self.bias = np.zeros(3)
        for d in sc.build_disturbances(None):
            if not d.time_only:
                raise ValueError(f"--disturbance perfect needs time-only disturbances, got {type(d).__name__}")
            self.bias += np.asarray(d.bias, float)
            self.terms += list(d._terms)

    def reset(self) -> None:
        self.z, self.game, self.inside_since, self.t_switch = None, self.switch is None, None, None

    def _estimates(self, t: float, q: np.ndarray):
        """``(c_hat, h (3,), h_dot (3,))``: the observer's after one Euler step, or the scenario's own."""
        if self.z is None:
            self.z = np.zeros((3, 4))
            self.z[:, 0] = q
        else:
            dz = self.z @ self.Ao.T + (q - self.z[:, 0])[:, None] * self.L
            dz[:, 0] += self.u_in
            self.z = self.z + self.sc.dt * dz
        if not self.perfect:
            return self.z[:, 1], self.z[:, 2], self.z[:, 3]
        h, h_dot = np.zeros(3), np.zeros(3)
        for i, a, w, p in self.terms:
            h[i] += a * np.sin(w * t + p)
            h_dot[i] += a * w * np.cos(w * t + p)
        return self.bias, h, h_dot

    def act(self, obs, info):
        meas, ref, single = measured(info)
        meas, ref = meas[0], ref[0]
        t = float(np.asarray(info["t"]).reshape(-1)[0])
        theta, e, psi = meas[MEASURED.slot("theta")], meas[MEASURED.slot("e")], meas[MEASURED.slot("eta")][2]
        c, s = np.cos(psi), np.sin(psi)
        jte = np.array([c * e[0] + s * e[1], -s * e[0] + c * e[1], e[2]])
        c_hat, h, h_dot = self._estimates(t, self.M @ theta)
        drift = self.M @ known_drift(meas[None], ref[None], self.sc.nominal, self.sc.gamma1)[0]  # M f_known
        base = -drift - c_hat
        if self.kin:
            base = base + self.M @ (self.G1 @ theta - self.G1 @ self.G1 @ jte)
        x = np.concatenate([theta, jte, np.stack([h, h_dot], axis=1).reshape(-1)])
        tau = base + self.feedback(x)
        if not self.game:
            cancel = -drift - c_hat - h - self.M @ (self.stiff * theta + jte)
            if self.switch == "sat":
                inside = bool(np.all(np.abs(cancel) <= self.limits))
                self.inside_since = (self.inside_since if self.inside_since is not None else t) if inside else None
                self.game = self.inside_since is not None and t - self.inside_since >= self.hold
            else:
                self.game = t >= float(self.switch)
            if self.game:
                self.t_switch = t
            else:
                tau = cancel
        applied = np.clip(tau, -self.limits, self.limits)
        self.u_in = applied + drift  # the observer's known input: the force applied and the known drift
        self.record(x, applied - base)
        return tau if single else tau[None]

    def feedback(self, x: np.ndarray) -> np.ndarray:
        """The game's input ``v`` at its state ``x`` (12,): ``-K x``."""
        return -self.K @ x

    def record(self, x: np.ndarray, v_applied: np.ndarray) -> None:
        """Called after each step's command with the game's state and the input it applied beyond the base."""


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--omega", type=float, default=1.0)
    p.add_argument("--discount", type=float, default=1e-2)
    p.add_argument("--q-scale", type=float, nargs="+", default=[2.0])
    p.add_argument("--bandwidth", type=float, nargs="+", default=[5.0])
    p.add_argument("--no-kin", action="store_true", help="cancel the known drift fully (its kinematic part too)")
    p.add_argument("--disturbance", choices=("observer", "perfect"), default="observer")
    p.add_argument("--switch", default="sat", help="'sat' (default), a time in s, or 'none'")
    p.add_argument(
        "--gain",
        choices=("lqr", "stackelberg", "nash"),
        default="lqr",
        help="the game's LQ optimum against no follower (default), or its equilibrium leader against the follower",
    )
    p.add_argument(
        "--follower-weight", type=float, default=1.0, help="multiplies the follower's G in --gain stackelberg|nash"
    )
    p.add_argument("--hold", type=float, default=1.0)
    p.add_argument("--stiff", type=float, default=0.3)
    p.add_argument("--json", required=True)
    args = p.parse_args(argv)
    sc = load_scenario("paper").without_randomization()
    switch = None if args.switch == "none" else args.switch
    rows = []
    for qs in args.q_scale:
        if args.gain == "lqr":
            K = game_gain(sc, args.omega, args.discount, qs, not args.no_kin)
        else:  # the equilibrium leader of the game with the scenario's follower (v = K_leader x)
            kw = {"omega": args.omega, "discount": args.discount, "q_scale": qs, "kin": not args.no_kin}
            kw["follower_weight"] = args.follower_weight
            K = -disturbance_game(sc, args.gain, **kw).K_leader
        for bw in args.bandwidth:
            law = SplitLaw(
                sc,
                K,
                omega=args.omega,
                bandwidth=bw,
                kin=not args.no_kin,
                perfect=args.disturbance == "perfect",
                switch=switch,
                hold=args.hold,
                stiff=args.stiff,
            )
            rows.append({"q_scale": qs, "bandwidth": bw, **windows(law, sc), "t_switch": law.t_switch})
            print(json.dumps({k: v for k, v in rows[-1].items() if not isinstance(v, list)}), flush=True)
    return write_report("vessel_game_split", argv, args, rows)


if __name__ == "__main__":
    raise SystemExit(main())

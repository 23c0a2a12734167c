"""What the linear-quadratic optimum of a vessel game with a disturbance state costs on the real vessel.

A probe for the leader game of issue 22, not a controller of the project. The game's state is
``x = [theta, J'e, c, h, h_dot]``: the velocity error, the position error in the body frame, and the load on
``M theta_dot`` that the kinematics do not explain, split into a constant ``c`` and a harmonic ``h`` at
``--omega`` (rad/s). Its linear model (the kinematic coupling of docs/method.md section 2 kept, rotation ignored):

    theta_dot = Gamma1 theta - Gamma1^2 J'e + M^-1 (tau + c + h),   d/dt J'e = theta - Gamma1 J'e,
    c_dot = 0,   h_ddot = -omega^2 h,

cost ``r2 = theta' Q theta + Qe |J'e|^2 + tau' R tau`` on the whole force, discounted by ``--discount``
(1/s; the undiscounted value of a persistent load is infinite). The law is its LQR optimum ``tau = -K x``
(``scipy.linalg.solve_continuous_are`` on ``A - discount/2 I``), with ``Q`` scaled by ``--q-scale`` for
design only (J2 is always the scenario's). ``c`` and ``h`` come from an observer on ``M theta_dot`` that
knows the nominal model (the identifier's known drift) and nothing else: per axis, states
``(M theta, c_unknown, h, h_dot)``, poles at ``-bw (1, 1.1, 1.2, 1.3)``, Euler steps of ``dt``. The same
observer with the learned-feedback law's gains (``--law canceled``) is the check that the observer is not
what costs. Prints and writes J2 by time window (0-10 s: the saturated transient; 10-30 s; 30-100 s) on the
paper's exact experiment, seed 0.

    python scripts/vessel_game_probe.py --q-scale 1 10 100 --json results/vessel_game_probe.json
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
from scipy.linalg import block_diag, solve_continuous_are
from scipy.signal import place_poles

from stackelberg_irl.vessel.identifier import known_drift
from usv_envs.files import atomic_write_text
from usv_envs.info import MEASURED, measured
from usv_envs.model import damping_matrix
from usv_envs.rollout import rollout
from usv_envs.scenario import load_scenario
from usv_envs.timegrid import TimeGrid

_FORCE = slice(1 + 9, 1 + 9 + 3)  # TimeGrid's rows: t, the reference's 9 components, the time-only force


class Probe:
    """``tau = -K [theta, J'e, c, h, h_dot]`` with the load observer of the module docstring."""

    name = "vessel-game-probe"

    def __init__(self, sc, K, omega: float, bandwidth: float, D_lin=None, known_force: bool = False) -> None:
        self.sc, self.K, self.omega = sc, K, omega
        # --disturbance-known: h and h_dot are the time-only disturbance and its rate, exactly (c: the known load)
        self.grid = TimeGrid(sc.reference, [d for d in sc.build_disturbances(None) if d.time_only], sc.dt)
        self.known_force = known_force
        # --damping-known: the observer's drift has the plant's damping, and its linear part is in the game's A
        self.model, self.D_lin = (sc.nominal, np.zeros((3, 3))) if D_lin is None else (sc.vessel, D_lin)
        self.M = sc.nominal.mass_matrix
        self.G1 = np.asarray(sc.gamma1, float)
        self.Ao = np.array([[0, 1, 1, 0], [0, 0, 0, 0], [0, 0, 0, 1], [0, 0, -(omega**2), 0.0]])
        poles = -bandwidth * np.array([1.0, 1.1, 1.2, 1.3])
        self.L = place_poles(self.Ao.T, np.array([[1.0], [0], [0], [0]]), poles).gain_matrix.T[:, 0]
        self.limits = np.asarray(sc.actuator_limits, float)

    def reset(self) -> None:
        self.z = None

    def act(self, obs, info):
        meas, ref, single = measured(info)
        theta, e = meas[:, MEASURED.slot("theta")], meas[:, MEASURED.slot("e")]
        psi = meas[:, MEASURED.slot("eta")][:, 2]
        c, s = np.cos(psi), np.sin(psi)
        jte = np.stack([c * e[:, 0] + s * e[:, 1], -s * e[:, 0] + c * e[:, 1], e[:, 2]], axis=1)
        q = theta @ self.M.T
        if self.z is None:
            self.z = np.zeros((q.shape[0], 3, 4))
            self.z[:, :, 0] = q
        else:  # one Euler step on the last step's force and known drift
            dz = self.z @ self.Ao.T + (q - self.z[:, :, 0])[:, :, None] * self.L
            dz[:, :, 0] += self.tau + self.drift
            self.z = self.z + self.sc.dt * dz
        self.drift = known_drift(meas, ref, self.model, self.sc.gamma1) @ self.M.T  # M f_known
        linear = (theta @ self.G1.T - jte @ (self.G1 @ self.G1).T) @ self.M.T - theta @ self.D_lin.T
        c_known = self.drift - linear  # what the linear model leaves
        if self.known_force:
            k = np.rint(np.asarray(info["t"], float).reshape(-1) / self.sc.dt).astype(np.int64)
            rows = self.grid.compute(np.concatenate([k, k + 1]))[_FORCE].T  # the force now and one step on
            d, d_next = rows[: len(k)], rows[len(k) :]
            x = np.concatenate([theta, jte, c_known, d, (d_next - d) / self.sc.dt], axis=1)
        else:
            x = np.concatenate([theta, jte, self.z[:, :, 1] + c_known, self.z[:, :, 2], self.z[:, :, 3]], axis=1)
        tau = -x @ self.K.T
        self.tau = np.clip(tau, -self.limits, self.limits)
        return tau[0] if single else tau


def damping_linearization(sc, speed: float) -> np.ndarray:
    """``d(D(nu) nu)/d nu`` of the plant at ``nu = (speed, 0, 0)`` (central differences)."""

    def force(nu):
        return damping_matrix(sc.vessel, nu) @ nu

    nu0, h = np.array([speed, 0.0, 0.0]), 1e-6
    return np.stack([(force(nu0 + h * d) - force(nu0 - h * d)) / (2 * h) for d in np.eye(3)], axis=1)


def lq_gain(sc, omega: float, discount: float, q_scale: float, Qe: float, D_lin=None) -> np.ndarray:
    M = sc.nominal.mass_matrix
    Minv, G1 = np.linalg.inv(M), np.asarray(sc.gamma1, float)
    Id, Z = np.eye(3), np.zeros((3, 3))
    A = np.block(
        [
            [G1 - (Z if D_lin is None else Minv @ D_lin), -G1 @ G1, Minv, Minv, Z],
            [Id, -G1, Z, Z, Z],
            [Z, Z, Z, Z, Z],
            [Z, Z, Z, Z, Id],
            [Z, Z, Z, -(omega**2) * Id, Z],
        ]
    )
    B = np.vstack([Minv, Z, Z, Z, Z])
    eps = 1e-9 * Id  # the uncontrollable load states carry no weight of their own
    Q = block_diag(q_scale * np.asarray(sc.Q, float), Qe * Id + eps, eps, eps, eps)
    R = np.asarray(sc.R, float)
    P = solve_continuous_are(A - 0.5 * discount * np.eye(15), B, Q, R)
    return np.linalg.solve(R, B.T @ P)


def windows(ctrl, sc) -> dict:
    tr = rollout(ctrl, sc, seed=0)
    t, r2 = tr["t"], tr["r2"]
    dt = float(t[1] - t[0])
    out = {f"J2_{a}_{b}s": float(r2[(t >= a) & (t < b)].sum() * dt) for a, b in ((0, 10), (10, 30), (30, 100))}
    out["J2"] = float(r2.sum() * dt)
    late = t >= 30
    out["rmse_position_after_30s"] = float(np.sqrt((tr["e"][late, :2] ** 2).sum(1).mean()))
    Q, R = np.asarray(sc.Q, float), np.asarray(sc.R, float)
    for a, b in ((0, 10), (30, 100)):  # per axis: theta' Q theta and tau' R tau (diagonal weights)
        m = (t >= a) & (t < b)
        out[f"theta_cost_{a}_{b}s"] = ((np.diag(Q) * tr["theta"][m] ** 2).sum(0) * dt).tolist()
        out[f"force_cost_{a}_{b}s"] = ((np.diag(R) * tr["tau"][m] ** 2).sum(0) * dt).tolist()
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--omega", type=float, default=1.0)
    p.add_argument("--discount", type=float, default=1e-3)
    p.add_argument("--bandwidth", type=float, nargs="+", default=[4.0, 8.0])
    p.add_argument("--q-scale", type=float, nargs="+", default=[1.0, 10.0, 100.0])
    p.add_argument("--Qe", type=float, default=0.0)
    p.add_argument(
        "--damping-known",
        type=float,
        metavar="SPEED",
        help="not causal-realistic: the observer knows the plant's damping and the game its linearization at surge "
        "SPEED m/s, so the law stops cancelling the damping as if it were a load",
    )
    p.add_argument(
        "--disturbance-known",
        action="store_true",
        help="not causal: the law reads the time-only disturbance and its rate exactly (the observer's are unused)",
    )
    p.add_argument("--json", required=True)
    args = p.parse_args(argv)
    sc = load_scenario("paper").without_randomization()
    M, G1, Id = sc.nominal.mass_matrix, np.asarray(sc.gamma1, float), np.eye(3)
    # the learned-feedback law at its canceled game's feedback-Stackelberg gain (10.2 1/s), in this state
    canceled = np.hstack([M @ (G1 + 10.2 * Id), -M @ (G1 @ G1 - Id), Id, Id, np.zeros((3, 3))])
    D_lin = None if args.damping_known is None else damping_linearization(sc, args.damping_known)
    rows = []
    for bw in args.bandwidth:
        known = args.disturbance_known
        probe = Probe(sc, canceled, args.omega, bw, None, known)
        rows.append({"law": "canceled", "bandwidth": bw, **windows(probe, sc)})
        for qs in args.q_scale:
            K = lq_gain(sc, args.omega, args.discount, qs, args.Qe, D_lin)
            probe = Probe(sc, K, args.omega, bw, D_lin, known)
            rows.append({"law": "lq", "q_scale": qs, "bandwidth": bw, **windows(probe, sc)})
            print(json.dumps(rows[-1]), flush=True)
    return write_report("vessel_game_probe", argv, args, rows)


def write_report(script: str, argv, args, rows: list) -> int:
    """``args.json``: the command that made it (``python scripts/SCRIPT.py ...``), its arguments and ``rows``."""
    report = {"command": f"python scripts/{script}.py " + " ".join(sys.argv[1:] if argv is None else argv)}
    report.update(vars(args), rows=rows)
    atomic_write_text(Path(args.json), json.dumps(report, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

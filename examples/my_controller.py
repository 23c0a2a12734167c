r"""Your own controller, benchmarked against the built-ins with the project's report, statistics and plots.

    python examples/my_controller.py                                   # paper and waves, seeds 0-4
    python examples/my_controller.py --scenarios calm --seeds 0-1 --horizon 5 --out /tmp/mine

A controller is any object with reset() and act(obs, info) -> force (the protocol
usv_envs.controller.Controller adds name, save and load, which only a controller with a model needs). This
one is a computed-torque law on the nominal model: it cancels the known Coriolis terms, feeds the reference's
acceleration forward and puts a PD law on the velocity and position errors,
tau = C(nu) nu + M (nu_d_dot - Kp J'e - Kd theta); the env saturates it at the actuator limits and reports
that (saturated time, peak command), so the law does not clip it itself. The same class runs from the
command line with no registration, by its reference (the module must be importable, here by PYTHONPATH):

    PYTHONPATH=examples usv-stackelberg benchmark --controllers my_controller:ComputedTorque,irl,dob-smc \
        --scenarios paper,waves --seeds 0-4 --out results/mine
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from stackelberg_irl.experiments import parse_seeds
from stackelberg_irl.experiments.benchmark import BenchmarkSpec, benchmark
from usv_envs import load_scenario
from usv_envs.info import measured
from usv_envs.model import coriolis_matrix
from usv_envs.tracking import virtual_control_derivative

sys.path.insert(0, str(Path(__file__).resolve().parent))  # so that "my_controller:ComputedTorque" imports


class ComputedTorque:
    """Computed torque on the nominal model: ``tau = C(nu) nu + M (nu_d_dot - Kp J'e - Kd theta)`` (N, N, N m)."""

    name = "computed-torque"

    def __init__(self, scenario="paper", kp: float = 2.0, kd: float = 3.0) -> None:
        self.scenario = load_scenario(scenario)
        self.kp, self.kd = float(kp), float(kd)
        self.M = self.scenario.nominal.mass_matrix

    def reset(self) -> None:
        """Nothing to restart: the law keeps no state."""

    def act(self, obs: np.ndarray, info: dict) -> np.ndarray:
        meas, ref, single = measured(info)  # (n, 12) eta, nu, e, theta as measured; (n, 9) the reference
        eta, nu, e, theta = meas[:, 0:3], meas[:, 3:6], meas[:, 6:9], meas[:, 9:12]
        c, s = np.cos(eta[:, 2]), np.sin(eta[:, 2])
        jte = np.stack([c * e[:, 0] + s * e[:, 1], -s * e[:, 0] + c * e[:, 1], e[:, 2]], axis=1)  # J(psi)' e
        nu_d_dot = np.stack(virtual_control_derivative(eta.T, nu.T, ref.T, self.scenario.gamma1), axis=1)
        coriolis = np.einsum("nij,nj->ni", coriolis_matrix(self.scenario.nominal, nu), nu)
        tau = coriolis + (nu_d_dot - self.kp * jte - self.kd * theta) @ self.M.T
        return tau[0] if single else tau  # the command: the env saturates it and reports the saturation


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scenarios", default="paper,waves")
    p.add_argument("--seeds", default="0-4")
    p.add_argument("--horizon", type=float, help="s: shorten every episode (a quick look)")
    p.add_argument("--out", default="results/my_controller")
    args = p.parse_args(argv)
    seeds = parse_seeds(args.seeds)  # a bad range is an error before anything is written
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    scenarios = []
    for name in args.scenarios.split(","):
        sc = load_scenario(name)
        if args.horizon is not None:  # a shortened copy, written where the workers can read it
            path = out / f"{sc.name}.yaml"
            path.write_text(load_scenario({**sc.config, "horizon": args.horizon}).to_yaml())
            name = str(path)
        scenarios.append(name)
    spec = BenchmarkSpec(["my_controller:ComputedTorque", "irl", "dob-smc"], scenarios, seeds, out=out)
    for path in benchmark(spec):
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

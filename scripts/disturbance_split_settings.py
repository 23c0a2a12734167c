"""The disturbance split's load model against the scenario's disturbance: J2 by scenario and setting, untrained.

The split's internal model is a constant plus a harmonic of ``load_frequency`` rad/s per axis, seen by an observer
of bandwidth ``observer_bandwidth`` (``stackelberg_irl.vessel.disturbance_split``). The defaults (starting at
1 rad/s, 5 rad/s) fit the paper's disturbance. For each scenario this runs, on the same seeds, ``irl`` (the
learned-feedback split, learning online from its prior) and the disturbance split frozen, with its prior
(``prior``) and with its game's analytic leader (``analytic``), for each ``--settings`` triple
``load_frequency,observer_bandwidth,q_scale``: the load model fixed at that frequency, or with ``,adaptive``
appended starting there and following the load's frequency (``adaptive_frequency``, the split's default).
Evaluated on the randomized scenario (``--seeds``) or, with ``--exact``, on its exact experiment (seed 0). Writes
JSON (the mean J2, its parts in 0-10 s, 10-30 s and 30-100 s, and the position RMSE after 30 s of each).
``--window`` sets the adaptive settings' ``frequency_window``; ``--oracle W`` replaces their estimate by ``W`` rad/s
(what the hold alone costs); ``--stiffness K`` every setting's ``switch_stiffness`` (the cancelling start's). The
window was chosen on the tuning seeds 100-104, not the evaluation seeds 0-9:

    python scripts/disturbance_split_settings.py --scenarios waves paper current gusts --seeds 100-104 \\
        --settings 1,5,2,adaptive 1,5,2 5.2,5,2 --window W --json F          # W = 2, 4, 10
    python scripts/disturbance_split_settings.py --scenarios waves --seeds 100-104 --settings 1,5,2,adaptive \\
        --oracle 5.2 --window W --json F                                     # W = 3, 10

    python scripts/disturbance_split_settings.py --scenarios waves current gusts --seeds 0-4 --json F
    python scripts/disturbance_split_settings.py --scenarios realistic paper --exact \\
        --settings 1,5,2 1,3,2 1,1.5,2 1,1,2 1,0.7,2 --json F
    python scripts/disturbance_split_settings.py --scenarios current gusts paper --seeds 100-104 \
        --settings 1,5,2,adaptive --stiffness K --json F                      # K = 0.3 (the default), 0.6
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

from stackelberg_irl.experiments.controllers import make_controller
from stackelberg_irl.experiments.evaluation import parse_seeds
from stackelberg_irl.vessel import IRLController, USVIRLConfig
from stackelberg_irl.vessel.disturbance_split import analytic_leader
from usv_envs.files import atomic_write_text
from usv_envs.rollout import rollouts, run_metrics
from usv_envs.scenario import load_scenario

# the defaults (adaptive); the same fixed at 1 rad/s; fixed at the waves' peak (Tp 1.2 s); Q x 1; a slower observer
DEFAULT_SETTINGS = ["1,5,2,adaptive", "1,5,2", "5.2,5,2", "1,5,1", "1,2,2"]


WINDOWS = ((0.0, 10.0), (10.0, 30.0), (30.0, 100.0))  # s: the saturated start, the settling, the steady state


def _score(ctrl, sc, seeds) -> dict:
    trajectories = rollouts(ctrl, sc, seeds)
    runs = [run_metrics(t) for t in trajectories]
    windows = {}
    for a, b in WINDOWS:  # J2's part in (a, b] s
        part = [np.sum(t["r2"][(t["t"] > a) & (t["t"] <= b)]) * sc.dt for t in trajectories]
        windows[f"J2_{a:g}_{b:g}s"] = float(np.mean(part))
    return {
        "J2": float(np.mean([r["J2"] for r in runs])),
        "rmse_position_after_30s": float(np.mean([r["rmse_position_after_30s"] for r in runs])),
        **windows,
    }


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scenarios", nargs="+", default=["waves", "current", "gusts"])
    p.add_argument("--seeds", default="0-4")
    p.add_argument("--exact", action="store_true", help="each scenario's exact experiment, seed 0")
    p.add_argument("--settings", nargs="+", default=DEFAULT_SETTINGS, help="frequency,bandwidth,q_scale[,adaptive]")
    p.add_argument("--window", type=float, help="frequency_window (s) of the adaptive settings (default: the split's)")
    p.add_argument("--oracle", type=float, help="the adaptive settings' estimate held at this frequency (rad/s)")
    p.add_argument("--stiffness", type=float, help="every setting's switch_stiffness (1/s; default: the split's)")
    p.add_argument("--json", required=True)
    args = p.parse_args(argv)
    seeds = [0] if args.exact else parse_seeds(args.seeds)
    report = {
        "command": "python scripts/disturbance_split_settings.py " + " ".join(sys.argv[1:] if argv is None else argv)
    }
    for name in args.scenarios:
        sc = load_scenario(name).without_randomization() if args.exact else load_scenario(name)
        row = {"irl": _score(make_controller("irl", sc), sc, seeds)}
        for setting in args.settings:
            fields = setting.split(",")
            if len(fields) not in (3, 4) or fields[3:] not in ([], ["adaptive"]):
                p.error(f"--settings: {setting!r} is not load_frequency,bandwidth,q_scale[,adaptive]")
            omega, bw, qs = (float(x) for x in fields[:3])
            cfg = USVIRLConfig.for_split("disturbance", learning=False)
            d = replace(cfg.disturbance, load_frequency=omega, observer_bandwidth=bw, q_scale=qs,
                        adaptive_frequency=len(fields) == 4)  # fmt: skip
            if d.adaptive_frequency and args.window is not None:
                d = replace(d, frequency_window=args.window)
            if args.stiffness is not None:
                d = replace(d, switch_stiffness=args.stiffness)
            cfg = replace(cfg, disturbance=d)
            prior, analytic = IRLController(sc, cfg), analytic_leader(IRLController(sc, cfg))
            for ctrl in (prior, analytic):
                if d.adaptive_frequency and args.oracle is not None:  # the hold alone: the estimate is known
                    bank = ctrl.disturbance.frequency
                    bank.estimate = lambda bank=bank: np.full(bank.power.shape[0], args.oracle)
            row[setting] = {"prior": _score(prior, sc, seeds), "analytic": _score(analytic, sc, seeds)}
        report[name] = row
        print(name, json.dumps(row), flush=True)
    atomic_write_text(Path(args.json), json.dumps(report, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""The disturbance split's noise gate: what sensor noise does to its learning, and where the gate's threshold sits.

Measured here, per scenario (seeds 0-9, the randomized scenario; ``realistic`` also without its sensor noise and
without its thruster lag, to tell which of its imperfections harms the learning):

- **the noise ratio** the gate tests (``DisturbanceSplit._quiet``): per settled step, the largest over the learner's
  six state components of the noise's power (from second differences) over the component's power, both averaged
  over a least-squares window; its percentiles over the settled steps of every run;
- **the untrained split online** (``irl-disturbance``, learning on) against the same controller frozen (its prior),
  with the gate off (``noise_gate = 0``) and at the default: mean J2, position RMSE after 30 s, the leader's
  ``value_error`` after the episode, and the windows the gate left out.

The default threshold (1e-3) was chosen from these numbers: far above every settled step of the noise-free
scenarios (at most 6e-6) and below the median of ``realistic``'s (3e-3); a window is left out when any of its
steps passes the gate, so every window of ``realistic`` is (seeds 0-9).

    python scripts/noise_gate.py --json results/noise_gate.json
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

from stackelberg_irl.experiments.evaluation import parse_seeds
from stackelberg_irl.vessel import IRLController, USVIRLConfig, value_error
from usv_envs.files import atomic_write_text
from usv_envs.rollout import rollouts, run_metrics
from usv_envs.scenario import load_scenario

VARIANTS = {"realistic, no noise": ("realistic", "sensor_noise"), "realistic, no lag": ("realistic", "lag")}


def scenario(name: str):
    """A built-in scenario, or ``realistic`` without its sensor noise or its thruster lag (``VARIANTS``)."""
    if name not in VARIANTS:
        return load_scenario(name)
    base, without = VARIANTS[name]
    sc = load_scenario(base)
    if without == "sensor_noise":
        return replace(sc, sensor_noise=(0.0,) * len(sc.sensor_noise))
    return replace(sc, thruster_time_constant=0.0, rate_limits=None)


def ratios(sc, seeds) -> np.ndarray:
    """The gate's noise ratio at every settled step of the frozen split's runs (its prior; a frozen controller
    neither learns nor probes, so the gate, set to 1e-12 to compute the ratio, acts on nothing)."""
    cfg = USVIRLConfig.for_split("disturbance", learning=False)
    ctrl = IRLController(sc, replace(cfg, disturbance=replace(cfg.disturbance, noise_gate=1e-12)))
    ds, seen = ctrl.disturbance, []
    state = ds.state

    def recording(meas, ref, t):
        st = state(meas, ref, t)
        r = (ds.noise_power / np.maximum(ds.state_power, 1e-300)).max(axis=1)
        seen.append(r[st["settled"]])
        return st

    ds.state = recording
    rollouts(ctrl, sc, seeds)
    return np.concatenate(seen)


def online(sc, seeds, gate: float) -> dict:
    """The untrained split learning online and frozen, with ``noise_gate = gate``."""
    out = {}
    for learning in (True, False):
        cfg = USVIRLConfig.for_split("disturbance", learning=learning)
        ctrl = IRLController(sc, replace(cfg, disturbance=replace(cfg.disturbance, noise_gate=gate)))
        runs = [run_metrics(r) for r in rollouts(ctrl, sc, seeds)]
        out["learning" if learning else "frozen"] = {
            "J2": float(np.mean([r["J2"] for r in runs])),
            "rmse_position_after_30s": float(np.mean([r["rmse_position_after_30s"] for r in runs])),
            "value_error": float(np.mean(value_error(ctrl))),
            "windows_solved": int(ctrl.learner.iterations * len(seeds) - ctrl.learner.excluded),  # or refused
            "steps_gated": int(ctrl.disturbance.noisy),
        }
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    names = ["paper", "waves", "current", "gusts", "realistic", *VARIANTS]
    p.add_argument("--scenarios", nargs="+", default=names, choices=names)
    p.add_argument("--seeds", default="0-9")
    p.add_argument("--json", required=True)
    args = p.parse_args(argv)
    seeds, default = parse_seeds(args.seeds), USVIRLConfig.for_split("disturbance").disturbance.noise_gate
    report = {"command": "python scripts/noise_gate.py " + " ".join(sys.argv[1:] if argv is None else argv)}
    report.update(vars(args), noise_gate=default, rows=[])
    for name in args.scenarios:
        sc = scenario(name)
        r = ratios(sc, seeds)
        percentiles = {str(q): float(np.percentile(r, q)) for q in (0, 5, 50, 95, 100)}
        row = {"scenario": name, "noise_ratio_percentiles": percentiles}
        row["gate_off"], row["gate_default"] = online(sc, seeds, 0.0), online(sc, seeds, default)
        report["rows"].append(row)
        print(json.dumps(row), flush=True)
    atomic_write_text(Path(args.json), json.dumps(report, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Where the leader's game cost J2 comes from, and how much any linear feedback on theta can change it.

J2 = int theta' Q theta + tau' R tau dt over the run (the applied leader force). The sections:

- ``structure``: per scenario (seed 0, one online episode), the share of J2 paid in the first 10 s, the
  fraction of those 10 s the leader is saturated, and the initial velocity error |theta(0)| that the
  kinematic loop's virtual control ``nu_d = J' (-Gamma1 e + eta_d_dot)`` creates from the initial
  position error; and the same controllers started on the reference (no initial error; the disturbances
  and their randomized scale unchanged): what is left of J2 is the cost of the force that follows the
  reference against the disturbances.
- ``best_linear_gain``: the J2-optimal fixed linear feedback ``v = K theta`` (nine entries, on top of the
  learned-feedback split's cancellation, no learning), found by Nelder-Mead from the prior
  ``-0.5 M``, with J2 of the episode itself as the objective (it knows the episode: an optimistic bound
  for a linear law), on ``paper`` seed 0 and on its on-reference start. The issue asks for learning to
  lower J2 by 20 % from ``irl-no-learning``; this is how far the best linear law gets.
- ``dob_smc_gains``: J2 of a different architecture over its gains: DOB-SMC (``DOBSMCGains.matched``)
  with its own kinematic gain Gamma1 (1 to 6 1/s; J2's theta keeps the scenario's 2.9), sliding gain
  (1 to 16 times diag M) and observer bandwidth (10, 30, 60), on ``paper`` seed 0 and its on-reference start:
  how far J2 moves when the whole feedback, not only its theta part, is changed.
- ``scenario_gamma1``: ``irl-no-learning`` on ``paper`` seed 0 with the *scenario's* Gamma1 changed
  (the controller's kinematic loop and J2's theta change together): J2 is not comparable across
  Gamma1, and lowering it is no way to meet a J2 target (the position error grows).

    usv-stackelberg study j2-structure --out results/bench_j2_structure.json
    usv-stackelberg study j2-structure --sections dob_smc_gains,scenario_gamma1   # the others in the JSON stay
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import yaml
from scipy.optimize import minimize

from baselines.dob_smc import DOBSMC, DOBSMCGains
from usv_envs.files import machine, write_json
from usv_envs.rollout import rollout, run_metrics
from usv_envs.scenario import load_scenario
from usv_envs.simulator import Simulator

from ..controllers import make_controller
from .common import add_sections_argument, fixed_linear_law, previous_result

CONTROLLERS = ("irl", "irl-no-learning", "irl-backstepping", "dob-smc")
SCENARIOS = ("paper", "waves", "gusts", "calm")
SECTIONS = ("structure", "best_linear_gain", "dob_smc_gains", "scenario_gamma1")


def on_reference(name: str):
    """``name`` started on its reference (pose and body velocity of the reference at t = 0, no initial
    spread or time offset); the disturbances and their randomized scale are kept."""
    sc = load_scenario(name)
    cfg = yaml.safe_load(sc.to_yaml())
    cfg["randomize"] = {k: v for k, v in (cfg.get("randomize") or {}).items() if k == "disturbance_scale"}
    ref = Simulator(load_scenario(cfg)).reset(np.random.default_rng(0)).ref[0]  # the reference at t = 0
    c, s = np.cos(ref[2]), np.sin(ref[2])
    nu = [c * ref[3] + s * ref[4], -s * ref[3] + c * ref[4], ref[5]]
    cfg["initial"] = {"eta": [float(x) for x in ref[:3]], "nu": [float(x) for x in nu]}
    cfg["name"] = f"{sc.name} (on reference)"
    return load_scenario(cfg)


def _row(traj) -> dict:
    """J2, its share in the first 10 s, the leader's saturation then, |theta(0)| and the RMSE after 30 s."""
    m = run_metrics(traj)
    t, r2 = traj["t"][1:], traj["r2"][1:]
    dt = float(t[1] - t[0])
    early = t <= 10.0
    return {
        "J2": m["J2"],
        "J2_first_10s": float(r2[early].sum() * dt),
        "share_first_10s": float(r2[early].sum() / r2.sum()),
        "saturated_fraction_first_10s": float(traj["leader_saturated"][1:][early].any(axis=1).mean()),
        "theta0_norm": float(np.linalg.norm(traj["theta"][0])),
        "rmse_position_after_30s": m["rmse_position_after_30s"],
    }


def _no_learning_J2(sc, seed: int) -> float:
    return run_metrics(rollout(make_controller("irl-no-learning", sc), sc, seed=seed))["J2"]


def structure(seed: int) -> dict:
    out = {}
    for name in SCENARIOS:
        for label, sc in ((name, load_scenario(name)), (f"{name} (on reference)", on_reference(name))):
            out[label] = {c: _row(rollout(make_controller(c, sc), sc, seed=seed)) for c in CONTROLLERS}
            r = out[label]["irl-no-learning"]
            print(
                f"{label:24s} J2 "
                + " ".join(f"{c} {out[label][c]['J2']:8.0f}" for c in CONTROLLERS)
                + f" | no-learning: {100 * r['share_first_10s']:.0f} % in the first 10 s, saturated "
                f"{100 * r['saturated_fraction_first_10s']:.0f} % of them, |theta(0)| {r['theta0_norm']:.2f} m/s",
                flush=True,
            )
    return out


def best_linear_gain(sc, seed: int, evals: int) -> dict:
    M = sc.nominal.mass_matrix
    K0 = -0.5 * M  # the learned-feedback split's prior, irl-no-learning's law
    calls = []

    def J2(x):
        m = run_metrics(rollout(fixed_linear_law(sc, x.reshape(3, 3)), sc, seed=seed))
        value = m["J2"] if not m["diverged"] else 1e12
        calls.append(value)
        return value

    t0 = time.perf_counter()
    prior = J2(K0.ravel())
    options = {"maxfev": evals, "xatol": 1e-3, "fatol": 1e-3, "adaptive": True}
    res = minimize(J2, K0.ravel(), method="Nelder-Mead", options=options)
    best = float(res.fun)
    no_learning = _no_learning_J2(sc, seed)
    out = {
        "scenario": sc.name,
        "seed": seed,
        "J2_prior_gain": prior,
        "J2_irl_no_learning": no_learning,
        "J2_best_linear_gain": best,
        "improvement_over_no_learning": 1.0 - best / no_learning,
        "best_K": res.x.reshape(3, 3).tolist(),
        "prior_K": K0.tolist(),
        "evaluations": len(calls),
        "wall_time_s": time.perf_counter() - t0,
    }
    print(
        f"{sc.name:24s} best linear v = K theta: J2 {best:.1f} vs irl-no-learning {no_learning:.1f} "
        f"({100 * out['improvement_over_no_learning']:.1f} % lower; the issue's target is 20 %), "
        f"{len(calls)} episodes",
        flush=True,
    )
    return out


def dob_smc_gains(sc, seed: int) -> dict:
    no_learning = _no_learning_J2(sc, seed)
    rows = []
    for g1 in (1.0, 2.0, 2.9, 4.0, 6.0):
        for k in (1.0, 2.2, 4.0, 8.0, 16.0):
            for k0 in (10.0, 30.0, 60.0):
                gains = DOBSMCGains.matched(sc, theta_gain=k, observer_gain=k0, gamma1=g1)
                m = run_metrics(rollout(DOBSMC(sc, gains), sc, seed=seed))
                row = {"gamma1": g1, "theta_gain": k, "observer_gain": k0, "J2": m["J2"], "diverged": m["diverged"]}
                rows.append({**row, "rmse_position_after_30s": m["rmse_position_after_30s"]})
    ok = [r for r in rows if not r["diverged"]]
    best = min(ok, key=lambda r: r["J2"])
    out = {
        "scenario": sc.name,
        "seed": seed,
        "J2_irl_no_learning": no_learning,
        "rows": rows,
        "best": best,
        "J2_range": [min(r["J2"] for r in ok), max(r["J2"] for r in ok)],
        "improvement_over_no_learning": 1.0 - best["J2"] / no_learning,
    }
    gain = out["improvement_over_no_learning"]
    print(
        f"{sc.name:24s} DOB-SMC over {len(rows)} gain sets: J2 {out['J2_range'][0]:.0f}-{out['J2_range'][1]:.0f} "
        f"vs irl-no-learning {no_learning:.0f} (best {100 * abs(gain):.1f} % {'below' if gain > 0 else 'above'} it: "
        f"Gamma1 {best['gamma1']}, K {best['theta_gain']} M, K0 {best['observer_gain']})",
        flush=True,
    )
    return out


def scenario_gamma1(seed: int) -> list:
    base = yaml.safe_load(load_scenario("paper").to_yaml())
    rows = []
    for g1 in (0.5, 1.0, 1.5, 2.0, 2.9, 4.0):
        sc = load_scenario({**base, "gamma1": g1, "name": f"paper (Gamma1 {g1})"})
        m = run_metrics(rollout(make_controller("irl-no-learning", sc), sc, seed=seed))
        rows.append({"gamma1": g1, "J2": m["J2"], "rmse_position_after_30s": m["rmse_position_after_30s"]})
        print(
            f"scenario Gamma1 {g1:3.1f}: irl-no-learning J2 {m['J2']:7.0f}, position RMSE after 30 s "
            f"{1000 * m['rmse_position_after_30s']:.1f} mm",
            flush=True,
        )
    return rows


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", default="results/bench_j2_structure.json")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--evals", type=int, default=300, help="episodes per Nelder-Mead search")
    add_sections_argument(p, SECTIONS)


def run(args: argparse.Namespace) -> int:
    out = Path(args.out)
    result = previous_result(out, args.sections, SECTIONS)
    if result.get("seed", args.seed) != args.seed:
        print(
            f"error: {out} holds sections of seed {result['seed']}, not {args.seed}: give another --out",
            file=sys.stderr,
        )
        return 2
    t0 = time.perf_counter()
    result.update(machine=machine(), seed=args.seed)
    starts = (load_scenario("paper"), on_reference("paper"))
    if "structure" in args.sections:
        result["structure"] = structure(args.seed)
    if "best_linear_gain" in args.sections:
        result["best_linear_gain"] = [best_linear_gain(sc, args.seed, args.evals) for sc in starts]
    if "dob_smc_gains" in args.sections:
        result["dob_smc_gains"] = [dob_smc_gains(sc, args.seed) for sc in starts]
    if "scenario_gamma1" in args.sections:
        result["scenario_gamma1"] = scenario_gamma1(args.seed)
    result["wall_time_s"] = time.perf_counter() - t0
    write_json(out, result)
    print(f"wrote {out}")
    return 0

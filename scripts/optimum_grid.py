"""The regret grid: every controller's J2 beside the perfect-knowledge optimum of the same episode.

For each scenario and seed the oracle (:func:`stackelberg_irl.experiments.optimum.optimum`: the true plant,
the seed's realized disturbances, the leader's limits, forces piecewise constant on 0.1 s) gives
``J2_optimal``; each controller runs the same episodes (its seeds as one batch of ``rollouts``) and gets
``regret = J2 / J2_optimal - 1``. Per scenario and controller the JSON holds the per-seed numbers and
their mean with a percentile-bootstrap 95 % CI (the benchmark's :func:`bootstrap_ci`), beside the steady
state after 30 s (position RMSE, J2 per second, RMS applied force per axis:
:func:`~stackelberg_irl.experiments.optimum.steady_state`); the optimum's own come from its replay through
the simulator. PPO and SAC are the leaders shipped for the built-in, also on its variants (``--exact``,
``--on-reference``). The property the tests check on 1 s episodes is checked here on the whole grid: no
controller's J2 is below the optimum's (a run that diverged ended early and is left out). The exit
status is 1 when it is violated.

    python scripts/optimum_grid.py --json optimum_grid.json                 # built-ins x seeds 0-9
    python scripts/optimum_grid.py --scenarios paper --seeds 0 --exact --json paper_exact.json

Solves are cached (``usv-stackelberg optimum``'s cache): a second run only re-evaluates the controllers.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np
from tqdm import tqdm

from stackelberg_irl.experiments.benchmark.stats import bootstrap_ci
from stackelberg_irl.experiments.controllers import REGISTRY, make_controller
from stackelberg_irl.experiments.evaluation import parse_seeds
from stackelberg_irl.experiments.optimum import optimum, regret, replay, started_on_reference, steady_state
from usv_envs.files import machine, write_json
from usv_envs.rollout import METRIC_KEYS, rollouts, run_metrics
from usv_envs.scenario import BUILTIN_SCENARIOS, load_scenario

KEYS = ("J2", "regret", "rmse_position_after_30s", "J2_rate_after_30s")
STEADY = ("rmse_position_after_30s", "J2_rate_after_30s", "rms_force_after_30s")


def _run(traj: dict, seed: int, J2_optimal: float) -> dict:
    m = run_metrics(traj)
    dt = float(traj["t"][1] - traj["t"][0])
    pos = np.hypot(traj["e"][:, 0], traj["e"][:, 1])
    steady = steady_state(dt, traj["r2"][1:], pos, traj["tau"][1:])
    run = {"seed": seed, "diverged": m["diverged"], "J2": m["J2"], "J2_optimal": J2_optimal}
    run["regret"] = None if m["diverged"] else regret(m["J2"], J2_optimal)
    return run | steady


def _stats(values) -> dict | None:
    v = [float(x) for x in values if x is not None]
    if not v:
        return None
    lo, hi = bootstrap_ci(v)
    return {"mean": float(np.mean(v)), "ci95": [lo, hi], "n": len(v)}


def scenario_grid(name: str, seeds: list[int], controllers: list[str], *, exact: bool, on_reference: bool) -> dict:
    """One scenario's optimum and controllers over ``seeds`` (module docstring)."""
    sc = base = load_scenario(name)
    if exact:
        sc = sc.without_randomization()
    if on_reference:
        sc = started_on_reference(sc)
    t0 = time.perf_counter()
    opts = [optimum(sc, s) for s in tqdm(seeds, desc=f"optimum {sc.name}", unit="seed", leave=False)]
    reps = [replay(o, sc) for o in opts]
    out = {
        "optimum": {
            "runs": [
                {
                    "seed": o.seed,
                    "J2_optimal": o.J2_optimal,
                    "replay_J2": r["J2"],
                    "iterations": o.iterations,
                    "solve_s": o.solve_s,
                    **{k: r[k] for k in STEADY},
                }
                for o, r in zip(opts, reps)
            ],
            "J2": _stats(o.J2_optimal for o in opts),
            "rmse_position_after_30s": _stats(r["rmse_position_after_30s"] for r in reps),
            "J2_rate_after_30s": _stats(r["J2_rate_after_30s"] for r in reps),
            "wall_s": time.perf_counter() - t0,
        },
        "controllers": {},
        "violations": [],
    }
    for name_c in tqdm(controllers, desc=f"controllers on {sc.name}", leave=False):
        spec = REGISTRY[name_c]  # a model-free leader: the one shipped for the built-in (on its variants too)
        model = spec.shipped_model(base) if spec.needs_model and base.name in BUILTIN_SCENARIOS else None
        try:
            controller = make_controller(name_c, sc, model)
        except ValueError as err:  # e.g. nmpc-oracle on a scenario whose future it cannot know
            out["controllers"][name_c] = {"refused": str(err)}
            continue
        trajs = rollouts(controller, sc, seeds, record=METRIC_KEYS)
        runs = [_run(traj, s, o.J2_optimal) for traj, s, o in zip(trajs, seeds, opts)]
        out["controllers"][name_c] = {
            "runs": runs,
            "diverged": sum(r["diverged"] for r in runs),
            **{k: _stats(r[k] for r in runs if not r["diverged"]) for k in KEYS},
        }
        out["violations"] += [
            {"controller": name_c, "seed": r["seed"], "J2": r["J2"], "J2_optimal": r["J2_optimal"]}
            for r in runs
            if not r["diverged"] and r["J2"] < r["J2_optimal"] * (1.0 - 1e-9)
        ]
    return out


def _cell(s: dict | None, fmt: str) -> str:
    if s is None:
        return "-"
    lo, hi = s["ci95"]
    return f"{s['mean']:{fmt}} [{lo:{fmt}}, {hi:{fmt}}]"


def markdown(grid: dict) -> str:
    """A table per scenario: J2, regret and position RMSE after 30 s, mean [95 % CI] over the seeds."""
    lines = []
    for name, g in grid["scenarios"].items():
        lines += [
            f"### {name}",
            "",
            "| controller | J2 | regret | position RMSE after 30 s (m) | J2 per s after 30 s | diverged |",
            "|---|---|---|---|---|---|",
        ]
        o = g["optimum"]
        lines.append(
            f"| optimum | {_cell(o['J2'], '.1f')} | 0 | {_cell(o['rmse_position_after_30s'], '.3f')} | "
            f"{_cell(o['J2_rate_after_30s'], '.2f')} | 0 |"
        )
        for c, s in g["controllers"].items():
            if "refused" in s:
                lines.append(f"| {c} | refused: {s['refused']} | | | | |")
                continue
            lines.append(
                f"| {c} | {_cell(s['J2'], '.1f')} | {_cell(s['regret'], '.3f')} | "
                f"{_cell(s['rmse_position_after_30s'], '.3f')} | {_cell(s['J2_rate_after_30s'], '.2f')} | "
                f"{s['diverged']} of {len(s['runs'])} |"
            )
        lines.append("")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scenarios", default=",".join(sorted(BUILTIN_SCENARIOS)), help="comma-separated")
    p.add_argument("--seeds", default="0-9")
    p.add_argument(
        "--controllers",
        default=None,
        help="comma-separated (default: every registered controller; 'none': the optimum alone)",
    )
    p.add_argument("--exact", action="store_true", help="randomization off (the paper's exact experiment)")
    p.add_argument("--on-reference", action="store_true", help="start the vessel on its reference")
    p.add_argument("--json", required=True)
    p.add_argument("--markdown", help="also write the tables here")
    args = p.parse_args(argv)
    seeds = parse_seeds(args.seeds)
    if args.controllers == "none":  # the optimum alone
        controllers = []
    else:
        controllers = args.controllers.split(",") if args.controllers else sorted(REGISTRY)
    grid = {
        "command": " ".join(["python", "scripts/optimum_grid.py", *(sys.argv[1:] if argv is None else argv)]),
        "machine": machine(),
        "seeds": seeds,
        "interval": 0.1,
        "scenarios": {},
    }
    for name in args.scenarios.split(","):
        grid["scenarios"][name] = scenario_grid(
            name, seeds, controllers, exact=args.exact, on_reference=args.on_reference
        )
    write_json(args.json, grid)
    text = markdown(grid)
    if args.markdown:
        from usv_envs.files import atomic_write_text

        atomic_write_text(args.markdown, text)
    print(text)
    bad = [v | {"scenario": n} for n, g in grid["scenarios"].items() for v in g["violations"]]
    for v in bad:
        print(f"VIOLATION: {v}", file=sys.stderr)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())

"""The ``usv-stackelberg`` command line.

Commands:
    scenarios [NAME]          list the built-in scenarios, or print one as YAML
    simulate                  run one controller for one episode; write CSV, JSON and a plot
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
from pathlib import Path

import numpy as np

CONTROLLERS = ("dob-smc", "zero")


def _controller(name: str, scenario):
    if name == "dob-smc":
        from baselines import DOBSMC

        return DOBSMC(scenario)
    if name == "zero":
        return lambda obs: np.zeros(3)
    raise ValueError(f"--controller must be one of {list(CONTROLLERS)}, got {name!r}")


def cmd_scenarios(args: argparse.Namespace) -> int:
    from usv_envs import BUILTIN_SCENARIOS, load_scenario

    if args.name is None:
        for name in BUILTIN_SCENARIOS:
            sc = load_scenario(name)
            kinds = ", ".join(d["type"] for d in sc.disturbances) or "no external disturbance"
            print(f"{name:8s} {sc.horizon:6.1f} s  vessel damping {sc.vessel.damping_name:11s} {kinds}")
        return 0
    print(load_scenario(args.name).to_yaml(), end="")
    return 0


def cmd_simulate(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from usv_envs import load_scenario
    from usv_envs.rollout import rollout, tracking_metrics

    sc = load_scenario(args.scenario)
    controller = _controller(args.controller, sc)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    with tqdm(total=1, desc=f"{sc.name} / {args.controller} / seed {args.seed}", unit="episode") as bar:
        traj = rollout(controller, sc, seed=args.seed)
        bar.update(1)
    metrics = tracking_metrics(traj)
    metrics["rmse_position_after_10s"] = tracking_metrics(traj, after=10.0)["rmse_position"]
    summary = {"controller": args.controller, "scenario": sc.name, "seed": args.seed, **metrics}
    (out / "metrics.json").write_text(json.dumps(summary, indent=2) + "\n")
    with open(out / "trajectory.csv", "w", newline="") as f:
        w = csv.writer(f)
        cols = ["eta", "eta_ref", "nu", "e", "theta", "tau", "tau_env"]
        w.writerow(["t"] + [f"{c}_{i}" for c in cols for i in range(3)])
        for k in range(len(traj["t"])):
            w.writerow([f"{traj['t'][k]:.4f}"] + [f"{traj[c][k, i]:.6g}" for c in cols for i in range(3)])
    _plot(traj, sc, args.controller, out / "trajectory.png")
    print(json.dumps(summary, indent=2))
    return 0


def _plot(traj, sc, label, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5))
    ax = axes[0]
    ax.plot(traj["eta_ref"][:, 0], traj["eta_ref"][:, 1], "k--", label="reference")
    ax.plot(traj["eta"][:, 0], traj["eta"][:, 1], label=label)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_aspect("equal")
    ax.legend()
    ax.set_title(f"scenario {sc.name}")
    ax = axes[1]
    t = traj["t"]
    for i, name in enumerate(("e_x (m)", "e_y (m)", "e_psi (rad)")):
        ax.plot(t, traj["e"][:, i], label=name)
    ax.set_xlabel("t (s)")
    ax.legend()
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="usv-stackelberg", description=__doc__, formatter_class=argparse.RawTextHelpFormatter
    )
    sub = p.add_subparsers(dest="command", required=True)
    s = sub.add_parser("scenarios", help="list built-in scenarios or print one as YAML")
    s.add_argument("name", nargs="?", help="built-in name or YAML path")
    s.set_defaults(func=cmd_scenarios)
    s = sub.add_parser("simulate", help="run one controller for one episode")
    s.add_argument("--scenario", default="paper", help="built-in name or YAML path (default: paper)")
    s.add_argument("--controller", default="dob-smc", choices=CONTROLLERS, help="controller (default: dob-smc)")
    s.add_argument("--seed", type=int, default=0, help="environment seed (default: 0)")
    s.add_argument("--out", default="results/simulate", help="output folder (default: results/simulate)")
    s.set_defaults(func=cmd_simulate)
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except ValueError as err:
        print(f"usv-stackelberg: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())

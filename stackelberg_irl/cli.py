"""The ``usv-stackelberg`` command line.

Commands:
    reproduce-paper   the paper's simulation: online IRL vs DOB-SMC, figures 2-6 and metrics
    train irl|ppo|sac online IRL over episodes, or an SB3 leader; logs and checkpoints
    evaluate          any controller on any scenario and seeds, metrics as JSON
    benchmark         controllers x scenarios x seeds (local or Ray): results.json, report.md, plots
    sweep ppo|sac     hyperparameter / seed sweep of an SB3 leader (local pool or Ray Tune)
    simulate          one controller for one episode: CSV, JSON and a plot
    scenarios [NAME]  list the built-in scenarios, or print one as YAML

Errors in the input are one line on stderr and exit status 2.
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
import time
from pathlib import Path

import numpy as np

from usv_envs._files import atomic_write_text

from .evaluation import CONTROLLERS, evaluate, make_controller, parse_seeds, run_metrics

SIMULATE_CONTROLLERS = (*CONTROLLERS, "zero")


def _bar(total: int, desc: str):
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit="step", unit_scale=True, mininterval=0.5, file=sys.stderr)


# ---------------------------------------------------------------------- scenarios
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


# ---------------------------------------------------------------------- simulate
def cmd_simulate(args: argparse.Namespace) -> int:
    from usv_envs import load_scenario
    from usv_envs.rollout import rollout

    sc = load_scenario(args.scenario)
    if args.controller == "zero":
        controller = lambda obs: np.zeros(3)  # noqa: E731
    else:
        controller = make_controller(args.controller, sc, args.model)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    with _bar(sc.horizon_steps, f"{sc.name} / {args.controller} / seed {args.seed}") as bar:
        traj = rollout(controller, sc, seed=args.seed, on_step=lambda: bar.update(1))
    summary = {"controller": args.controller, "scenario": sc.name, "seed": args.seed, **run_metrics(traj)}
    atomic_write_text(out / "metrics.json", json.dumps(summary, indent=2) + "\n")
    _write_trajectory_csv(traj, out / "trajectory.csv")
    _plot_single(traj, sc, args.controller, out / "trajectory.png")
    print(json.dumps(summary, indent=2))
    return 0


def _write_trajectory_csv(traj, path: Path) -> None:
    cols = ["eta", "eta_ref", "nu", "e", "theta", "tau", "tau_env"]
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["t"] + [f"{c}_{i}" for c in cols for i in range(3)])
        for k in range(len(traj["t"])):
            w.writerow([f"{traj['t'][k]:.4f}"] + [f"{traj[c][k, i]:.6g}" for c in cols for i in range(3)])


def _plot_single(traj, sc, label, path: Path) -> None:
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
    for i, name in enumerate(("e_x (m)", "e_y (m)", "e_psi (rad)")):
        ax.plot(traj["t"], traj["e"][:, i], label=name)
    ax.set_xlabel("t (s)")
    ax.legend()
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


# ---------------------------------------------------------------------- reproduce-paper
_MD_ROWS = (
    ("rmse_position", "position RMSE (m)"),
    ("rmse_position_after_10s", "position RMSE after 10 s (m)"),
    ("rmse_heading", "heading RMSE (rad)"),
    ("iae", "IAE of the position error (m s)"),
    ("max_position_error", "maximum position error (m)"),
    ("control_energy", "control energy, integral of |tau|^2 (N^2 s)"),
    ("saturation_fraction", "fraction of steps saturated"),
    ("diverged", "diverged"),
)


def metrics_markdown(metrics: dict, notes: list[str]) -> str:
    names = list(metrics)
    lines = ["| metric | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
    for key, label in _MD_ROWS:
        cells = []
        for n in names:
            v = metrics[n][key]
            cells.append("n/a" if v is None else str(v).lower() if isinstance(v, bool) else f"{v:.4g}")
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n\n" + "\n".join(f"- {n}" for n in notes) + "\n"


def cmd_reproduce_paper(args: argparse.Namespace) -> int:
    from baselines import DOBSMC
    from usv_envs import load_scenario
    from usv_envs.rollout import rollout

    from .plots import paper_figures
    from .usv import IRLController, USVIRLConfig

    sc = load_scenario("paper")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    irl = IRLController(sc, record=True)
    dob = DOBSMC(sc)
    # ablation: the same controller with its actor-critic learning off (zero weights): what the
    # known value part and the identifier do alone
    frozen = IRLController(sc, USVIRLConfig(learning=False))
    trajs, metrics, wall = {}, {}, {}
    for name, ctrl in (("irl", irl), ("dob-smc", dob), ("irl-no-learning", frozen)):
        ctrl.reset()
        t0 = time.perf_counter()
        with _bar(sc.horizon_steps, f"paper / {name}") as bar:
            trajs[name] = rollout(ctrl, sc, seed=args.seed, on_step=lambda: bar.update(1))
        wall[name] = time.perf_counter() - t0
        metrics[name] = run_metrics(trajs[name])
    figures = paper_figures({k: trajs[k] for k in ("irl", "dob-smc")}, irl.history, out)
    result = {
        "scenario": "paper",
        "seed": args.seed,
        **metrics,
        "settings": {
            "irl": {"config": irl.config.__dict__, "wall_time_s": wall["irl"]},
            "dob-smc": {"gains": dob.gains.__dict__, "wall_time_s": wall["dob-smc"]},
        },
    }
    atomic_write_text(out / "metrics.json", json.dumps(result, indent=2, default=float) + "\n")
    notes = [
        "Paper scenario as reconstructed in method.md section 7 (plant damping = the paper's Delta, "
        "nominal model M and C only, actuator limits 20 N, 20 N, 10 N m), seed "
        f"{args.seed}; command: usv-stackelberg reproduce-paper --out {args.out}.",
        "IRL: online from zero weights, leader mode "
        f"{irl.config.leader}, paper gains k1c=0.94, k1a=0.53, k2c=0.81, k2a=0.62, Gamma1=2.9, "
        f"Gamma_theta=2.2; identifier gain {irl.config.identifier_gain} (reconstructed).",
        "DOB-SMC: method.md section 6 gains (Gamma1=0.5, K=(2,2,1), eps=(0.3,0.3,0.1), phi=0.05, K0=10).",
        "irl-no-learning: the IRL controller with its actor-critic learning off (zero weights), i.e. the "
        "known value part (backstepping on the identified dynamics) and the identifier alone. Compare it "
        "with irl to see what the learned residual contributes on this scenario.",
    ]
    md = "# Paper reproduction: metrics\n\n" + metrics_markdown(metrics, notes)
    atomic_write_text(out / "metrics.md", md)
    print(md)
    print("wrote " + ", ".join(str(p) for p in [*figures, out / "metrics.json", out / "metrics.md"]))
    return 0


# ---------------------------------------------------------------------- train
def cmd_train(args: argparse.Namespace) -> int:
    if args.algo in ("ppo", "sac"):
        return _train_sb3(args)
    if args.algo != "irl":
        raise ValueError(f"train: algorithm must be one of irl, ppo, sac, got {args.algo!r}")
    if args.steps is not None or args.follower != "none" or args.hyperparams is not None:
        raise ValueError("train irl: --steps, --follower and --hyperparams are for ppo and sac; use --episodes")
    from usv_envs import load_scenario
    from usv_envs.rollout import rollout

    from .usv import IRLController, USVIRLConfig

    sc = load_scenario(args.scenario)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if args.episodes < 1:
        raise ValueError(f"--episodes must be >= 1, got {args.episodes}")
    start = 0
    if args.resume:
        ctrl = IRLController.load(args.resume, learning=True, scenario=sc)
        meta = _checkpoint_meta(args.resume)
        if meta.get("seed") != args.seed:
            raise ValueError(f"--resume {args.resume} was trained with --seed {meta.get('seed')}, not {args.seed}")
        start = int(meta["episode"]) + 1
    else:
        ctrl = IRLController(sc, USVIRLConfig(leader=args.leader))
    run_name = f"{sc.name}__irl__{args.seed}__{time.strftime('%Y%m%d-%H%M%S')}"
    atomic_write_text(
        out / "config.json",
        json.dumps({"scenario": sc.config, "irl": ctrl.config.__dict__, "seed": args.seed}, indent=2) + "\n",
    )
    csv_path = out / "progress.csv"
    new_csv = not csv_path.exists() or start == 0
    from torch.utils.tensorboard import SummaryWriter

    writer = SummaryWriter(log_dir=str(out / "tensorboard" / run_name))
    with open(csv_path, "w" if new_csv else "a", newline="") as f:
        w = csv.writer(f)
        if new_csv:
            w.writerow(["episode", "env_seed", *_TRAIN_COLS])
        total = (args.episodes - start) * sc.horizon_steps
        with _bar(max(total, 0), f"train irl on {sc.name}") as bar:
            for ep in range(start, args.episodes):
                ctrl.reset()
                traj = rollout(ctrl, sc, seed=args.seed + ep, on_step=lambda: bar.update(1))
                ctrl.end_episode()
                m = run_metrics(traj)
                norms = {k: float(getattr(ctrl.learner, k).norm()) for k in ("W1c", "W1a", "W2c", "W2a")}
                row = {**m, **{f"norm_{k}": v for k, v in norms.items()}}
                w.writerow([ep, args.seed + ep, *("" if row[c] is None else row[c] for c in _TRAIN_COLS)])
                f.flush()
                for k, v in row.items():
                    if v is not None:
                        writer.add_scalar(f"train/{k}", float(v), ep)
                ctrl.save(out / "checkpoints" / f"episode_{ep:04d}.pt", extra={"episode": ep, "seed": args.seed})
                ctrl.save(out / "last.pt", extra={"episode": ep, "seed": args.seed})
    writer.close()
    ctrl.save(out / "model.pt", extra={"episode": args.episodes - 1, "seed": args.seed})
    print(f"wrote {out / 'model.pt'}, {csv_path}, checkpoints in {out / 'checkpoints'}")
    return 0


def _train_sb3(args: argparse.Namespace) -> int:
    from baselines.sb3_leaders import load_hyperparams, train_sb3

    if args.resume:
        raise ValueError(f"train {args.algo}: --resume is for irl (SB3 checkpoints are in OUT/checkpoints)")
    hp = load_hyperparams(args.algo, args.hyperparams)
    steps = int(args.steps if args.steps is not None else hp.get("n_timesteps", 100_000))
    with _bar(steps, f"train {args.algo} on {args.scenario} ({args.follower} follower)") as bar:
        train_sb3(args.algo, args.scenario, seed=args.seed, steps=steps, out=args.out, follower=args.follower,
                  hyperparams=hp, on_steps=bar.update, eval_every=args.eval_every)  # fmt: skip
    print(f"wrote {Path(args.out) / 'model'} (policy.pt, normalization.npz, config.json)")
    return 0


_TRAIN_COLS = (
    "rmse_position", "rmse_position_after_10s", "rmse_heading", "iae", "max_position_error", "control_energy",
    "saturation_fraction", "diverged", "norm_W1c", "norm_W1a", "norm_W2c", "norm_W2a",
)  # fmt: skip


def _checkpoint_meta(path) -> dict:
    from .usv import FORMAT, FORMAT_VERSION, safe_torch_load

    extra = safe_torch_load(path, FORMAT, FORMAT_VERSION).get("extra")
    if not isinstance(extra, dict) or "episode" not in extra:
        raise ValueError(f"{path}: not a training checkpoint (no episode number)")
    return extra


# ---------------------------------------------------------------------- evaluate
def cmd_evaluate(args: argparse.Namespace) -> int:
    from usv_envs import load_scenario

    sc = load_scenario(args.scenario)
    seeds = parse_seeds(args.seeds)
    if args.model is not None and not Path(args.model).exists():
        raise ValueError(f"--model {args.model}: no such file")
    controller = make_controller(args.controller, sc, args.model)
    with _bar(len(seeds) * sc.horizon_steps, f"evaluate {args.controller} on {sc.name}") as bar:
        result = evaluate(controller, sc, seeds, on_step=lambda: bar.update(1))
    result["controller"] = args.controller
    result["model"] = args.model
    text = json.dumps(result, indent=2)
    if args.json:
        atomic_write_text(args.json, text + "\n")
    print(text)
    return 0


# ---------------------------------------------------------------------- benchmark
def cmd_benchmark(args: argparse.Namespace) -> int:
    from .benchmark import make_cells, run_benchmark, write_benchmark

    if not args.target > 0:
        raise ValueError(f"--target must be > 0, got {args.target}")

    models = {}
    for item in args.model or []:
        name, sep, path = item.partition("=")
        if not sep or not path:
            raise ValueError(f"--model must look like ppo=PATH, got {item!r}")
        if not Path(path).exists():
            raise ValueError(f"--model {item}: no such file or folder")
        models[name] = path
    controllers = [c.strip() for c in args.controllers.split(",") if c.strip()]
    scenarios = [s.strip() for s in args.scenarios.split(",") if s.strip()]
    if args.adversary_steps < 0:
        raise ValueError(f"--adversary-steps must be >= 0, got {args.adversary_steps}")
    cells = make_cells(controllers, scenarios, parse_seeds(args.seeds), models, args.mismatch, args.adversary_steps)
    t0 = time.perf_counter()
    from tqdm import tqdm

    with tqdm(total=len(cells), desc=f"benchmark ({args.executor})", unit="run", file=sys.stderr) as bar:
        results = run_benchmark(cells, args.executor, args.workers, args.address, on_result=lambda: bar.update(1))
    wall = time.perf_counter() - t0
    command = "usv-stackelberg " + " ".join(sys.argv[1:]) if sys.argv[0].endswith("usv-stackelberg") else ""
    command = (
        command
        or f"usv-stackelberg benchmark --controllers {args.controllers} --scenarios {args.scenarios} "
        f"--seeds {args.seeds}"
        + (" --mismatch" if args.mismatch else "")
    )
    settings = {"executor": args.executor, "workers": args.workers, "cells": len(cells), "wall_time_s": wall}
    efficiency = None
    if args.sample_efficiency:
        from .benchmark import sample_efficiency

        efficiency = sample_efficiency(controllers, models, args.target, seed=min(parse_seeds(args.seeds)))
    paths = write_benchmark(results, args.out, command, settings, efficiency)
    print((Path(args.out) / "report.md").read_text())
    print("wrote " + ", ".join(str(p) for p in paths))
    return 0


# ---------------------------------------------------------------------- sweep
def cmd_sweep(args: argparse.Namespace) -> int:
    from baselines.sb3_leaders import load_hyperparams
    from baselines.sweep import execute_sweep, plan_sweep, write_sweep

    if args.space is not None and not Path(args.space).exists():
        raise ValueError(f"--space {args.space}: no such file")
    hp = load_hyperparams(args.algo, args.hyperparams)
    plan = plan_sweep(
        args.algo, args.scenario, args.space, args.samples, args.steps, args.sample_seed, parse_seeds(args.seeds),
        parse_seeds(args.eval_seeds), args.eval_every, hp, args.executor, args.scheduler, args.address, args.out,
        args.keep_models,
    )  # fmt: skip
    from tqdm import tqdm

    t0 = time.perf_counter()
    desc = f"sweep {args.algo} ({args.executor})"
    with tqdm(total=len(plan.trials), desc=desc, unit="trial", file=sys.stderr) as bar:
        sweep = execute_sweep(plan, args.workers, on_result=lambda: bar.update(1))
    sweep["settings"]["wall_time_s"] = time.perf_counter() - t0
    command = "usv-stackelberg " + " ".join(sys.argv[1:]) if sys.argv[0].endswith("usv-stackelberg") else ""
    paths = write_sweep(sweep, args.out, command)
    print((Path(args.out) / "report.md").read_text())
    print("wrote " + ", ".join(str(p) for p in paths))
    return 0


# ---------------------------------------------------------------------- parser
def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="usv-stackelberg", description=__doc__, formatter_class=argparse.RawTextHelpFormatter
    )
    sub = p.add_subparsers(dest="command", required=True)

    s = sub.add_parser("reproduce-paper", help="the paper's simulation: IRL vs DOB-SMC, figures 2-6, metrics")
    s.add_argument("--out", default="results/paper", help="output folder (default: results/paper)")
    s.add_argument("--seed", type=int, default=0, help="environment seed (default: 0)")
    s.set_defaults(func=cmd_reproduce_paper)

    s = sub.add_parser("train", help="train a controller: irl (episodes of online learning), ppo or sac")
    s.add_argument("algo", help="irl, ppo or sac")
    s.add_argument("--scenario", default="paper", help="built-in name or YAML path (default: paper)")
    s.add_argument("--seed", type=int, default=0, help="seed; irl episode i runs env seed SEED+i (default: 0)")
    s.add_argument("--episodes", type=int, default=5, help="irl: number of episodes (default: 5)")
    s.add_argument("--leader", choices=("stackelberg", "nash"), default="stackelberg", help="irl: leader mode")
    s.add_argument("--resume", help="irl: continue from a checkpoint written by an earlier run")
    s.add_argument("--steps", type=int, help="ppo/sac: env steps (default: the hyperparameter file's n_timesteps)")
    s.add_argument("--follower", choices=("none", "fixed", "adversarial"), default="none",
                   help="ppo/sac: the follower during training (default: none)")  # fmt: skip
    s.add_argument("--hyperparams", help="ppo/sac: an rl-zoo3 style YAML file (default: the shipped one)")
    s.add_argument("--eval-every", type=int, default=0,
                   help="ppo/sac: evaluate every N steps and save the learning curve (default: 0, off)")  # fmt: skip
    s.add_argument("--out", default="runs/train", help="output folder (default: runs/train)")
    s.set_defaults(func=cmd_train)

    s = sub.add_parser("evaluate", help="evaluate a controller on a scenario and seeds")
    s.add_argument("--controller", required=True, choices=CONTROLLERS, help=", ".join(CONTROLLERS))
    s.add_argument("--model", help="a saved controller (without it: IRL learns online from scratch, ppo/sac use "
                   "the leader shipped for a built-in scenario)")  # fmt: skip
    s.add_argument("--scenario", default="paper", help="built-in name or YAML path (default: paper)")
    s.add_argument("--seeds", default="0", help="'0,1,2' or a range '0-9' (default: 0)")
    s.add_argument("--json", help="write the result to this file")
    s.set_defaults(func=cmd_evaluate)

    s = sub.add_parser("benchmark", help="controllers x scenarios x seeds: results.json, report.md, plots")
    s.add_argument("--controllers", default="irl,dob-smc,ppo,sac",
                   help="comma list of " + ", ".join(CONTROLLERS) + " (default: all)")  # fmt: skip
    s.add_argument("--scenarios", default="paper,waves,current,gusts", help="comma list of names or YAML paths")
    s.add_argument("--seeds", default="0-9", help="'0,1,2' or a range '0-9' (default: 0-9)")
    s.add_argument("--model", action="append",
                   help="NAME=PATH of a trained model (default for ppo/sac: the leader shipped for a built-in "
                   "scenario)")  # fmt: skip
    s.add_argument("--mismatch", action="store_true", help="also run the plant with mass and damping +-20 %%")
    s.add_argument("--adversary-steps", type=int, default=0,
                   help="train a PPO worst-case follower this long against each leader (default: 0, off)")  # fmt: skip
    s.add_argument("--sample-efficiency", action="store_true",
                   help="also report the env steps each controller needs to reach --target on paper")  # fmt: skip
    s.add_argument("--target", type=float, default=0.1, help="position-RMSE target in m (default: 0.1)")
    s.add_argument("--executor", choices=("local", "ray"), default="local", help="process pool or Ray tasks")
    s.add_argument("--address", help="Ray cluster address (default: start a local one)")
    s.add_argument("--workers", type=int, help="parallel runs (default: the number of CPUs)")
    s.add_argument("--out", default="results/benchmark", help="output folder (default: results/benchmark)")
    s.set_defaults(func=cmd_benchmark)

    s = sub.add_parser("sweep", help="hyperparameter / seed sweep of a PPO or SAC leader (local or Ray Tune)")
    s.add_argument("algo", choices=("ppo", "sac"), help="ppo or sac")
    s.add_argument("--scenario", default="paper", help="built-in name or YAML path (default: paper)")
    s.add_argument("--space", help="search space YAML (default: baselines/hyperparams/ALGO_space.yml)")
    s.add_argument("--samples", type=int, default=8,
                   help="configurations drawn from the space; 0: base hyperparameters only (default: 8)")  # fmt: skip
    s.add_argument("--sample-seed", type=int, default=0, help="seed of the configuration draw (default: 0)")
    s.add_argument("--hyperparams", help="base rl-zoo3 style YAML file (default: the shipped one)")
    s.add_argument("--steps", type=int, help="env steps per trial (default: the base file's n_timesteps)")
    s.add_argument("--seeds", default="0", help="training seeds of every configuration (default: 0)")
    s.add_argument("--eval-seeds", default="1000-1002", help="evaluation seeds (default: 1000-1002)")
    s.add_argument("--eval-every", type=int, default=0,
                   help="intermediate evaluation every N steps (needed by --scheduler asha; default: 0)")  # fmt: skip
    s.add_argument("--executor", choices=("local", "ray"), default="local", help="process pool or Ray Tune")
    s.add_argument("--scheduler", choices=("fifo", "asha"), default="fifo",
                   help="Ray Tune trial scheduler; asha stops poor trials early (default: fifo)")  # fmt: skip
    s.add_argument("--address", help="Ray cluster address (default: start a local one)")
    s.add_argument("--workers", type=int, help="parallel trials (default: the number of CPUs)")
    s.add_argument("--keep-models", action="store_true", help="keep every trial's model in OUT/trials/")
    s.add_argument("--out", default="results/sweep", help="output folder (default: results/sweep)")
    s.set_defaults(func=cmd_sweep)

    s = sub.add_parser("simulate", help="run one controller for one episode")
    s.add_argument("--scenario", default="paper", help="built-in name or YAML path (default: paper)")
    s.add_argument("--controller", default="dob-smc", choices=SIMULATE_CONTROLLERS, help="(default: dob-smc)")
    s.add_argument("--model", help="a saved controller")
    s.add_argument("--seed", type=int, default=0, help="environment seed (default: 0)")
    s.add_argument("--out", default="results/simulate", help="output folder (default: results/simulate)")
    s.set_defaults(func=cmd_simulate)

    s = sub.add_parser("scenarios", help="list built-in scenarios or print one as YAML")
    s.add_argument("name", nargs="?", help="built-in name or YAML path")
    s.set_defaults(func=cmd_scenarios)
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

"""The one-shot commands: ``reproduce-paper``, ``evaluate``, ``simulate`` and ``scenarios``."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from .choices import COMPUTE_MODES, CONTROLLERS
from .common import NONNEG, SCENARIO_HELP, bar, controller_help, print_result, runs_table, step_bars
from .optimum import add_scenario_variants, scenario_variant

__all__ = ["add_evaluate", "add_reproduce_paper", "add_scenarios", "add_simulate"]


# what evaluate prints per run (the JSON of --json has every metric)
EVALUATE_COLUMNS = {
    "seed": "seed",
    "J2": "J2",
    "J2_optimal": "J2_optimal",
    "regret": "regret",
    "rmse_position_after_30s": "RMSE after 30 s [m]",
    "settling_time": "settling [s]",
    "saturation_fraction": "saturated (fraction)",
    "diverged": "diverged",
}


def cmd_scenarios(args: argparse.Namespace) -> int:
    from usv_envs.describe import annotated_yaml, describe_builtins

    print(describe_builtins() if args.name is None else annotated_yaml(args.name), end="")
    return 0


def cmd_simulate(args: argparse.Namespace) -> int:
    from usv_envs.scenario import load_scenario

    from ..experiments.controllers import resolve
    from ..experiments.simulate import simulate

    sc = load_scenario(args.scenario)
    if args.controller != "zero":
        resolve(args.controller)  # a bad name is an error before the run's progress bar
    with bar(sc.horizon_steps, f"{sc.name} / {args.controller} / seed {args.seed}") as b:
        summary = simulate(
            args.controller, sc, seed=args.seed, model=args.model, out=args.out, on_step=lambda: b.update(1)
        )
    print(runs_table([summary], EVALUATE_COLUMNS))
    out = Path(args.out)
    print("wrote " + ", ".join(str(out / f) for f in ("trajectory.csv", "metrics.json", "trajectory.png")))
    return 0


def cmd_reproduce_paper(args: argparse.Namespace) -> int:
    from ..experiments.paper import reproduce_paper

    progress, bars = step_bars()
    try:
        md, paths = reproduce_paper(args.out, args.seed, progress)
    finally:
        for b in bars:
            b.close()
    print(md)
    print("wrote " + ", ".join(str(p) for p in paths))
    return 0


def cmd_evaluate(args: argparse.Namespace) -> int:
    from usv_envs.files import atomic_write_text

    from ..experiments.controllers import make_controller
    from ..experiments.evaluation import evaluate, parse_seeds
    from ..experiments.optimum import add_regret

    sc = scenario_variant(args)
    seeds = parse_seeds(args.seeds)
    if args.model is not None and not Path(args.model).exists():
        raise ValueError(f"--model {args.model}: no such file")
    controller = make_controller(args.controller, sc, args.model)
    with bar(
        sc.horizon_steps,
        f"evaluate {args.controller} on {sc.name} ({len(seeds)} seed{'s' if len(seeds) > 1 else ''}, batched)",
    ) as b:
        result = evaluate(controller, sc, seeds, on_step=lambda: b.update(1), compute=args.compute_time)
    if args.regret:
        with bar(len(seeds), f"optimum of {sc.name} per seed (cached after the first solve)", unit="seed") as b:
            add_regret(result, sc, on_seed=lambda: b.update(1))
    result["controller"] = args.controller
    result["model"] = args.model
    if args.json:
        atomic_write_text(args.json, json.dumps(result, indent=2) + "\n")
    print_result(runs_table(result["runs"], EVALUATE_COLUMNS), args.json)
    return 0


def add_reproduce_paper(sub) -> None:
    s = sub.add_parser(
        "reproduce-paper",
        help="the paper's simulation: IRL vs DOB-SMC, figures 2-6, metrics",
        description="Runs the online IRL leader, DOB-SMC with the reconstructed comparison gains and with matched "
        "ones, the learning ablation and the other leader modes on the paper's exact experiment, and the episode's "
        "perfect-knowledge optimum "
        "(cached after the first run). Writes into --out: fig2_trajectories.png, fig3_errors.png, fig4_weights.png, "
        "fig5_identifier.png, fig6_inputs.png, metrics.json (every metric, the settings, the optimum) and "
        "metrics.md (the metric x controller table, the notes, a caption per figure).",
    )
    s.add_argument("--out", default="results/paper", help="output folder (default: results/paper)")
    s.add_argument("--seed", type=NONNEG, default=0, help="environment seed (default: 0)")
    s.set_defaults(func=cmd_reproduce_paper)


def add_evaluate(sub) -> None:
    s = sub.add_parser("evaluate", help="evaluate a controller on a scenario and seeds")
    s.add_argument("--controller", required=True, help=controller_help(CONTROLLERS))
    s.add_argument(
        "--model",
        help="a saved controller (without it: IRL learns online from its prior, ppo/sac use the leader shipped "
        "for a built-in scenario)",
    )
    s.add_argument("--scenario", default="paper", help=SCENARIO_HELP)
    s.add_argument("--seeds", default="0", help="'0,1,2' or a range '0-9' (default: 0)")
    add_scenario_variants(s)
    s.add_argument(
        "--regret",
        action="store_true",
        help="add each run's J2_optimal (the perfect-knowledge optimum, usv-stackelberg optimum) and regret = "
        "J2 / J2_optimal - 1",
    )
    s.add_argument("--json", help="write the result to this file")
    s.add_argument(
        "--compute-time",
        choices=COMPUTE_MODES,
        default="first",
        help="which runs carry the controller's compute_ms_per_step and compute_ms_per_update (one vessel, "
        "its act timed step by step in a separate pass after a warm-up episode; wall-clock): the first "
        "seed's (default), every seed's, or none",
    )
    s.set_defaults(func=cmd_evaluate)


def add_simulate(sub) -> None:
    s = sub.add_parser("simulate", help="run one controller for one episode")
    s.add_argument("--scenario", default="paper", help=SCENARIO_HELP)
    s.add_argument(
        "--controller",
        default="dob-smc",
        help=f"{controller_help(CONTROLLERS)}; or zero (no leader force) (default: dob-smc)",
    )
    s.add_argument("--model", help="a saved controller")
    s.add_argument("--seed", type=NONNEG, default=0, help="environment seed (default: 0)")
    s.add_argument("--out", default="results/simulate", help="output folder (default: results/simulate)")
    s.set_defaults(func=cmd_simulate)


def add_scenarios(sub) -> None:
    s = sub.add_parser("scenarios", help="list built-in scenarios or print one as YAML")
    s.add_argument("name", nargs="?", help="built-in name or YAML path")
    s.set_defaults(func=cmd_scenarios)

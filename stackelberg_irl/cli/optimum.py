"""The ``optimum`` command: the perfect-knowledge optimum of J2 for a scenario's seeds, as JSON."""

from __future__ import annotations

import argparse
import json

from .choices import CONTROLLERS
from .common import SCENARIO_HELP, bar, print_result, runs_table

__all__ = ["add_optimum", "add_scenario_variants", "scenario_variant"]


def add_scenario_variants(s: argparse.ArgumentParser) -> None:
    """``--no-randomize`` and ``--on-reference``: the variants of a scenario the oracle's checks use."""
    s.add_argument(
        "--no-randomize",
        action="store_true",
        help="the scenario with its randomize section off (--scenario paper --no-randomize: the paper's exact "
        "experiment)",
    )
    s.add_argument(
        "--on-reference",
        action="store_true",
        help="start the vessel on its reference (eta = eta_d(0), nu = nu_d(0); the initial spread and time offset off)",
    )


def scenario_variant(args: argparse.Namespace):
    from usv_envs.scenario import load_scenario

    from ..experiments.optimum import started_on_reference

    sc = load_scenario(args.scenario)
    if args.no_randomize:
        sc = sc.without_randomization()
    return started_on_reference(sc) if args.on_reference else sc


def cmd_optimum(args: argparse.Namespace) -> int:
    from usv_envs.files import atomic_write_text

    from ..experiments.evaluation import parse_seeds, summarize
    from ..experiments.optimum import optimum
    from ..experiments.optimum.problem import check_interval

    sc = scenario_variant(args)
    seeds = parse_seeds(args.seeds)
    check_interval(sc.dt, sc.horizon_steps, args.interval)  # before the progress bar: a one-line error
    runs = []
    with bar(len(seeds), f"optimum of {sc.name} ({len(seeds)} seeds, IPOPT)", unit="seed") as b:
        for seed in seeds:
            opt = optimum(sc, seed, interval=args.interval, warm_start=args.warm_start, cache=not args.no_cache)
            runs.append(opt.record())
            b.update(1)
    keys = ("J2_optimal", "iterations", "solve_s")
    result = {"scenario": sc.name, "interval": args.interval, "runs": runs, "summary": summarize(runs, keys=keys)}
    if args.json:
        atomic_write_text(args.json, json.dumps(result, indent=2) + "\n")
    columns = {"seed": "seed", "J2_optimal": "J2_optimal", "status": "status", "iterations": "iterations"}
    columns.update(solve_s="solve [s]", cached="cached")
    print_result(runs_table(runs, columns), args.json)
    return 0


def _interval(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number of seconds, got {text!r}") from None
    if not value > 0:
        raise argparse.ArgumentTypeError(f"expected a positive number of seconds, got {text!r}")
    return value


def add_optimum(sub) -> None:
    s = sub.add_parser(
        "optimum",
        help="the perfect-knowledge optimum of J2 per seed (CasADi + IPOPT; cached on disk)",
        description="The minimum of the leader's J2 over the episode given the true plant, the true initial state "
        "and the realized disturbances of each seed (hindsight; sensors ignored), the actuator limits and thrusters "
        "respected; forces piecewise constant on --interval s; no terminal cost. Results are cached by the "
        "scenario's content, seed, horizon and interval ($USV_STACKELBERG_CACHE, else ~/.cache/usv-stackelberg).",
    )
    s.add_argument("--scenario", default="paper", help=SCENARIO_HELP)
    s.add_argument("--seeds", default="0", help="'0,1,2' or a range '0-9' (default: 0)")
    add_scenario_variants(s)
    s.add_argument("--interval", type=_interval, default=0.1, help="s between force changes (default: 0.1)")
    s.add_argument(
        "--warm-start", default="dob-smc", choices=CONTROLLERS, help="the controller whose run starts the solver"
    )
    s.add_argument("--no-cache", action="store_true", help="solve even when the cache has the result (not stored)")
    s.add_argument("--json", help="write the result to this file")
    s.set_defaults(func=cmd_optimum)

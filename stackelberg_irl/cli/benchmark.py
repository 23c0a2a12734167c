"""``usv-stackelberg benchmark``: controllers x scenarios x seeds (local or Ray), results.json, report.md,
plots; SIGINT or SIGTERM keeps the finished cells (``--resume`` completes them)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .choices import ADVERSARY_OBJECTIVES, CONTROLLERS, EXECUTORS
from .common import (
    NONNEG,
    add_pool_options,
    add_resume,
    bar,
    command_line,
    controller_help,
    print_report,
    same_names,
    sigterm_interrupts,
)

__all__ = ["add_benchmark"]

# the options that are BenchmarkSpec fields of the same name
SAME_NAMES = (
    "out mismatch adversary_steps adversary_objective executor workers address sample_efficiency target resume "
    "compute_time regret"
).split()


def _models(items: list[str] | None) -> dict[str, str]:
    models = {}
    for item in items or []:
        name, sep, path = item.partition("=")
        if not sep or not path:
            raise ValueError(f"--model must look like ppo=PATH, got {item!r}")
        if not Path(path).exists():
            raise ValueError(f"--model {item}: no such file or folder")
        models[name] = path
    return models


def _names(text: str) -> list[str]:
    return [c.strip() for c in text.split(",") if c.strip()]


def cmd_benchmark(args: argparse.Namespace) -> int:
    from ..experiments.benchmark import BenchmarkInterrupted, BenchmarkSpec, benchmark
    from ..experiments.evaluation import parse_seeds

    for flag, text in (("--controllers", args.controllers), ("--scenarios", args.scenarios)):
        if not _names(text):
            raise ValueError(f"{flag} must name at least one, got {text!r}")
    parse_seeds(args.seeds)  # checked before any work
    command = command_line() or (
        f"usv-stackelberg benchmark --controllers {args.controllers} --scenarios {args.scenarios} --seeds {args.seeds}"
        + (" --mismatch" if args.mismatch else "")
        + (" --compute-time" if args.compute_time else "")
        + (" --regret" if args.regret else "")
    )
    bars = []

    def on_cells(n: int):
        bars.append(bar(n, f"benchmark ({args.executor})", unit="run"))
        return lambda: bars[-1].update(1)

    stop_state = {"status": 130}
    try:
        with sigterm_interrupts() as stop_state:
            spec = BenchmarkSpec(
                controllers=_names(args.controllers),
                scenarios=_names(args.scenarios),
                seeds=parse_seeds(args.seeds),
                models=_models(args.model),
                command=command,
                **same_names(args, SAME_NAMES),
            )
            paths = benchmark(spec, on_cells=on_cells)
    except BenchmarkInterrupted as stop:
        for b in bars:
            b.close()
        print(f"usv-stackelberg: {stop}", file=sys.stderr)
        return stop_state["status"]
    finally:
        for b in bars:
            b.close()
    print_report(Path(args.out) / "report.md", paths)
    return 0


def add_benchmark(sub) -> None:
    s = sub.add_parser("benchmark", help="controllers x scenarios x seeds: results.json, report.md, plots")
    s.add_argument(
        "--controllers",
        default="irl,dob-smc,ppo,sac",
        help=f"comma list, each {controller_help(CONTROLLERS)} (default: irl,dob-smc,ppo,sac)",
    )
    s.add_argument(
        "--scenarios",
        default="paper,waves,current,gusts",
        help="comma list of names or YAML paths (default: paper,waves,current,gusts)",
    )
    s.add_argument("--seeds", default="0-9", help="'0,1,2' or a range '0-9' (default: 0-9)")
    s.add_argument(
        "--model",
        action="append",
        help="NAME=PATH of a trained model (default for ppo/sac: the leader shipped for a built-in scenario)",
    )
    s.add_argument("--mismatch", action="store_true", help="also run the plant with mass and damping +-20 %%")
    adversary = "train a PPO worst-case follower this long against each leader (default: 0, off)"
    s.add_argument("--adversary-steps", type=NONNEG, default=0, help=adversary)
    s.add_argument(
        "--adversary-objective",
        choices=ADVERSARY_OBJECTIVES,
        default="leader-cost",
        help="what that follower maximizes: the leader's cost J2 (default) or minimizes its own r1 "
        "(follower-cost, the paper's follower)",
    )
    s.add_argument(
        "--sample-efficiency",
        action="store_true",
        help="also report the env steps each controller needs to reach --target on paper",
    )
    s.add_argument("--target", type=float, default=0.1, help="position-RMSE target in m (default: 0.1)")
    s.add_argument(
        "--compute-time",
        action="store_true",
        help="also time each controller on the first seed of each cell (compute_ms_per_step, compute_ms_per_update: "
        "one vessel, its act step by step after a warm-up episode; wall-clock, so use few --workers)",
    )
    s.add_argument(
        "--regret",
        action="store_true",
        help="also each run's regret to its episode's perfect-knowledge optimum (J2 / J2_optimal - 1; the optimum "
        "solved once per scenario, variant and seed, then read from its cache: usv-stackelberg optimum)",
    )
    s.add_argument("--executor", choices=EXECUTORS, default="local", help="process pool or Ray tasks")
    add_pool_options(s, "runs")
    s.add_argument("--out", default="results/benchmark", help="output folder (default: results/benchmark)")
    add_resume(s, "run of the same grid", "cells in OUT/cells")
    s.set_defaults(func=cmd_benchmark)

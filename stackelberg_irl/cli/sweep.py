"""``usv-stackelberg sweep NAME``: a hyperparameter or seed sweep of an SB3 leader, or a configuration
sweep of a controller that needs no offline training, in a local pool or on Ray Tune."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .choices import EXECUTORS, SB3_LEADERS, SCHEDULERS, SWEEP_OBJECTIVES, SWEEPABLE
from .common import (
    NONNEG,
    POSITIVE,
    SCENARIO_HELP,
    add_pool_options,
    add_resume,
    bar,
    command_line,
    one_of,
    print_report,
    same_names,
    sigterm_interrupts,
)

__all__ = ["add_sweep"]

# the options that are SweepSpec fields of the same name
SAME_NAMES = "algo scenario space samples steps eval_every executor scheduler address out keep_models objective".split()


def _sweep_base(args: argparse.Namespace):
    """The base hyperparameters of an SB3 sweep; a configurable controller has none (``--hyperparams`` is
    then an error)."""
    from baselines.sb3 import load_hyperparams

    from ..experiments.sweep import sweep_target, untrained

    if untrained(args.algo):
        return None if args.hyperparams is None else {"--hyperparams": args.hyperparams}
    return load_hyperparams(sweep_target(args.algo).sb3_algorithm, args.hyperparams)


def cmd_sweep(args: argparse.Namespace) -> int:
    from ..experiments.evaluation import parse_seeds
    from ..experiments.sweep import SweepInterrupted, SweepSpec, execute_sweep, plan_sweep, write_sweep

    if args.space is not None and not Path(args.space).exists():
        raise ValueError(f"--space {args.space}: no such file")
    spec = SweepSpec(
        seed=args.sample_seed,
        train_seeds=parse_seeds(args.seeds),
        eval_seeds=parse_seeds(args.eval_seeds),
        hyperparams=_sweep_base(args),
        **same_names(args, SAME_NAMES),
    )
    plan = plan_sweep(spec)
    with bar(len(plan.trials), f"sweep {args.algo} ({args.executor})", unit="trial") as b, sigterm_interrupts() as st:
        try:
            sweep = execute_sweep(plan, workers=args.workers, on_result=lambda: b.update(1), resume=args.resume)
        except SweepInterrupted as stop:
            b.close()
            print(f"usv-stackelberg: {stop}", file=sys.stderr)
            return st["status"]
    paths = write_sweep(sweep, args.out, command_line())
    print_report(Path(args.out) / "report.md", paths)
    return 0


def add_sweep(sub) -> None:
    names = SWEEPABLE
    leaders = [n.upper() for n in names if n in SB3_LEADERS]
    configurable = [n.upper() for n in names if n not in SB3_LEADERS]
    s = sub.add_parser(
        "sweep",
        help=f"hyperparameter / seed sweep of a {' or '.join(leaders)} leader, configuration sweep of "
        f"{' or '.join(configurable)} (local or Ray Tune)",
    )
    s.add_argument("algo", choices=names, help=one_of(names))
    s.add_argument("--scenario", default="paper", help=SCENARIO_HELP)
    s.add_argument("--space", help="search space YAML (default: baselines/hyperparams/ALGO_space.yml)")
    samples = "configurations drawn from the space; 0: base hyperparameters only (default: 8)"
    s.add_argument("--samples", type=NONNEG, default=8, help=samples)
    s.add_argument("--sample-seed", type=NONNEG, default=0, help="seed of the configuration draw (default: 0)")
    s.add_argument("--hyperparams", help="base rl-zoo3 style YAML file (default: the shipped one)")
    s.add_argument("--steps", type=POSITIVE, help="env steps per trial (default: the base file's n_timesteps)")
    s.add_argument("--seeds", default="0", help="training seeds of every configuration (default: 0)")
    s.add_argument("--eval-seeds", default="1000-1002", help="evaluation seeds (default: 1000-1002)")
    every = "intermediate evaluation every N steps (needed by --scheduler asha; default: 0)"
    s.add_argument("--eval-every", type=NONNEG, default=0, help=every)
    s.add_argument("--executor", choices=EXECUTORS, default="local", help="process pool or Ray Tune")
    s.add_argument(
        "--scheduler",
        choices=SCHEDULERS,
        default="fifo",
        help="Ray Tune trial scheduler; asha stops poor trials early (default: fifo)",
    )
    add_pool_options(s, "trials")
    s.add_argument("--keep-models", action="store_true", help="keep every trial's model in OUT/trials/")
    add_resume(s, "local sweep of the same plan", "trials in OUT/done")
    s.add_argument(
        "--objective",
        choices=SWEEP_OBJECTIVES,
        default="rmse",
        help="what a configuration minimizes on the evaluation seeds: position RMSE after 10 s, or the leader's "
        "game cost J2 (default: rmse)",
    )
    s.add_argument("--out", default="results/sweep", help="output folder (default: results/sweep)")
    s.set_defaults(func=cmd_sweep)

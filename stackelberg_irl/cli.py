"""The ``usv-stackelberg`` command line.

Commands:
    reproduce-paper   the paper's simulation: online IRL vs DOB-SMC, figures 2-6 and metrics
    train irl|ppo|sac online IRL over episodes, or an SB3 leader; logs and checkpoints
    evaluate          any controller on any scenario and seeds, metrics as JSON
    benchmark         controllers x scenarios x seeds (local or Ray): results.json, report.md, plots
    sweep ALGO        hyperparameter / seed sweep of a PPO or SAC leader, configuration sweep of DOB-SMC or IRL
    simulate          one controller for one episode: CSV, JSON and a plot
    scenarios [NAME]  list the built-in scenarios, or print one as YAML

Errors in the input are one line on stderr and exit status 2. This module parses
arguments and calls the library (:mod:`stackelberg_irl.experiments`, :mod:`stackelberg_irl.training`,
:mod:`baselines.sb3_leaders`); nothing else.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import sys
from contextlib import contextmanager
from pathlib import Path

from tqdm import tqdm

from baselines.sb3_leaders import load_hyperparams
from usv_envs import __version__
from usv_envs.files import atomic_write_text
from usv_envs.scenario import BUILTIN_SCENARIOS, describe_builtins, load_scenario
from usv_envs.seeds import training_seed

from .experiments.adversarial import ADVERSARY_OBJECTIVES
from .experiments.benchmark import BenchmarkInterrupted, benchmark
from .experiments.controllers import CONTROLLERS, make_controller
from .experiments.evaluation import evaluate, parse_seeds
from .experiments.model_free import FOLLOWERS, train_model_free
from .experiments.paper import reproduce_paper
from .experiments.simulate import SIMULATE_CONTROLLERS, simulate
from .experiments.sweep import SweepInterrupted, execute_sweep, plan_sweep, write_sweep
from .experiments.training import train_irl
from .learner import LEADER_MODES
from .vessel import VALUE_SPLITS


def _bar(total: int, desc: str, unit: str = "step") -> tqdm:
    return tqdm(total=total, desc=desc, unit=unit, unit_scale=unit == "step", mininterval=0.5, file=sys.stderr)


def _command() -> str:
    """The command line as typed, for the reports (empty when not run as ``usv-stackelberg``)."""
    return "usv-stackelberg " + " ".join(sys.argv[1:]) if sys.argv[0].endswith("usv-stackelberg") else ""


def _step_bars():
    """A ``progress(label, steps)`` factory of per-step callbacks, and the bars to close."""
    bars: list[tqdm] = []

    def progress(label: str, steps: int):
        if bars:
            bars[-1].close()  # one bar at a time
        bars.append(_bar(steps, label))
        return lambda: bars[-1].update(1)

    return progress, bars


# ---------------------------------------------------------------------- commands
def cmd_scenarios(args: argparse.Namespace) -> int:
    print(describe_builtins() if args.name is None else load_scenario(args.name).to_yaml(), end="")
    return 0


def cmd_simulate(args: argparse.Namespace) -> int:
    sc = load_scenario(args.scenario)
    with _bar(sc.horizon_steps, f"{sc.name} / {args.controller} / seed {args.seed}") as bar:
        summary = simulate(args.controller, sc, args.seed, args.model, args.out, on_step=lambda: bar.update(1))
    print(json.dumps(summary, indent=2))
    return 0


def cmd_reproduce_paper(args: argparse.Namespace) -> int:
    progress, bars = _step_bars()
    try:
        md, paths = reproduce_paper(args.out, args.seed, progress)
    finally:
        for b in bars:
            b.close()
    print(md)
    print("wrote " + ", ".join(str(p) for p in paths))
    return 0


def cmd_train(args: argparse.Namespace) -> int:
    if args.algo == "irl":
        sc = load_scenario(args.scenario)
        training_seed(args.seed, args.episodes - 1)  # the episodes' env seeds exist: checked before any work
        with _bar(args.episodes * sc.horizon_steps, f"train irl on {sc.name}") as bar:
            train_irl(sc, args.episodes, args.seed, args.out, args.leader, args.resume, on_step=lambda: bar.update(1),
                      probing=args.probing, value_split=args.value_split, average=args.average)  # fmt: skip
        out = Path(args.out)
        print(f"wrote {out / 'model.pt'}, {out / 'progress.csv'}, checkpoints in {out / 'checkpoints'}")
        return 0
    hp = load_hyperparams(args.algo, args.hyperparams)
    if args.resume is not None and not (Path(args.resume) / "state.json").is_file():
        raise ValueError(f"--resume {args.resume}: not a training state folder (no state.json; it is "
                         f"OUT/checkpoints/last of an earlier run)")  # fmt: skip
    steps = int(args.steps if args.steps is not None else hp.get("n_timesteps", 100_000))
    with _bar(steps, f"train {args.algo} on {args.scenario} ({args.follower} follower)") as bar:
        train_model_free(args.algo, args.scenario, follower=args.follower, seed=args.seed, steps=steps, out=args.out,
                         hyperparams=hp, on_steps=bar.update, eval_every=args.eval_every,
                         resume=args.resume)  # fmt: skip
    print(f"wrote {Path(args.out) / 'model'} (policy.pt, normalization.npz, config.json)")
    return 0


def cmd_evaluate(args: argparse.Namespace) -> int:
    sc = load_scenario(args.scenario)
    seeds = parse_seeds(args.seeds)
    if args.model is not None and not Path(args.model).exists():
        raise ValueError(f"--model {args.model}: no such file")
    controller = make_controller(args.controller, sc, args.model)
    with _bar(sc.horizon_steps, f"evaluate {args.controller} on {sc.name} ({len(seeds)} seeds, batched)") as bar:
        result = evaluate(controller, sc, seeds, on_step=lambda: bar.update(1))
    result["controller"] = args.controller
    result["model"] = args.model
    text = json.dumps(result, indent=2)
    if args.json:
        atomic_write_text(args.json, text + "\n")
    print(text)
    return 0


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


@contextmanager
def _sigterm_interrupts():
    """Within: SIGTERM stops a long job as SIGINT does (its finished parts are kept). Yields a dict whose
    ``"status"`` is the exit status of such a stop: 130 (SIGINT) or 143 (SIGTERM), the shells' 128 + N."""
    state = {"status": 130}

    def on_term(signum, frame):
        state["status"] = 143
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, on_term)
    try:
        yield state
    finally:
        signal.signal(signal.SIGTERM, previous)


def cmd_benchmark(args: argparse.Namespace) -> int:
    for flag, text in (("--controllers", args.controllers), ("--scenarios", args.scenarios)):
        if not [c for c in text.split(",") if c.strip()]:
            raise ValueError(f"{flag} must name at least one, got {text!r}")
    parse_seeds(args.seeds)  # checked before any work
    command = _command() or (
        f"usv-stackelberg benchmark --controllers {args.controllers} --scenarios {args.scenarios} --seeds {args.seeds}"
        + (" --mismatch" if args.mismatch else "")
    )
    bars: list[tqdm] = []

    def on_cells(n: int):
        bars.append(_bar(n, f"benchmark ({args.executor})", unit="run"))
        return lambda: bars[-1].update(1)

    stop_state = {"status": 130}
    try:
        with _sigterm_interrupts() as stop_state:
            paths = benchmark(
                [c.strip() for c in args.controllers.split(",") if c.strip()],
                [s.strip() for s in args.scenarios.split(",") if s.strip()],
                parse_seeds(args.seeds), args.out, _models(args.model), args.mismatch, args.adversary_steps,
                args.executor, args.workers, args.address, args.sample_efficiency, args.target, command, on_cells,
                args.adversary_objective, resume=args.resume,
            )  # fmt: skip
    except BenchmarkInterrupted as stop:
        for b in bars:
            b.close()
        print(f"usv-stackelberg: {stop}", file=sys.stderr)
        return stop_state["status"]
    finally:
        for b in bars:
            b.close()
    print((Path(args.out) / "report.md").read_text())
    print("wrote " + ", ".join(str(p) for p in paths))
    return 0


def _sweep_base(args: argparse.Namespace):
    """The base hyperparameters of an SB3 sweep; DOB-SMC and IRL have none (``--hyperparams`` is then an error)."""
    if args.algo in ("dob-smc", "irl"):
        return None if args.hyperparams is None else {"--hyperparams": args.hyperparams}
    return load_hyperparams(args.algo, args.hyperparams)


def cmd_sweep(args: argparse.Namespace) -> int:
    if args.space is not None and not Path(args.space).exists():
        raise ValueError(f"--space {args.space}: no such file")
    plan = plan_sweep(
        args.algo, args.scenario, args.space, args.samples, args.steps, args.sample_seed, parse_seeds(args.seeds),
        parse_seeds(args.eval_seeds), args.eval_every, _sweep_base(args), args.executor,
        args.scheduler, args.address, args.out, args.keep_models, args.objective,
    )  # fmt: skip
    with _bar(len(plan.trials), f"sweep {args.algo} ({args.executor})", unit="trial") as bar, \
            _sigterm_interrupts() as stop_state:  # fmt: skip
        try:
            sweep = execute_sweep(plan, args.workers, on_result=lambda: bar.update(1), resume=args.resume)
        except SweepInterrupted as stop:
            bar.close()
            print(f"usv-stackelberg: {stop}", file=sys.stderr)
            return stop_state["status"]
    paths = write_sweep(sweep, args.out, _command())
    print((Path(args.out) / "report.md").read_text())
    print("wrote " + ", ".join(str(p) for p in paths))
    return 0


# ---------------------------------------------------------------------- parser
def _count(low: int):
    """An argparse type: an int >= ``low`` (a named one-line error otherwise)."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer >= {low}, got {text!r}") from None
        if value < low:
            raise argparse.ArgumentTypeError(f"expected an integer >= {low}, got {value}")
        return value

    return parse


NONNEG, POSITIVE = _count(0), _count(1)


def _writable(path: Path, flag: str) -> None:
    """``path`` can be created or written: its first existing ancestor is a writable folder."""
    parent = path
    while not parent.exists():
        parent = parent.parent
    if parent != path and not parent.is_dir():
        raise ValueError(f"{flag} {path}: {parent} is a file, not a folder")
    if not os.access(parent if parent != path else path, os.W_OK):
        raise ValueError(f"{flag} {path}: not writable")


def check_outputs(args: argparse.Namespace) -> None:
    """The output paths, checked before any work starts: ``--out`` a folder (or creatable), ``--json`` a file."""
    out = getattr(args, "out", None)
    if out is not None:
        path = Path(out)
        if path.exists() and not path.is_dir():
            raise ValueError(f"--out {out}: is a file, not a folder")
        _writable(path, "--out")
    js = getattr(args, "json", None)
    if js is not None:
        path = Path(js)
        if path.is_dir():
            raise ValueError(f"--json {js}: is a folder, not a file")
        _writable(path.parent, "--json")


class _Parser(argparse.ArgumentParser):
    """argparse with its usage errors as the CLI's one-line errors (exit status 2, no usage dump)."""

    def error(self, message: str):
        where = self.prog.removeprefix("usv-stackelberg").strip()  # the subcommand, if any
        raise ValueError(f"{where}: {message}" if where else message)


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="usv-stackelberg", description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = p.add_subparsers(dest="command", required=True)
    scenario_help = f"built-in name ({', '.join(BUILTIN_SCENARIOS)}) or YAML path (default: paper)"

    s = sub.add_parser("reproduce-paper", help="the paper's simulation: IRL vs DOB-SMC, figures 2-6, metrics")
    s.add_argument("--out", default="results/paper", help="output folder (default: results/paper)")
    s.add_argument("--seed", type=NONNEG, default=0, help="environment seed (default: 0)")
    s.set_defaults(func=cmd_reproduce_paper)

    s = sub.add_parser("train", help="train a controller: irl (episodes of online learning), ppo or sac")
    algos = s.add_subparsers(dest="algo", required=True, metavar="{irl,ppo,sac}")
    t = algos.add_parser("irl", help="episodes of online IRL learning; progress CSV, TensorBoard, checkpoints")
    t.add_argument("--scenario", default="paper", help=scenario_help)
    t.add_argument("--seed", type=NONNEG, default=0,
                   help="seed; episode i runs env seed 1,000,000 + 100,000 SEED + i (default: 0)")  # fmt: skip
    t.add_argument("--episodes", type=POSITIVE, default=5, help="number of episodes (default: 5)")
    t.add_argument("--leader", choices=LEADER_MODES, default="stackelberg", help="leader mode (default: stackelberg)")
    t.add_argument("--probing", type=float, default=0.0,
                   help="exploration amplitude in N of the training episodes (default: 0)")  # fmt: skip
    t.add_argument("--value-split", choices=VALUE_SPLITS, default="learned-feedback",
                   help="the leader's value decomposition (default: learned-feedback)")  # fmt: skip
    t.add_argument("--average", action="store_true",
                   help="start each episode from the running average of the episodes' final weights "
                   "(a decreasing step 1/(k+1): the weights settle as episodes accumulate)")  # fmt: skip
    t.add_argument("--resume", help="continue from a checkpoint written by an earlier run")
    t.add_argument("--out", default="runs/train", help="output folder (default: runs/train)")
    t.set_defaults(func=cmd_train)
    for algo in ("ppo", "sac"):
        t = algos.add_parser(algo, help=f"a Stable-Baselines3 {algo.upper()} leader; TensorBoard, checkpoints")
        t.add_argument("--scenario", default="paper", help=scenario_help)
        t.add_argument("--seed", type=NONNEG, default=0,
                       help="seed; the training envs run env seeds from 1,000,000 + 100,000 SEED "
                            "(default: 0)")  # fmt: skip
        t.add_argument("--steps", type=POSITIVE, help="env steps (default: the hyperparameter file's n_timesteps)")
        t.add_argument("--follower", choices=FOLLOWERS, default="none", help="the follower during training "
                       "(default: none)")  # fmt: skip
        t.add_argument("--hyperparams", help="an rl-zoo3 style YAML file (default: the shipped one)")
        t.add_argument("--eval-every", type=NONNEG, default=0,
                       help="evaluate every N steps: the learning curve in config.json and TensorBoard "
                            "(default: 0)")  # fmt: skip
        t.add_argument("--resume", help="continue from OUT/checkpoints/last of an earlier run (a continuation, "
                       "not bit-identical: the envs restart, SAC's buffer refills)")  # fmt: skip
        t.add_argument("--out", default="runs/train", help="output folder (default: runs/train)")
        t.set_defaults(func=cmd_train)

    s = sub.add_parser("evaluate", help="evaluate a controller on a scenario and seeds")
    s.add_argument("--controller", required=True, choices=CONTROLLERS, help=", ".join(CONTROLLERS))
    s.add_argument("--model", help="a saved controller (without it: IRL learns online from its prior, ppo/sac use "
                   "the leader shipped for a built-in scenario)")  # fmt: skip
    s.add_argument("--scenario", default="paper", help=scenario_help)
    s.add_argument("--seeds", default="0", help="'0,1,2' or a range '0-9' (default: 0)")
    s.add_argument("--json", help="write the result to this file")
    s.set_defaults(func=cmd_evaluate)

    s = sub.add_parser("benchmark", help="controllers x scenarios x seeds: results.json, report.md, plots")
    s.add_argument("--controllers", default="irl,dob-smc,ppo,sac",
                   help="comma list of " + ", ".join(CONTROLLERS) + " (default: irl,dob-smc,ppo,sac)")  # fmt: skip
    s.add_argument("--scenarios", default="paper,waves,current,gusts", help="comma list of names or YAML paths")
    s.add_argument("--seeds", default="0-9", help="'0,1,2' or a range '0-9' (default: 0-9)")
    s.add_argument("--model", action="append",
                   help="NAME=PATH of a trained model (default for ppo/sac: the leader shipped for a built-in "
                   "scenario)")  # fmt: skip
    s.add_argument("--mismatch", action="store_true", help="also run the plant with mass and damping +-20 %%")
    s.add_argument("--adversary-steps", type=NONNEG, default=0,
                   help="train a PPO worst-case follower this long against each leader (default: 0, off)")  # fmt: skip
    s.add_argument("--adversary-objective", choices=ADVERSARY_OBJECTIVES, default="leader-cost",
                   help="what that follower maximizes: the leader's cost J2 (default) or minimizes its own r1 "
                   "(follower-cost, the paper's follower)")  # fmt: skip
    s.add_argument("--sample-efficiency", action="store_true",
                   help="also report the env steps each controller needs to reach --target on paper")  # fmt: skip
    s.add_argument("--target", type=float, default=0.1, help="position-RMSE target in m (default: 0.1)")
    s.add_argument("--executor", choices=("local", "ray"), default="local", help="process pool or Ray tasks")
    s.add_argument("--address", help="Ray cluster address (default: start a local one)")
    s.add_argument("--workers", type=POSITIVE, help="parallel runs (default: the number of CPUs)")
    s.add_argument("--out", default="results/benchmark", help="output folder (default: results/benchmark)")
    s.add_argument("--resume", action="store_true",
                   help="continue an interrupted run of the same grid into the same --out (its finished cells "
                   "in OUT/cells are kept)")  # fmt: skip
    s.set_defaults(func=cmd_benchmark)

    s = sub.add_parser("sweep", help="hyperparameter / seed sweep of a PPO or SAC leader, configuration sweep of "
                                     "DOB-SMC or IRL (local or Ray Tune)")  # fmt: skip
    s.add_argument("algo", choices=("ppo", "sac", "dob-smc", "irl"), help="ppo, sac, dob-smc or irl")
    s.add_argument("--scenario", default="paper", help=scenario_help)
    s.add_argument("--space", help="search space YAML (default: baselines/hyperparams/ALGO_space.yml)")
    s.add_argument("--samples", type=NONNEG, default=8,
                   help="configurations drawn from the space; 0: base hyperparameters only (default: 8)")  # fmt: skip
    s.add_argument("--sample-seed", type=NONNEG, default=0, help="seed of the configuration draw (default: 0)")
    s.add_argument("--hyperparams", help="base rl-zoo3 style YAML file (default: the shipped one)")
    s.add_argument("--steps", type=POSITIVE, help="env steps per trial (default: the base file's n_timesteps)")
    s.add_argument("--seeds", default="0", help="training seeds of every configuration (default: 0)")
    s.add_argument("--eval-seeds", default="1000-1002", help="evaluation seeds (default: 1000-1002)")
    s.add_argument("--eval-every", type=NONNEG, default=0,
                   help="intermediate evaluation every N steps (needed by --scheduler asha; default: 0)")  # fmt: skip
    s.add_argument("--executor", choices=("local", "ray"), default="local", help="process pool or Ray Tune")
    s.add_argument("--scheduler", choices=("fifo", "asha"), default="fifo",
                   help="Ray Tune trial scheduler; asha stops poor trials early (default: fifo)")  # fmt: skip
    s.add_argument("--address", help="Ray cluster address (default: start a local one)")
    s.add_argument("--workers", type=POSITIVE, help="parallel trials (default: the number of CPUs)")
    s.add_argument("--keep-models", action="store_true", help="keep every trial's model in OUT/trials/")
    s.add_argument("--resume", action="store_true",
                   help="continue an interrupted local sweep of the same plan into the same --out (its finished "
                   "trials in OUT/done are kept)")  # fmt: skip
    s.add_argument("--objective", choices=("rmse", "J2"), default="rmse",
                   help="what a configuration minimizes on the evaluation seeds: position RMSE after 10 s, or the "
                        "leader's game cost J2 (default: rmse)")  # fmt: skip
    s.add_argument("--out", default="results/sweep", help="output folder (default: results/sweep)")
    s.set_defaults(func=cmd_sweep)

    s = sub.add_parser("simulate", help="run one controller for one episode")
    s.add_argument("--scenario", default="paper", help=scenario_help)
    s.add_argument("--controller", default="dob-smc", choices=SIMULATE_CONTROLLERS, help="(default: dob-smc)")
    s.add_argument("--model", help="a saved controller")
    s.add_argument("--seed", type=NONNEG, default=0, help="environment seed (default: 0)")
    s.add_argument("--out", default="results/simulate", help="output folder (default: results/simulate)")
    s.set_defaults(func=cmd_simulate)

    s = sub.add_parser("scenarios", help="list built-in scenarios or print one as YAML")
    s.add_argument("name", nargs="?", help="built-in name or YAML path")
    s.set_defaults(func=cmd_scenarios)
    return p


def main(argv: list[str] | None = None) -> int:
    try:
        args = build_parser().parse_args(argv)
        check_outputs(args)
        return args.func(args)
    except ValueError as err:
        print(f"usv-stackelberg: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # outside the benchmark's own handling (which keeps its finished cells)
        print("usv-stackelberg: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())

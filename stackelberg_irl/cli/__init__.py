"""usv-stackelberg: the command line of the toolkit (usv-stackelberg COMMAND --help for each).

Commands:
    reproduce-paper   the paper's simulation: online IRL vs DOB-SMC, figures 2-6 and metrics
    train irl|ppo|sac online IRL over episodes, or an SB3 leader; logs and checkpoints
    evaluate          any controller on any scenario and seeds: a table, the metrics as JSON with --json
                      (--regret: beside the optimum)
    optimum           the perfect-knowledge optimum of J2 per seed (CasADi + IPOPT): a table, --json
    benchmark         controllers x scenarios x seeds (local or Ray): results.json, report.md, plots
    sweep ALGO        hyperparameter / seed sweep of a PPO or SAC leader, configuration sweep of DOB-SMC, IRL or NMPC
    simulate          one controller for one episode: CSV, JSON and a plot
    scenarios [NAME]  list the built-in scenarios, or print one as YAML
    study NAME        a research measurement (stackelberg_irl.experiments.studies), JSON
    upgrade-model P.. rewrite model files written before model files carried checksums, verified

A controller is a built-in name, a reference module:factory to your own, or an installed plugin's name; a
scenario is a built-in name or a YAML file. Errors in the input are one line on stderr and exit status 2.
The manual: docs/ (mkdocs serve).
"""

# The package: one module a command or a group of them (runs: reproduce-paper, evaluate, simulate,
# scenarios; train; benchmark; sweep), each with its parser (add_NAME) and its command function; common:
# what they share; choices: what the parsers offer, as data. The docstring above is the parser's
# description (usv-stackelberg --help). Building the parsers imports no library behind the commands (no
# torch, no compiled kernels: tests/test_cli_light.py); each command imports what it needs when it runs.

from __future__ import annotations

import argparse
import os
import sys

from usv_envs import __version__

from .benchmark import add_benchmark
from .common import Parser, check_outputs
from .models import add_upgrade_model
from .optimum import add_optimum
from .runs import add_evaluate, add_reproduce_paper, add_scenarios, add_simulate
from .sweep import add_sweep
from .train import add_train

__all__ = ["build_parser", "main"]


def build_parser() -> argparse.ArgumentParser:
    """The parser of every command (one module of this package a command or a group of them)."""
    p = Parser(prog="usv-stackelberg", description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = p.add_subparsers(dest="command", required=True)
    for add in (
        add_reproduce_paper,
        add_train,
        add_evaluate,
        add_optimum,
        add_benchmark,
        add_sweep,
        add_simulate,
        add_scenarios,
        add_upgrade_model,
    ):
        add(sub)
    _add_study(sub)  # study NAME ...: the research measurements (stackelberg_irl.experiments.studies)
    return p


def _add_study(sub) -> None:
    """``study NAME ...``: the rest of the command line goes, unparsed, to the studies' own parser
    (:func:`stackelberg_irl.experiments.studies.main`, which lists them for ``study --help``)."""
    s = sub.add_parser("study", help="a research measurement by name (study --help lists them)", add_help=False)
    s.add_argument("argv", nargs=argparse.REMAINDER, metavar="NAME ...", help="the study and its options")
    s.set_defaults(func=_run_study)


def _run_study(args: argparse.Namespace) -> int:
    from ..experiments.studies import main as study

    return study(args.argv)


def _optimum_error(err: BaseException) -> bool:
    """Whether ``err`` is the optimum's solver failure (only possible once its module was imported)."""
    oracle = sys.modules.get("stackelberg_irl.experiments.optimum.oracle")
    return oracle is not None and isinstance(err, oracle.OptimumError)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        if argv[:1] == ["study"]:  # the studies parse their own command lines (study --help lists them)
            return _run_study(argparse.Namespace(argv=argv[1:]))
        args = build_parser().parse_args(argv)
        check_outputs(args)
        return args.func(args)
    except ValueError as err:
        print(f"usv-stackelberg: error: {' '.join(str(err).split())}", file=sys.stderr)  # one line, always
        return 2
    except KeyboardInterrupt:  # outside the benchmark's own handling (which keeps its finished cells)
        print("usv-stackelberg: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # stdout closed early (``| head``): end quietly, as a command killed by SIGPIPE does
        try:  # the interpreter's final flush of stdout then goes nowhere instead of printing a second error
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        except (OSError, ValueError, AttributeError):  # stdout is not a file (captured, replaced)
            pass
        return 141
    except OSError as err:  # a path the system refuses (a name too long, a permission): the user's input
        from usv_envs.validation import shown

        where = "" if err.filename is None else f"{shown(str(err.filename), 80)}: "
        print(f"usv-stackelberg: error: {where}{err.strerror or err}", file=sys.stderr)
        return 2
    except RuntimeError as err:
        if not _optimum_error(err):
            raise
        print(f"usv-stackelberg: error: {' '.join(str(err).split())}", file=sys.stderr)  # one line, always
        return 2

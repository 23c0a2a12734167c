"""What the commands share: progress bars, the command line for the reports, argument types, the check of
the output paths before any work, the parser whose usage errors are one line, and SIGTERM as an
interrupt."""

from __future__ import annotations

import argparse
import re
import signal
import sys
import tempfile
from collections.abc import Iterable
from contextlib import contextmanager
from pathlib import Path

from tqdm import tqdm

from ..experiments.report import fmt
from .choices import BUILTIN_SCENARIOS

__all__ = [
    "NONNEG",
    "POSITIVE",
    "SCENARIO_HELP",
    "Parser",
    "add_pool_options",
    "add_resume",
    "bar",
    "check_outputs",
    "command_line",
    "controller_help",
    "one_of",
    "plain",
    "print_report",
    "print_result",
    "runs_table",
    "same_names",
    "sigterm_interrupts",
    "step_bars",
]


def plain(doc: str) -> str:
    """A docstring as help text: its reStructuredText roles and literals (``:func:`x```, double backquotes)
    as plain text."""
    return re.sub(r":[a-z]+:`~?([^`]+)`", r"\1", doc).replace("``", "")


def controller_help(names: Iterable[str]) -> str:
    """What a controller argument accepts: the registered ``names``, a reference, a plugin's name."""
    return (
        f"a registered name ({', '.join(names)}), a reference module:factory (factory(scenario) builds the "
        "controller; the module must be importable), or the name of an installed plugin (entry point group "
        "usv_stackelberg.controllers)"
    )


SCENARIO_HELP = f"built-in name ({', '.join(BUILTIN_SCENARIOS)}) or YAML path (default: paper)"


def bar(total: int, desc: str, unit: str = "step") -> tqdm:
    """A progress bar on stderr."""
    return tqdm(total=total, desc=desc, unit=unit, unit_scale=unit == "step", mininterval=0.5, file=sys.stderr)


def command_line() -> str:
    """The command line as typed, for the reports (empty when not run as ``usv-stackelberg``)."""
    return "usv-stackelberg " + " ".join(sys.argv[1:]) if sys.argv[0].endswith("usv-stackelberg") else ""


def step_bars():
    """A ``progress(label, steps)`` factory of per-step callbacks, and the bars to close."""
    bars: list[tqdm] = []

    def progress(label: str, steps: int):
        if bars:
            bars[-1].close()  # one bar at a time
        bars.append(bar(steps, label))
        return lambda: bars[-1].update(1)

    return progress, bars


def add_pool_options(parser: argparse.ArgumentParser, unit: str) -> None:
    """``--address`` and ``--workers`` of a command whose jobs (``unit``) run in a local pool or on Ray."""
    parser.add_argument("--address", help="Ray cluster address (default: start a local one)")
    parser.add_argument("--workers", type=POSITIVE, help=f"parallel {unit} (default: the number of CPUs)")


def add_resume(parser: argparse.ArgumentParser, what: str, kept: str) -> None:
    """``--resume``: continue an interrupted ``what`` whose finished parts (``kept``) stay on disk."""
    parser.add_argument(
        "--resume",
        action="store_true",
        help=f"continue an interrupted {what} into the same --out (its finished {kept} are kept)",
    )


def same_names(args: argparse.Namespace, names: Iterable[str]) -> dict:
    """``{name: args.name}``: the options that a spec's fields take unchanged."""
    return {name: getattr(args, name) for name in names}


def one_of(names: Iterable[str]) -> str:
    """``"a, b or c"``."""
    names = list(names)
    return names[0] if len(names) == 1 else ", ".join(names[:-1]) + " or " + names[-1]


def print_report(report: Path, paths: list[Path]) -> None:
    """Print a written report, then the paths written."""
    print(report.read_text())
    print("wrote " + ", ".join(str(p) for p in paths))


def _cell(value) -> str:
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    return fmt(value, 5, grouping=False) if isinstance(value, float) else str(value)


def runs_table(runs: list[dict], columns: dict[str, str]) -> str:
    """A plain-text table of ``runs`` (one row each, then their mean when there are several): ``columns``
    maps a run's key to its heading; a key no run has is left out, a missing value is ``-``."""
    keys = [k for k in columns if any(k in r for r in runs)]
    rows = [[_cell(r.get(k)) for k in keys] for r in runs]
    if len(runs) > 1:
        means = []
        for k in keys:
            v = [r[k] for r in runs if isinstance(r.get(k), (int, float)) and not isinstance(r.get(k), bool)]
            means.append("mean" if k == "seed" else _cell(sum(v) / len(v)) if v and k != "diverged" else "")
        rows.append(means)
    table = [[columns[k] for k in keys], *rows]
    widths = [max(len(row[i]) for row in table) for i in range(len(keys))]
    return "\n".join("  ".join(c.rjust(w) for c, w in zip(row, widths)) for row in table)


def print_result(table: str, json_path: str | None) -> None:
    """What a command that computes a JSON result prints on stdout: ``table``, then where the JSON went
    (``--json``), or how to get it."""
    print(table)
    print(f"wrote {json_path}" if json_path else "(the full result as JSON: --json FILE)")


@contextmanager
def sigterm_interrupts():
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
    """The folder ``path`` can be created or written into: its first existing ancestor is a folder in which a
    file can be created (tried: permissions alone say yes to root, and nothing on ``/proc``)."""
    parent = path
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise ValueError(f"{flag} {path}: {parent} is a file, not a folder")
    try:
        with tempfile.TemporaryFile(dir=parent):
            pass
    except OSError as err:
        raise ValueError(f"{flag} {path}: cannot write in {parent} ({err.strerror or err})") from None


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


class Parser(argparse.ArgumentParser):
    """argparse with its usage errors as the CLI's one-line errors (exit status 2, no usage dump)."""

    def error(self, message: str):
        where = self.prog.removeprefix("usv-stackelberg").strip()  # the subcommand, if any
        raise ValueError(f"{where}: {message}" if where else message)

"""A command line of named subcommands, built from a registry: ``usv-stackelberg study NAME`` here,
``scripts/bench.py NAME`` and ``scripts/models.py NAME`` in the repository.

A :class:`Tool` is one subcommand: its help text (the first line is its one-line summary in the
tool's list), a function that adds its arguments to its parser, and a function that runs it on the
parsed arguments and returns the exit status (``None`` for 0). :meth:`Tool.of` makes one from a
module that has a docstring, ``add_arguments(parser)`` and ``run(args)``.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from types import ModuleType

RAW = argparse.RawDescriptionHelpFormatter


@dataclass(frozen=True)
class Tool:
    """One subcommand: ``doc`` (its ``--help`` text), ``add_arguments(parser)`` and ``run(args)``."""

    doc: str
    add_arguments: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace], int | None]

    @classmethod
    def of(cls, module: ModuleType) -> Tool:
        return cls(module.__doc__ or "", module.add_arguments, module.run)

    @property
    def summary(self) -> str:
        return self.doc.strip().splitlines()[0] if self.doc.strip() else ""


def tool_parser(prog: str, doc: str, tools: dict[str, Tool]) -> argparse.ArgumentParser:
    """``prog NAME [options]``: one subparser per tool, each with its own ``--help``."""
    p = argparse.ArgumentParser(prog=prog, description=doc, formatter_class=RAW)
    sub = p.add_subparsers(dest="name", required=True, metavar="NAME")
    for name, tool in tools.items():
        s = sub.add_parser(name, help=tool.summary.replace("%", "%%"), description=tool.doc, formatter_class=RAW)
        tool.add_arguments(s)
        s.set_defaults(tool_run=tool.run)
    return p


def run_tool(prog: str, doc: str, tools: dict[str, Tool], argv: Sequence[str] | None = None) -> int:
    """Parse ``argv`` (default: the command line) and run the tool it names; its exit status."""
    args = tool_parser(prog, doc, tools).parse_args(argv)
    return args.tool_run(args) or 0

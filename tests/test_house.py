"""The house rules a reader relies on, parsed from the source (issue 20's targets, kept from rotting).

- No file of the packages, scripts or tests over :data:`MAX_LINES` lines.
- No function outside a ``_fast`` kernel package with more than :data:`MAX_POSITIONAL` positional
  parameters (keyword-only ones are fine: a call must name them).
- No magic offset into a packed array outside a ``_fast`` package: a subscript whose index is an
  integer literal of :data:`MAGIC_OFFSET` or more, or a slice with such a bound (``P[29:56]``,
  ``k[12]``; a prefix ``s[:24]`` is not a block); kernels read packed arrays through a named
  layout (``usv_envs._fast.layout``).
- Fewer than :data:`MAX_FMT_SKIP` ``# fmt: skip`` markers in the whole tree (ruff lays code out).
- No test races the machine: no ``assert`` reads a clock (``time.perf_counter()``, ``monotonic()``,
  ``time()``, ``process_time()``), and a test function that signals or kills a process does so only after
  :func:`tests.test_long_jobs._wait_until_held` (the run holds until the signal: it cannot finish first).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SOURCES = ("usv_envs", "baselines", "stackelberg_irl", "scripts")
MAX_LINES = 450
MAX_POSITIONAL = 8
MAGIC_OFFSET = 10
MAX_FMT_SKIP = 50


def python_files(roots=SOURCES, with_tests: bool = False) -> list[Path]:
    files = [p for r in roots for p in (ROOT / r).rglob("*.py")]
    files.append(ROOT / "usv_envs_gym_plugin.py")
    if with_tests:
        files += list((ROOT / "tests").rglob("*.py"))
    return sorted(files)


def in_kernel_package(path: Path) -> bool:
    return "_fast" in path.relative_to(ROOT).parts or path.stem == "_fast"


def long_signatures(tree: ast.AST) -> list[tuple[str, int]]:
    out = []
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
            a = node.args
            n = len(a.posonlyargs) + len(a.args) - (1 if a.args and a.args[0].arg in ("self", "cls") else 0)
            if n > MAX_POSITIONAL:
                out.append((getattr(node, "name", "<lambda>"), n))
    return out


def _big_int(node) -> bool:
    return isinstance(node, ast.Constant) and type(node.value) is int and node.value >= MAGIC_OFFSET


def magic_offsets(tree: ast.AST) -> list[int]:
    """Line numbers of subscripts that index or slice with a literal offset of MAGIC_OFFSET or more."""
    lines = []
    for node in ast.walk(tree):
        if not isinstance(node, ast.Subscript):
            continue
        parts = node.slice.elts if isinstance(node.slice, ast.Tuple) else [node.slice]
        for p in parts:
            if isinstance(p, ast.Slice) and p.lower is None:
                continue  # a prefix (a digest's first characters), not a block of a packed array
            bounds = [p.lower, p.upper] if isinstance(p, ast.Slice) else [p]
            if any(b is not None and _big_int(b) for b in bounds):
                lines.append(node.lineno)
    return lines


@pytest.mark.parametrize("path", python_files(with_tests=True), ids=lambda p: str(p.relative_to(ROOT)))
def test_no_file_is_too_long(path):
    n = len(path.read_text().splitlines())
    assert n <= MAX_LINES, f"{path.relative_to(ROOT)} has {n} lines (at most {MAX_LINES})"


OUTSIDE_KERNELS = [p for p in python_files() if not in_kernel_package(p)]


@pytest.mark.parametrize("path", OUTSIDE_KERNELS, ids=lambda p: str(p.relative_to(ROOT)))
def test_no_long_positional_signature_outside_the_kernels(path):
    bad = long_signatures(ast.parse(path.read_text()))
    assert not bad, f"{path.relative_to(ROOT)}: {bad} take more than {MAX_POSITIONAL} positional parameters"


@pytest.mark.parametrize("path", OUTSIDE_KERNELS, ids=lambda p: str(p.relative_to(ROOT)))
def test_no_magic_offset_outside_the_kernels(path):
    bad = magic_offsets(ast.parse(path.read_text()))
    assert not bad, f"{path.relative_to(ROOT)}: literal offsets >= {MAGIC_OFFSET} at lines {bad}"


CLOCKS = {"perf_counter", "monotonic", "time", "process_time", "perf_counter_ns", "monotonic_ns", "time_ns"}
SIGNALS = {"send_signal", "kill", "terminate"}


def _called(node, names) -> list[ast.Call]:
    return [
        c
        for c in ast.walk(node)
        if isinstance(c, ast.Call)
        and isinstance(c.func, (ast.Attribute, ast.Name))
        and (c.func.attr if isinstance(c.func, ast.Attribute) else c.func.id) in names
    ]


def clock_asserts(tree: ast.AST) -> list[int]:
    """Lines of ``assert`` statements that call a clock."""
    return [a.lineno for a in ast.walk(tree) if isinstance(a, ast.Assert) and _called(a, CLOCKS)]


def unheld_signals(tree: ast.AST) -> list[str]:
    """Functions that signal or kill a process without first waiting until it holds (``_wait_until_held``)."""
    bad = []
    for fn in ast.walk(tree):
        if isinstance(fn, ast.FunctionDef) and fn.name != "_wait_until_held":
            held = [c.lineno for c in _called(fn, {"_wait_until_held"})]
            if any(not held or c.lineno < min(held) for c in _called(fn, SIGNALS)):
                bad.append(fn.name)
    return bad


@pytest.mark.parametrize("path", python_files(roots=("tests",)), ids=lambda p: p.name)
def test_no_test_races_the_machine(path):
    tree = ast.parse(path.read_text())
    assert not clock_asserts(tree), f"{path.name}: asserts that read a clock, lines {clock_asserts(tree)}"
    assert not unheld_signals(tree), f"{path.name}: signals a process it did not hold: {unheld_signals(tree)}"


def test_few_fmt_skips():
    count = sum(p.read_text().count("# fmt: skip") for p in python_files(with_tests=True))
    assert count < MAX_FMT_SKIP, f"{count} '# fmt: skip' markers (fewer than {MAX_FMT_SKIP})"


def test_the_checks_can_fail():
    tree = ast.parse("def f(a, b, c, d, e, f, g, h, i, *, j): return P[29:56], k[12], x[3], y[:, 0:3], h[:24]")
    assert long_signatures(tree) == [("f", 9)]
    assert magic_offsets(tree) == [1, 1]
    assert not long_signatures(ast.parse("def f(self, a, b, c, d, e, f, g, h, *, i, j): pass"))
    races = ast.parse(
        "def t():\n    t0 = time.monotonic()\n    assert time.monotonic() - t0 < 5\n    p.send_signal(2)\n"
        "def u(p, h):\n    _wait_until_held(h, p)\n    p.kill()\n"
    )
    assert clock_asserts(races) == [3] and unheld_signals(races) == ["t"]
    assert in_kernel_package(ROOT / "usv_envs" / "_fast" / "step.py")
    assert not in_kernel_package(ROOT / "usv_envs" / "simulator.py")

"""One safe reader for the YAML a user gives: scenario files (:mod:`usv_envs.scenario`) and
hyperparameter files (:mod:`baselines.sb3.hyperparams`).

- :func:`read_text`: at most :data:`MAX_FILE_BYTES` bytes are read, whatever size the file system
  reports (a ``/proc`` file says 0 bytes); a folder, a pipe or a device is refused; the bytes must be
  UTF-8.
- :func:`safe_yaml`: no NUL byte nor any other character YAML forbids; exactly one document; at most
  :data:`MAX_YAML_ALIASES` aliases, :data:`MAX_YAML_NODES` nodes with every alias expanded (an "alias
  bomb" of a few hundred bytes is billions of nodes), :data:`MAX_YAML_DEPTH` levels of nesting, no alias
  to the node it sits in; only YAML's own types (``yaml.SafeLoader``: a ``!!python/...`` tag is refused).

Every refusal is a ``ValueError`` of one line that starts with the file's name, and with the line and
column where the parser says where: ``FILE:LINE:COL: what``.
"""

from __future__ import annotations

import os
import re
import stat
from pathlib import Path
from typing import Any

import yaml

__all__ = ["MAX_FILE_BYTES", "MAX_YAML_ALIASES", "MAX_YAML_DEPTH", "MAX_YAML_NODES", "read_text", "safe_yaml"]

MAX_FILE_BYTES = 1_000_000  # a scenario or hyperparameter file is a few hundred bytes; this bounds what is parsed
MAX_YAML_ALIASES = 50  # YAML aliases (*name) a file may use: an "alias bomb" expands a few bytes exponentially
MAX_YAML_NODES = 20_000  # nodes once aliases are expanded: a resolved scenario has ~150, rl-zoo3's ppo.yml ~3,000;
# (the pure-Python parser takes ~90 s for a 1 MB list of 500,000 numbers: the count stops it within 20,000)
MAX_YAML_DEPTH = 32  # nested collections: a scenario nests 4 deep; the parser and the checks recurse on depth

# libyaml's parser when PyYAML has it (30 times faster than the pure-Python one); both give the same data
_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
_RESOLVER = yaml.resolver.Resolver()  # the safe loader's: a plain scalar's type (keys 'a' and a are one, 1 and '1' two)
# characters YAML 1.1 does not allow in a stream (the parser's own check, found here with its place)
_FORBIDDEN = re.compile("[^\t\n\r\x20-\x7e\x85\xa0-\ud7ff\ue000-\ufffd\U00010000-\U0010ffff]")
_WHAT_CHARS = 200  # at most this much of the parser's explanation is shown


class _Refused(ValueError):
    """A refusal of this module (already one named line)."""


def read_text(path: str | Path, name: str) -> str:
    """The UTF-8 text of the regular file ``path`` (``name`` starts each error): at most
    :data:`MAX_FILE_BYTES` bytes, counted while reading (never the size the file system reports)."""
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0))
    except (OSError, ValueError) as err:  # ValueError: a NUL in the path
        raise ValueError(f"{name}: cannot read it ({getattr(err, 'strerror', None) or err})") from None
    try:
        mode = os.fstat(fd).st_mode
        if stat.S_ISDIR(mode):
            raise ValueError(f"{name}: is a folder, not a file")
        if not stat.S_ISREG(mode):
            raise ValueError(f"{name}: is not a regular file (a pipe or a device is not read)")
        chunks, size = [], 0
        while size <= MAX_FILE_BYTES:
            chunk = os.read(fd, MAX_FILE_BYTES + 1 - size)
            if not chunk:
                break
            chunks.append(chunk)
            size += len(chunk)
    except OSError as err:
        raise ValueError(f"{name}: cannot read it ({err.strerror or err})") from None
    finally:
        os.close(fd)
    if size > MAX_FILE_BYTES:
        raise ValueError(f"{name} is more than {MAX_FILE_BYTES:,} bytes; at most {MAX_FILE_BYTES:,} are read")
    try:
        return b"".join(chunks).decode("utf-8")
    except UnicodeDecodeError as err:
        raise ValueError(f"{name} is not UTF-8 text (byte {err.start}: {err.reason})") from None


def _at(name: str, line: int, col: int) -> str:
    """``NAME:LINE:COL`` from a 0-based line and column (as the parser's marks count)."""
    return f"{name}:{line + 1}:{col + 1}"


def _place(text: str, index: int) -> tuple[int, int]:
    """The 0-based line and column of character ``index`` of ``text``."""
    line = text.count("\n", 0, index)
    return line, index - (text.rfind("\n", 0, index) + 1)


def _one_line(what: str) -> str:
    what = " ".join(str(what).split())
    return what if len(what) <= _WHAT_CHARS else what[: _WHAT_CHARS - 3] + "..."


def _summary(err: yaml.YAMLError, name: str) -> str:
    """One line for a parser or constructor error: where it is (its problem's mark) and what."""
    mark = getattr(err, "problem_mark", None) or getattr(err, "context_mark", None)
    problem, context = getattr(err, "problem", None), getattr(err, "context", None)
    what = _one_line(problem or context or err)
    if problem and context:
        what += f" ({_one_line(context)})"
    if "python/" in what:
        what += "; only YAML's own types are read"
    where = name if mark is None else _at(name, mark.line, mark.column)
    return f"{where}: not valid YAML: {what}"


def _check_events(text: str, name: str) -> None:
    """Refuse, from the parser's events (before anything is built), a second document, too many aliases,
    nodes (aliases expanded) or levels, and an alias to the node it sits in. The parser stops at
    :data:`MAX_YAML_NODES` nodes as written; the aliases are counted to the end (the error says how many)."""
    aliases, written, nodes, documents = 0, 0, 0, 0  # nodes as written; nodes with aliases expanded
    first_alias_over = first_node_over = None  # where each limit was first passed
    sizes: dict[str, int] = {}  # anchor -> nodes of its node, aliases expanded
    open_nodes: list[tuple[str | None, int]] = []  # the collections being read: (anchor, nodes before it)
    keys: list[set | None] = []  # per open collection: a mapping's plain keys so far (None: a sequence)
    at_key: list[bool] = []  # per open collection: whether a mapping's next node is a key
    for ev in yaml.parse(text, Loader=_LOADER):
        where = _at(name, ev.start_mark.line, ev.start_mark.column)
        written += isinstance(ev, yaml.NodeEvent)  # scalars, collections, aliases
        if written > MAX_YAML_NODES:
            raise _Refused(f"{where}: more than {MAX_YAML_NODES:,} YAML nodes; at most {MAX_YAML_NODES:,} are read")
        if isinstance(ev, yaml.DocumentStartEvent):
            documents += 1
            if documents > 1:
                raise _Refused(f"{where}: a second YAML document (after ---); a file holds one")
        elif isinstance(ev, yaml.AliasEvent):
            aliases += 1
            if aliases == MAX_YAML_ALIASES + 1:
                first_alias_over = where
            if any(anchor == ev.anchor for anchor, _ in open_nodes):
                raise _Refused(f"{where}: the alias *{ev.anchor} refers to a node it is inside of (a cycle)")
            if ev.anchor not in sizes:
                raise _Refused(f"{where}: the alias *{ev.anchor} has no anchor &{ev.anchor} before it")
            nodes += sizes[ev.anchor]
        elif isinstance(ev, yaml.ScalarEvent):
            nodes += 1
            if ev.anchor is not None:
                sizes[ev.anchor] = 1
            if keys and keys[-1] is not None and at_key[-1] and ev.value != "<<":
                key = (ev.tag or _RESOLVER.resolve(yaml.ScalarNode, ev.value, ev.implicit), ev.value)  # (type, text)
                if key in keys[-1]:  # the constructor would keep the last value silently
                    raise _Refused(f"{where}: the key {ev.value[:60]!r} is given twice in one mapping")
                keys[-1].add(key)
        elif isinstance(ev, yaml.CollectionStartEvent):
            nodes += 1
            open_nodes.append((ev.anchor, nodes - 1))
            if len(open_nodes) > MAX_YAML_DEPTH:
                raise _Refused(f"{where}: nested more than {MAX_YAML_DEPTH} levels deep; at most {MAX_YAML_DEPTH}")
            keys.append(set() if isinstance(ev, yaml.MappingStartEvent) else None)
            at_key.append(True)
            continue  # its parent's key/value turn passes when it ends
        elif isinstance(ev, yaml.CollectionEndEvent):
            anchor, before = open_nodes.pop()
            keys.pop()
            at_key.pop()
            if anchor is not None:
                sizes[anchor] = nodes - before
        if isinstance(ev, (yaml.ScalarEvent, yaml.AliasEvent, yaml.CollectionEndEvent)) and at_key:
            at_key[-1] = not at_key[-1]  # a node of the open collection has ended: a mapping's key, then its value
        if nodes > MAX_YAML_NODES and first_node_over is None:
            first_node_over = where
    if first_alias_over is not None:
        raise _Refused(
            f"{name} uses {aliases} YAML aliases; at most {MAX_YAML_ALIASES} are allowed "
            f"(alias {MAX_YAML_ALIASES + 1} at {first_alias_over.removeprefix(name + ':')})"
        )
    if first_node_over is not None:
        raise _Refused(
            f"{first_node_over}: more than {MAX_YAML_NODES:,} YAML nodes once its aliases are expanded; "
            f"at most {MAX_YAML_NODES:,}"
        )


def safe_yaml(text: str, name: str) -> Any:
    """The data of the YAML ``text`` (``None`` for an empty one), checked as the module docstring says;
    every error is one line that starts with ``name`` (and ``:LINE:COL`` where the parser knows it)."""
    if len(text) > MAX_FILE_BYTES:
        raise ValueError(f"{name} is more than {MAX_FILE_BYTES:,} characters; at most {MAX_FILE_BYTES:,} are read")
    bad = _FORBIDDEN.search(text)
    if bad:
        char = bad.group()
        what = "a NUL byte" if char == "\0" else f"the character U+{ord(char):04X}"
        raise ValueError(f"{_at(name, *_place(text, bad.start()))}: {what}; YAML text does not allow it")
    try:
        _check_events(text, name)
        return yaml.load(text, Loader=_LOADER)  # the safe loader: YAML's own types only
    except _Refused:
        raise
    except yaml.YAMLError as err:
        raise ValueError(_summary(err, name)) from None
    except (ValueError, OverflowError) as err:  # a constructor's conversion: an integer of 5,000 digits, a date
        raise ValueError(f"{name}: not valid YAML: {_one_line(err)}") from None

"""Saved files: atomic writes and safe, checked loading, shared by every package.

- :func:`atomic_write`, :func:`atomic_write_text`: write a temporary file beside the target,
  then rename it over the target (a reader sees the old file or the new one, never a part);
- :func:`atomic_folder`: the same for a folder of files (a trained model);
- :func:`load_torch`: ``torch.load(..., weights_only=True)`` with every failure mapped to one
  ``ValueError`` naming the file;
- :func:`load_json`: a JSON file, with the same error rule;
- :func:`check_format`: a payload's ``format`` and ``version`` fields, checked.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

__all__ = ["atomic_folder", "atomic_write", "atomic_write_text", "check_format", "load_json", "load_torch"]


def atomic_write(path: str | Path, write: Callable[[Path], object]) -> None:
    """``write(tmp)`` to a temporary file in ``path``'s folder (created if missing), then rename it
    over ``path``: a reader sees the old file or the new one, never a partial one."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        write(Path(tmp))
        os.chmod(tmp, 0o644)  # mkstemp makes it private; an output file is an ordinary file
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write_text(path: str | Path, text: str) -> None:
    """Write ``text`` to ``path`` atomically (:func:`atomic_write`)."""
    atomic_write(path, lambda tmp: tmp.write_text(text))


@contextmanager
def atomic_folder(path: str | Path) -> Iterator[Path]:
    """Yield a temporary folder beside ``path``; on success it replaces ``path`` (an existing folder
    is moved aside first and removed after), on failure it is removed and ``path`` is untouched."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(dir=path.parent, prefix=path.name + ".", suffix=".tmp"))
    try:
        tmp.chmod(0o755)  # mkdtemp makes it private; a model folder is an ordinary folder
        yield tmp
        if path.exists():
            old = path.with_name(path.name + ".old")
            shutil.rmtree(old, ignore_errors=True)
            os.replace(path, old)
            os.replace(tmp, path)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(tmp, path)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def load_torch(path: str | Path) -> Any:
    """``torch.load(path, weights_only=True)`` on the CPU; a missing, corrupt or unsafe file is a
    ``ValueError`` naming it."""
    import torch  # here, not at module level: importing the environments must not import torch

    path = Path(path)
    if not path.is_file():
        raise ValueError(f"{path}: no such model file")
    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except Exception as err:  # torch raises several types for corrupt or unsafe files
        raise ValueError(f"{path}: not a readable checkpoint ({type(err).__name__}: {str(err)[:200]})") from None


def load_json(path: str | Path, what: str) -> Any:
    """The JSON value in ``path``; an unreadable or invalid file is a ``ValueError`` naming it as ``what``."""
    try:
        return json.loads(Path(path).read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise ValueError(f"{path}: not a {what} file ({err})") from None


def check_format(payload: Any, path: str | Path, fmt: str, version: int, what: str | None = None) -> dict:
    """``payload`` if it is a mapping whose ``format`` is ``fmt`` and ``version`` is ``version``."""
    what = what or f"{fmt}"
    if not isinstance(payload, dict) or payload.get("format") != fmt:
        found = payload.get("format") if isinstance(payload, dict) else type(payload).__name__
        raise ValueError(f"{path}: not a {what} file (format {found!r}, expected {fmt!r})")
    if payload.get("version") != version:
        raise ValueError(f"{path}: {what} version {payload.get('version')!r}, this code reads version {version}")
    return payload

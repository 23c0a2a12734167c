"""Saved files: atomic writes and safe, checked loading, shared by every package.

- :func:`atomic_write`, :func:`atomic_write_text`: write a temporary file beside the target,
  then rename it over the target (a reader sees the old file or the new one, never a part);
- :func:`atomic_folder`: the same for a folder of files (a trained model);
- :func:`load_torch`: ``torch.load(..., weights_only=True)`` with every failure mapped to one
  ``ValueError`` naming the file;
- :func:`load_json`: a JSON file, with the same error rule;
- :func:`check_format`: a payload's ``format`` and ``version`` fields, checked;
- :func:`seal`, :func:`verify`: a payload's checksum (SHA-256 over its tensors, arrays and plain
  values, in a canonical order) and the library versions that wrote it, added on save and checked
  on load, with every floating-point tensor required to be finite; :func:`file_digest`,
  :func:`seal_files`, :func:`verify_files`: the same for the files of a model folder.

A file whose checksum does not match (one flipped byte in a tensor, an edited value) is refused
with one ``ValueError`` naming the file; so is a non-finite weight.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import shutil
import tempfile
import warnings
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

__all__ = [
    "INTEGRITY", "atomic_folder", "atomic_write", "atomic_write_text", "check_finite", "check_format", "digest",
    "file_digest", "library_versions",
    "load_json", "load_torch", "seal", "seal_files", "verify", "verify_files",
]  # fmt: skip

INTEGRITY = "integrity"  # the payload key of the checksum record: {"sha256": ..., "versions": {...}}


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


def _is_tensor(x) -> bool:
    return type(x).__module__.startswith("torch") and hasattr(x, "detach") and hasattr(x, "numpy")


def _feed(h, obj, where: str) -> None:
    """Feed ``obj`` to the hash ``h`` canonically: mappings by sorted key, sequences in order, tensors and
    arrays as dtype, shape and bytes, anything else as its JSON."""
    import numpy as np

    if isinstance(obj, dict):
        h.update(b"{")
        for key in sorted(obj, key=str):
            _feed(h, str(key), where)
            _feed(h, obj[key], f"{where}.{key}")
        h.update(b"}")
    elif isinstance(obj, (list, tuple)):
        h.update(b"[")
        for i, v in enumerate(obj):
            _feed(h, v, f"{where}[{i}]")
        h.update(b"]")
    elif _is_tensor(obj) or isinstance(obj, np.ndarray):
        a = np.ascontiguousarray(obj.detach().cpu().numpy() if _is_tensor(obj) else obj)
        h.update(f"T{a.dtype.str}{a.shape}".encode())
        h.update(a.tobytes())
    else:
        try:
            h.update(("V" + json.dumps(obj, sort_keys=True, allow_nan=True)).encode())
        except TypeError:
            raise ValueError(f"{where}: a {type(obj).__name__} cannot be checksummed") from None


def digest(payload) -> str:
    """The SHA-256 (hex) of ``payload``'s content (its :data:`INTEGRITY` record left out)."""
    h = hashlib.sha256()
    body = {k: v for k, v in payload.items() if k != INTEGRITY} if isinstance(payload, dict) else payload
    _feed(h, body, "payload")
    return h.hexdigest()


def _non_finite(obj, where: str) -> str | None:
    """The location of the first non-finite floating-point value in ``obj`` (None: all finite)."""
    import numpy as np

    if isinstance(obj, dict):
        for key, v in obj.items():
            bad = _non_finite(v, f"{where}.{key}" if where else str(key))
            if bad:
                return bad
    elif isinstance(obj, (list, tuple)):
        for i, v in enumerate(obj):
            bad = _non_finite(v, f"{where}[{i}]")
            if bad:
                return bad
    elif _is_tensor(obj) or isinstance(obj, np.ndarray):
        a = obj.detach().cpu().numpy() if _is_tensor(obj) else obj
        if a.dtype.kind in "fc" and not np.isfinite(a).all():
            return where
    elif isinstance(obj, float) and not math.isfinite(obj):
        return where
    return None


def check_finite(payload, path: str | Path) -> None:
    """A ``ValueError`` naming the file and the entry if any floating-point value in ``payload`` is NaN or inf."""
    bad = _non_finite(payload, "")
    if bad is not None:
        raise ValueError(f"{path}: non-finite values in {bad} (NaN or inf weights are refused)")


def seal(payload: dict, versions: dict | None = None) -> dict:
    """``payload`` with its :data:`INTEGRITY` record: the SHA-256 of its content and ``versions``
    (the library versions that wrote it). Non-finite weights are refused before anything is written."""
    check_finite(payload, "the payload to save")
    body = {k: v for k, v in payload.items() if k != INTEGRITY}
    return {**body, INTEGRITY: {"sha256": digest(body), "versions": dict(versions or library_versions())}}


def verify(payload, path: str | Path, legacy: bool = False) -> None:
    """Check a loaded payload: its checksum matches its content and every floating-point value is finite.
    ``legacy``: a file of a format version written before checksums (loaded with a warning, unverified)."""
    if not isinstance(payload, dict):
        raise ValueError(f"{path}: not a checkpoint (a {type(payload).__name__}, expected a mapping)")
    record = payload.get(INTEGRITY)
    if record is None and legacy:
        warnings.warn(f"{path}: written before model files carried a checksum; its content cannot be verified "
                      f"(save it again to add one)", UserWarning, stacklevel=3)  # fmt: skip
    elif not isinstance(record, dict) or not isinstance(record.get("sha256"), str):
        raise ValueError(f"{path}: no checksum record ({INTEGRITY!r}); the file is damaged or not this project's")
    elif digest(payload) != record["sha256"]:
        raise ValueError(f"{path}: checksum mismatch: the file was changed or damaged after it was written")
    check_finite({k: v for k, v in payload.items() if k != INTEGRITY}, path)


def library_versions() -> dict:
    """The versions of the libraries a model file depends on (recorded when it is saved)."""
    import platform
    from importlib import metadata

    out = {"python": platform.python_version()}
    for dist in ("usv-stackelberg", "numpy", "torch", "gymnasium", "stable-baselines3"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            continue
    return out


def file_digest(path: str | Path) -> str:
    """The SHA-256 (hex) of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def seal_files(folder: str | Path, names, meta: dict) -> dict:
    """``meta`` (a folder's JSON record) with its :data:`INTEGRITY` record: the SHA-256 of each file
    ``names`` in ``folder`` and of ``meta``'s own content."""
    folder = Path(folder)
    # the record as it reads back from JSON (numpy scalars as floats, tuples as lists)
    body = json.loads(json.dumps({k: v for k, v in meta.items() if k != INTEGRITY}, default=float))
    files = {name: file_digest(folder / name) for name in names}
    return {**body, INTEGRITY: {"sha256": digest(body), "files": files, "versions": library_versions()}}


def verify_files(folder: str | Path, meta: dict, legacy: bool = False) -> None:
    """Check a folder against its JSON record sealed by :func:`seal_files` (``legacy``: a format version
    written before checksums, loaded with a warning)."""
    folder = Path(folder)
    record = meta.get(INTEGRITY)
    if record is None and legacy:
        warnings.warn(f"{folder}: written before model folders carried checksums; its files cannot be verified "
                      f"(save it again to add them)", UserWarning, stacklevel=3)  # fmt: skip
        return
    if not isinstance(record, dict) or not isinstance(record.get("files"), dict):
        raise ValueError(f"{folder}: no checksum record ({INTEGRITY!r}) in its JSON; damaged or not this project's")
    if digest(meta) != record.get("sha256"):
        raise ValueError(f"{folder}: checksum mismatch in its JSON record: changed or damaged after it was written")
    for name, expected in record["files"].items():
        path = folder / str(name)
        if not path.is_file():
            raise ValueError(f"{folder}: {name} is missing")
        if file_digest(path) != expected:
            raise ValueError(f"{path}: checksum mismatch: the file was changed or damaged after it was written")

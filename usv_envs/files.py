"""Saved files: atomic writes and safe, checked loading, shared by every package.

- :func:`atomic_write`, :func:`atomic_write_text`: write a temporary file beside the target,
  then rename it over the target (a reader sees the old file or the new one, never a part);
- :func:`atomic_folder`: the same for a folder of files (a trained model);
- :func:`load_torch`: ``torch.load(..., weights_only=True)`` with every failure mapped to one
  ``ValueError`` naming the file;
- :func:`load_json`: a JSON file, with the same error rule, its size and nesting capped (the bounded
  reading of model files is :mod:`usv_envs.reading`);
- :func:`check_format`: a payload's ``format`` and ``version`` fields, checked;
- :func:`seal`, :func:`verify`: a payload's checksum (SHA-256 over its tensors, arrays and plain
  values, in a canonical order) and the library versions that wrote it, added on save and checked
  on load, with every floating-point tensor required to be finite; :func:`file_digest`,
  :func:`seal_files`, :func:`verify_files`: the same for the files of a model folder.

A file whose checksum does not match (one flipped byte in a tensor, an edited value) is refused
with one ``ValueError`` naming the file; so is a non-finite weight, and so is a file of a format
version written before checksums: such a file is upgraded only explicitly
(``usv-stackelberg upgrade-model PATH``), never loaded unverified.
"""

from __future__ import annotations

import hashlib
import io
import json
import math
import os
import platform
import shutil
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from .reading import MAX_PAYLOAD_DEPTH, load_json, load_torch_bytes, one_line, read_model_bytes

__all__ = [
    "INTEGRITY",
    "atomic_folder",
    "atomic_write",
    "atomic_write_text",
    "check_finite",
    "check_format",
    "check_sealed_bytes",
    "digest",
    "machine",
    "write_json",
    "file_digest",
    "library_versions",
    "load_json",
    "load_sealed_torch",
    "load_torch",
    "load_torch_bytes",
    "one_line",
    "read_model_bytes",
    "save_sealed_torch",
    "sealed_torch_bytes",
    "seal",
    "seal_files",
    "torch_bytes",
    "verify",
    "verify_files",
]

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
    return load_torch_bytes(read_model_bytes(path), path)


def torch_bytes(payload) -> bytes:
    """``torch.save(payload)`` into memory: the canonical bytes of a payload (the archive's records are
    named ``archive/...`` whatever the file is called, and the same content gives the same bytes)."""
    import torch

    buf = io.BytesIO()
    torch.save(payload, buf)
    return buf.getvalue()


def save_sealed_torch(payload: dict, path: str | Path) -> None:
    """Seal ``payload`` (:func:`seal`) and write its canonical bytes (:func:`torch_bytes`) atomically: the bytes
    of the payload as loading gives it back, so that the check on load re-creates them exactly (pickle shares
    an object written twice; equal values written as separate objects, such as two one-character strings,
    come back as one cached object)."""
    data = sealed_torch_bytes(payload)
    atomic_write(path, lambda tmp: tmp.write_bytes(data))


def sealed_torch_bytes(payload: dict) -> bytes:
    """The bytes :func:`save_sealed_torch` writes for ``payload``."""
    import torch

    data = torch_bytes(seal(payload))
    return torch_bytes(torch.load(io.BytesIO(data), weights_only=True))


def load_sealed_torch(path: str | Path) -> dict:
    """Load and verify a file written by :func:`save_sealed_torch` (:func:`check_sealed_bytes`)."""
    raw = read_model_bytes(path)
    payload = load_torch_bytes(raw, path)
    check_sealed_bytes(payload, raw, path)
    return payload


def check_sealed_bytes(payload, raw: bytes, path: str | Path) -> None:
    """:func:`verify` the payload loaded from the bytes ``raw`` (its checksum, finite values) and, when the
    running torch is the one that wrote it, that ``raw`` is exactly its content's canonical bytes
    (:func:`torch_bytes`), so a flipped byte outside the tensors and values (the archive's headers,
    timestamps or padding) is refused too."""
    verify(payload, path)
    import torch

    versions = payload[INTEGRITY].get("versions")
    if isinstance(versions, dict) and versions.get("torch") == torch.__version__ and torch_bytes(payload) != raw:
        raise ValueError(
            f"{path}: the file's bytes are not the canonical bytes of its content (damaged after "
            f"it was written, or not written by save_sealed_torch)"
        )


def check_format(payload: Any, path: str | Path, fmt: str, version: int, what: str | None = None) -> dict:
    """``payload`` if it is a mapping whose ``format`` is ``fmt`` and ``version`` is ``version``."""
    what = what or f"{fmt}"
    if not isinstance(payload, dict) or payload.get("format") != fmt:
        found = payload.get("format") if isinstance(payload, dict) else type(payload).__name__
        raise ValueError(f"{path}: not a {what} file (format {repr(found)[:60]}, expected {fmt!r})")
    if type(payload.get("version")) is not int or payload.get("version") != version:  # JSON true == 1
        found = payload.get("version")
        raise ValueError(f"{path}: {what} version {repr(found)[:20]}, this code reads version {version}")
    return payload


def _is_tensor(x) -> bool:
    return type(x).__module__.startswith("torch") and hasattr(x, "detach") and hasattr(x, "numpy")


def _deeper(where: str, depth: int) -> int:
    if depth >= MAX_PAYLOAD_DEPTH:
        raise ValueError(f"{where[:80]}...: nested more than {MAX_PAYLOAD_DEPTH} levels deep")
    return depth + 1


def _feed(h, obj, where: str, depth: int = 0) -> None:
    """Feed ``obj`` to the hash ``h`` canonically: mappings by sorted key, sequences in order, tensors and
    arrays as dtype, shape and bytes, anything else as its JSON (nested at most :data:`MAX_PAYLOAD_DEPTH`)."""
    if isinstance(obj, dict):
        depth = _deeper(where, depth)
        h.update(b"{")
        for key in sorted(obj, key=str):
            _feed(h, str(key), where, depth)
            _feed(h, obj[key], f"{where}.{key}", depth)
        h.update(b"}")
    elif isinstance(obj, (list, tuple)):
        depth = _deeper(where, depth)
        h.update(b"[")
        for i, v in enumerate(obj):
            _feed(h, v, f"{where}[{i}]", depth)
        h.update(b"]")
    elif _is_tensor(obj) or isinstance(obj, np.ndarray):
        a = np.ascontiguousarray(obj.detach().cpu().numpy() if _is_tensor(obj) else obj)
        h.update(f"T{a.dtype.str}{a.shape}".encode())
        h.update(a.tobytes())
    else:
        try:
            h.update(("V" + json.dumps(obj, sort_keys=True, allow_nan=True)).encode())
        except (TypeError, ValueError):  # ValueError: an int too long to write as text
            raise ValueError(f"{where[:80]}: a {type(obj).__name__} cannot be checksummed") from None


def digest(payload) -> str:
    """The SHA-256 (hex) of ``payload``'s content: everything but the ``sha256`` field of its
    :data:`INTEGRITY` record (the library versions and file checksums in it are covered)."""
    h = hashlib.sha256()
    body = payload
    if isinstance(payload, dict) and isinstance(payload.get(INTEGRITY), dict):
        body = {**payload, INTEGRITY: {k: v for k, v in payload[INTEGRITY].items() if k != "sha256"}}
    _feed(h, body, "payload")
    return h.hexdigest()


def _non_finite(obj, where: str, depth: int = 0) -> str | None:
    """The location of the first non-finite floating-point value in ``obj`` (None: all finite)."""
    if isinstance(obj, (dict, list, tuple)):
        depth = _deeper(where or "payload", depth)
        items = obj.items() if isinstance(obj, dict) else enumerate(obj)
        for key, v in items:
            inner = (f"{where}.{key}" if where else str(key)) if isinstance(obj, dict) else f"{where}[{key}]"
            bad = _non_finite(v, inner, depth)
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
    (the library versions that wrote it). Non-finite weights are refused before anything is written.
    A sealed torch payload is written with :func:`save_sealed_torch` (its canonical bytes), which
    :func:`check_sealed_bytes` expects; ``torch.save`` to a path names the archive after the file."""
    check_finite(payload, "the payload to save")
    sealed = {
        **{k: v for k, v in payload.items() if k != INTEGRITY},
        INTEGRITY: {"versions": dict(versions or library_versions())},
    }
    sealed[INTEGRITY]["sha256"] = digest(sealed)
    return sealed


def verify(payload, path: str | Path) -> None:
    """Check a loaded payload: its checksum matches its content and every floating-point value is finite."""
    if not isinstance(payload, dict):
        raise ValueError(f"{path}: not a checkpoint (a {type(payload).__name__}, expected a mapping)")
    record = payload.get(INTEGRITY)
    if not isinstance(record, dict) or not isinstance(record.get("sha256"), str):
        raise ValueError(f"{path}: no checksum record ({INTEGRITY!r}); the file is damaged or not this project's")
    try:
        same = digest(payload) == record["sha256"]
        check_finite({k: v for k, v in payload.items() if k != INTEGRITY}, path)
    except ValueError as err:
        raise ValueError(one_line(err) if str(err).startswith(str(path)) else f"{path}: {one_line(err)}") from None
    if not same:
        raise ValueError(f"{path}: checksum mismatch: the file was changed or damaged after it was written")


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
    body = {k: v for k, v in meta.items() if k != INTEGRITY}
    record = {"files": {name: file_digest(folder / name) for name in names}, "versions": library_versions()}
    sealed = json.loads(json.dumps({**body, INTEGRITY: record}, default=float))  # as it reads back from JSON
    sealed[INTEGRITY]["sha256"] = digest(sealed)
    return sealed


def verify_files(folder: str | Path, meta: dict, data: dict) -> None:
    """Check a folder's JSON record ``meta`` sealed by :func:`seal_files` (its own checksum) and the files'
    bytes ``data`` (``{name: bytes}``, :func:`read_folder`) against the checksums it records, which must be
    exactly those files'."""
    folder = Path(folder)
    record = meta.get(INTEGRITY) if isinstance(meta, dict) else None
    if not isinstance(record, dict) or not isinstance(record.get("files"), dict):
        raise ValueError(f"{folder}: no checksum record ({INTEGRITY!r}) in its JSON; damaged or not this project's")
    try:
        same = digest(meta) == record.get("sha256")
    except ValueError as err:
        raise ValueError(f"{folder}: {one_line(err)}") from None
    if not same:
        raise ValueError(f"{folder}: checksum mismatch in its JSON record: changed or damaged after it was written")
    if set(record["files"]) != set(data):
        raise ValueError(
            f"{folder}: its JSON record's checksums are of {sorted(record['files'])[:4]}, not {sorted(data)}"
        )
    for name, raw in data.items():
        if hashlib.sha256(raw).hexdigest() != record["files"][name]:
            raise ValueError(
                f"{folder / name}: checksum mismatch: the file was changed or damaged after it was written"
            )


def machine() -> dict:
    """The Python, processor, numpy and Gymnasium versions and the CPU count, recorded beside a result."""
    return {
        "python": platform.python_version(),
        "processor": platform.processor() or platform.machine(),
        "numpy": np.__version__,
        "gymnasium": gym.__version__,
        "cpus": os.cpu_count(),
    }


def write_json(path: str | Path, result: dict, indent: int = 2) -> Path:
    """``result`` as JSON at ``path`` (written atomically; the folders made as needed)."""
    path = Path(path)
    atomic_write_text(path, json.dumps(result, indent=indent) + "\n")
    return path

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
import platform
import shutil
import tempfile
import warnings
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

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


def read_model_bytes(path: str | Path) -> bytes:
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"{path}: no such model file")
    try:
        return path.read_bytes()
    except OSError as err:
        raise ValueError(f"{path}: not readable ({err})") from None


def load_torch_bytes(raw: bytes, path: str | Path) -> Any:
    """:func:`load_torch` of a file's bytes ``raw`` (``path`` names it in errors)."""
    import io

    import torch  # here, not at module level: importing the environments must not import torch

    try:
        return torch.load(io.BytesIO(raw), map_location="cpu", weights_only=True)
    except Exception as err:  # torch raises several types for corrupt or unsafe files
        raise ValueError(f"{path}: not a readable checkpoint ({type(err).__name__}: {one_line(err)})") from None


def one_line(err: BaseException, limit: int = 200) -> str:
    """An exception's message as one plain line (torch's are several lines with terminal colour codes)."""
    import re

    text = re.sub(r"\x1b\[[0-9;]*m", "", str(err)).strip()
    return (text.splitlines() or [""])[0][:limit]


def torch_bytes(payload) -> bytes:
    """``torch.save(payload)`` into memory: the canonical bytes of a payload (the archive's records are
    named ``archive/...`` whatever the file is called, and the same content gives the same bytes)."""
    import io

    import torch

    buf = io.BytesIO()
    torch.save(payload, buf)
    return buf.getvalue()


def save_sealed_torch(payload: dict, path: str | Path) -> None:
    """Seal ``payload`` (:func:`seal`) and write its canonical bytes (:func:`torch_bytes`) atomically: the bytes
    of the payload as loading gives it back, so that the check on load re-creates them exactly (pickle shares
    an object written twice; equal values written as separate objects, such as two one-character strings,
    come back as one cached object)."""
    import io

    import torch

    data = torch_bytes(seal(payload))
    data = torch_bytes(torch.load(io.BytesIO(data), weights_only=True))
    atomic_write(path, lambda tmp: tmp.write_bytes(data))


def load_sealed_torch(path: str | Path, legacy: bool = False) -> dict:
    """Load and verify a file written by :func:`save_sealed_torch` (:func:`check_sealed_bytes`); ``legacy``:
    a payload without a record is loaded with a warning."""
    raw = read_model_bytes(path)
    payload = load_torch_bytes(raw, path)
    check_sealed_bytes(payload, raw, path, legacy)
    return payload


def check_sealed_bytes(payload, raw: bytes, path: str | Path, legacy: bool = False) -> None:
    """:func:`verify` the payload loaded from the bytes ``raw`` (its checksum, finite values) and, when the
    running torch is the one that wrote it, that ``raw`` is exactly its content's canonical bytes
    (:func:`torch_bytes`), so a flipped byte outside the tensors and values (the archive's headers,
    timestamps or padding) is refused too."""
    verify(payload, path, legacy=legacy)
    record = payload.get(INTEGRITY)
    if record is not None:
        import torch

        if record.get("versions", {}).get("torch") == torch.__version__ and torch_bytes(payload) != raw:
            raise ValueError(
                f"{path}: the file's bytes are not the canonical bytes of its content (damaged after "
                f"it was written, or not written by save_sealed_torch)"
            )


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
    """The SHA-256 (hex) of ``payload``'s content: everything but the ``sha256`` field of its
    :data:`INTEGRITY` record (the library versions and file checksums in it are covered)."""
    h = hashlib.sha256()
    body = payload
    if isinstance(payload, dict) and isinstance(payload.get(INTEGRITY), dict):
        body = {**payload, INTEGRITY: {k: v for k, v in payload[INTEGRITY].items() if k != "sha256"}}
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


def verify(payload, path: str | Path, legacy: bool = False) -> None:
    """Check a loaded payload: its checksum matches its content and every floating-point value is finite.
    ``legacy``: a file of a format version written before checksums (loaded with a warning, unverified)."""
    if not isinstance(payload, dict):
        raise ValueError(f"{path}: not a checkpoint (a {type(payload).__name__}, expected a mapping)")
    record = payload.get(INTEGRITY)
    if record is None and legacy:
        warnings.warn(
            f"{path}: written before model files carried a checksum; its content cannot be verified "
            f"(save it again to add one)",
            UserWarning,
            stacklevel=3,
        )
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
    body = {k: v for k, v in meta.items() if k != INTEGRITY}
    record = {"files": {name: file_digest(folder / name) for name in names}, "versions": library_versions()}
    sealed = json.loads(json.dumps({**body, INTEGRITY: record}, default=float))  # as it reads back from JSON
    sealed[INTEGRITY]["sha256"] = digest(sealed)
    return sealed


def verify_files(folder: str | Path, meta: dict, legacy: bool = False) -> None:
    """Check a folder against its JSON record sealed by :func:`seal_files` (``legacy``: a format version
    written before checksums, loaded with a warning)."""
    folder = Path(folder)
    record = meta.get(INTEGRITY)
    if record is None and legacy:
        warnings.warn(
            f"{folder}: written before model folders carried checksums; its files cannot be verified "
            f"(save it again to add them)",
            UserWarning,
            stacklevel=3,
        )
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

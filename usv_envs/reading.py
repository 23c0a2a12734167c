"""Reading model files safely: every read bounded, every parse bounded, nothing followed.

- :func:`read_capped`: a file's bytes, refused unless it is a regular file (never a symbolic link, a FIFO
  or a device) of at most a stated size (:data:`MAX_MODEL_BYTES`, :data:`MAX_JSON_BYTES`,
  :data:`MAX_ARRAYS_BYTES`): at most the cap plus one byte is read, whatever size the file reports;
  :func:`read_folder`: a model folder's files, every entry of the folder a regular file;
- :func:`load_torch_bytes`, :func:`load_arrays_bytes`: a torch file (``weights_only=True``) and an ``.npz``
  file from their bytes, their zip records checked first (stored, and within the file: a record's
  declared size is what a reader allocates);
- :func:`parse_json`, :func:`load_json`: JSON nested at most :data:`MAX_JSON_DEPTH` levels, checked on the
  text before ``json.loads`` (which recurses);
- :func:`scenario_field`: a model's scenario is a built-in name or an embedded mapping, never a path;
- :func:`named_errors`, :func:`old_version`: the one-line ``ValueError`` naming the file.

Every refusal is one ``ValueError`` naming the file (:mod:`usv_envs.files` re-exports the names it had).
"""

from __future__ import annotations

import io
import json
import math
import os
import re
import stat
import struct
import zipfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "MAX_ARRAYS_BYTES",
    "MAX_JSON_BYTES",
    "MAX_JSON_DEPTH",
    "MAX_MODEL_BYTES",
    "MAX_ZIP_ENTRIES",
    "UPGRADE",
    "json_depth",
    "format_version",
    "load_arrays_bytes",
    "load_json",
    "load_torch_bytes",
    "named_errors",
    "old_version",
    "one_line",
    "parse_json",
    "read_capped",
    "read_folder",
    "read_model_bytes",
    "scenario_field",
]

UPGRADE = "usv-stackelberg upgrade-model"  # the one command that rewrites a model file of an older format version
# What a model file may make us read (each is read whole, at most its cap plus one byte, before it is parsed):
# a torch file (policy.pt, an IRL .pt): the project's are < 100 kB; this bounds what one reads and allocates
# the largest SB3 policy the hyperparameter schema allows (2^25 parameters): policy.pt 128 MiB, optimizers.pt 256 MiB
MAX_MODEL_BYTES = 512 * 2**20
MAX_JSON_BYTES = 2**20  # a model folder's config.json / state.json: the project's are < 10 kB
MAX_ARRAYS_BYTES = 2**20  # normalization.npz: a few arrays of 14 and 3 numbers (< 2 kB)
MAX_JSON_DEPTH = 64  # nesting of any JSON read here (the project's records: 5 levels; json.loads recurses)
MAX_PAYLOAD_DEPTH = 64  # nesting inside a model's payload (the checksum and the finite-value check recurse)
_BLOCK = 2**20  # bytes read at a time
# records of a .pt or .npz archive (one per tensor or array, and a few more): a policy of SAC's 10 critics of 16
# layers with its optimizer state has ~3,000; 200,000 empty records (16 MiB) made ZipFile allocate 245 MiB
MAX_ZIP_ENTRIES = 10_000
_DIRECTORY_ENTRY_BYTES = 128  # a record's share of the central directory: torch's take 61 (46 + name + zip64 extra)
MAX_JSON_FILE_BYTES = 64 * 2**20  # any other JSON file load_json reads (finished jobs, controller settings)


def one_line(err: BaseException, limit: int = 200) -> str:
    """An exception's message as one plain line (torch's are several lines with terminal colour codes)."""
    text = re.sub(r"\x1b\[[0-9;]*m", "", str(err)).strip()
    return (text.splitlines() or [""])[0][:limit]


def read_capped(path: str | Path, cap: int, what: str = "model file") -> bytes:
    """The bytes of the regular file ``path``, refused (one ``ValueError`` naming it) if it is missing, a
    symbolic link or not a regular file (a FIFO, a device, a folder), or larger than ``cap`` bytes: at most
    ``cap + 1`` bytes are read, whatever size the file reports."""
    path = Path(path)
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        raise ValueError(f"{path}: no such {what}") from None
    except OSError as err:
        raise ValueError(f"{path}: not readable ({err.strerror})") from None
    if stat.S_ISLNK(st.st_mode):
        raise ValueError(f"{path}: a symbolic link; a {what} is read only as a regular file")
    if not stat.S_ISREG(st.st_mode):
        raise ValueError(f"{path}: not a regular file; a {what} is read only as a regular file")
    flags = os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_NONBLOCK", 0)
    try:
        fd = os.open(path, flags)
    except OSError as err:
        raise ValueError(f"{path}: not readable ({err.strerror})") from None
    with os.fdopen(fd, "rb") as f:
        if not stat.S_ISREG(os.fstat(f.fileno()).st_mode):  # replaced between the check and the open
            raise ValueError(f"{path}: not a regular file; a {what} is read only as a regular file")
        chunks, size = [], 0
        while size <= cap:  # in blocks: f.read(cap + 1) would allocate the whole cap up front
            block = f.read(min(_BLOCK, cap + 1 - size))
            if not block:
                break
            chunks.append(block)
            size += len(block)
    data = b"".join(chunks)
    if len(data) > cap:
        raise ValueError(f"{path}: larger than {cap:,} bytes, the most a {what} may be")
    return data


def read_folder(folder: str | Path, caps: dict) -> dict:
    """``{name: bytes}`` of the files ``caps`` names in the model folder ``folder`` (:func:`read_capped`, each
    with its cap) after checking that every entry of the folder is a regular file (no symbolic links, no
    sub-folders, FIFOs or devices); other regular files are left alone."""
    folder = Path(folder)
    try:
        entries = sorted(os.scandir(folder), key=lambda e: e.name)
    except OSError as err:
        raise ValueError(f"{folder}: not a readable model folder ({err.strerror})") from None
    for e in entries:
        if e.is_symlink():
            raise ValueError(f"{folder}: {e.name} is a symbolic link; a model folder holds regular files only")
        if not e.is_file(follow_symlinks=False):
            raise ValueError(f"{folder}: {e.name} is not a regular file; a model folder holds regular files only")
    present = {e.name for e in entries}
    for name in caps:
        if name not in present:
            raise ValueError(f"{folder}: {name} is missing")
    return {name: read_capped(folder / name, cap) for name, cap in caps.items()}


def read_model_bytes(path: str | Path, cap: int | None = None) -> bytes:
    """A torch model file's bytes (:func:`read_capped` with ``cap``, by default :data:`MAX_MODEL_BYTES`)."""
    return read_capped(path, MAX_MODEL_BYTES if cap is None else cap, "model file")


def _check_archive(raw: bytes, path, what: str) -> zipfile.ZipFile:
    """``raw`` as a zip archive whose records are stored uncompressed (as ``torch.save`` and ``np.savez``
    write them) and fit in it: a record's declared size is what a reader allocates for it."""
    try:
        end = zipfile._EndRecData(io.BytesIO(raw))  # the end record (zip64 too): CPython's own reader's first step
    except (OSError, ValueError, EOFError, struct.error):
        end = None
    if end is None:
        raise ValueError(f"{path}: not a {what} (not a zip archive: no end of central directory record)")
    entries, directory = end[zipfile._ECD_ENTRIES_TOTAL], end[zipfile._ECD_SIZE]
    if entries > MAX_ZIP_ENTRIES:  # ZipFile would build an object per record first
        raise ValueError(f"{path}: not a {what} ({entries:,} records in its archive; at most {MAX_ZIP_ENTRIES:,})")
    if directory > MAX_ZIP_ENTRIES * _DIRECTORY_ENTRY_BYTES:  # ZipFile reads the directory by its size, not count
        raise ValueError(
            f"{path}: not a {what} (a central directory of {directory:,} bytes; at most "
            f"{MAX_ZIP_ENTRIES * _DIRECTORY_ENTRY_BYTES:,})"
        )
    try:
        archive = zipfile.ZipFile(io.BytesIO(raw))
        infos = archive.infolist()
    except (zipfile.BadZipFile, ValueError, OSError, EOFError) as err:
        raise ValueError(f"{path}: not a {what} (not a zip archive: {one_line(err)})") from None
    if len(infos) > MAX_ZIP_ENTRIES:  # an end record that understates its directory (which is bounded above)
        raise ValueError(f"{path}: not a {what} ({len(infos):,} records in its archive; at most {MAX_ZIP_ENTRIES:,})")
    for info in infos:
        if info.compress_type != zipfile.ZIP_STORED or info.file_size != info.compress_size:
            raise ValueError(f"{path}: not a {what} (record {info.filename[:60]!r} is compressed)")
    if sum(info.file_size for info in infos) > len(raw):
        raise ValueError(f"{path}: not a {what} (its records declare more bytes than the file has)")
    return archive


def load_torch_bytes(raw: bytes, path: str | Path) -> Any:
    """:func:`load_torch` of a file's bytes ``raw`` (``path`` names it in errors); the archive's records
    are checked first (:func:`_check_archive`)."""
    import torch  # here, not at module level: importing the environments must not import torch

    _check_archive(raw, path, "readable checkpoint")
    try:
        return torch.load(io.BytesIO(raw), map_location="cpu", weights_only=True)
    except Exception as err:  # torch raises several types for corrupt or unsafe files
        raise ValueError(f"{path}: not a readable checkpoint ({type(err).__name__}: {one_line(err)})") from None


def load_arrays_bytes(raw: bytes, path: str | Path) -> dict:
    """The arrays of an ``.npz`` file's bytes ``raw`` (``np.load(..., allow_pickle=False)``), each record's
    header read first: its shape and dtype must account for exactly the record's bytes, so a header that
    declares a large array allocates nothing."""
    from numpy.lib import format as npy

    archive = _check_archive(raw, path, "numpy .npz file")
    out = {}
    try:
        for info in archive.infolist():
            data = archive.read(info)
            f = io.BytesIO(data)
            version = npy.read_magic(f)
            if version not in ((1, 0), (2, 0)):
                raise ValueError(f"array format version {version}")
            header = npy.read_array_header_1_0 if version == (1, 0) else npy.read_array_header_2_0
            shape, _, dtype = header(f)
            if dtype.hasobject or math.prod(shape) * dtype.itemsize != len(data) - f.tell():
                raise ValueError(f"{info.filename[:60]!r} declares {shape} {dtype}, not its {len(data)} bytes")
            f.seek(0)
            out[info.filename.removesuffix(".npy")] = npy.read_array(f, allow_pickle=False)
    except Exception as err:  # numpy and zipfile raise several types for malformed records
        raise ValueError(f"{path}: not a numpy .npz file ({type(err).__name__}: {one_line(err)})") from None
    return out


def json_depth(data: bytes) -> int:
    """The deepest nesting of arrays and objects in the JSON text ``data`` (UTF-8 bytes: no multi-byte
    character holds an ASCII byte), counted without parsing, in linear time and without recursion: a quote
    preceded by an odd run of backslashes is escaped, the others open and close strings, and the brackets
    outside strings are counted. A regular expression over strings would rescan the rest of the text from every
    quote of an unterminated string: quadratic, an hour on 1 MB."""
    a = np.frombuffer(data, dtype=np.uint8)
    if a.size == 0:
        return 0
    slash = a == ord("\\")
    run = np.cumsum(slash)  # backslashes so far; minus the count at the last non-backslash: the run ending here
    run -= np.maximum.accumulate(np.where(slash, 0, run))
    before = np.concatenate([[0], run[:-1]])  # the run of backslashes just before each byte
    quote = (a == ord('"')) & (before % 2 == 0)
    inside = (np.cumsum(quote) % 2 == 1) | quote  # within a string, or one of its quotes
    opening = ((a == ord("[")) | (a == ord("{"))) & ~inside
    closing = ((a == ord("]")) | (a == ord("}"))) & ~inside
    steps = opening.astype(np.int64) - closing
    return int(max(np.cumsum(steps).max(), 0))


def parse_json(raw: bytes, path: str | Path, what: str) -> Any:
    """The JSON value of the bytes ``raw``: UTF-8, nested at most :data:`MAX_JSON_DEPTH` levels (checked on
    the text before ``json.loads``, which recurses), else a ``ValueError`` naming ``path`` as ``what``."""
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as err:
        raise ValueError(f"{path}: not a {what} file (not UTF-8 text: byte {err.start}: {err.reason})") from None
    depth = json_depth(raw)
    if depth > MAX_JSON_DEPTH:
        raise ValueError(f"{path}: not a {what} file (nested {depth} levels deep; at most {MAX_JSON_DEPTH})")
    try:
        return json.loads(text)
    except (json.JSONDecodeError, RecursionError, ValueError) as err:
        raise ValueError(f"{path}: not a {what} file ({one_line(err)})") from None


def load_json(path: str | Path, what: str, cap: int = MAX_JSON_FILE_BYTES) -> Any:
    """The JSON value in ``path`` (:func:`read_capped` at most ``cap`` bytes, :func:`parse_json`); an unreadable,
    oversized, too deeply nested or invalid file is a ``ValueError`` naming it as ``what``."""
    return parse_json(read_capped(path, cap, f"{what} file"), path, what)


@contextmanager
def named_errors(path: str | Path, what: str) -> Iterator[None]:
    """Any exception inside as one one-line ``ValueError`` naming ``path`` (a ``ValueError`` that already
    names it keeps its message; any other becomes "PATH: invalid WHAT (Type: message)")."""
    try:
        yield
    except ValueError as err:
        text = one_line(err, 300)
        raise ValueError(text if text.startswith(str(path)) else f"{path}: invalid {what} ({text})") from None
    except Exception as err:  # malformed content of any kind (a RecursionError, a TypeError) is one named error
        raise ValueError(f"{path}: invalid {what} ({type(err).__name__}: {one_line(err)})") from None


def format_version(payload, fmt: str) -> int | None:
    """``payload``'s ``version`` when it is a mapping of the format ``fmt`` whose version is an integer (JSON's
    ``true`` and ``1.0`` equal 1 in Python, and are no version); otherwise None."""
    if isinstance(payload, dict) and payload.get("format") == fmt and type(payload.get("version")) is int:
        return payload["version"]
    return None


def old_version(path: str | Path, what: str, version) -> ValueError:
    """The refusal of a model file of a format version written before checksums (loaded only once upgraded)."""
    return ValueError(
        f"{path}: {what} version {version} has no checksum and is not loaded; upgrade it explicitly "
        f"(verifying what can be): {UPGRADE} {path}"
    )


def scenario_field(value, path: str | Path):
    """A model file's ``scenario`` field: a built-in scenario's name or an embedded mapping, never a path
    (loading a model reads no other file)."""
    from .scenario import BUILTIN_SCENARIOS

    if (isinstance(value, str) and value in BUILTIN_SCENARIOS) or isinstance(value, dict):
        return value
    shown = repr(value)[:60] if isinstance(value, (str, int, float, bool, type(None))) else type(value).__name__
    raise ValueError(
        f"{path}: its scenario field must be a built-in scenario name {list(BUILTIN_SCENARIOS)} or a mapping, "
        f"got {shown}"
    )

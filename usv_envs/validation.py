"""Input validation shared by every package: each check names the field and what was expected.

Every check takes ``field`` (the dotted name the user wrote, e.g. ``scenario.integrator.dt``
or ``DOBSMCGains.K``) and raises ``ValueError`` with a message that starts with it, early,
before any work. Nothing is clipped or coerced silently: a value is accepted as given
(converted to ``float``/``tuple``) or refused.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

__all__ = ["check_keys", "choice", "matrix", "number", "positive_int", "symmetric_positive_definite", "vector"]


def _condition(positive: bool, nonneg: bool) -> str:
    return "a positive number" if positive else ("a number >= 0" if nonneg else "a finite number")


def shown(value: Any, limit: int = 80) -> str:
    """``repr(value)``, cut to ``limit`` characters (with its length) for an error message."""
    try:
        text = repr(value)
    except ValueError:  # an int past Python's 4,300-digit limit on str()
        return f"an {type(value).__name__} too large to show"
    return text if len(text) <= limit else f"{text[: limit - 3]}... ({len(text):,} characters)"


def number(field: str, value: Any, positive: bool = False, nonneg: bool = False) -> float:
    """``value`` as a finite float (``> 0`` with ``positive``, ``>= 0`` with ``nonneg``); bools are refused."""
    if isinstance(value, bool):
        raise ValueError(f"{field} must be {_condition(positive, nonneg)}, got {shown(value)}")
    try:
        x = float(value)
    except (TypeError, ValueError, OverflowError):  # OverflowError: an int of hundreds of digits
        raise ValueError(f"{field} must be {_condition(positive, nonneg)}, got {shown(value)}") from None
    if not math.isfinite(x) or (positive and x <= 0) or (nonneg and x < 0):
        raise ValueError(f"{field} must be {_condition(positive, nonneg)}, got {shown(value)}")
    return x


def vector(
    field: str, value: Any, n: int = 3, positive: bool = False, nonneg: bool = False, scalar_ok: bool = False
) -> tuple[float, ...]:
    """``value`` as a tuple of ``n`` finite floats; with ``scalar_ok`` a number stands for ``n`` copies.
    Each element is checked like :func:`number` and named ``field[i]``."""
    if scalar_ok and (isinstance(value, (int, float, np.number)) and not isinstance(value, bool)):
        return (number(field, value, positive, nonneg),) * n
    if isinstance(value, np.ndarray) and value.ndim == 1:
        value = value.tolist()
    if not isinstance(value, (list, tuple)) or len(value) != n:
        what = f"a number or a list of {n} numbers" if scalar_ok else f"a list of {n} numbers"
        raise ValueError(f"{field} must be {what}, got {value!r}")
    return tuple(number(f"{field}[{i}]", v, positive, nonneg) for i, v in enumerate(value))


def positive_int(field: str, value: Any) -> int:
    """``value`` as an int >= 1 (bools and floats are refused)."""
    if not isinstance(value, (int, np.integer)) or isinstance(value, bool) or value < 1:
        raise ValueError(f"{field} must be a positive integer, got {value!r}")
    return int(value)


def seed_value(field: str, seed: Any) -> int | None:
    """A reset seed: None, or an integer >= 0 (a Python or NumPy integer, returned as ``int``); a bool, a
    float, a string or anything else is refused with a one-line error (Gymnasium's own would name no field)."""
    if seed is None:
        return None
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"{field} must be None or an integer >= 0, got {seed!r} ({type(seed).__name__})")
    return int(seed)


def optional_callable(field: str, value: Any, signature: str) -> Any:
    """``value`` if it is None or callable; anything else is refused, naming the expected ``signature``."""
    if value is not None and not callable(value):
        raise ValueError(f"{field} must be None or a callable {signature}, got {value!r}")
    return value


def choice(field: str, value: Any, options) -> Any:
    """``value`` if it is one of ``options`` (compared by equality; unhashable values are refused too)."""
    if not isinstance(value, (str, int, float, type(None))) or value not in tuple(options):
        raise ValueError(f"{field} must be one of {sorted(options)}, got {value!r}")
    return value


def check_keys(field: str, cfg: Any, allowed, required=frozenset()) -> dict:
    """``cfg`` as a dict after checking it is a mapping with keys among ``allowed`` and all of ``required``."""
    where = f"{field}: " if field else ""
    if not isinstance(cfg, Mapping):
        raise ValueError(f"{field or 'config'} must be a mapping, got {cfg!r}")
    unknown = set(cfg) - set(allowed)
    if unknown:
        names = sorted(map(str, unknown))
        raise ValueError(f"{where}unknown keys {names}; expected some of {sorted(allowed)}")
    missing = set(required) - set(cfg)
    if missing:
        raise ValueError(f"{where}missing keys {sorted(missing)}")
    return dict(cfg)


def symmetric_positive_definite(field: str, value: Any, n: int = 3, semidefinite: bool = False) -> np.ndarray:
    """A read-only ``n x n`` weight from a number (multiple of I), a list of ``n`` (diagonal) or a
    matrix; it must be finite, symmetric and positive definite (``semidefinite``: positive semidefinite)."""
    if isinstance(value, bool):
        raise ValueError(f"{field} must be a number, a list of {n} or a {n}x{n} matrix, got {value!r}")
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{field} must be a number, a list of {n} or a {n}x{n} matrix, got {value!r}") from None
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{field} must be finite, got {value!r}")
    if arr.ndim == 0:
        arr = float(arr) * np.eye(n)
    elif arr.shape == (n,):
        arr = np.diag(arr)
    elif arr.shape != (n, n):
        raise ValueError(f"{field} must be a number, a list of {n} or a {n}x{n} matrix, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{field} must be finite, got {value!r}")
    if not np.allclose(arr, arr.T):
        raise ValueError(f"{field} must be symmetric, got {arr.tolist()}")
    eig = np.linalg.eigvalsh(arr)
    if semidefinite and np.min(eig) < -1e-12 * max(1.0, float(np.max(np.abs(eig)))):
        raise ValueError(f"{field} must be positive semidefinite, got eigenvalues {eig}")
    if not semidefinite and np.min(eig) <= 0:
        raise ValueError(f"{field} must be positive definite, got eigenvalues {eig}")
    arr.setflags(write=False)
    return arr


def matrix(field: str, value: Any, n: int) -> np.ndarray:
    """A finite ``n x n`` matrix from a number (multiple of I) or a matrix."""
    try:
        arr = np.array(value, dtype=float)  # a copy: the caller may keep a read-only original
    except (TypeError, ValueError):
        raise ValueError(f"{field} must be a scalar or a finite {n}x{n} matrix, got {value!r}") from None
    if arr.ndim == 0:
        arr = float(arr) * np.eye(n)
    if arr.shape != (n, n) or not np.all(np.isfinite(arr)):
        raise ValueError(f"{field} must be a scalar or a finite {n}x{n} matrix, got shape {arr.shape}")
    return arr

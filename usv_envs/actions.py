"""The players' actions: validation (named errors) and physical actuator saturation."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

__all__ = ["COMPONENTS", "clip", "clip_batch", "validate_action"]

COMPONENTS = ("X (surge force)", "Y (sway force)", "N (yaw moment)")


def validate_action(agent: str, action, batch: int | None):
    """Check one player's action: shape (3,) (or (batch, 3)), real dtype, finite.

    Returns three floats (one vessel) or a float64 array (n, 3). Raises ``ValueError``
    naming the agent and, for a non-finite value, the component.
    """
    if batch is None and isinstance(action, np.ndarray) and action.shape == (3,) and action.dtype.kind == "f":
        a0, a1, a2 = action.tolist()
        if math.isfinite(a0 + a1 + a2):
            return a0, a1, a2
    arr = np.asarray(action)
    if arr.dtype.kind not in "fiu":
        raise ValueError(f"{agent} action must be real numbers (float dtype), got dtype {arr.dtype}")
    shape = (3,) if batch is None else (batch, 3)
    if arr.shape != shape:
        raise ValueError(f"{agent} action must have shape {shape} ([X, Y, N] in N, N, N m), got {arr.shape}")
    arr = arr.astype(np.float64, copy=False)
    finite = np.isfinite(arr)
    if not finite.all():
        bad = np.argwhere(~finite)[0]
        comp = COMPONENTS[bad[-1]]
        where = "" if batch is None else f" (env {bad[0]})"
        raise ValueError(f"{agent} action component {comp}{where} is {arr[tuple(bad)]}; expected a finite number")
    if batch is None:
        return tuple(arr.tolist())
    return arr


def clip(a: Sequence[float], lim: tuple[float, float, float]):
    """One vessel: ``(saturated force, saturated flags)`` as two 3-tuples."""
    a0, a1, a2 = a
    l0, l1, l2 = lim
    s0, s1, s2 = a0 > l0 or a0 < -l0, a1 > l1 or a1 < -l1, a2 > l2 or a2 < -l2
    if s0:
        a0 = l0 if a0 > 0 else -l0
    if s1:
        a1 = l1 if a1 > 0 else -l1
    if s2:
        a2 = l2 if a2 > 0 else -l2
    return (a0, a1, a2), (s0, s1, s2)


def clip_batch(a: np.ndarray, lim: tuple[float, float, float]):
    """A batch (n, 3): ``(three (n,) force components, (n, 3) saturated flags)``."""
    lim_arr = np.asarray(lim)
    c = np.minimum(np.maximum(a, -lim_arr), lim_arr)
    sat = c != a
    c = c.T
    return (c[0], c[1], c[2]), sat

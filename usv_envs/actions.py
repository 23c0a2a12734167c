"""The players' actions: validation with named errors (saturation is the simulator's, in its kernel)."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["COMPONENTS", "as_array", "validate_action"]

COMPONENTS = ("X (surge force)", "Y (sway force)", "N (yaw moment)")


def as_array(agent: str, action) -> np.ndarray:
    """``np.asarray(action)``, its failures (a ragged list, a torch tensor that requires grad, ...) as one
    ``ValueError`` naming the agent."""
    try:
        return np.asarray(action)
    except (ValueError, TypeError, RuntimeError) as err:
        hint = " (detach it first)" if "requires grad" in str(err) else ""
        raise ValueError(
            f"{agent} action must be 3 real numbers ([X, Y, N] in N, N, N m), got a "
            f"{type(action).__name__} numpy cannot read as one array{hint}"
        ) from None


def validate_action(agent: str, action, batch: int | None):
    """Check one player's action: shape (3,) (or (batch, 3)), real dtype, finite.

    Returns three floats (one vessel) or a float64 array (n, 3). Raises ``ValueError``
    naming the agent and, for a non-finite value, the component.
    """
    # the fast path for float64/32/16 (``tolist`` gives Python floats); a longdouble array goes the general way,
    # cast to float64 like every other action
    if (
        batch is None
        and isinstance(action, np.ndarray)
        and action.shape == (3,)
        and action.dtype.kind == "f"
        and action.dtype.itemsize <= 8
    ):
        a0, a1, a2 = action.tolist()
        if math.isfinite(a0 + a1 + a2):
            return a0, a1, a2
    arr = as_array(agent, action)
    if arr.dtype.kind not in "fiu":
        raise ValueError(f"{agent} action must be real numbers (float dtype), got dtype {arr.dtype}")
    shape = (3,) if batch is None else (batch, 3)
    if arr.shape != shape:
        raise ValueError(f"{agent} action must have shape {shape} ([X, Y, N] in N, N, N m), got {arr.shape}")
    given = arr
    with np.errstate(over="ignore"):  # a wider float beyond float64's range becomes inf, named below
        arr = arr.astype(np.float64, copy=False)
    finite = np.isfinite(arr)
    if not finite.all():
        bad = np.argwhere(~finite)[0]
        comp = COMPONENTS[bad[-1]]
        where = "" if batch is None else f" (env {bad[0]})"
        value = given[tuple(bad)]
        why = "outside float64's range" if np.isfinite(value) else "not finite"
        raise ValueError(f"{agent} action component {comp}{where} is {value!s} ({why}); expected a finite number")
    if batch is None:
        return tuple(arr.tolist())
    return arr

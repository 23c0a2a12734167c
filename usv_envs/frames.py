"""Math namespaces and the rotation ``J(psi)``, for code that runs on one vessel (floats) or a batch.

The physics in this package is written once, component by component, and runs on
Python floats for a single vessel (fast: no array overhead per operation) or on
numpy arrays of shape ``(n,)`` for ``n`` vessels at once. The namespace is picked
from the type of an argument, never by the caller.

``math.sin``/``math.cos`` agree bit for bit with ``numpy.sin``/``numpy.cos`` on
float64 for the builds we test on (the vector-equals-single test checks it);
``math.atan2`` does not, so the scalar namespace uses numpy's.

The rotation from the body frame to the earth frame (Fossen 2011, eq. 2.41) is
``J(psi) = [[c, -s, 0], [s, c, 0], [0, 0, 1]]`` with ``c, s = cos psi, sin psi``. It is
written here once: :func:`body_to_earth` (``J nu``) and :func:`earth_to_body` (``J' x``)
on components (compiled, so the kernels inline them), :func:`rotation` as a matrix for matrix code.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
from numba import njit

__all__ = ["ARRAY", "SCALAR", "body_to_earth", "cos_sin", "earth_to_body", "ops_for", "rotation", "wrap_angle"]


def _scalar_atan2(y: float, x: float) -> float:
    return float(np.arctan2(y, x))


SCALAR = SimpleNamespace(sin=math.sin, cos=math.cos, atan2=_scalar_atan2)
ARRAY = SimpleNamespace(sin=np.sin, cos=np.cos, atan2=np.arctan2)


def ops_for(x: object) -> SimpleNamespace:
    """The namespace for ``x``: ``SCALAR`` for a float, ``ARRAY`` otherwise."""
    return SCALAR if isinstance(x, float) else ARRAY


_TWO_PI = 2.0 * math.pi


@njit(cache=True)
def wrap_angle(a):
    """Wrap an angle (float or array, rad) to the interval (-pi, pi]."""
    return math.pi - (math.pi - a) % _TWO_PI


def cos_sin(psi):
    """``(cos psi, sin psi)`` for a float or an array."""
    if isinstance(psi, float):
        return math.cos(psi), math.sin(psi)
    return np.cos(psi), np.sin(psi)


@njit(cache=True, inline="always")
def body_to_earth(c, s, x, y):
    """The planar part of ``J(psi) [x, y, .]``: ``(c x - s y, s x + c y)``."""
    return c * x - s * y, s * x + c * y


@njit(cache=True, inline="always")
def earth_to_body(c, s, x, y):
    """The planar part of ``J(psi)' [x, y, .]``: ``(c x + s y, c y - s x)``."""
    return c * x + s * y, c * y - s * x


def rotation(psi) -> np.ndarray:
    """``J(psi)`` as a matrix: (3, 3) for a float, (n, 3, 3) for an array of headings."""
    c, s = cos_sin(psi)
    psi = np.asarray(psi, dtype=float)
    J = np.zeros((*psi.shape, 3, 3))
    J[..., 0, 0] = c
    J[..., 0, 1] = -s
    J[..., 1, 0] = s
    J[..., 1, 1] = c
    J[..., 2, 2] = 1.0
    return J

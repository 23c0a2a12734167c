"""The rotation ``J(psi)`` on components and the heading wrap, compiled for the kernels (inlined).

``J(psi) = [[c, -s, 0], [s, c, 0], [0, 0, 1]]`` (:func:`usv_envs.model.J`), ``c, s = cos psi, sin psi``.
"""

from __future__ import annotations

import math

from numba import njit

__all__ = ["body_to_earth", "earth_to_body", "wrap_angle"]

_TWO_PI = 2.0 * math.pi


@njit(cache=True)
def wrap_angle(a):
    """Wrap an angle (float or array, rad) to the interval (-pi, pi]."""
    return math.pi - (math.pi - a) % _TWO_PI


@njit(cache=True, inline="always")
def body_to_earth(c, s, x, y):
    """The planar part of ``J(psi) [x, y, .]``: ``(c x - s y, s x + c y)``."""
    return c * x - s * y, s * x + c * y


@njit(cache=True, inline="always")
def earth_to_body(c, s, x, y):
    """The planar part of ``J(psi)' [x, y, .]``: ``(c x + s y, c y - s x)``."""
    return c * x + s * y, c * y - s * x

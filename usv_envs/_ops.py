"""Math namespaces for code that runs on one vessel (floats) or on a batch (arrays).

The physics in this package is written once, component by component, and runs on
Python floats for a single vessel (fast: no array overhead per operation) or on
numpy arrays of shape ``(n,)`` for ``n`` vessels at once. The namespace is picked
from the type of an argument, never by the caller.

``math.sin``/``math.cos`` agree bit for bit with ``numpy.sin``/``numpy.cos`` on
float64 for the builds we test on (the vector-equals-single test checks it);
``math.atan2`` does not, so the scalar namespace uses numpy's.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

__all__ = ["SCALAR", "ARRAY", "ops_for", "wrap_angle"]


def _scalar_atan2(y: float, x: float) -> float:
    return float(np.arctan2(y, x))


SCALAR = SimpleNamespace(sin=math.sin, cos=math.cos, atan2=_scalar_atan2)
ARRAY = SimpleNamespace(sin=np.sin, cos=np.cos, atan2=np.arctan2)


def ops_for(x: object) -> SimpleNamespace:
    """The namespace for ``x``: ``SCALAR`` for a float, ``ARRAY`` otherwise."""
    return SCALAR if isinstance(x, float) else ARRAY


_TWO_PI = 2.0 * math.pi


def wrap_angle(a):
    """Wrap an angle (float or array, rad) to the interval (-pi, pi]."""
    return math.pi - (math.pi - a) % _TWO_PI

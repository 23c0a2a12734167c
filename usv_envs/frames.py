"""Math namespaces and the rotation ``J(psi)``, for code that runs on one vessel (floats) or a batch.

Some physics in this package (the disturbances, the references) is written once, component by
component, and runs on Python floats for a single vessel (fast: no array overhead per operation) or
on numpy arrays of shape ``(n,)`` for ``n`` vessels at once. The namespace is picked from the type
of an argument, never by the caller.

``math.sin``/``math.cos`` agree bit for bit with ``numpy.sin``/``numpy.cos`` on
float64 for the builds we test on (the vector-equals-single test checks it);
``math.atan2`` does not, so the scalar namespace uses numpy's.

The rotation from the body frame to the earth frame (Fossen 2011, eq. 2.41) is
``J(psi) = [[c, -s, 0], [s, c, 0], [0, 0, 1]]``: :func:`usv_envs.model.J` (here as :func:`rotation`,
a matrix for matrix code); its component form for the kernels is :mod:`usv_envs._fast.frames`.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

from .model import J as rotation

__all__ = ["ARRAY", "SCALAR", "ops_for", "rotation"]


def _scalar_atan2(y: float, x: float) -> float:
    return float(np.arctan2(y, x))


SCALAR = SimpleNamespace(sin=math.sin, cos=math.cos, atan2=_scalar_atan2)
ARRAY = SimpleNamespace(sin=np.sin, cos=np.cos, atan2=np.arctan2)


def ops_for(x: object) -> SimpleNamespace:
    """The namespace for ``x``: ``SCALAR`` for a float, ``ARRAY`` otherwise."""
    return SCALAR if isinstance(x, float) else ARRAY

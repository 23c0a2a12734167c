"""Named slots of a packed float64 array: the one place a kernel's memory layout is written down.

A compiled kernel takes its constants as one float64 array (one argument, one signature). A
:func:`layout` names every slot of such an array: ``L.dt`` is the index of a scalar, ``L.weights``
and ``L.weights_end`` bound a block, so a kernel reads ``P[L.dt]`` and
``P[L.weights:L.weights_end].reshape(3, 3, 3)``, never ``P[67]``. The layout is a named tuple of
ints, which numba freezes as compile-time constants when a kernel reads it as a global (no cost
per call). :meth:`pack` builds the array from named values, checking each block's size.
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np

__all__ = ["layout"]


def layout(typename: str, **fields: int | tuple[int, ...]):
    """A layout named ``typename`` with ``fields`` (name -> shape: an int size or a shape tuple; 1 for a
    scalar), in order. Its attributes: ``<name>`` (first index), ``<name>_end`` (one past the last, for
    blocks), and ``size`` (the array's length)."""
    names, values, shapes = [], [], {}
    start = 0
    for name, shape in fields.items():
        shape = (shape,) if isinstance(shape, int) else tuple(shape)
        size = math.prod(shape)
        if size < 1:
            raise ValueError(f"layout {typename}: field {name!r} must have a positive size, got shape {shape}")
        shapes[name] = shape
        names.append(name)
        values.append(start)
        if shape != (1,):
            names.append(f"{name}_end")
            values.append(start + size)
        start += size
    names.append("size")
    values.append(start)
    base = namedtuple(typename, names)

    class Layout(base):
        __slots__ = ()
        SHAPES = shapes

        def pack(self, **values) -> np.ndarray:
            """The packed array of ``values`` (every field, by name, each of its field's shape)."""
            missing, unknown = set(self.SHAPES) - set(values), set(values) - set(self.SHAPES)
            if missing or unknown:
                raise ValueError(f"{typename}.pack: missing {sorted(missing)}, unknown {sorted(unknown)}")
            P = np.empty(self.size)
            for name, shape in self.SHAPES.items():
                a = np.asarray(values[name], dtype=np.float64)
                if a.size != math.prod(shape):
                    raise ValueError(f"{typename}.pack: {name} must have shape {shape}, got {a.shape}")
                P[self.slot(name)] = a.ravel() if shape != (1,) else a.reshape(())
            return P

        def slot(self, name: str):
            """The index (scalar) or slice (block) of field ``name``."""
            start = getattr(self, name)
            return start if self.SHAPES[name] == (1,) else slice(start, getattr(self, f"{name}_end"))

        def read(self, P: np.ndarray, name: str):
            """Field ``name`` of the packed array ``P``, in its shape (a float for a scalar)."""
            shape = self.SHAPES[name]
            return float(P[self.slot(name)]) if shape == (1,) else P[self.slot(name)].reshape(shape)

    Layout.__name__ = Layout.__qualname__ = typename
    return Layout(*values)

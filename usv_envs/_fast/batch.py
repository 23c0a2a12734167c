"""Compiled kernels over independent runs: one serial build and one parallel build of the same code.

A batch kernel loops over the runs of a batch (axis 0 of its first argument) with ``numba.prange``
and computes each run by the same arithmetic alone. :func:`batch_kernel` compiles it twice: serial
(``prange`` is then a plain ``range``) and parallel over threads, and calls the parallel build from
:data:`PARALLEL_RUNS` runs up, where the threads' start-up costs less than they save. A run's numbers
do not depend on the batch or the build (tested).
"""

from __future__ import annotations

import re
import types

from numba import njit

__all__ = ["PARALLEL_RUNS", "batch_kernel", "specialize"]

PARALLEL_RUNS = 256  # from this many runs on, a batch kernel splits them over threads (numba.prange)


def batch_kernel(fn):
    """``fn`` (a loop over independent runs with ``prange``; its first argument has the runs on axis 0)
    compiled twice: serial, and parallel over threads for :data:`PARALLEL_RUNS` runs or more. Each run is
    computed by the same code alone either way, so the numbers do not depend on the batch (tested). The
    parallel build is a separately named function, so numba's on-disk cache (keyed on the name, not the
    flags) keeps the two apart. ``call.serial`` is the serial dispatcher (callable from compiled code)."""
    serial = njit(cache=True)(fn)
    parallel = njit(cache=True, parallel=True)(specialize(fn, "parallel"))

    def call(*args):
        return (parallel if args[0].shape[0] >= PARALLEL_RUNS else serial)(*args)

    call.serial, call.parallel = serial, parallel
    call.__doc__, call.__name__ = fn.__doc__, fn.__name__.lstrip("_")
    return call


def binding_name(*fns) -> str:
    """A suffix that names compiled functions ``fns`` by module and qualified name (an identifier), so
    two bindings of one source never share a name, in memory or in numba's on-disk cache."""
    text = "__".join(f"{f.__module__}.{getattr(f, '__qualname__', f.__name__)}" for f in fns)
    return re.sub(r"\W", "_", text)


def specialize(fn, suffix: str, **names):
    """A copy of the Python function ``fn`` named ``<name>_<suffix>`` that reads the globals ``names``
    (e.g. ``STEP=rk4_step``) in place of its module's: one source, one compiled build per binding. The
    name keeps numba's on-disk cache (keyed on the name) apart per binding; bind once the module is
    loaded (the copy sees its globals as they are then)."""
    scope = dict(fn.__globals__)
    scope.update(names)
    twin = types.FunctionType(fn.__code__, scope, f"{fn.__name__}_{suffix}", fn.__defaults__, fn.__closure__)
    twin.__qualname__ = f"{fn.__qualname__}_{suffix}"
    twin.__doc__ = fn.__doc__
    return twin

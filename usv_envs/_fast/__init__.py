"""The compiled fast path of the simulator and the controllers, behind one seam.

Everything here is private: the readable specifications live outside (the model in
:mod:`usv_envs.model`, the simulator's step in :mod:`usv_envs.simulator`, each controller's ``act``),
and each kernel here is tested equal to its specification. Packed arrays are read only through a
named :func:`~usv_envs._fast.layout.layout`; nothing outside this package (and the controllers'
own ``_fast`` modules) knows a memory layout.
"""

from .batch import PARALLEL_RUNS, batch_kernel
from .layout import layout

__all__ = ["PARALLEL_RUNS", "batch_kernel", "layout"]

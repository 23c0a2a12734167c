"""The players' info of a simulator state, and the measured arrays a controller reads every step.

:class:`StateInfo` is the info a rollout hands its players: a read-only mapping over a
:class:`usv_envs.simulator.SimState` whose values are computed when a key is read (a controller
reads a few keys each step). :func:`measured` gives any info mapping's measured pose, velocity,
tracking errors and reference in one piece: from the packed state for a :class:`StateInfo`, key by
key for any other mapping (the envs' dicts); the same numbers either way (tested).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from ._fast.layout import layout
from .simulator import COLUMNS, INFO_GETTERS, INFO_KEYS, SCALARS

__all__ = ["MEASURED", "StateInfo", "measured"]

# the columns of measured()'s first array (a controller's kernel reads them by these names)
MEASURED = layout("Measured", eta=3, nu=3, e=3, theta=3)
_MEASURED = slice(COLUMNS["eta_meas"][0], COLUMNS["theta_meas"][1])  # the state's record holds them in one block
_ORDER = [COLUMNS[f"{k}_meas"][0] - _MEASURED.start for k in MEASURED.SHAPES]
if _ORDER != [getattr(MEASURED, k) for k in MEASURED.SHAPES]:
    raise ImportError("usv_envs.info: the record's measured columns are not in MEASURED's order")


class StateInfo(Mapping):
    """The info of a state, read lazily: the batched values, or with ``run=i`` run ``i``'s alone (floats
    for :data:`usv_envs.simulator.SCALARS`)."""

    __slots__ = ("run", "s")

    def __init__(self, s, run: int | None = None) -> None:
        self.s, self.run = s, run

    def __getitem__(self, key):
        v = INFO_GETTERS[key](self.s)
        if self.run is None:
            return v
        v = v[self.run]
        return SCALARS[key](v) if key in SCALARS else v

    def __iter__(self):
        return iter(INFO_KEYS)

    def __len__(self) -> int:
        return len(INFO_KEYS)


def measured(info: Mapping) -> tuple[np.ndarray, np.ndarray, bool]:
    """``(meas (n, 12), ref (n, 9), single)`` of a step's info: ``eta``, ``nu``, ``e``, ``theta`` as
    measured, the reference and its two derivatives, and whether the info is one vessel's ((3,) values)
    rather than a batch's. A :class:`StateInfo` gives them in one piece from the packed state (a copy);
    any other mapping is read key by key."""
    if isinstance(info, StateInfo):
        rows = slice(None) if info.run is None else slice(info.run, info.run + 1)
        return info.s.data[rows, _MEASURED].copy(), info.s.ref[rows], info.run is not None
    eta = np.asarray(info["eta"], dtype=np.float64)
    single = eta.ndim == 1
    eta = eta.reshape(-1, 3)
    n = eta.shape[0]
    rest = [np.asarray(info[k], dtype=np.float64).reshape(n, 3) for k in ("nu", "e", "theta")]
    ref = [np.asarray(info[k], dtype=np.float64).reshape(n, 3) for k in ("eta_ref", "eta_ref_dot", "eta_ref_ddot")]
    return np.concatenate([eta, *rest], axis=1), np.concatenate(ref, axis=1), single

"""What depends on time alone, tabulated on the step grid ``t_k = k dt``."""

from __future__ import annotations

import numpy as np

__all__ = ["TimeGrid"]


class TimeGrid:
    """Columns: ``t``, the reference's nine components, and the summed force of the
    time-only disturbances (sinusoids). Rows are computed in vectorized chunks as
    the episode reaches them, so a step looks values up instead of evaluating
    transcendental functions, and one vessel and a batch read identical numbers.
    The cache holds at most ``MAX_CACHED`` steps (11 min at dt = 0.01 s); later rows
    are computed on demand by the same vectorized functions.
    """

    CHUNK = 4096
    MAX_CACHED = 1 << 16

    def __init__(self, reference, time_forces: list, dt: float) -> None:
        self.reference = reference
        self.time_forces = time_forces
        self.dt = dt
        self.columns = np.empty((13, 0))
        self._extend(self.CHUNK - 1)

    def compute(self, k: np.ndarray) -> np.ndarray:
        """Rows for the step indices ``k`` (an int array), (13, len(k)), without caching."""
        t = np.asarray(k) * self.dt
        ref = self.reference(t)
        force = [np.zeros_like(t)] * 3
        for d in self.time_forces:
            force = [a + b for a, b in zip(force, d.force(t, None, None))]
        block = np.empty((13, t.shape[0]))
        for i, c in enumerate((t, *ref, *force)):
            block[i] = c  # broadcasts constant components
        return block

    def _extend(self, k_max: int) -> None:
        n0 = self.columns.shape[1]
        n1 = min(max(int(k_max) + 1, n0 + self.CHUNK), self.MAX_CACHED)
        if n1 <= n0:
            return
        block = self.compute(np.arange(n0, n1))
        self.columns = np.concatenate([self.columns, block], axis=1)
        self.columns_t = np.ascontiguousarray(self.columns.T)  # rows as (k, 13), for one-row lookups

    def batch(self, k: np.ndarray) -> np.ndarray:
        """Rows ``k`` as a (13, n) array (a broadcast view when all runs are at the same step)."""
        kmax = int(k.max())
        if kmax == int(k.min()) and kmax < self.columns.shape[1]:
            return np.broadcast_to(self.columns[:, kmax : kmax + 1], (13, k.shape[0]))
        if kmax >= self.columns.shape[1]:
            self._extend(kmax)
            if kmax >= self.columns.shape[1]:
                inside = k < self.columns.shape[1]
                out = np.empty((13, k.shape[0]))
                out[:, inside] = self.columns[:, k[inside]]
                out[:, ~inside] = self.compute(k[~inside])
                return out
        return self.columns[:, k]

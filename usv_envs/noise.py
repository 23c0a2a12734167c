"""Random processes as values: per-run noise streams and Gauss-Markov processes, stepped purely.

Each run's noise comes from its own generator (seeded from the environment's generator at reset) and
is drawn in blocks of :data:`NormalStream.BLOCK` vectors, so a batch of runs draws exactly the numbers
the same runs draw one at a time. The state of a stream (:class:`StreamState`) and of a process
(:class:`GaussMarkovState`) is a value that the simulator's state carries: reading or advancing
returns a new state and leaves the old one as it was (a refill draws from a copy of a run's
generator), so stepping a copy of a state twice gives the same numbers.

All runs of a stream refill their blocks at the same step (one position for the batch): a run that
restarts mid-block fills the rest of the current block from its new generator. A generator's numbers
do not depend on how they are split into draws, so each run reads the same sequence as if it had its
own position.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

__all__ = ["GaussMarkov", "GaussMarkovState", "NormalStream", "StreamState", "run_generator"]


def run_generator(rng: np.random.Generator) -> np.random.Generator:
    """A run's own generator, seeded by one draw from ``rng`` (the environment's generator)."""
    return np.random.Generator(np.random.PCG64(int(rng.integers(0, 2**63))))


def _copy(gen: np.random.Generator) -> np.random.Generator:
    bits = np.random.PCG64()
    bits.state = gen.bit_generator.state
    return np.random.Generator(bits)


class StreamState(NamedTuple):
    """A stream's state: the current block of every run ``buf`` (n, BLOCK, dim), the row the next read
    takes (``BLOCK``: a refill first) and each run's generator (None before its reset)."""

    buf: np.ndarray
    pos: int
    gens: tuple


class NormalStream:
    """Per-run streams of standard normal vectors (``dim``) for ``n`` runs (module docstring)."""

    BLOCK = 128

    def __init__(self, dim: int, n: int) -> None:
        self.dim, self.n = dim, n

    def initial(self) -> StreamState:
        """The state before any run's reset."""
        return StreamState(np.zeros((self.n, self.BLOCK, self.dim)), self.BLOCK, (None,) * self.n)

    def start(self, state: StreamState, gens: dict, read: bool = False) -> tuple[StreamState, np.ndarray | None]:
        """The state in which the runs of ``gens`` (run index -> generator) read from their generator
        from now on; with ``read``, also their first vectors now ((len(gens), dim), in the dict's order)."""
        k = len(gens)
        all_gens = list(state.gens)
        buf, first = state.buf, np.empty((k, self.dim)) if read else None
        rest = self.BLOCK - state.pos  # rows left in the current block
        if rest:
            buf = buf.copy()
        for j, (i, gen) in enumerate(gens.items()):
            all_gens[i] = gen
            draw = gen.standard_normal((int(read) + rest, self.dim))
            if read:
                first[j] = draw[0]
            buf[i, state.pos :] = draw[int(read) :]
        return StreamState(buf, state.pos, tuple(all_gens)), first

    def next(self, state: StreamState) -> tuple[np.ndarray, StreamState]:
        """The next vector of every run (n, dim) and the stream's next state."""
        buf, pos, gens = state
        if pos == self.BLOCK:
            buf, fresh = np.empty_like(buf), []
            for i, gen in enumerate(gens):
                if gen is None:
                    raise RuntimeError("a noise stream was read before reset(rng)")
                gen = _copy(gen)  # the old state keeps its generator as it was
                buf[i] = gen.standard_normal((self.BLOCK, self.dim))
                fresh.append(gen)
            gens, pos = tuple(fresh), 0
        return buf[:, pos], StreamState(buf, pos + 1, gens)


class GaussMarkovState(NamedTuple):
    """A Gauss-Markov process's value ``x`` ((dim,) for one run, (n, dim) for a batch) and its noise."""

    x: np.ndarray
    stream: StreamState


class GaussMarkov:
    """Vector Ornstein-Uhlenbeck process ``dx = -(x - mean)/T dt + sigma sqrt(2/T) dW``, batched, by its
    exact discretization ``x+ = mean + a (x - mean) + sigma sqrt(1 - a^2) w``, ``a = exp(-dt/T)``, each
    run started from the stationary distribution at its reset."""

    def __init__(self, mean, sigma, time_constant, dt, batch):
        self.mean = np.asarray(mean, dtype=float)
        self.sigma = np.asarray(sigma, dtype=float)
        self.dim = self.mean.shape[0]
        self.a = math.exp(-dt / time_constant)
        self.b = self.sigma * math.sqrt(1.0 - self.a * self.a)
        self.batch = batch
        self._stream = NormalStream(self.dim, 1 if batch is None else batch)

    def initial(self) -> GaussMarkovState:
        """The state before any reset: every run at the mean."""
        x = self.mean.copy() if self.batch is None else np.tile(self.mean, (self.batch, 1))
        return GaussMarkovState(x, self._stream.initial())

    def draw(self, rng: np.random.Generator) -> tuple:
        """One run's randomness from ``rng``: its generator and its first value (stationary)."""
        gen = run_generator(rng)
        return gen, self.mean + self.sigma * gen.standard_normal(self.dim)

    def restart(self, state: GaussMarkovState, draws: dict) -> GaussMarkovState:
        """``state`` with the runs of ``draws`` (run index, None for one run -> :meth:`draw`'s value) restarted."""
        x = state.x.copy()
        for i, (_, x0) in draws.items():
            if self.batch is None:
                x = x0
            else:
                x[i] = x0
        gens = {0 if i is None else i: gen for i, (gen, _) in draws.items()}
        stream, _ = self._stream.start(state.stream, gens)
        return GaussMarkovState(x, stream)

    def advance(self, state: GaussMarkovState) -> GaussMarkovState:
        """The state one step later."""
        w, stream = self._stream.next(state.stream)
        if self.batch is None:
            w = w[0]
        return GaussMarkovState(self.mean + self.a * (state.x - self.mean) + self.b * w, stream)

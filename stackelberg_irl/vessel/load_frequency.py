"""The load's dominant frequency, estimated online from the load observer's estimate: a constant-Q filter bank.

The disturbance split's internal model is a harmonic load of one frequency per run
(:mod:`~stackelberg_irl.vessel.disturbance_split`); its game's feedforward depends on that frequency strongly
(a 1 rad/s load is rejected nearly whole, a 5 rad/s one nearly not at all: the vessel's mass filters it, and
fighting it costs force). A fixed frequency fits one sea: the paper's 1 rad/s model costs 55 % more J2 than
``irl`` on ``waves`` (energy near 5.2 rad/s), the waves' peak frequency about 10 % less (docs/findings.md). This
estimator finds the frequency from the data, as marine observers with adaptive wave filtering estimate the waves'
peak frequency online rather than assume it (Strand and Fossen, 1999, in *New Directions in Nonlinear Observer
Design*, LNCIS 244; Belleter, Galeazzi and Fossen, Ocean Engineering 97, 2015).

It is a running spectrum analyzer: per run and axis, ``N_BANDS`` second-order band-pass filters

    H_k(s) = (w_k / Q) s / (s^2 + (w_k / Q) s + w_k^2),        w_k = lo (hi / lo)^(k / (N_BANDS - 1)),

(constant relative bandwidth ``1 / Q``, ``Q = BAND_Q``; discretized by the bilinear transform,
:func:`scipy.signal.cont2discrete`) on the observer's load estimate, each band's output power averaged over
``window`` s (a first-order average, ``d P / dt = (y^2 - P) / window``) and summed over the three axes. The
estimate is the band of most power, refined by a parabola through the log powers of it and its neighbours in log
frequency (``|H_k|`` is symmetric in ``log(w / w_k)``, so a single line between two bands is placed between them);
at the range's ends the end band's centre (a line within half a band of an end is placed at that end; elsewhere
within 1.5 % of its frequency: ``tests/test_disturbance_split.py``). One frequency per run: the three axes' powers
are summed in their own units (N^2 and (N m)^2), so the axis of the largest load sets it, and a scenario whose axes
carry loads of different frequencies gets the strongest one's. A constant or slowly varying load puts its power in
the lowest band, and the estimate at the range's floor: below about 1 rad/s a harmonic and the observer's constant
are not told apart within an episode (a 0.3 rad/s model cost 3.3 times the J2 of a 1 rad/s one on ``current``:
``scripts/disturbance_split_settings.py --scenarios current gusts --settings 0.3,5,2 1,5,2``).
"""

from __future__ import annotations

import numpy as np
from scipy.signal import cont2discrete

__all__ = ["BAND_Q", "N_BANDS", "LoadFrequencyEstimator"]

N_BANDS = 13  # quarter-octave bands over the default range 1-8 rad/s
BAND_Q = 4.0  # each band's quality factor (its -3 dB width is a quarter of its centre frequency)


class LoadFrequencyEstimator:
    """The filter bank of the module docstring over ``[lo, hi]`` rad/s for ``dt`` s steps and a power average of
    ``window`` s. :meth:`reset` for ``n`` runs, :meth:`update` once per step with the load estimate (n, 3),
    :meth:`estimate` the per-run frequency (n,)."""

    def __init__(self, lo: float, hi: float, dt: float, window: float) -> None:
        if not 0 < lo < hi:
            raise ValueError(f"LoadFrequencyEstimator: the range must have 0 < lo < hi, got ({lo!r}, {hi!r})")
        self.centers = np.geomspace(lo, hi, N_BANDS)
        if np.pi / dt <= hi:
            raise ValueError(f"LoadFrequencyEstimator: hi {hi!r} rad/s must be below the Nyquist rate {np.pi / dt}")
        Ad, Bd, Cd, Dd = [], [], [], []
        for w in self.centers:  # controllable canonical form of H_k, discretized by the bilinear transform
            A = np.array([[0.0, 1.0], [-(w**2), -w / BAND_Q]])
            sys = cont2discrete((A, np.array([[0.0], [1.0]]), np.array([[0.0, w / BAND_Q]]), np.zeros((1, 1))), dt,
                                method="bilinear")  # fmt: skip
            Ad.append(sys[0]), Bd.append(sys[1][:, 0]), Cd.append(sys[2][0]), Dd.append(sys[3][0, 0])
        self.Ad, self.Bd, self.Cd, self.Dd = np.array(Ad), np.array(Bd), np.array(Cd), np.array(Dd)
        self.alpha = dt / window
        self.lo, self.hi, self.ratio = lo, hi, (hi / lo) ** (1.0 / (N_BANDS - 1))
        self.reset(0)

    def reset(self, n: int) -> None:
        """``n`` runs, filters at rest, powers zero."""
        self.x = np.zeros((n, 3, N_BANDS, 2))
        self.power = np.zeros((n, N_BANDS))

    def update(self, load: np.ndarray) -> None:
        """One step of every band on ``load`` (n, 3), the observer's load estimate per axis."""
        u = load[:, :, None]
        y = (self.x * self.Cd).sum(axis=-1) + self.Dd * u
        self.x = np.einsum("kij,nakj->naki", self.Ad, self.x) + self.Bd * u[..., None]
        self.power += self.alpha * ((y**2).sum(axis=1) - self.power)

    def estimate(self) -> np.ndarray:
        """Per run, the dominant frequency (rad/s) in ``[lo, hi]`` (the module docstring)."""
        k = self.power.argmax(axis=1)
        inner = (k > 0) & (k < N_BANDS - 1)
        w = self.centers[k]
        if inner.any():
            rows, kk = np.nonzero(inner)[0], k[inner]
            lp = np.log(np.maximum(self.power[rows[:, None], kk[:, None] + np.arange(-1, 2)], 1e-300))
            curv = lp[:, 0] - 2 * lp[:, 1] + lp[:, 2]
            delta = np.where(curv < 0, 0.5 * (lp[:, 0] - lp[:, 2]) / np.where(curv < 0, curv, -1.0), 0.0)
            w[inner] = self.centers[kk] * self.ratio ** np.clip(delta, -0.5, 0.5)
        return np.clip(w, self.lo, self.hi)

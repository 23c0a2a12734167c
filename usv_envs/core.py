"""The simulation core every environment shares: tracking errors, costs, observation, step.

Pure functions (component-wise, float or batch):

- :func:`tracking_errors`: ``e = eta - eta_d`` (heading wrapped to (-pi, pi]),
  ``nu_d = J(psi)' (-Gamma1 e + eta_d_dot)`` (the paper's eq. 4) and ``theta = nu - nu_d``.
- :func:`virtual_control_derivative`: ``nu_d_dot`` from the reference's second derivative.
- :func:`running_costs`: the paper's r1 (follower) and r2 (leader), eqs. 6-7.

:class:`USVCore` holds the state of one vessel (floats) or of a batch (arrays) and
steps it: saturate the players' forces, add the scenario's disturbances, integrate,
update the errors. The Gymnasium env, the PettingZoo env and the vector env are
thin shells around it.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence

import numpy as np

from ._ops import ops_for, wrap_angle
from .dynamics import INTEGRATORS, vessel_derivative
from .scenario import Scenario

__all__ = [
    "OBS_DIM",
    "OBS_NAMES",
    "USVCore",
    "observation_vector",
    "running_costs",
    "tracking_errors",
    "virtual_control_derivative",
]

OBS_NAMES = (
    "e_x", "e_y", "e_psi",
    "theta_u", "theta_v", "theta_r",
    "u", "v", "r",
    "u_ref", "v_ref", "r_ref",
    "cos_psi", "sin_psi",
)  # fmt: skip
OBS_DIM = len(OBS_NAMES)


class _Mat3:
    """A constant 3x3 matrix applied to components, with a fast path when diagonal."""

    def __init__(self, m: np.ndarray) -> None:
        m = np.asarray(m, dtype=float)
        self.diag = bool(np.all(m == np.diag(np.diag(m))))
        self.d = tuple(float(x) for x in np.diag(m))
        self.m = tuple(tuple(float(x) for x in row) for row in m)

    def apply(self, a, b, c):
        if self.diag:
            d0, d1, d2 = self.d
            return d0 * a, d1 * b, d2 * c
        (m00, m01, m02), (m10, m11, m12), (m20, m21, m22) = self.m
        return (m00 * a + m01 * b + m02 * c, m10 * a + m11 * b + m12 * c, m20 * a + m21 * b + m22 * c)

    def form(self, x: Sequence, y: Sequence):
        """``x' M y``."""
        p, q, r = self.apply(y[0], y[1], y[2])
        return x[0] * p + x[1] * q + x[2] * r


def tracking_errors(eta: Sequence, nu: Sequence, ref: Sequence, gamma1: _Mat3 | np.ndarray):
    """``(e, nu_d, theta)`` as 3-tuples; ``ref`` is a reference's 9 components."""
    g = gamma1 if isinstance(gamma1, _Mat3) else _Mat3(gamma1)
    x, y, psi = eta
    ex = x - ref[0]
    ey = y - ref[1]
    epsi = wrap_angle(psi - ref[2])
    xp = ops_for(psi)
    c, s = xp.cos(psi), xp.sin(psi)
    if g.diag:
        d0, d1, d2 = g.d
        g0, g1, g2 = d0 * ex, d1 * ey, d2 * epsi
    else:
        g0, g1, g2 = g.apply(ex, ey, epsi)
    wx, wy, wr = ref[3] - g0, ref[4] - g1, ref[5] - g2  # -Gamma1 e + eta_d_dot
    nud = (c * wx + s * wy, c * wy - s * wx, wr)
    theta = (nu[0] - nud[0], nu[1] - nud[1], nu[2] - nud[2])
    return (ex, ey, epsi), nud, theta


def virtual_control_derivative(eta: Sequence, nu: Sequence, ref: Sequence, gamma1: _Mat3 | np.ndarray):
    """``nu_d_dot = J_dot' w + J' (-Gamma1 e_dot + eta_d_ddot)``, ``w = -Gamma1 e + eta_d_dot``,
    ``e_dot = J nu - eta_d_dot`` (method.md section 2)."""
    g = gamma1 if isinstance(gamma1, _Mat3) else _Mat3(gamma1)
    (ex, ey, epsi), _, _ = tracking_errors(eta, nu, ref, g)
    psi = eta[2]
    u, v, r = nu
    xp = ops_for(psi)
    c, s = xp.cos(psi), xp.sin(psi)
    g0, g1, g2 = g.apply(ex, ey, epsi)
    wx, wy = ref[3] - g0, ref[4] - g1
    edx, edy, edp = c * u - s * v - ref[3], s * u + c * v - ref[4], r - ref[5]
    h0, h1, h2 = g.apply(edx, edy, edp)
    zx, zy, zr = ref[6] - h0, ref[7] - h1, ref[8] - h2
    return (
        r * (-s * wx + c * wy) + c * zx + s * zy,
        r * (-c * wx - s * wy) - s * zx + c * zy,
        zr,
    )


def running_costs(theta: Sequence, pi_rc: Sequence, pi_rd: Sequence, Q: _Mat3, R: _Mat3, G: _Mat3):
    """``r1 = pi_rd' G pi_rd + pi_rc' R pi_rd - theta' Q theta`` (follower, eq. 6) and
    ``r2 = theta' Q theta + pi_rc' R pi_rc`` (leader, eq. 7, without the optional Pi term)."""
    if Q.diag and R.diag and G.diag:  # the usual case, written out (hot path of every env step)
        q0, q1, q2 = Q.d
        p0, p1, p2 = R.d
        g0, g1, g2 = G.d
        t0, t1, t2 = theta
        u0, u1, u2 = pi_rc
        w0, w1, w2 = pi_rd
        tq = q0 * t0 * t0 + q1 * t1 * t1 + q2 * t2 * t2
        r1 = g0 * w0 * w0 + g1 * w1 * w1 + g2 * w2 * w2 + p0 * u0 * w0 + p1 * u1 * w1 + p2 * u2 * w2 - tq
        return r1, tq + p0 * u0 * u0 + p1 * u1 * u1 + p2 * u2 * u2
    tq = Q.form(theta, theta)
    r1 = G.form(pi_rd, pi_rd) + R.form(pi_rc, pi_rd) - tq
    r2 = tq + R.form(pi_rc, pi_rc)
    return r1, r2


def observation_vector(e, theta, nu, ref, psi) -> list:
    """The 14 observation components (see ``OBS_NAMES``)."""
    xp = ops_for(psi)
    c, s = xp.cos(psi), xp.sin(psi)
    return [
        e[0], e[1], e[2], theta[0], theta[1], theta[2], nu[0], nu[1], nu[2],
        c * ref[3] + s * ref[4], c * ref[4] - s * ref[3], ref[5], c, s,
    ]  # fmt: skip


PiTerm = Callable[[Sequence, Sequence, Sequence], object]


class TimeGrid:
    """What depends on time alone, tabulated on the step grid ``t_k = k dt``.

    Columns: ``t``, the reference's nine components, and the summed force of the
    time-only disturbances (sinusoids). Rows are computed in vectorized chunks as
    the episode reaches them, so a step looks values up instead of evaluating
    transcendental functions, and one vessel and a batch read identical numbers.
    The cache holds at most ``MAX_CACHED`` steps (11 min at dt = 0.01 s); later rows
    are computed on demand by the same vectorized functions.
    """

    CHUNK = 4096
    MAX_CACHED = 1 << 16

    def __init__(self, reference, time_forces: list, dt: float, scalar_rows: bool) -> None:
        self.reference = reference
        self.time_forces = time_forces
        self.dt = dt
        self.scalar_rows = scalar_rows
        self.columns = np.empty((13, 0))
        self.rows: list[list[float]] = []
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
        if self.scalar_rows:
            self.rows.extend(block.T.tolist())

    def row(self, k: int) -> list[float]:
        """Row ``k`` as 13 floats."""
        if k >= len(self.rows):
            self._extend(k)
            if k >= len(self.rows):
                return self.compute(np.array([k]))[:, 0].tolist()
        return self.rows[k]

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


class USVCore:
    """State and step of one vessel (``batch=None``) or of ``batch`` vessels at once.

    Attributes after :meth:`reset` / :meth:`step` (components are floats or arrays):
    ``t``, ``state`` (6), ``ref`` (9), ``e``, ``theta``, ``nu_d`` (3 each), and from the
    last step ``tau`` (applied leader force), ``tau_follower``, ``tau_env``, ``current``,
    ``r1``, ``r2``, ``leader_saturated``, ``follower_saturated`` (per axis),
    ``diverged``.
    """

    def __init__(self, scenario: Scenario, batch: int | None = None, pi_term: PiTerm | None = None) -> None:
        self.scenario = sc = scenario
        self.batch = batch
        self.pi_term = pi_term
        self.params = sc.vessel
        self.dt = sc.dt
        self._step_fn = INTEGRATORS[sc.integrator].step
        self._substeps = sc.substeps
        self.reference = sc.reference
        self.Q, self.R, self.G = _Mat3(sc.Q), _Mat3(sc.R), _Mat3(sc.G)
        self.gamma1 = _Mat3(sc.gamma1)
        self.act_limits = tuple(float(x) for x in sc.actuator_limits)
        self.fol_limits = tuple(float(x) for x in sc.follower_limits)
        self.max_err2 = None if sc.max_position_error is None else sc.max_position_error**2
        self.disturbances = sc.build_disturbances(batch)
        time_only = [d for d in self.disturbances if d.time_only]
        self._forces = [d for d in self.disturbances if d.provides_force and not d.time_only]
        self.grid = TimeGrid(sc.reference, time_only, sc.dt, scalar_rows=batch is None)
        self._currents = [d for d in self.disturbances if d.current() is not None]
        if len(self._currents) > 1:
            raise ValueError("scenario.disturbances: at most one 'current' entry is allowed")
        n = 1 if batch is None else batch
        self._zeros = 0.0 if batch is None else np.zeros(n)
        z = self._zeros
        self.k = 0 if batch is None else np.zeros(n, dtype=np.int64)  # steps since reset
        self.state = [z] * 6
        self.tau = self.tau_follower = self.tau_env = (z, z, z)
        self.current = (z, z)
        self.r1 = self.r2 = z
        self.leader_saturated = self.follower_saturated = (False,) * 3 if batch is None else np.zeros((n, 3), bool)
        self.diverged = False if batch is None else np.zeros(n, bool)
        self._no_force = (z, z, z)
        self._no_saturation = self.follower_saturated  # all false; shared, so read-only for a batch
        if batch is not None:
            self._no_saturation = self._no_saturation.copy()
            self._no_saturation.setflags(write=False)
        self._update_tracking()

    # ------------------------------------------------------------------ reset
    def _initial_state(self, rng: np.random.Generator) -> list[float]:
        sc = self.scenario
        x0 = list(sc.eta0) + list(sc.nu0)
        spread = list(sc.spread_eta) + list(sc.spread_nu)
        if any(spread):
            x0 = [float(a + w * rng.uniform(-1.0, 1.0)) if w > 0 else a for a, w in zip(x0, spread)]
        return x0

    def reset(self, rng: np.random.Generator | Sequence[np.random.Generator], indices: Sequence[int] | None = None):
        """Start new episodes. One vessel: ``rng`` is its generator. A batch: ``rng`` is a list of
        per-run generators indexed like the batch and ``indices`` the runs to reset (all if None).

        Draw order per run: the initial-state spread, then each disturbance in order.
        """
        if self.batch is None:
            self.state = self._initial_state(rng)
            for d in self.disturbances:
                d.reset(rng)
            self.k = 0
            self.diverged = False
            self.tau = self.tau_follower = self.tau_env = (0.0, 0.0, 0.0)
            self.r1 = self.r2 = 0.0
            self.leader_saturated = self.follower_saturated = (False, False, False)
        else:
            idx = range(self.batch) if indices is None else indices
            state = np.array(self.state)  # (6, n) copy
            k = self.k.copy()
            for i in idx:
                state[:, i] = self._initial_state(rng[i])
                for d in self.disturbances:
                    d.reset(rng[i], i)
                k[i] = 0
            self.state = list(state)
            self.k = k
            sel = np.zeros(self.batch, bool)
            sel[list(idx)] = True
            self.diverged = self.diverged & ~sel
            keep = ~sel
            self.tau, self.tau_follower, self.tau_env = (
                tuple(np.where(keep, c, 0.0) for c in vec) for vec in (self.tau, self.tau_follower, self.tau_env)
            )
            self.r1, self.r2 = np.where(keep, self.r1, 0.0), np.where(keep, self.r2, 0.0)
            self.leader_saturated = self.leader_saturated & keep[:, None]
            self.follower_saturated = self.follower_saturated & keep[:, None]
        self._update_current()
        self._update_tracking()

    # ------------------------------------------------------------------ step
    def _update_current(self) -> None:
        self.current = self._currents[0].current() if self._currents else (self._zeros, self._zeros)

    def _update_tracking(self) -> None:
        row = self.grid.row(self.k) if self.batch is None else self.grid.batch(self.k)
        self.t = row[0]
        self.ref = row[1:10]
        self._time_force = row[10:13]
        self.e, self.nu_d, self.theta = tracking_errors(self.state[:3], self.state[3:], self.ref, self.gamma1)

    def _env_force(self):
        t, eta, nu = self.t, self.state[:3], self.state[3:]
        X, Y, N = self._time_force
        for d in self._forces:
            fx, fy, fn = d.force(t, eta, nu)
            X, Y, N = X + fx, Y + fy, N + fn
        return X, Y, N

    def step(self, leader: Sequence, follower: Sequence | None) -> None:
        """Advance one ``dt`` with the players' forces (3 floats, or (n, 3) arrays); both saturate.
        ``None`` for either player means no force from it."""
        clip = _clip3 if self.batch is None else _clip_batch
        if leader is None:
            pi_rc, self.leader_saturated = self._no_force, self._no_saturation
        else:
            pi_rc, self.leader_saturated = clip(leader, self.act_limits)
        if follower is None:  # no follower: skip clipping zeros (the batch's hot path)
            pi_rd, self.follower_saturated = self._no_force, self._no_saturation
        else:
            pi_rd, self.follower_saturated = clip(follower, self.fol_limits)
        tau_env = self._env_force()
        r1, r2 = running_costs(self.theta, pi_rc, pi_rd, self.Q, self.R, self.G)
        if self.pi_term is not None:
            r2 = r2 + self.pi_term(self.theta, pi_rc, pi_rd)
        tau = (pi_rc[0] + pi_rd[0] + tau_env[0], pi_rc[1] + pi_rd[1] + tau_env[1], pi_rc[2] + pi_rd[2] + tau_env[2])
        params = self.params
        current = self.current if self._currents else None

        def f(t, s):
            return vessel_derivative(t, s, tau, params, current)

        state, t, h = self.state, self.t, self.dt
        if self._substeps == 1:
            state = self._step_fn(f, t, state, h)
        else:
            h = h / self._substeps
            for i in range(self._substeps):
                state = self._step_fn(f, t + i * h, state, h)
        self.state = state
        self.k = self.k + 1
        self.tau, self.tau_follower, self.tau_env = pi_rc, pi_rd, tau_env
        self.r1, self.r2 = r1, r2
        for d in self.disturbances:
            d.advance()
        self._update_current()
        self._update_tracking()
        self._check_divergence()

    def _check_divergence(self) -> None:
        x, y, psi, u, v, r = self.state
        total = x + y + psi + u + v + r
        e2 = self.e[0] * self.e[0] + self.e[1] * self.e[1]
        if self.batch is None:
            self.diverged = not math.isfinite(total) or (self.max_err2 is not None and e2 > self.max_err2)
        else:
            bad = ~np.isfinite(total)
            if self.max_err2 is not None:
                bad |= e2 > self.max_err2
            self.diverged = bad

    # ------------------------------------------------------------------ views
    def observation(self) -> np.ndarray:
        """The observation (``OBS_NAMES``): shape (14,) or (batch, 14)."""
        comps = observation_vector(self.e, self.theta, self.state[3:], self.ref, self.state[2])
        if self.batch is None:
            return np.array(comps)
        return np.stack(comps, axis=1)

    def observation_and_info(self) -> tuple[np.ndarray, dict]:
        """Both at once; for one vessel they are views of one fresh array (one allocation)."""
        if self.batch is not None:
            return self.observation(), info_dict(self)
        comps = observation_vector(self.e, self.theta, self.state[3:], self.ref, self.state[2])
        return info_dict(self, comps)


_COMPONENTS = ("X (surge force)", "Y (sway force)", "N (yaw moment)")


def validate_action(agent: str, action, batch: int | None):
    """Check one player's action: shape (3,) (or (batch, 3)), real dtype, finite.

    Returns three floats (one vessel) or a float64 array (n, 3). Raises ``ValueError``
    naming the agent and, for a non-finite value, the component.
    """
    if batch is None and isinstance(action, np.ndarray) and action.shape == (3,) and action.dtype.kind == "f":
        a0, a1, a2 = action.tolist()
        if math.isfinite(a0 + a1 + a2):
            return a0, a1, a2
    arr = np.asarray(action)
    if arr.dtype.kind not in "fiu":
        raise ValueError(f"{agent} action must be real numbers (float dtype), got dtype {arr.dtype}")
    shape = (3,) if batch is None else (batch, 3)
    if arr.shape != shape:
        raise ValueError(f"{agent} action must have shape {shape} ([X, Y, N] in N, N, N m), got {arr.shape}")
    arr = arr.astype(np.float64, copy=False)
    finite = np.isfinite(arr)
    if not finite.all():
        bad = np.argwhere(~finite)[0]
        comp = _COMPONENTS[bad[-1]]
        where = "" if batch is None else f" (env {bad[0]})"
        raise ValueError(f"{agent} action component {comp}{where} is {arr[tuple(bad)]}; expected a finite number")
    if batch is None:
        return tuple(arr.tolist())
    return arr


def _clip3(a: Sequence[float], lim: tuple[float, float, float]):
    a0, a1, a2 = a
    l0, l1, l2 = lim
    s0, s1, s2 = a0 > l0 or a0 < -l0, a1 > l1 or a1 < -l1, a2 > l2 or a2 < -l2
    if s0:
        a0 = l0 if a0 > 0 else -l0
    if s1:
        a1 = l1 if a1 > 0 else -l1
    if s2:
        a2 = l2 if a2 > 0 else -l2
    return (a0, a1, a2), (s0, s1, s2)


def _clip_batch(a: np.ndarray, lim: tuple[float, float, float]):
    lim_arr = np.asarray(lim)
    c = np.minimum(np.maximum(a, -lim_arr), lim_arr)
    sat = c != a
    c = c.T
    return (c[0], c[1], c[2]), sat


INFO_KEYS = (
    "t", "eta", "nu", "eta_ref", "eta_ref_dot", "eta_ref_ddot", "e", "theta", "tau", "tau_follower",
    "tau_env", "current", "r1", "r2", "leader_saturated", "follower_saturated", "diverged",
)  # fmt: skip


_SAT_PATTERNS = {bits: np.array(bits, dtype=bool) for bits in itertools.product((False, True), repeat=6)}


def info_dict(core: USVCore, obs_components: list | None = None):
    """The per-step info of one vessel or of a batch (arrays with a leading batch axis).

    ``tau``, ``tau_follower`` and ``tau_env`` are the forces that acted over the step
    just taken (zeros after a reset); ``r1``/``r2`` the running costs at its start.
    With ``obs_components`` (one vessel), returns ``(obs, info)`` built from one array.
    """
    s, ref = core.state, core.ref
    if core.batch is None:
        extra = obs_components or ()
        flat = np.array(
            [*s, *ref, *core.e, *core.theta, *core.tau, *core.tau_follower, *core.tau_env, *core.current, *extra]
        )
        sat = _SAT_PATTERNS[(*core.leader_saturated, *core.follower_saturated)].copy()
        info = {
            "t": core.t,
            "eta": flat[0:3],
            "nu": flat[3:6],
            "eta_ref": flat[6:9],
            "eta_ref_dot": flat[9:12],
            "eta_ref_ddot": flat[12:15],
            "e": flat[15:18],
            "theta": flat[18:21],
            "tau": flat[21:24],
            "tau_follower": flat[24:27],
            "tau_env": flat[27:30],
            "current": flat[30:32],
            "r1": core.r1,
            "r2": core.r2,
            "leader_saturated": sat[0:3],
            "follower_saturated": sat[3:6],
            "diverged": core.diverged,
        }
        return info if obs_components is None else (flat[32:], info)
    n = core.batch
    z = core._zeros
    flat = np.empty((32, n))
    for i, c in enumerate(
        (*s, *ref, *core.e, *core.theta, *core.tau, *core.tau_follower, *core.tau_env, *core.current)
    ):
        flat[i] = c  # broadcasts floats (e.g. a constant reference heading)
    flat = flat.T
    return {
        "t": np.asarray(core.t + z, dtype=float),
        "eta": flat[:, 0:3],
        "nu": flat[:, 3:6],
        "eta_ref": flat[:, 6:9],
        "eta_ref_dot": flat[:, 9:12],
        "eta_ref_ddot": flat[:, 12:15],
        "e": flat[:, 15:18],
        "theta": flat[:, 18:21],
        "tau": flat[:, 21:24],
        "tau_follower": flat[:, 24:27],
        "tau_env": flat[:, 27:30],
        "current": flat[:, 30:32],
        "r1": np.asarray(core.r1 + z, dtype=float),
        "r2": np.asarray(core.r2 + z, dtype=float),
        "leader_saturated": np.asarray(core.leader_saturated),
        "follower_saturated": np.asarray(core.follower_saturated),
        "diverged": np.asarray(core.diverged),
    }

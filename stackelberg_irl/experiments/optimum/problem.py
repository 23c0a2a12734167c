"""The optimum of an episode as a nonlinear program: direct multiple shooting on the simulator's own steps.

The leader's J2 of an episode is, as the simulator sums it (:func:`usv_envs.rollout.leader_cost`),
``J2 = dt sum_k (theta_k' Q theta_k + tau_k' R tau_k)`` over its steps (``+ e_k' Qe e_k`` with the scenario's
tracking weight ``costs.Qe``), ``theta_k`` the velocity error at step ``k``'s start, ``e_k`` the tracking error
and ``tau_k`` the force the thrusters deliver over step ``k``. The oracle minimizes it
over the leader's commands, piecewise constant on intervals of ``m`` steps (``interval = m dt``), within
the actuator limits, given perfect knowledge (:mod:`.episode`): the true plant, the true initial state and
the realized disturbances. The state at each interval's start is a decision variable (multiple shooting,
Bock and Plitt 1984); inside an interval the simulator's integrator runs its ``m`` steps exactly
(:func:`usv_envs.symbolic.step`), the running cost is summed at each step's start as the simulator sums
it, and continuity closes the intervals. There is no terminal cost: the episode ends at its horizon, as
J2 does (the optimum relaxes in the last seconds). The damping's ``|w|`` terms are smoothed by
``SMOOTH_ABS`` = 1e-3 m/s (IPOPT cycles on their kink where an optimal velocity rests at zero, as on
``calm``); every such term multiplies a velocity, so the force changes by at most 1e-3 times a damping
coefficient times a velocity, and the replay of the optimum through the exact simulator (with a small
feedback: open loop, 100 s of any small mismatch grow) reproduces its J2 to 1e-5 (``tests/test_optimum.py``).
Where the exact-Hessian Newton iteration still cycles (a nonconvex episode: paper seed 2 alternates
between two points 4e-5 apart in J2), the solve continues from its last iterate with a limited-memory
Hessian (L-BFGS), which converges there (:attr:`Program.fallback`; the optimum's status says so).

Thrusters with a lag (``actuators.time_constant``) add the delivered force to the state: per step
``f <- f + alpha (c - f)``, ``alpha = 1 - exp(-dt / T)``, from ``f = 0`` at reset, exactly the simulator's
filter. A slew-rate limit (``actuators.rate_limits``) is a constraint on each interval's first step
``|alpha (c - f)| <= rate dt`` (within an interval the command is constant and ``|c - f|`` only shrinks, so
the first step is the largest): the optimum is taken over commands that never hit the slew limit, where
the simulator's force is the filter's exactly.

The program (IPOPT, exact Hessian by CasADi's automatic differentiation; one simulation step is one ``SX``
function, an interval ``m`` calls of it, mapped over the intervals, so the KKT matrix is block-banded) is
warm-started from a controller's episode (its commands and states). The episode's signals and wave fields
are the program's parameters, so one program serves every seed of a scenario: its functions are generated
as C, compiled once (``gcc -O1``, about 10 s) into a library cached by the source's digest
(:func:`cache_dir`), and loaded from there (a 100 s episode then solves about 10x faster than in CasADi's
virtual machine, which is the fallback where no C compiler is found).
"""

from __future__ import annotations

import hashlib
import math
import os
import shutil
import subprocess
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from usv_envs.symbolic import casadi, step, theta, wave_coefficients, wave_force

from .episode import Episode

__all__ = ["Program", "cache_dir", "check_interval", "interval_steps", "parameters", "program"]

_PARAMS = 15  # per simulation step: t, the reference's 9 components, the exogenous force (3), the current (2)
_REF, _EXO, _CUR = range(1, 10), range(10, 13), range(13, 15)  # where they sit in a step's parameters
TOLERANCE = 1e-9  # IPOPT's tol (its scaled NLP error)
SMOOTH_ABS = 1e-3  # m/s, rad/s: the damping's |w| as sqrt(w^2 + SMOOTH_ABS^2) (usv_envs.symbolic.derivative)
MAX_ITER = 200  # exact-Hessian iterations (most episodes take 10-20; beyond 200 it is cycling)
FALLBACK_MAX_ITER = 1000  # limited-memory (L-BFGS) iterations of the fallback, from where the exact solve stopped
_PROGRAMS: dict = {}  # structure -> Program, for this process


def cache_dir() -> Path:
    """Where the oracle keeps its compiled programs and its results: ``$USV_STACKELBERG_CACHE``, else
    ``$XDG_CACHE_HOME/usv-stackelberg``, else ``~/.cache/usv-stackelberg``."""
    env = os.environ.get("USV_STACKELBERG_CACHE")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "usv-stackelberg"


def interval_steps(episode: Episode, interval: float) -> int:
    """The simulation steps per control interval of ``episode`` (:func:`check_interval`)."""
    return check_interval(episode.dt, episode.steps, interval)


def check_interval(dt: float, steps: int, interval: float) -> int:
    """The simulation steps per control interval: ``interval`` a multiple of ``dt`` that divides the
    episode's ``steps`` (a named error otherwise)."""
    m = round(float(interval) / dt)
    if m < 1 or not math.isclose(m * dt, float(interval), rel_tol=1e-9, abs_tol=1e-12):
        raise ValueError(
            f"optimum interval must be a positive multiple of the scenario's dt = {dt} s, got {interval!r}"
        )
    if steps % m:
        raise ValueError(f"optimum interval {interval} s ({m} steps) must divide the episode's {steps} steps")
    return m


@dataclass(frozen=True)
class Program:
    """The assembled program: ``solver`` (a CasADi ``nlpsol``), its bounds, and the layout of the decision
    vector ``w = [X (nx, K + 1) column-major, U (3, K) column-major]``; ``compiled`` whether its functions
    run as compiled C."""

    solver: object
    nx: int
    intervals: int
    steps_per_interval: int
    lbw: np.ndarray
    ubw: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    lagged: bool
    compiled: bool
    source: object = None  # the library path or the symbolic program the solvers are made from
    options: dict | None = None
    _fallback: list = field(default_factory=list)

    @property
    def fallback(self):
        """The same program with IPOPT's limited-memory Hessian (made at first use)."""
        if not self._fallback:
            ipopt = {**self.options["ipopt"], "hessian_approximation": "limited-memory", "max_iter": FALLBACK_MAX_ITER}
            self._fallback.append(
                casadi().nlpsol("optimum_lbfgs", "ipopt", self.source, {**self.options, "ipopt": ipopt})
            )
        return self._fallback[0]

    def pack(self, X: np.ndarray, U: np.ndarray) -> np.ndarray:
        return np.concatenate([np.asarray(X, float).ravel(), np.asarray(U, float).ravel()])

    def unpack(self, w) -> tuple[np.ndarray, np.ndarray]:
        w = np.asarray(w, dtype=float).ravel()
        n = self.nx * (self.intervals + 1)
        return w[:n].reshape(self.intervals + 1, self.nx), w[n:].reshape(self.intervals, 3)


def _step_function(episode: Episode, lagged: bool):
    """``S(x, u, q, waves) -> (x_next, cost)`` of one simulation step (``x`` with the delivered force when
    ``lagged``; ``q`` the step's 15 parameters; ``waves`` the wave fields' coefficients and force scales)."""
    ca = casadi()
    sc = episode.scenario
    nx = 9 if lagged else 6
    nw = sum(4 * w.components + 1 for w, _ in episode.waves)
    x, u, q, wv = ca.SX.sym("x", nx), ca.SX.sym("u", 3), ca.SX.sym("q", _PARAMS), ca.SX.sym("w", nw)
    Q, R = np.asarray(sc.Q, float), np.asarray(sc.R, float)
    s = [x[i] for i in range(6)]
    ref, exo, cur = [q[i] for i in _REF], [q[i] for i in _EXO], [q[i] for i in _CUR]
    if lagged:
        alpha = 1.0 - math.exp(-sc.dt / sc.thruster_time_constant)
        tau = [x[6 + i] + alpha * (u[i] - x[6 + i]) for i in range(3)]
    else:
        tau = [u[i] for i in range(3)]
    e, th = theta(s, ref, sc.gamma1)
    thv, tv = ca.vertcat(*th), ca.vertcat(*tau)
    cost = sc.dt * (ca.bilin(Q, thv, thv) + ca.bilin(R, tv, tv))
    if sc.tracking_weight:  # costs.Qe: r2 weights the tracking error too, as the simulator sums it
        ev = ca.vertcat(*e)
        cost = cost + sc.dt * ca.bilin(np.asarray(sc.Qe, float), ev, ev)
    total = [tau[i] + exo[i] for i in range(3)]
    at = 0
    for w, _ in episode.waves:
        n = 4 * w.components
        wf = wave_force(q[0], s, [wv[at + i] for i in range(n)], direction=w.direction, length=w.L, beam=w.B)
        total = [total[i] + wv[at + n] * wf[i] for i in range(3)]
        at += n + 1
    s = step(sc.integrator, s, total, cur, sc.vessel, dt=sc.dt, substeps=sc.substeps, smooth=SMOOTH_ABS)
    return ca.Function("step", [x, u, q, wv], [ca.vertcat(*s, *(tau if lagged else [])), cost])


def _interval_function(episode: Episode, m: int, lagged: bool):
    """``F(x, u, p, waves) -> (x_next, cost, slew)`` of one interval of ``m`` steps (module docstring): ``m``
    calls of one step's function, so its derivatives are generated once."""
    ca = casadi()
    sc = episode.scenario
    S = _step_function(episode, lagged)
    nx = 9 if lagged else 6
    x, u, p = ca.MX.sym("x", nx), ca.MX.sym("u", 3), ca.MX.sym("p", _PARAMS * m)
    wv = ca.MX.sym("w", S.size1_in(3))
    alpha = 1.0 - math.exp(-sc.dt / sc.thruster_time_constant) if lagged else 1.0
    slew = alpha * (u - x[6:9]) if lagged else ca.MX.zeros(0, 1)
    s, cost = x, 0
    for j in range(m):
        s, c = S(s, u, p[_PARAMS * j : _PARAMS * (j + 1)], wv)
        cost = cost + c
    return ca.Function("interval", [x, u, p, wv], [s, cost, slew])


def parameters(episode: Episode, m: int) -> np.ndarray:
    """The program's parameter vector for ``episode``: the signals of its steps, interval by interval,
    then each wave field's coefficients and force scale."""
    K = episode.steps // m
    signals = np.concatenate([episode.t[:, None], episode.ref, episode.force, episode.current], axis=1)
    waves = [np.append(wave_coefficients(w), scale) for w, scale in episode.waves]
    return np.concatenate([signals.reshape(K, m * _PARAMS).ravel(), *waves])


def _structure(episode: Episode, m: int) -> str:
    """What the program's code depends on (not the seed): the scenario's model, costs, integration and
    actuators, the wave fields' geometry, the interval and the number of intervals."""
    sc = episode.scenario
    parts = [sc.vessel, sc.Q.tolist(), sc.R.tolist(), sc.gamma1.tolist(), sc.dt, sc.integrator, sc.substeps,
             sc.thruster_time_constant, sc.rate_limits, m, episode.steps // m, SMOOTH_ABS,
             [(w.components, w.direction, w.L, w.B) for w, _ in episode.waves]]  # fmt: skip
    if sc.tracking_weight:  # costs.Qe (absent from the programs of the paper's r2, whose digests stay as they were)
        parts.append(("Qe", sc.Qe.tolist()))
    return repr(parts)


def program(episode: Episode, interval: float = 0.1, *, compiled: bool | None = None) -> Program:
    """The program of ``episode`` with commands piecewise constant on ``interval`` (s) (module docstring),
    built once per structure in a process. ``compiled``: run its functions as compiled C (None: when a C
    compiler is found and ``$USV_STACKELBERG_COMPILE`` is not ``0``)."""
    m = interval_steps(episode, interval)
    if compiled is None:
        compiled = os.environ.get("USV_STACKELBERG_COMPILE", "1") != "0" and _compiler() is not None
    key = (_structure(episode, m), bool(compiled))
    if key not in _PROGRAMS:
        _PROGRAMS[key] = _build(episode, m, bool(compiled))
    return _PROGRAMS[key]


def _build(episode: Episode, m: int, compiled: bool) -> Program:
    ca = casadi()
    sc = episode.scenario
    K = episode.steps // m
    lagged = bool(sc.actuator_dynamics)
    nx = 9 if lagged else 6
    slewed = lagged and sc.rate_limits is not None
    ipopt = {
        "tol": TOLERANCE,
        "max_iter": MAX_ITER,
        "print_level": 0,
        "mu_strategy": "adaptive",
        "linear_solver": "mumps",
        # The plant's damping has |u|, |v|, |r| terms: where an optimal velocity sits at zero the Hessian
        # jumps and IPOPT can cycle at a dual infeasibility of ~1e-3 with the objective frozen (paper, seed
        # 2, 0.6 s). Such a point is accepted, as "Solved_To_Acceptable_Level" in the optimum's status,
        # only when it is feasible to 1e-9, its dual infeasibility is at most 1e-2 and its objective has
        # not moved (relative 1e-12) for 10 iterations in a row.
        "acceptable_tol": 1e-2,
        "acceptable_dual_inf_tol": 1e-2,
        "acceptable_constr_viol_tol": 1e-9,
        "acceptable_obj_change_tol": 1e-12,
        "acceptable_iter": 10,
    }
    opts = {"ipopt": ipopt, "print_time": False}
    lib = _library_path(episode, m) if compiled else None
    if lib is not None and lib.exists():
        source = str(lib)
    else:
        source = _nlp(episode, m, lagged, slewed)
        if lib is not None:
            _compile(ca.nlpsol("optimum", "ipopt", source, opts), lib)
            source = str(lib)
    solver = ca.nlpsol("optimum", "ipopt", source, opts)
    lim = np.asarray(sc.actuator_limits, float)
    lbw = np.concatenate([np.full((K + 1) * nx, -np.inf), np.tile(-lim, K)])
    ubw = np.concatenate([np.full((K + 1) * nx, np.inf), np.tile(lim, K)])
    lbg, ubg = np.zeros(nx * K), np.zeros(nx * K)
    if slewed:
        rate = np.tile(np.asarray(sc.rate_limits, float) * sc.dt, K)
        lbg, ubg = np.concatenate([lbg, -rate]), np.concatenate([ubg, rate])
    return Program(solver, nx, K, m, lbw, ubw, lbg, ubg, lagged, compiled, source, opts)


def _nlp(episode: Episode, m: int, lagged: bool, slewed: bool) -> dict:
    """The program's symbolic form: decision vector, parameters, objective and constraints."""
    ca = casadi()
    K = episode.steps // m
    nx = 9 if lagged else 6
    F = _interval_function(episode, m, lagged)
    nw = F.size1_in(3)
    X, U = ca.MX.sym("X", nx, K + 1), ca.MX.sym("U", 3, K)
    par = ca.MX.sym("p", _PARAMS * m * K + nw)
    P = ca.reshape(par[: _PARAMS * m * K], _PARAMS * m, K)
    xn, cost, slew = F.map(K, "serial")(X[:, :K], U, P, par[_PARAMS * m * K :])
    g = [ca.vec(xn - X[:, 1:])] + ([ca.vec(slew)] if slewed else [])
    return {"x": ca.vertcat(ca.vec(X), ca.vec(U)), "p": par, "f": ca.sum2(cost), "g": ca.vertcat(*g)}


def _compiler() -> str | None:
    return os.environ.get("CC") or shutil.which("gcc") or shutil.which("cc")


_SOURCES = ("symbolic.py", "dynamics.py")  # usv_envs's files the program's code is generated from


def _library_path(episode: Episode, m: int) -> Path:
    """Where the compiled program of this structure lives: named by the digest of the structure, CasADi's
    version and the source of the modules that generate it (a changed model is a new library)."""
    import usv_envs

    h = hashlib.sha256(_structure(episode, m).encode())
    h.update(casadi().__version__.encode())
    h.update(Path(__file__).read_bytes())
    for name in _SOURCES:
        h.update((Path(usv_envs.__file__).parent / name).read_bytes())
    return cache_dir() / "programs" / f"optimum-{h.hexdigest()[:24]}.so"


def _compile(solver, lib: Path) -> None:
    """Generate ``solver``'s functions as C, compile them into ``lib`` (written atomically)."""
    with tempfile.TemporaryDirectory() as tmp:
        src = Path(tmp) / "optimum.c"
        cwd = os.getcwd()
        os.chdir(tmp)  # CasADi writes the generated file into the working folder
        try:
            solver.generate_dependencies(src.name)
        finally:
            os.chdir(cwd)
        out = Path(tmp) / "optimum.so"
        cmd = [_compiler(), "-fPIC", "-shared", "-O1", str(src), "-o", str(out)]
        done = subprocess.run(cmd, capture_output=True, text=True)
        if done.returncode != 0:
            raise RuntimeError(f"optimum: compiling the program failed ({' '.join(cmd)}): {done.stderr[-300:]}")
        lib.parent.mkdir(parents=True, exist_ok=True)
        part = lib.with_name(f".{lib.name}.{os.getpid()}.tmp")
        shutil.copyfile(out, part)
        os.replace(part, lib)

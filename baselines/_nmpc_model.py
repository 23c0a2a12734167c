"""The NMPC's prediction as compiled CasADi functions: one control interval, and the horizon's rollout.

One control interval is ``m`` simulation steps of the scenario's integrator (:func:`usv_envs.symbolic.step`,
the simulator's own step, on the model the controller is given) with the command held, each step adding
the predicted exogenous force to the command. The running cost ``dt (theta' Q theta + tau' R tau)`` is
summed at each step's start as the simulator sums J2. For the Gauss-Newton step the interval returns, at
its start ``(x, u)``, the state's sensitivities ``A = dx+/dx``, ``B = dx+/du`` and the Gauss-Newton blocks
``H = Jr' Jr`` (9, 9), ``g = Jr' r`` of the residual ``r = sqrt(dt) L theta`` over its steps (``Q = L' L``).
The rollout maps it over the horizon (``mapaccum``: each interval starts where the last ended, single
shooting) and condenses the Gauss-Newton model on the commands (:func:`rollout_function`).

The per-step parameters are the reference's 9 components and the exogenous force (3) the prediction
assumes, so one function serves the causal NMPC (a disturbance estimate) and the oracle (the known force).
Functions are generated as C and compiled once (``gcc -O2``) into a library cached by the source's digest
under :func:`cache_dir` (the same folder as the experiments' optimum uses); without a C compiler they run in
CasADi's virtual machine (the same numbers, slower).
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from usv_envs._fast.layout import layout
from usv_envs.symbolic import casadi, step, theta

__all__ = ["PARAM", "PARAMS", "cache_dir", "compiler", "interval_function", "rollout_function"]

PARAM = layout("NMPCParam", ref=9, force=3)  # per simulation step: the reference (3 x 3), the exogenous force
PARAMS = PARAM.size
_LOADED: dict = {}  # (structure, compiled) -> Function, for this process


def cache_dir() -> Path:
    """``$USV_STACKELBERG_CACHE``, else ``$XDG_CACHE_HOME/usv-stackelberg``, else ``~/.cache/usv-stackelberg``
    (a copy of :func:`stackelberg_irl.experiments.optimum.problem.cache_dir`: baselines do not import the
    experiments layer)."""
    env = os.environ.get("USV_STACKELBERG_CACHE")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "usv-stackelberg"


def compiler() -> str | None:
    """The C compiler to use (``$CC``, gcc, cc), or None."""
    return os.environ.get("CC") or shutil.which("gcc") or shutil.which("cc")


def _root(Q: np.ndarray) -> np.ndarray:
    """``L`` with ``L' L = Q`` for a symmetric positive semi-definite ``Q``."""
    w, V = np.linalg.eigh(0.5 * (Q + Q.T))
    if w.min() < -1e-12 * max(1.0, abs(w).max()):
        raise ValueError(f"nmpc: the scenario's Q must be positive semi-definite, eigenvalues {w.tolist()}")
    return np.sqrt(np.clip(w, 0.0, None))[:, None] * V.T


def interval_function(scenario, model, steps: int, integration_steps: int | None = None):
    """``F(x, u, p) -> (x+, A, B, H, g, cost)`` of one control interval of ``steps`` simulation steps on
    ``model`` (a :class:`usv_envs.vessel.VesselParams`), ``p`` the steps' parameters (``PARAMS`` each).
    ``integration_steps`` (a divisor of ``steps``; default ``steps``): integrate the interval with that many
    steps of ``steps / integration_steps`` simulation steps each (a coarser prediction), the cost of each
    sampled at its start and counted for the simulation steps it spans."""
    ca = casadi()
    sc = scenario
    n_int = steps if integration_steps is None else int(integration_steps)
    if n_int < 1 or steps % n_int:
        raise ValueError(
            f"NMPCSettings.integration_steps must divide the interval's {steps} steps, got {integration_steps!r}"
        )
    span = steps // n_int
    h = sc.dt * span
    Lq = _root(np.asarray(sc.Q, float))
    Lqe = _root(np.asarray(sc.Qe, float))
    R = np.asarray(sc.R, float)
    x, u, p = ca.SX.sym("x", 6), ca.SX.sym("u", 3), ca.SX.sym("p", PARAMS * steps)
    s, res, cost = [x[i] for i in range(6)], [], 0
    for j in range(n_int):
        q = [p[PARAMS * j * span + i] for i in range(PARAMS)]
        e, th = theta(s, q[PARAM.ref : PARAM.ref_end], sc.gamma1)
        thv = ca.vertcat(*th)
        r = np.sqrt(h) * ca.mtimes(ca.DM(Lq), thv)
        if sc.tracking_weight:  # costs.Qe: the tracking error is a residual of the stage cost too
            r = ca.vertcat(r, np.sqrt(h) * ca.mtimes(ca.DM(Lqe), ca.vertcat(*e)))
        res.append(r)
        cost = cost + ca.sumsqr(r) + h * ca.bilin(ca.DM(R), u, u)
        force = [u[i] + q[PARAM.force + i] for i in range(3)]
        s = step(sc.integrator, s, force, [0.0, 0.0], model, dt=h, substeps=sc.substeps)
    xn = ca.vertcat(*s)
    r = ca.vertcat(*res)
    xu = ca.vertcat(x, u)
    Jr = ca.jacobian(r, xu)
    Jx = ca.jacobian(xn, xu)
    H, g = ca.mtimes(Jr.T, Jr), ca.mtimes(Jr.T, r)
    return ca.Function("interval", [x, u, p], [xn, Jx[:, :6], Jx[:, 6:], H, g, cost])


def rollout_function(scenario, model, *, intervals: int, steps: int, integration_steps=None, compiled=None):
    """The Gauss-Newton model of the horizon's cost, condensed: ``G(x0, U (3, N), P (PARAMS steps, N)) ->
    (Hc (3N, 3N), gc (3N,), cost)`` with ``cost(U + dU) ~ cost + gc' dU + 1/2 dU' Hc dU`` (the interval
    function mapped with its state accumulated, single shooting; ``dx_j = S_j dU`` from the sensitivities,
    so ``Hc = 2 sum_j T_j' H_j T_j + 2 rho blkdiag(R)`` with ``T_j = [S_j; E_j]``, ``rho = dt steps`` the
    input cost's weight per interval). Compiled C (cached; ``compiled`` None: when a C compiler is found and
    ``$USV_STACKELBERG_COMPILE`` is not ``0``) or CasADi's virtual machine. The returned callable takes numpy
    arrays, ``U`` as (N, 3) and ``P`` as (N, PARAMS steps), and returns numpy arrays (:class:`Native` or
    :class:`Virtual`)."""
    if compiled is None:  # USV_STACKELBERG_COMPILE=0 (the tests) keeps to the virtual machine
        compiled = os.environ.get("USV_STACKELBERG_COMPILE", "1") != "0" and compiler() is not None
    sc = scenario
    key = (repr((model, sc.Q.tolist(), sc.R.tolist(), sc.gamma1.tolist(), sc.dt, sc.integrator, sc.substeps,
                 sc.Qe.tolist())), intervals, steps, integration_steps, bool(compiled))  # fmt: skip
    if key not in _LOADED:
        G = _condensed(sc, interval_function(sc, model, steps, integration_steps), int(intervals), sc.dt * steps)
        _LOADED[key] = Native(G, _compile(G)) if compiled else Virtual(G)
    return _LOADED[key]


class Virtual:
    """The condensed rollout ``G`` run in CasADi's virtual machine, on numpy arrays (:func:`rollout_function`)."""

    def __init__(self, fn) -> None:
        self.fn = fn

    def __call__(self, x0: np.ndarray, U: np.ndarray, P: np.ndarray):
        H, g, cost = self.fn(x0, U.T, P.T)
        return H.full(), g.full().ravel(), float(cost)


class Native:
    """The condensed rollout called in its compiled library through ctypes, on numpy arrays: CasADi's own
    call converts every argument and result (about 1.5 ms of the 90-command horizon's 3 ms). The results
    are this object's buffers, overwritten by the next call. Inputs in CasADi's column-major order: ``U``
    (N, 3) row-major is ``U'`` (3, N) column-major, ``P`` (N, PARAMS steps) is ``P'``."""

    def __init__(self, fn, lib: Path) -> None:
        self.lib = ctypes.CDLL(str(lib))
        name = fn.name()
        self.entry = getattr(self.lib, name)
        self.entry.restype = ctypes.c_int
        sizes = [ctypes.c_longlong() for _ in range(4)]  # casadi_int is long long in the generated C
        getattr(self.lib, f"{name}_work")(*[ctypes.byref(v) for v in sizes])
        n_arg, n_res, n_iw, n_w = (int(v.value) for v in sizes)
        self.iw, self.w = np.zeros(max(n_iw, 1), np.int64), np.zeros(max(n_w, 1))
        self.arg, self.res = (ctypes.c_void_p * max(n_arg, 3))(), (ctypes.c_void_p * max(n_res, 3))()
        n = fn.size1_out(1)
        self.H, self.g, self.cost = np.zeros((n, n)), np.zeros(n), np.zeros(1)
        for i, out in enumerate((self.H, self.g, self.cost)):
            self.res[i] = out.ctypes.data
        self.shapes = [fn.size_in(i) for i in range(3)]

    def __call__(self, x0: np.ndarray, U: np.ndarray, P: np.ndarray):
        args = [np.ascontiguousarray(a, dtype=np.float64) for a in (x0, U, P)]
        for i, (a, (rows, cols)) in enumerate(zip(args, self.shapes)):
            if a.size != rows * cols:
                raise ValueError(f"nmpc: rollout argument {i} must have {rows} x {cols} values, got {a.shape}")
            self.arg[i] = a.ctypes.data
        wp, iwp = self.w.ctypes.data_as(ctypes.c_void_p), self.iw.ctypes.data_as(ctypes.c_void_p)
        if self.entry(self.arg, self.res, iwp, wp, 0) != 0:
            raise RuntimeError("nmpc: the compiled rollout failed")
        return self.H.T, self.g, float(self.cost[0])  # H column-major: its transpose in numpy's order


def _condensed(sc, F, N: int, rho: float):
    """The condensed Gauss-Newton model of ``N`` intervals of ``F`` (:func:`rollout_function`), as one MX function."""
    ca = casadi()
    x0, U, P = ca.MX.sym("x0", 6), ca.MX.sym("U", 3, N), ca.MX.sym("P", F.size1_in(2), N)
    _, A, B, H, g, cost = F.mapaccum("rollout", N)(x0, U, P)
    R = ca.DM(np.asarray(sc.R, float))
    S = ca.MX(6, 3 * N)  # structurally zero: dx_0 = 0
    Hc, gc = ca.MX(3 * N, 3 * N), ca.MX(3 * N, 1)
    for j in range(N):
        E = ca.DM(3, 3 * N)
        E[:, 3 * j : 3 * j + 3] = ca.DM.eye(3)
        T = ca.vertcat(S, ca.sparsify(E))
        Hj = H[:, 9 * j : 9 * j + 9]
        Hc = Hc + ca.mtimes(T.T, ca.mtimes(Hj, T))
        gc = gc + ca.mtimes(T.T, g[:, j])
        S = ca.mtimes(A[:, 6 * j : 6 * j + 6], S) + ca.mtimes(B[:, 3 * j : 3 * j + 3], ca.sparsify(E))
    Hc = 2.0 * Hc + ca.kron(ca.DM.eye(N), 2.0 * rho * R)
    gc = 2.0 * gc + ca.vec(ca.mtimes(2.0 * rho * R, U))
    return ca.Function("nmpc_qp", [x0, U, P], [ca.densify(Hc), gc, ca.sum2(cost)])


def _compile(fn):
    """The path of ``fn`` compiled as C in the cache (compiled and stored atomically when missing; the
    library's name the digest of the generated C)."""
    ca = casadi()
    with tempfile.TemporaryDirectory() as tmp:
        name = fn.name()
        src = Path(tmp) / f"{name}.c"
        gen = ca.CodeGenerator(src.name, {"with_header": False})
        gen.add(fn)
        gen.generate(tmp + os.sep)
        digest = hashlib.sha256(src.read_bytes()).hexdigest()[:24]
        lib = cache_dir() / "programs" / f"nmpc-{digest}.so"
        if not lib.exists():
            lib.parent.mkdir(parents=True, exist_ok=True)
            out = Path(tmp) / f"{name}.so"
            cmd = [compiler(), "-fPIC", "-shared", "-O2", str(src), "-o", str(out)]
            done = subprocess.run(cmd, capture_output=True, text=True)
            if done.returncode != 0:
                raise RuntimeError(f"nmpc: compiling the prediction failed ({' '.join(cmd)}): {done.stderr[-300:]}")
            part = lib.with_name(f".{lib.name}.{os.getpid()}.tmp")
            shutil.copyfile(out, part)
            os.replace(part, lib)
    return lib

"""The oracle: the perfect-knowledge optimum of an episode's J2, its forces, a replay, and a disk cache.

:func:`optimum` records the episode of a scenario and seed (:func:`.episode.record_episode`), runs a
controller on it for a warm start (``dob-smc`` by default: its commands and states, averaged over each
interval), solves the program (:mod:`.problem`) and returns an :class:`Optimum`. Results are cached on
disk (:func:`.problem.cache_dir` ``/results``) under the digest of the episode (the scenario's content,
the seed's recorded signals and initial state), the interval and the horizon: a benchmark never solves an
episode twice, and a hit returns the numbers a miss computed (the commands are stored, J2 with them).
A solve that does not converge is :class:`OptimumError`, never a number.

:func:`replay` runs the optimum's commands through the project's simulator (the real one, as a controller
would see it: saturation, thrusters, the disturbances drawn for the seed) with a small feedback on the
deviation from the optimum's predicted states, and returns the simulator's J2 of that run; it matches the
oracle's own J2 to the order of the solver's tolerance (``tests/test_optimum.py``).
"""

from __future__ import annotations

import json
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np
from gymnasium.utils import seeding

from usv_envs.files import atomic_write
from usv_envs.model import J
from usv_envs.rollout import rollouts
from usv_envs.scenario import load_scenario
from usv_envs.simulator import Simulator

from .episode import Episode, record_episode
from .problem import cache_dir, interval_steps, parameters, program

__all__ = ["FORMAT", "Optimum", "OptimumError", "optima", "optimum", "replay", "steady_state"]

FORMAT = "usv-stackelberg/optimum"
VERSION = 2  # 2: the smoothed damping kink and the limited-memory fallback (problem.py)
ACCEPTED = ("Solve_Succeeded", "Solved_To_Acceptable_Level")


class OptimumError(RuntimeError):
    """The solver did not reach an optimum of the episode (its status says why)."""


@dataclass(frozen=True)
class Optimum:
    """The optimum of one episode: ``J2_optimal`` and the commands ``commands`` (K, 3; piecewise constant
    on ``interval`` s) that reach it, ``states`` (K + 1, 6 or 9) the predicted state at each interval's
    start (with the delivered force when the thrusters lag), the solver's ``status``, ``iterations`` and
    ``solve_s``, and ``cached`` (whether it came from the cache)."""

    scenario: str
    seed: int
    J2_optimal: float
    interval: float
    horizon: float
    commands: np.ndarray
    states: np.ndarray
    status: str
    iterations: int
    solve_s: float
    compiled: bool
    cached: bool = False

    def record(self) -> dict:
        """The JSON face of one run: ``seed``, ``J2_optimal`` and how it was obtained."""
        d = asdict(self)
        for k in ("commands", "states"):
            d.pop(k)
        return d


def _warm_start(episode: Episode, m: int, nx: int, controller) -> tuple[np.ndarray, np.ndarray]:
    """States at each interval's start and each interval's mean command from ``controller``'s run of the
    episode (the simulator's own run of that seed)."""
    sc = episode.scenario
    run = rollouts(controller, sc, [episode.seed], max_steps=episode.steps)[0]
    T = len(run["t"]) - 1  # a run that diverged is extended by its last command, held at the last state
    x = np.concatenate([run["eta"], run["nu"]], axis=1)
    cmd = np.clip(run["tau_command"][1:], -np.asarray(sc.actuator_limits), np.asarray(sc.actuator_limits))
    if T < episode.steps:
        x = np.concatenate([x, np.repeat(x[-1:], episode.steps - T, axis=0)])
        cmd = np.concatenate([cmd, np.repeat(cmd[-1:] if T else np.zeros((1, 3)), episode.steps - T, axis=0)])
    K = episode.steps // m
    X = x[::m][: K + 1]
    if nx == 9:  # the delivered force at each interval's start (zero at reset)
        f = np.concatenate([np.zeros((1, 3)), run["tau"][1:]])
        f = np.concatenate([f, np.repeat(f[-1:], max(0, episode.steps + 1 - len(f)), axis=0)])
        X = np.concatenate([X, f[::m][: K + 1]], axis=1)
    return X, cmd.reshape(K, m, 3).mean(axis=1)


def _cache_path(episode: Episode, interval: float):
    key = episode.key()
    return cache_dir() / "results" / f"{key[:32]}-{episode.steps}x{interval:g}.npz"


def _load(path, episode: Episode, interval: float) -> Optimum | None:
    try:
        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(str(z["meta"]))
            if meta.get("format") != FORMAT or meta.get("version") != VERSION or meta.get("key") != episode.key():
                return None
            commands, states = z["commands"], z["states"]
    except (OSError, ValueError, KeyError):  # a corrupt or foreign file is a miss (it is then overwritten)
        return None
    fields = {k: meta[k] for k in ("J2_optimal", "status", "iterations", "solve_s", "compiled")}
    return Optimum(episode.scenario.name, episode.seed, interval=interval, horizon=episode.steps * episode.dt,
                   commands=commands, states=states, cached=True, **fields)  # fmt: skip


def _store(path, episode: Episode, opt: Optimum) -> None:
    meta = {"format": FORMAT, "version": VERSION, "key": episode.key(), **opt.record()}

    def write(tmp):
        with open(tmp, "wb") as fh:
            np.savez(fh, meta=np.array(json.dumps(meta)), commands=opt.commands, states=opt.states)

    atomic_write(path, write)


def optimum(
    scenario,
    seed: int,
    *,
    interval: float = 0.1,
    steps: int | None = None,
    warm_start: str | object = "dob-smc",
    cache: bool = True,
    compiled: bool | None = None,
) -> Optimum:
    """The perfect-knowledge optimum of ``scenario``'s episode for ``seed`` (module docstring): commands
    piecewise constant on ``interval`` s over ``steps`` simulation steps (the scenario's horizon if None),
    warm-started from ``warm_start`` (a registered controller's name or a controller), from the disk cache
    when ``cache``. :class:`OptimumError` when the solver fails."""
    sc = load_scenario(scenario)
    episode = record_episode(sc, seed, steps)
    m = interval_steps(episode, interval)
    path = _cache_path(episode, interval)
    if cache and path.exists():
        hit = _load(path, episode, interval)
        if hit is not None:
            return hit
    prog = program(episode, interval, compiled=compiled)
    if isinstance(warm_start, str):
        from ..controllers import make_controller  # the registry imports the baselines, the oracle does not

        warm_start = make_controller(warm_start, sc)
    X, U = _warm_start(episode, m, prog.nx, warm_start)
    lbw, ubw = prog.lbw.copy(), prog.ubw.copy()
    lbw[: prog.nx] = ubw[: prog.nx] = X[0]
    t0 = time.perf_counter()
    bounds = {"p": parameters(episode, m), "lbx": lbw, "ubx": ubw, "lbg": prog.lbg, "ubg": prog.ubg}
    sol = prog.solver(x0=prog.pack(X, U), **bounds)
    stats = prog.solver.stats()
    last = str(stats.get("return_status", "unknown"))
    status, iterations = f"{last} after {stats.get('iter_count')} iterations", int(stats.get("iter_count", 0))
    if last not in ACCEPTED:  # the exact-Hessian iteration cycles: L-BFGS from where it stopped (problem.py)
        sol = prog.fallback(x0=sol["x"], **bounds)
        stats = prog.fallback.stats()
        last = str(stats.get("return_status", "unknown"))
        status += f"; limited-memory Hessian from there: {last} after {stats.get('iter_count')}"
        iterations += int(stats.get("iter_count", 0))
    elapsed = time.perf_counter() - t0
    J2 = float(sol["f"])
    if last not in ACCEPTED or not np.isfinite(J2):
        raise OptimumError(f"optimum: IPOPT did not solve scenario {sc.name!r} seed {seed} ({status})")
    Xs, Us = prog.unpack(sol["x"])
    opt = Optimum(sc.name, int(seed), J2, float(interval), episode.steps * episode.dt, Us, Xs, status,
                  iterations, elapsed, prog.compiled)  # fmt: skip
    if cache:
        _store(path, episode, opt)
    return opt


def replay(opt: Optimum, scenario, *, gain: float = 0.5, steps: int | None = None) -> dict:
    """Run ``opt``'s commands through the simulator on its seed's episode (``steps``: the optimum's own
    if None), each interval's command corrected by a feedback on the deviation of the true state from the
    optimum's predicted state at the interval's start: ``- M (gain^2 J(psi)' d_eta + 2 gain d_nu)`` (a
    critically damped loop of bandwidth ``gain`` rad/s; 0: open loop, where over 100 s the 1e-3 m/s smoothing
    of the program's damping, or any rounding, grows into a different episode). The commands are clipped to the
    limits first (IPOPT honours its bounds to within 1e-8). Returns the simulator's ``J2``, ``diverged`` and
    the steady state (:func:`steady_state`; None for an episode that ends before 30 s)."""
    sc = load_scenario(scenario)
    sim = Simulator(sc, None)
    state = sim.reset(seeding.np_random(opt.seed)[0])
    m = round(opt.interval / sc.dt)
    n = len(opt.commands) * m if steps is None else int(steps)
    lim = np.asarray(sc.actuator_limits, dtype=float)
    M = sc.nominal.mass_matrix  # what a controller would know of the vessel
    r2, pos, tau = np.zeros(n), np.zeros(n + 1), np.zeros((n, 3))
    pos[0] = np.hypot(*state.e[0, :2])
    for k in range(n):
        j = k // m
        if k % m == 0:
            u = np.clip(opt.commands[j], -lim, lim)
            if gain:
                d = np.concatenate([state.eta[0], state.nu[0]]) - opt.states[j, :6]
                d[2] = (d[2] + np.pi) % (2.0 * np.pi) - np.pi
                u = u - M @ (gain * gain * (J(state.eta[0, 2]).T @ d[:3]) + 2.0 * gain * d[3:])
        state = sim.step(state, u, None)
        r2[k], pos[k + 1], tau[k] = state.r2[0], np.hypot(*state.e[0, :2]), state.tau[0]
    out = {"J2": float(np.sum(r2) * sc.dt), "diverged": bool(state.diverged[0])}
    return out | steady_state(sc.dt, r2, pos, tau)


def steady_state(dt: float, r2: np.ndarray, pos: np.ndarray, tau: np.ndarray, after: float = 30.0) -> dict:
    """What a run pays after ``after`` s, from each step's running cost ``r2`` (n,), the position error at
    every sample ``pos`` (n + 1,) and the applied force over each step ``tau`` (n, 3):
    ``rmse_position_after_30s`` (m, over the samples at ``t >= after``, as
    :func:`usv_envs.rollout.run_metrics`), ``J2_rate_after_30s`` (J2 per second) and
    ``rms_force_after_30s`` (per axis, N, N, N m); None each for a run that ends before ``after``."""
    n = len(r2)
    if n * dt < after:
        return dict.fromkeys(("rmse_position_after_30s", "J2_rate_after_30s", "rms_force_after_30s"))
    k0 = int(np.ceil(after / dt - 1e-9))
    return {
        "rmse_position_after_30s": float(np.sqrt(np.mean(pos[k0:] ** 2))),
        "J2_rate_after_30s": float(np.mean(r2[k0:])),
        "rms_force_after_30s": np.sqrt(np.mean(tau[k0:] ** 2, axis=0)).tolist(),
    }


def optima(scenario, seeds: Sequence[int], **kwargs) -> list[Optimum]:
    """:func:`optimum` of each seed, in order."""
    return [optimum(scenario, s, **kwargs) for s in seeds]

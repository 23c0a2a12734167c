"""Run a controller for episodes, all seeds as one batch, and summarize the tracking.

:func:`rollouts` runs a controller (``act(obs, info)`` on a batch, or a plain callable
``f(obs)``) for one episode per seed, all seeds stepped together by one
:class:`usv_envs.simulator.Simulator` (the vector env's core: run ``i`` is seeded like
``gym.make("USVStackelberg-v0").reset(seed=seeds[i])``), and records each run's trajectory
up to its horizon or its divergence. Each run's numbers are those of running its seed
alone (the simulator is one kernel over runs, and the controllers' batched code treats
runs independently; tested). :func:`rollout` is the one-seed case. :func:`tracking_metrics`
and :func:`run_metrics` reduce a trajectory to the usual numbers, :func:`leader_cost` to
the leader's game cost ``J2``.

Compiled episodes. A controller may offer ``compiled_act(single) -> CompiledAct | None``: its act as a
compiled kernel (:class:`CompiledAct`), or None to decline (e.g. in the middle of an episode). When it
does, there is no follower and the simulator allows it (:meth:`Simulator.compiled_inputs`: every
exogenous signal a function of time alone, no sensors, no Pi term), :func:`rollouts` runs the whole
episode in one compiled loop (:mod:`usv_envs._fast.episode`): the controller's kernel and the
simulator's step in turn, the calls of the Python loop in its order, so the same numbers. This is
the one place that knows about it: a controller does not see the simulator's kernel or its record.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from gymnasium.utils import seeding

from ._fast.episode import episode_kernel
from ._fast.step import GRID, REF
from .actions import as_array, validate_action
from .info import StateInfo
from .policies import as_policy
from .scenario import MAX_STEPS, Scenario, load_scenario
from .simulator import COLUMNS, DIVERGED, Simulator
from .validation import number, positive_int, shown

__all__ = [
    "METRIC_KEYS",
    "RECORD_BUDGET_BYTES",
    "SETTLING_THRESHOLD",
    "TRAJECTORY_KEYS",
    "CompiledAct",
    "late_rmse",
    "leader_cost",
    "rollout",
    "rollouts",
    "run_metrics",
    "settling_time",
    "tracking_metrics",
]

_REF_ETA = REF.slot("eta")  # the reference's pose in SimState.ref
# a trajectory's arrays: name -> columns of SimState.data (flags as bools)
_RECORDED = ("eta", "nu", "e", "theta", "tau", "tau_command", "tau_follower", "tau_env", "r1", "r2", "leader_saturated")
TRAJECTORY_KEYS = ("t", "eta_ref", *_RECORDED)
METRIC_KEYS = ("t", "e", "tau", "tau_command", "leader_saturated", "r2")  # what run_metrics (J2 included) reads
SETTLING_THRESHOLD = 0.1  # m: the position error a run must stay below to count as settled
# bytes a rollouts() call may allocate for its record (the trajectories, their times and the time grid): a
# scenario the project accepts can ask for 1e7 steps, whose full record is gigabytes; past this the call is
# refused before the run starts, naming what to record less of. Change it here (a module attribute).
RECORD_BUDGET_BYTES = 1 << 30


def _as_actions(agent: str, action, n: int) -> np.ndarray:
    """A controller's output as an (n, 3) float64 array (a wrong shape or dtype is the named error)."""
    a = as_array(agent, action)
    if a.dtype.kind in "fiu" and a.size == 3 * n:
        return a.astype(np.float64, copy=False).reshape(n, 3)
    return validate_action(agent, a, n)


def rollouts(
    controller: Any,
    scenario: str | Scenario | dict = "paper",
    seeds: Sequence[int] = (0,),
    follower: Any = None,
    max_steps: int | None = None,
    on_step: Callable[[], object] | None = None,
    record: Sequence[str] = TRAJECTORY_KEYS,
    single: bool = False,
) -> list[dict[str, np.ndarray]]:
    """One episode per seed, batched; returns per run arrays ``t`` (T+1,), ``eta``, ``nu``, ... (T+1, 3),
    ``r1``, ``r2``, ``leader_saturated`` (T+1, 3) and the scalar flag ``diverged``. Row 0 is the initial
    state; a run that diverges ends at the step that diverged. ``follower`` is a batched policy (or
    None); ``on_step()`` is called after every step (a progress bar). ``record``: the trajectory keys
    to keep (:data:`TRAJECTORY_KEYS`; ``t`` always): a large batch over a long horizon needs
    ``n * steps * 8`` bytes per recorded component, and a call whose record would pass
    :data:`RECORD_BUDGET_BYTES` is refused before it runs (a ``ValueError`` naming the size). The players
    see the batch (``obs`` (n, 14) and the info with a leading batch axis), or with ``single`` (one seed)
    one vessel's (14,) and info.

    A controller that offers a compiled act (:class:`CompiledAct`, the module docstring) runs the whole
    episode in one compiled loop when the episode allows it: the same calls in the same order, so the
    same numbers (tested), without the per-step Python (``on_step`` is then called once per step at the
    end)."""
    sc = load_scenario(scenario)
    seeds = [int(s) for s in seeds]
    n = len(seeds)
    if n == 0:
        raise ValueError("rollouts: seeds must not be empty")
    if single and n != 1:
        raise ValueError(f"rollouts: single=True needs one seed, got {n}")
    steps = sc.horizon_steps if max_steps is None else positive_int("rollouts: max_steps", max_steps)
    if steps > MAX_STEPS:  # the scenario's own bound on an episode's steps
        raise ValueError(f"rollouts: max_steps must be at most {MAX_STEPS:,}, got {shown(max_steps)}")
    unknown = set(record) - set(TRAJECTORY_KEYS)
    if unknown:
        raise ValueError(f"rollouts: record must name keys among {list(TRAJECTORY_KEYS)}, got {sorted(unknown)}")
    keys = [k for k in _RECORDED if k in record]
    cols = np.array([c for k in keys for c in range(*COLUMNS[k])], dtype=np.intp)
    with_ref = "eta_ref" in record
    _check_record_budget(steps, n, len(cols) + 1 + 3 * with_ref, sc.name)
    policy, reset = as_policy(controller, "controller")
    if policy is None:
        raise ValueError("controller must not be None")
    other, other_reset = as_policy(follower, "follower")
    sim = Simulator(sc, n)
    state = sim.reset([seeding.np_random(s)[0] for s in seeds])
    for hook in (reset, other_reset):
        if hook is not None:
            hook()
    compiled = None if other is not None else _compiled_episode(controller, sim, state, steps, cols, single)
    if compiled is not None:  # the whole episode ran in compiled code: the same numbers
        data, length, alive, rows = compiled
        times = np.repeat(rows[:, GRID.t : GRID.t + 1], n, axis=1)  # every run is at the same step
        refs = np.repeat(rows[:, None, GRID.ref + REF.eta : GRID.ref + REF.eta_end], n, axis=1) if with_ref else None
        if on_step is not None:
            for _ in range(int(length.max())):
                on_step()
        steps = 0  # nothing left for the step-by-step loop
    else:
        data = np.zeros((steps + 1, n, len(cols)))
        times = np.zeros((steps + 1, n))
        refs = np.zeros((steps + 1 if with_ref else 1, n, 3))
        data[0], times[0], refs[0] = state.data[:, cols], state.t, state.ref[:, _REF_ETA]
        length = np.full(n, steps)
        alive = np.ones(n, bool)
    all_alive = True
    with np.errstate(invalid="ignore", over="ignore"):  # a diverged run's NaNs are not recorded
        for k in range(steps):
            obs, info = (state.obs[0], StateInfo(state, 0)) if single else (state.obs, StateInfo(state))
            u = _as_actions("leader", policy(obs, info), n)
            w = None if other is None else _as_actions("follower", other(obs, info), n)
            if not all_alive:  # a diverged run is no longer recorded: its players' outputs are ignored
                u = np.where(alive[:, None], u, 0.0)
                w = None if w is None else np.where(alive[:, None], w, 0.0)
            u = validate_action("leader", u, n) if not np.isfinite(u).all() else u
            if w is not None and not np.isfinite(w).all():
                validate_action("follower", w, n)
            state = sim.step(state, u, w)
            data[k + 1], times[k + 1] = state.data[:, cols], state.t
            if with_ref:
                refs[k + 1] = state.ref[:, _REF_ETA]
            if on_step is not None:
                on_step()
            if state.data[:, DIVERGED].any():
                ended = state.diverged & alive
                length[ended] = k + 1
                alive &= ~ended
                all_alive = False
                if not alive.any():
                    break
    out = []
    for i in range(n):
        T = length[i] + 1
        run = {"t": times[:T, i]}
        if with_ref:
            run["eta_ref"] = refs[:T, i]
        start = 0
        for key in keys:
            a, b = COLUMNS[key]
            col = data[:T, i, start] if b == a + 1 else data[:T, i, start : start + b - a]
            run[key] = col != 0.0 if key == "leader_saturated" else col
            start += b - a
        run["diverged"] = np.asarray(not alive[i])
        out.append(run)
    return out


def _check_record_budget(steps: int, n: int, columns: int, scenario: str) -> None:
    """Refuse a record (``steps + 1`` rows of ``n`` runs x ``columns`` floats, and the time grid's rows that a
    compiled episode precomputes) above :data:`RECORD_BUDGET_BYTES`, before anything is allocated."""
    need = 8 * (steps + 1) * (n * columns + GRID.size)
    if need > RECORD_BUDGET_BYTES:
        raise ValueError(
            f"rollouts: recording {steps:,} steps of {n} run(s) of scenario {scenario!r} needs {need / 2**30:.1f} GiB, "
            f"above usv_envs.rollout.RECORD_BUDGET_BYTES = {RECORD_BUDGET_BYTES / 2**30:.1f} GiB; record fewer keys "
            f"(record=...), fewer seeds per call, or fewer steps (max_steps, a shorter horizon or a larger dt)"
        )


@dataclass(frozen=True)
class CompiledAct:
    """A controller's act as a compiled kernel (the module docstring's protocol).

    ``kernel(eta, nu, ref, memory, start, P) -> (tau, memory)``: the commands (n, 3) of ``n`` vessels at
    poses ``eta``, velocities ``nu`` (n, 3) and references ``ref`` (n, 9: the nine components), from the
    controller's per-run ``memory`` (n, ``width``; zeros at the start) and constants ``P``; ``start`` (n,)
    bool marks the episode's first step. ``finish(memory)`` hands the final memory back to the controller
    (its state after the episode, as ``act`` step by step would leave it)."""

    kernel: Callable
    P: np.ndarray
    width: int
    finish: Callable[[np.ndarray], None]


def _compiled_episode(controller, sim: Simulator, state, steps: int, cols, single: bool):
    """The episode through :func:`usv_envs._fast.episode.episode_kernel`, or None when the controller offers
    no compiled act (or declines, returning None) or the simulator needs Python between steps."""
    offer = getattr(controller, "compiled_act", None)
    inputs = sim.compiled_inputs(steps) if callable(offer) else None
    act = offer(single) if inputs is not None else None
    if act is None:
        return None
    step, P_sim, rows = inputs
    run = episode_kernel(step, act.kernel)
    memory = np.zeros((state.data.shape[0], act.width))
    out, length, alive, memory, bad = run(state.data, rows, P_sim, act.P, memory, steps, np.asarray(cols, np.int64))
    act.finish(memory)
    if bad >= 0:
        raise ValueError(f"{type(controller).__name__}.compiled_act: the command at step {bad} is not finite")
    return out, length, alive, rows


def rollout(
    controller: Any,
    scenario: str | Scenario | dict = "paper",
    seed: int = 0,
    follower: Any = None,
    max_steps: int | None = None,
    on_step=None,
) -> dict[str, np.ndarray]:
    """One episode (:func:`rollouts` with one seed; the players see one vessel's observation and info,
    as in :class:`usv_envs.gym_env.USVStackelbergEnv`)."""
    return rollouts(controller, scenario, [seed], follower, max_steps, on_step, single=True)[0]


def tracking_metrics(traj: dict[str, np.ndarray], after: float = 0.0) -> dict[str, float]:
    """Position RMSE (m), heading RMSE (rad), IAE (integral of |e_xy|, m s), maximum position
    error (m), control energy (integral of |tau|^2, N^2 s), saturation fraction, divergence,
    over samples with ``t >= after`` (integrals by the left rectangle rule on the step grid)."""
    t = traj["t"]
    dt = float(t[1] - t[0]) if len(t) > 1 else 0.0
    sel = t >= after
    if not sel.any():
        raise ValueError(f"tracking_metrics: no samples at or after t = {after} s (the run ends at {t[-1]:.2f} s)")
    pos = np.hypot(traj["e"][sel, 0], traj["e"][sel, 1])
    head = traj["e"][sel, 2]
    tau = traj["tau"][1:][sel[1:]]  # the force applied over each step, reported after it
    sat = traj["leader_saturated"][1:][sel[1:]]
    return {
        "rmse_position": float(np.sqrt(np.mean(pos**2))),
        "rmse_heading": float(np.sqrt(np.mean(head**2))),
        "iae": float(np.sum(pos[:-1]) * dt) if len(pos) > 1 else 0.0,
        "max_position_error": float(np.max(pos)),
        "control_energy": float(np.sum(tau**2) * dt),
        "saturation_fraction": float(np.mean(np.any(sat, axis=1))) if len(sat) else 0.0,
        "diverged": bool(traj["diverged"]),
    }


def settling_time(traj: dict, threshold: float = SETTLING_THRESHOLD) -> float | None:
    """The first time (s) after which the position error stays at or below ``threshold`` (m) to the
    end of the run, or None if it does not settle (it ends above the threshold, or diverged)."""
    threshold = number("settling_time.threshold", threshold, positive=True)
    if bool(traj["diverged"]):
        return None
    pos = np.hypot(traj["e"][:, 0], traj["e"][:, 1])
    above = np.flatnonzero(~(pos <= threshold))  # NaN counts as above
    if not len(above):
        return float(traj["t"][0])
    last = int(above[-1])
    return None if last == len(pos) - 1 else float(traj["t"][last + 1])


def run_metrics(traj: dict, settling_threshold: float = SETTLING_THRESHOLD) -> dict[str, Any]:
    """The evaluation metrics of one run: :func:`tracking_metrics` over the whole run; the leader's
    game cost ``J2`` (:func:`leader_cost`); the steady state, ``rmse_position_after_10s`` / ``_after_30s``
    and ``rmse_heading_after_30s`` (None for a run that ends before then); the transient,
    ``settling_time`` (:func:`settling_time`, s, None if never), ``peak_command`` and ``peak_force``
    (per axis, the largest commanded and applied leader force, N, N, N m: a command far above the
    limits is a controller that relies on saturation) and ``saturated_time`` (s with any axis
    saturated)."""
    m = tracking_metrics(traj)
    m["J2"] = leader_cost(traj)
    for after in (10, 30):
        late = traj["t"][-1] >= after
        steady = tracking_metrics(traj, after=float(after)) if late else None
        m[f"rmse_position_after_{after}s"] = None if steady is None else steady["rmse_position"]
        if after == 30:
            m["rmse_heading_after_30s"] = None if steady is None else steady["rmse_heading"]
    t = traj["t"]
    dt = float(t[1] - t[0]) if len(t) > 1 else 0.0
    m["settling_time"] = settling_time(traj, settling_threshold)
    m["peak_command"] = np.abs(traj["tau_command"][1:]).max(axis=0).tolist() if len(t) > 1 else [0.0] * 3
    m["peak_force"] = np.abs(traj["tau"][1:]).max(axis=0).tolist() if len(t) > 1 else [0.0] * 3
    m["saturated_time"] = float(np.sum(np.any(traj["leader_saturated"][1:], axis=1)) * dt)
    return m


def late_rmse(metrics: dict) -> float:
    """Position RMSE after 10 s of a :func:`run_metrics` result, or over the whole run when it is shorter."""
    late = metrics["rmse_position_after_10s"]
    return float(metrics["rmse_position"] if late is None else late)


def leader_cost(traj: dict) -> float:
    """``J2 = int r2 dt`` of a rollout (the rewards are evaluated at each step's start)."""
    t = traj["t"]
    dt = float(t[1] - t[0])
    return float(np.sum(traj["r2"][1:]) * dt)

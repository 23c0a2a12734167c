"""A controller's own compute time: what one vessel's controller costs per simulation step and per update.

:func:`compute_time` runs the controller for one episode of one seed, batch size 1 (``single=True``: the
controller sees one vessel's ``(14,)`` observation and info, as in :class:`usv_envs.gym_env.USVStackelbergEnv`),
through :func:`usv_envs.rollout.rollouts`' step-by-step Python loop, and reads a clock
(:func:`time.perf_counter` unless told otherwise) immediately before and after each call of the controller's
``act(obs, info)``. What is measured is that call alone, the controller's work as a Python caller pays it:
its reading of the observation and the info (the rollout's info computes a value when it is read), its own
Python and its compiled kernels. The simulator's step, the recording and the rest of the loop are outside the
interval. A controller that offers a compiled act (:class:`usv_envs.rollout.CompiledAct`, e.g. DOB-SMC) runs an
evaluation's episode inside one compiled loop, where it costs less (no Python call per step, and a batch
shares the loop); the timing pass still calls its ``act`` step by step (a proxy hides ``compiled_act``), so
its number is that of its ``act``, the same kernel behind a Python call, not amortized over a batch of seeds.

A controller with a compiled act is also timed as compiled code: ``compute_ms_per_step_compiled`` is its
kernel (``compiled_act(single=True)``) replayed over the timed episode's recorded inputs (pose, velocity and
the reference's nine components, one vessel) in one compiled loop (:func:`usv_envs._fast.episode.replay_kernel`),
the clock read once before and once after that loop, divided by the steps: the controller's part of a
compiled episode of one vessel, without the simulator and without any Python per step (the same calls in
the same order as the episode, so the same work: its final memory is the episode's, tested). Inside a
compiled loop no call can be timed alone, so this number has no per-update median. None for a controller
without a compiled act, or on a scenario whose episodes do not compile (sensors, state-dependent forces:
:meth:`usv_envs.simulator.Simulator.compiled_inputs`).

Warm-up: before the timed episode the same episode runs once untimed (``warmup=True``), so first-call costs
(numba compilation or loading its cache, lazy imports, first allocations) fall outside the measurement on
every code path the timed episode takes (and the replay loop runs once untimed, its compilation).
``warmup=False`` times the first calls too. The timed episode starts with the controller's ``reset()``, as
every rollout does, so it is the episode an evaluation of that seed runs.

The numbers (:func:`compute_stats` computes the first three from the recorded intervals):

- ``compute_ms_per_step``: the total time of the timed episode's act calls divided by its steps (one call
  per simulation step), in ms: the mean over the run;
- ``compute_ms_per_update``: the median over the steps at which the controller performed a control update,
  in ms. A controller says which steps those are with an optional integer attribute ``updates``, the number
  of control updates its act calls have made (read before and after each call, outside the timed interval;
  a step at which it grew is an update step): the IRL learner counts the steps at which its learning
  updated the weights (:class:`stackelberg_irl.vessel.IRLController`: the least-squares solve of its critics,
  every ``ls_intervals`` intervals, or with the gradient laws every interval's close; a frozen one every
  step), a model-predictive controller would count its solves. A controller without the attribute
  computes its command at every step (DOB-SMC, the SB3 leaders, a plain callable): every step is an update
  step and the median is over all steps. None when the episode had no update step (e.g. an IRL episode
  shorter than its first solve);
- ``compute_updates``: how many update steps the median is over;
- ``compute_ms_per_step_compiled``: above (None where there is no compiled act).

These are wall-clock numbers of the machine they ran on: not deterministic, and not part of any comparison
of results for equality.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from gymnasium.utils import seeding

from ._fast.episode import replay_kernel
from .policies import as_policy
from .rollout import rollouts
from .scenario import Scenario, load_scenario
from .simulator import Simulator

__all__ = ["COMPUTE_KEYS", "compute_stats", "compute_time"]

COMPUTE_KEYS = ("compute_ms_per_step", "compute_ms_per_update", "compute_updates", "compute_ms_per_step_compiled")
_INPUTS = ("eta", "nu", "eta_ref", "eta_ref_dot", "eta_ref_ddot")  # a compiled act's inputs: pose, velocity, reference


def _updates(controller: Any) -> int | None:
    """The controller's update counter (None when it has none: every act is an update)."""
    n = getattr(controller, "updates", None)
    if n is None:
        return None
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)):
        raise ValueError(f"{type(controller).__name__}.updates must be an int (its control updates), got {n!r}")
    return int(n)


class _Timed:
    """``controller`` behind a stopwatch: its ``act`` timed and its update steps marked; no ``compiled_act``,
    so a rollout steps it from Python."""

    def __init__(self, controller: Any, clock: Callable[[], float]) -> None:
        policy, reset = as_policy(controller, "controller")
        if policy is None:
            raise ValueError("compute_time: controller must not be None")
        self.controller, self.policy, self._reset, self.clock = controller, policy, reset, clock
        self.seconds: list[float] = []
        self.updated: list[bool] = []
        self.inputs: list[np.ndarray] | None = None  # each step's (eta, nu, ref) for the compiled replay

    def reset(self) -> None:
        if self._reset is not None:
            self._reset()
        self.seconds, self.updated = [], []
        self.inputs = None if self.inputs is None else []

    def act(self, obs, info):
        before = _updates(self.controller)
        t0 = self.clock()
        u = self.policy(obs, info)
        t1 = self.clock()
        after = _updates(self.controller)
        self.seconds.append(float(t1) - float(t0))
        self.updated.append(True if before is None else after != before)
        if self.inputs is not None:  # read after the interval: not the controller's time
            self.inputs.append(np.concatenate([np.asarray(info[k], dtype=np.float64).reshape(3) for k in _INPUTS]))
        return u


def compute_stats(seconds: Sequence[float], updated: Sequence[bool]) -> dict[str, Any]:
    """The compute numbers of one timed episode from each step's act duration ``seconds`` (s) and whether
    that step was an update step (the module docstring): mean per step and median per update, in ms."""
    s = np.asarray(seconds, dtype=float)
    up = np.asarray(updated, dtype=bool)
    if s.ndim != 1 or s.size == 0 or up.shape != s.shape:
        raise ValueError(f"compute_stats: need one duration and one update flag per step, got {s.shape}, {up.shape}")
    if not np.isfinite(s).all() or (s < 0).any():
        raise ValueError("compute_stats: the durations must be finite and non-negative (a clock that went back?)")
    return {
        "compute_ms_per_step": float(s.mean() * 1e3),
        "compute_ms_per_update": float(np.median(s[up]) * 1e3) if up.any() else None,
        "compute_updates": int(up.sum()),
    }


def compute_time(
    controller: Any,
    scenario: str | Scenario | dict = "paper",
    seed: int = 0,
    *,
    warmup: bool = True,
    max_steps: int | None = None,
    clock: Callable[[], float] = time.perf_counter,
) -> dict[str, Any]:
    """The controller's own compute time on one episode of ``seed`` (the module docstring says exactly what
    is measured): :data:`COMPUTE_KEYS`. ``max_steps`` shortens the episode; ``clock()`` returns seconds
    (a scripted clock makes the arithmetic testable)."""
    sc = load_scenario(scenario)
    seed = int(seed)
    steps = sc.horizon_steps if max_steps is None else int(max_steps)
    timed = _Timed(controller, clock)
    offer = getattr(controller, "compiled_act", None)
    if callable(offer) and _compiles(sc, seed, steps):
        timed.inputs = []
    if warmup:
        rollouts(timed, sc, [seed], max_steps=steps, record=("t",), single=True)
    rollouts(timed, sc, [seed], max_steps=steps, record=("t",), single=True)
    out = compute_stats(timed.seconds, timed.updated)
    out["compute_ms_per_step_compiled"] = None if timed.inputs is None else _replay_ms(timed, warmup)
    return out


def _compiles(sc: Scenario, seed: int, steps: int) -> bool:
    """Whether an episode of ``seed`` on ``sc`` runs in one compiled loop for a controller that offers it."""
    sim = Simulator(sc, 1)
    sim.reset([seeding.np_random(seed)[0]])
    return sim.compiled_inputs(steps) is not None


def _replay_ms(timed: _Timed, warmup: bool) -> float | None:
    """Milliseconds per step of the controller's compiled act replayed over the timed episode's inputs (one vessel)."""
    if timed._reset is not None:
        timed._reset()  # a compiled act is offered at an episode's start
    act = timed.controller.compiled_act(True)
    if act is None:
        return None
    x = np.asarray(timed.inputs)[:, None, :]  # (T, 1, 15): one vessel
    eta, nu, ref = (np.ascontiguousarray(p) for p in np.split(x, [3, 6], axis=2))
    kernel = replay_kernel(act.kernel)
    memory = np.zeros((1, act.width))
    if warmup:
        kernel(eta, nu, ref, act.P, memory.copy())
    t0 = timed.clock()
    memory, _ = kernel(eta, nu, ref, act.P, memory)
    t1 = timed.clock()
    act.finish(memory)
    return (float(t1) - float(t0)) / eta.shape[0] * 1e3

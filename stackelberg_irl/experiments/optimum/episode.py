"""What the oracle knows of an episode: the true plant, the initial state and the realized disturbances.

:func:`record_episode` draws an episode exactly as the simulator does for a seed (the env's seeding,
:func:`usv_envs.rollout.rollouts`) and records, step by step, everything exogenous to the vessel: the
reference, the time-only disturbance force, the gust processes' force and the current, all as the
simulator holds them over each step (scaled by the seed's disturbance scale). None of these depends on
what the vessel does, so the record is the episode's realized disturbance sequence whatever the
controller. The one disturbance that does depend on the vessel, the wave force (it is evaluated at the
vessel's position and heading), is kept as its drawn wave field (:class:`usv_envs.disturbances.Waves`
after reset) for the optimizer to evaluate exactly (:func:`usv_envs.symbolic.wave_force`). Sensors do not
apply: the oracle knows the true state.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field

import numpy as np
from gymnasium.utils import seeding

from usv_envs.disturbances import Current, Gusts, SinusoidForce, Waves
from usv_envs.model import J
from usv_envs.scenario import Scenario, load_scenario
from usv_envs.simulator import Simulator

__all__ = ["Episode", "UnsupportedDisturbance", "record_episode", "started_on_reference"]

# disturbances whose force or current is a function of time and their own process only
_EXOGENOUS = (SinusoidForce, Gusts, Current)


class UnsupportedDisturbance(ValueError):
    """A scenario's disturbance the oracle cannot model (a custom type whose force may depend on the vessel)."""


@dataclass(frozen=True)
class Episode:
    """One episode as the oracle sees it (module docstring). ``steps`` simulation steps of ``dt``;
    ``ref`` (steps, 9) the reference at each step's start, ``force`` (steps, 3) the exogenous
    disturbance force held over each step, ``current`` (steps, 2) the current, ``t`` (steps,) the
    episode's time at each step's start (the wave force's argument), ``waves`` the drawn wave fields
    with their force scale."""

    scenario: Scenario
    seed: int
    x0: np.ndarray
    t: np.ndarray
    ref: np.ndarray
    force: np.ndarray
    current: np.ndarray
    waves: tuple = field(default=())  # (Waves, scale) pairs

    @property
    def steps(self) -> int:
        return int(self.t.shape[0])

    @property
    def dt(self) -> float:
        return float(self.scenario.dt)

    def key(self) -> str:
        """A digest of everything the optimum depends on: the scenario's content and the recorded signals
        (so a changed scenario file, seed or horizon is a different key)."""
        h = hashlib.sha256()
        h.update(json.dumps(self.scenario.config, sort_keys=True, default=str).encode())
        for a in (self.x0, self.t, self.ref, self.force, self.current):
            h.update(np.ascontiguousarray(a, dtype=np.float64).tobytes())
        for w, scale in self.waves:
            for a in (w.omega, w.phase, w.rho_g_a_D, np.array([w.direction, scale])):
                h.update(np.ascontiguousarray(a, dtype=np.float64).tobytes())
        return h.hexdigest()


def record_episode(scenario, seed: int, steps: int | None = None) -> Episode:
    """The episode of ``scenario`` (a name, file, mapping or :class:`Scenario`) for ``seed``: its initial
    state and exogenous signals over ``steps`` (the scenario's horizon if None), recorded by stepping the
    simulator (module docstring). A disturbance type the oracle does not know is
    :class:`UnsupportedDisturbance`."""
    sc = load_scenario(scenario)
    sim = Simulator(sc, None)
    for d in sim.disturbances:
        if not isinstance(d, (*_EXOGENOUS, Waves)):
            raise UnsupportedDisturbance(
                f"scenario.disturbances: the oracle models {sorted(c.type_name for c in (*_EXOGENOUS, Waves))}, "
                f"not {getattr(d, 'type_name', type(d).__name__)!r} (its force may depend on the vessel)"
            )
    n = sc.horizon_steps if steps is None else int(steps)
    if n < 1:
        raise ValueError(f"record_episode: steps must be at least 1, got {steps!r}")
    state = sim.reset(seeding.np_random(int(seed))[0])
    scale = sim.disturbance_scale(0)
    pushes = [(j, d) for j, d in enumerate(sim.disturbances) if isinstance(d, Gusts)]
    t, ref, force, current = np.zeros(n), np.zeros((n, 9)), np.zeros((n, 3)), np.zeros((n, 2))
    x0 = np.concatenate([state.eta[0], state.nu[0]])
    eta, nu = tuple(state.eta[0]), tuple(state.nu[0])  # unused by these disturbances' forces
    zero = np.zeros(3)
    for k in range(n):
        t[k], ref[k], current[k] = state.t[0], state.ref[0], state.current[0]
        f = state.time_force[0].copy()
        for j, d in pushes:
            f += scale * np.asarray(d.force(state.t, eta, nu, state.processes[j]), dtype=float).reshape(3)
        force[k] = f
        state = sim.step(state, zero, None)
    waves = tuple((d, scale) for d in sim.disturbances if isinstance(d, Waves))
    return Episode(sc, int(seed), x0, t, ref, force, current, waves)


def started_on_reference(scenario) -> Scenario:
    """``scenario`` with the vessel started on its reference: ``eta(0) = eta_d(0)``, ``nu(0) = nu_d(0) =
    J(psi_d)' eta_d_dot(0)`` (zero tracking error), the initial-state spread and the time offset off (the
    other randomizations kept)."""
    sc = load_scenario(scenario)
    r = np.asarray(sc.reference(0.0), dtype=float)
    nu = J(r[2]).T @ r[3:6]
    rnd = {**sc.config.get("randomize", {}), "eta": 0.0, "nu": 0.0, "time_offset": 0.0}
    initial = {"eta": [float(a) for a in r[0:3]], "nu": [float(a) for a in nu]}
    return Scenario.from_dict({**sc.config, "initial": initial, "randomize": rnd})

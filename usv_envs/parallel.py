"""PettingZoo parallel environment: the leader and the follower act simultaneously."""

from __future__ import annotations

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from pettingzoo import ParallelEnv

from .actions import validate_action
from .gym_env import apply_reset_options, player_spaces, render_fps
from .render import RenderedEnv
from .scenario import Scenario, load_scenario
from .simulator import Simulator
from .validation import seed_value

__all__ = ["USVStackelbergParallelEnv", "aec_env", "env", "parallel_env"]

STATE_NAMES = ("t", "x", "y", "psi", "u", "v", "r", "x_d", "y_d", "psi_d", "x_d_dot", "y_d_dot", "psi_d_dot")


class USVStackelbergParallelEnv(RenderedEnv, ParallelEnv):
    """The two-player tracking game (agents ``leader`` = pi_rc, ``follower`` = pi_rd).

    Both agents' forces enter the dynamics through the input gain ``g = M^-1``, on top
    of the scenario's disturbances: ``M nu_dot + C nu + D nu = pi_rc + pi_rd + tau_env``.
    Observations, action units, saturation and info keys are those of
    :class:`usv_envs.gym_env.USVStackelbergEnv` (see its docstring). Rewards: leader
    ``-r2 dt``, follower ``-r1 dt`` (the paper's eqs. 6-7; the ``Pi`` term is off unless
    ``pi_term`` is given). The env is simultaneous-move; the leader-first order of a
    Stackelberg game lives in the learner, which computes the leader's action first
    and the follower's response to it within the same step.

    An episode is truncated for both agents after ``scenario.horizon_steps`` steps and
    terminated for both on divergence (``info["diverged"]``). ``state()`` returns
    ``[t, eta, nu, eta_d, eta_d_dot]`` (13 values, see ``STATE_NAMES``).
    """

    metadata = {"name": "usv_stackelberg_v0", "render_modes": ["human", "rgb_array"], "is_parallelizable": True}

    def __init__(self, scenario: str | Scenario | dict | None = "paper", render_mode: str | None = None, pi_term=None):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} or None, got {render_mode!r}")
        self.scenario = load_scenario(scenario)
        self.metadata = {**type(self).metadata, "render_fps": render_fps(self.scenario.dt)}  # simulated time
        self.possible_agents = ["leader", "follower"]
        self.agents: list[str] = []
        self.render_mode = render_mode
        self.sim = Simulator(self.scenario, None, pi_term)
        self.sim_state = None  # the simulator's state (usv_envs.simulator.SimState) after reset
        # built once: the same space objects on every call, so seeding them sticks
        both = {a: player_spaces(self.scenario, a) for a in self.possible_agents}
        self._action_spaces = {a: both[a][0] for a in self.possible_agents}
        self._observation_spaces = {a: both[a][1] for a in self.possible_agents}
        self.state_space = spaces.Box(-np.inf, np.inf, shape=(len(STATE_NAMES),), dtype=np.float64)
        self._renderer = None
        self._steps = 0
        self.np_random, _ = seeding.np_random(None)

    def observation_space(self, agent: str) -> spaces.Box:
        self._check_agent(agent)
        return self._observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Box:
        self._check_agent(agent)
        return self._action_spaces[agent]

    def _check_agent(self, agent: str) -> None:
        if agent not in self.possible_agents:
            raise ValueError(f"agent must be one of {self.possible_agents}, got {agent!r}")

    def reset(self, seed: int | None = None, options: dict | None = None):
        seed = seed_value("reset: seed", seed)
        if seed is not None or not hasattr(self, "_seeded"):
            self.np_random, _ = seeding.np_random(seed)
            self._seeded = True
        self.agents = list(self.possible_agents)
        self._steps = 0
        self.sim_state = apply_reset_options(self.sim, self.sim.reset(self.np_random), options)
        if self._renderer is not None:
            self._renderer.reset(self.sim.time_offset(0))
        obs, info = self.sim.observation_and_info(self.sim_state)
        if self.render_mode == "human":
            self.render()
        return {a: obs.copy() for a in self.agents}, {a: dict(info) for a in self.agents}

    def step(self, actions: dict):
        if not self.agents:
            raise RuntimeError("the episode is over; call reset() before step()")
        if not isinstance(actions, dict) or set(actions) != set(self.agents):
            got = sorted(actions) if isinstance(actions, dict) else type(actions).__name__
            raise ValueError(f"actions must be a dict with one action per agent {self.agents}, got {got}")
        leader = validate_action("leader", actions["leader"], None)
        follower = validate_action("follower", actions["follower"], None)
        s = self.sim_state = self.sim.step(self.sim_state, leader, follower)
        self._steps += 1
        obs, info = self.sim.observation_and_info(s)
        rewards = {"leader": float(-s.r2[0] * self.sim.dt), "follower": float(-s.r1[0] * self.sim.dt)}
        term = bool(s.diverged[0])
        trunc = self._steps >= self.scenario.horizon_steps and not term
        agents = self.agents
        if term or trunc:
            self.agents = []
        if self._renderer is not None:
            self._renderer.record(s)
        if self.render_mode == "human":
            self.render()
        return (
            {a: obs.copy() for a in agents},
            rewards,
            {a: term for a in agents},
            {a: trunc for a in agents},
            {a: dict(info) for a in agents},
        )

    def state(self) -> np.ndarray:
        s = self.sim_state
        return np.array([s.t[0], *s.eta[0], *s.nu[0], *s.ref[0, :6]], dtype=np.float64)


def parallel_env(scenario: str | Scenario | dict | None = "paper", render_mode: str | None = None, pi_term=None):
    """The PettingZoo parallel env (``scenario``: built-in name, YAML path, dict or Scenario)."""
    return USVStackelbergParallelEnv(scenario=scenario, render_mode=render_mode, pi_term=pi_term)


def aec_env(scenario: str | Scenario | dict | None = "paper", render_mode: str | None = None, pi_term=None):
    """The PettingZoo AEC env (``usv_envs.env()``): the parallel env through PettingZoo's own
    ``parallel_to_aec`` conversion, so the agents act in turn (leader, then follower) and a step of
    the simulator happens once both have acted; the same game, numbers and rewards."""
    from pettingzoo.utils.conversions import parallel_to_aec

    return parallel_to_aec(parallel_env(scenario, render_mode, pi_term))


env = aec_env  # PettingZoo's convention: module.env() is the AEC env, module.parallel_env() the parallel one

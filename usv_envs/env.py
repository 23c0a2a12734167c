"""Gymnasium environment ``USVStackelberg-v0``: one player's view of the tracking game."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from .actions import validate_action
from .policies import as_policy
from .render import RenderedEnv
from .scenario import Scenario, load_scenario
from .simulator import OBS_DIM, Simulator

__all__ = ["USVStackelbergEnv", "AGENTS", "other_player", "play_step", "player_spaces", "warn_time_limit"]

AGENTS = ("leader", "follower")


def other_player(agent: str, follower: Any, leader: Any) -> tuple[str, Any]:
    """``(name, policy)`` of the player that is not ``agent``; passing a policy for ``agent`` itself is an error."""
    if agent not in AGENTS:
        raise ValueError(f"agent must be 'leader' or 'follower', got {agent!r}")
    other = "follower" if agent == "leader" else "leader"
    if (leader if agent == "leader" else follower) is not None:
        raise ValueError(f"with agent={agent!r} the {agent} is the learner; pass only {other}=...")
    return other, (follower if agent == "leader" else leader)


def play_step(sim: Simulator, state, agent: str, mine, theirs):
    """``(next state, reward)`` of one step seen by ``agent``: the leader's reward is ``-r2 dt``,
    the follower's ``-r1 dt`` (the paper's eqs. 6-7)."""
    if agent == "leader":
        nxt = sim.step(state, mine, theirs)
        return nxt, -nxt.r2 * sim.dt
    nxt = sim.step(state, theirs, mine)
    return nxt, -nxt.r1 * sim.dt


def player_spaces(scenario: Scenario, agent: str) -> tuple[spaces.Box, spaces.Box]:
    """``(action_space, observation_space)`` of one player: forces within its limits (N, N, N m)
    and the 14 observation components."""
    limits = scenario.actuator_limits if agent == "leader" else scenario.follower_limits
    lim = np.asarray(limits, dtype=np.float64)
    return (
        spaces.Box(-lim, lim, shape=(3,), dtype=np.float64),
        spaces.Box(-np.inf, np.inf, shape=(OBS_DIM,), dtype=np.float64),
    )


def warn_time_limit(limit: int | None, scenario: Scenario) -> None:
    """Warn when a time limit from the registration differs from the scenario's horizon."""
    if limit is not None and limit != scenario.horizon_steps:
        gym.logger.warn(
            f"USVStackelberg: the time limit is {limit} steps but scenario {scenario.name!r} lasts "
            f"{scenario.horizon_steps} steps ({scenario.horizon} s at dt = {scenario.dt} s); pass "
            f"max_episode_steps={scenario.horizon_steps} or use usv_envs.make(scenario)"
        )


class USVStackelbergEnv(RenderedEnv, gym.Env):
    r"""Trajectory tracking of a 3-DOF surface vessel against a disturbance, as a Stackelberg game.

    ## Description
    CyberShip II (Skjetne et al. 2004) tracks a reference ``eta_d(t)`` while the
    scenario's disturbances act. Two players apply body-frame forces through the same
    input gain ``g = M^-1``: the **leader** (the anti-disturbance controller ``pi_rc``)
    and the **follower** (the worst-case disturbance ``pi_rd``), as in Meng et al.,
    "Stackelberg game-based anti-disturbance control for unmanned surface vessels via
    integrative reinforcement learning", Intell. Robot. 5(1), 2025. This env gives one
    player's view (``agent="leader"`` by default); the other player is a pluggable
    policy. The full two-player env is :func:`usv_envs.parallel_env`.

    ## Action space
    ``Box(-limits, limits, (3,), float64)``, physical units; the leader's limits are
    the scenario's ``actuator_limits``, the follower's its ``follower_limits``.

    | index | name | unit |
    |---|---|---|
    | 0 | X, surge force | N |
    | 1 | Y, sway force | N |
    | 2 | N, yaw moment | N m |

    Forces outside the limits saturate (physical actuator limits) and are flagged in
    ``info["leader_saturated"]`` / ``info["follower_saturated"]``. Wrong shape or
    dtype, NaN or inf raise ``ValueError`` naming the agent and component. Forces are
    held constant over a step. Normalizing actions for an RL library is a wrapper's
    job (``gymnasium.wrappers.RescaleAction``).

    ## Observation space
    ``Box(-inf, inf, (14,), float64)``, the same for both players:

    | index | name | meaning | unit |
    |---|---|---|---|
    | 0-2 | e_x, e_y, e_psi | ``eta - eta_d``, heading wrapped to (-pi, pi] | m, m, rad |
    | 3-5 | theta_u, theta_v, theta_r | ``nu - nu_d``, ``nu_d = J' (-Gamma1 e + eta_d_dot)`` | m/s, m/s, rad/s |
    | 6-8 | u, v, r | body velocity ``nu`` | m/s, m/s, rad/s |
    | 9-11 | u_ref, v_ref, r_ref | ``J(psi)' eta_d_dot``, the reference velocity in the body frame | m/s, m/s, rad/s |
    | 12-13 | cos_psi, sin_psi | heading | - |

    ## Rewards
    Running costs of the paper (eqs. 6-7), evaluated at the start of the step with
    the applied (saturated) forces and multiplied by ``dt`` (so an episode's return is
    minus the integral cost):

    - leader: ``-r2 dt``, ``r2 = theta' Q theta + pi_rc' R pi_rc (+ Pi)``;
    - follower: ``-r1 dt``, ``r1 = pi_rd' G pi_rd + pi_rc' R pi_rd - theta' Q theta``.

    ``Pi`` (the paper's follower coupling term in r2) is off by default; pass
    ``pi_term=f(theta, pi_rc, pi_rd)`` to add it.

    ## Starting state
    The scenario's ``initial.eta`` and ``initial.nu``, optionally spread uniformly
    (``initial.spread``) from the env's generator; disturbance randomness (wave
    phases, Gauss-Markov noise seeds) is drawn from the same generator at reset.

    ## Episode end
    Termination: divergence, a non-finite state or a position error beyond the
    scenario's ``max_position_error`` (``info["diverged"] = True``). Truncation: the
    time limit through ``TimeLimit``; the registration uses 10 000 steps, the built-in
    scenarios' horizon (100 s at dt = 0.01 s). For another horizon pass
    ``max_episode_steps=scenario.horizon_steps`` or use :func:`usv_envs.make`.

    ## Info
    ``t``, ``eta``, ``nu``, ``eta_ref`` (+ ``_dot``, ``_ddot``), ``e``, ``theta``, ``tau``
    (applied leader force), ``tau_follower``, ``tau_env`` (the scenario's disturbance
    force that entered the dynamics over the step), ``current`` (earth-frame current
    velocity), ``r1``, ``r2``, ``leader_saturated``, ``follower_saturated``,
    ``diverged``.

    ## Arguments
    ``scenario``: a built-in name (``paper``, ``calm``, ``waves``, ``current``,
    ``gusts``), a YAML path, a dict or a :class:`Scenario`. ``agent``: ``"leader"``
    or ``"follower"``. ``follower`` / ``leader``: the other player (see
    :func:`usv_envs.policies.as_policy`); default none (no force). ``pi_term``: the
    optional Pi coupling. ``render_mode``: ``"human"`` or ``"rgb_array"``.

    ## Version history
    - v0: initial release.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 25}

    def __init__(
        self,
        scenario: str | Scenario | dict | None = "paper",
        agent: str = "leader",
        follower: Any = None,
        leader: Any = None,
        pi_term=None,
        render_mode: str | None = None,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} or None, got {render_mode!r}")
        self.scenario = load_scenario(scenario)
        self.agent = agent
        self.other, other_policy = other_player(agent, follower, leader)
        self._other_policy, self._other_reset = as_policy(other_policy, self.other)
        self.sim = Simulator(self.scenario, None, pi_term)
        self.sim_state = None  # the simulator's state (usv_envs.simulator.SimState) after reset
        self.action_space, self.observation_space = player_spaces(self.scenario, agent)
        self.render_mode = render_mode
        self._renderer = None
        self._obs = None
        self._info: dict = {}
        self._limit_checked = False

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if not self._limit_checked:
            self._limit_checked = True
            limit = None if self.spec is None else self.spec.max_episode_steps
            warn_time_limit(limit, self.scenario)
        if options:
            raise ValueError(f"reset options are not supported, got {sorted(options)}")
        self.sim_state = self.sim.reset(self.np_random)
        if self._other_reset is not None:
            self._other_reset()
        self._obs, self._info = self.sim.observation_and_info(self.sim_state)
        if self._renderer is not None:
            self._renderer.reset()
        if self.render_mode == "human":
            self.render()
        return self._obs, self._info

    def step(self, action):
        if self._obs is None:
            raise RuntimeError("call reset() before step()")
        mine = validate_action(self.agent, action, None)
        if self._other_policy is None:
            theirs = None  # no force from the other player
        else:
            theirs = validate_action(self.other, self._other_policy(self._obs, self._info), None)
        s, reward = play_step(self.sim, self.sim_state, self.agent, mine, theirs)
        self.sim_state = s
        self._obs, self._info = self.sim.observation_and_info(s)
        if self._renderer is not None:
            self._renderer.record(s)
        if self.render_mode == "human":
            self.render()
        return self._obs, float(reward[0]), bool(s.diverged[0]), False, self._info

    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array' or 'human'")
        return RenderedEnv.render(self)

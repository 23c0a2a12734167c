"""Gymnasium environment ``USVStackelberg-v0``: one player's view of the tracking game."""

from __future__ import annotations

import dataclasses
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from .actions import validate_action
from .policies import as_policy
from .render import RenderedEnv
from .scenario import Scenario, load_scenario
from .simulator import OBS_DIM, Simulator
from .tracking import OBS_FRAMES, body_frame_observation
from .validation import choice, number, seed_value

__all__ = [
    "AGENTS",
    "OBS_DTYPES",
    "RESET_OPTIONS",
    "USVStackelbergEnv",
    "apply_reset_options",
    "frame_steps",
    "other_player",
    "play_step",
    "player_spaces",
]

AGENTS = ("leader", "follower")
OBS_DTYPES = ("float64", "float32")


def frame_steps(scenario: Scenario, control_period: float | None) -> int:
    """Simulator steps per agent step for an agent acting every ``control_period`` s (None: every ``dt``):
    a whole number of the scenario's ``dt`` that divides its horizon."""
    if control_period is None:
        return 1
    period = number("control_period", control_period, positive=True)
    if period > scenario.horizon:  # checked before the ratio: 1e308 / dt is not a step count
        raise ValueError(
            f"control_period must be at most the horizon of scenario {scenario.name!r} ({scenario.horizon} s), "
            f"got {period}"
        )
    ratio = period / scenario.dt
    k = int(round(ratio))
    if k < 1 or abs(ratio - k) > 1e-9 * ratio:
        raise ValueError(
            f"control_period must be a positive multiple of the scenario's dt = {scenario.dt} s, got {control_period!r}"
        )
    if scenario.horizon_steps % k:
        raise ValueError(
            f"control_period {period} s must divide the horizon of scenario {scenario.name!r} "
            f"({scenario.horizon} s = {scenario.horizon_steps} steps of {scenario.dt} s)"
        )
    return k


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


RESET_OPTIONS = ("eta", "nu")


def apply_reset_options(sim: Simulator, state, options: dict | None):
    """``reset(options=...)``, the same in every API: ``eta`` and/or ``nu`` (3 numbers, or (n, 3) for a
    batch) replace the initial pose / velocity after the seed's draws (the episode's disturbances
    and noise stay the seed's); any other key is warned about and ignored (PettingZoo's API test
    passes a dummy one)."""
    if not options:
        return state
    if not isinstance(options, dict):
        raise ValueError(f"reset options must be a dict, got {type(options).__name__}")
    unknown = sorted(str(k) for k in options if k not in RESET_OPTIONS)
    if unknown:
        gym.logger.warn(
            f"USVStackelberg: reset options {unknown} are not options of this env (known: "
            f"{list(RESET_OPTIONS)}); ignored"
        )
    given = {}
    for key in RESET_OPTIONS:
        if key in options:
            v = np.asarray(options[key], dtype=np.float64) if _real(options[key]) else None
            if v is None or v.shape not in ((3,), (sim.n, 3)) or not np.isfinite(v).all():
                raise ValueError(
                    f"reset option {key} must be 3 finite numbers (or {sim.n} rows of 3), got {options[key]!r}"
                )
            given[key] = np.broadcast_to(v, (sim.n, 3))
    return sim.with_vessel(state, **given) if given else state


def _real(value) -> bool:
    try:
        return np.asarray(value).dtype.kind in "fiu"
    except (TypeError, ValueError):
        return False


def render_fps(period: float) -> float:
    """Frames per second of a video with one frame every ``period`` seconds of simulated time."""
    fps = 1.0 / period
    return int(round(fps)) if abs(fps - round(fps)) < 1e-9 * fps else fps


def player_limits(scenario: Scenario, agent: str) -> np.ndarray:
    """One player's force limits (N, N, N m): the scenario's ``actuator_limits`` or ``follower_limits``."""
    return np.asarray(scenario.actuator_limits if agent == "leader" else scenario.follower_limits, dtype=np.float64)


def player_spaces(
    scenario: Scenario, agent: str, normalize_actions: bool = False, obs_dtype: str = "float64"
) -> tuple[spaces.Box, spaces.Box]:
    """``(action_space, observation_space)`` of one player: forces within its limits (N, N, N m), or
    ``[-1, 1]`` float32 with ``normalize_actions`` (times the limits inside the env), and the 14
    observation components in ``obs_dtype``."""
    if not isinstance(normalize_actions, bool):
        raise ValueError(f"normalize_actions must be true or false, got {normalize_actions!r}")
    dtype = np.dtype(choice("obs_dtype", obs_dtype, OBS_DTYPES))
    lim = player_limits(scenario, agent)
    act = (
        spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float32)
        if normalize_actions
        else spaces.Box(-lim, lim, shape=(3,), dtype=np.float64)
    )
    return act, spaces.Box(-np.inf, np.inf, shape=(OBS_DIM,), dtype=dtype)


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
    held constant over a step. With ``normalize_actions=True`` the action space is
    ``Box(-1, 1, (3,), float32)`` and an action is the fraction of the limits (an action
    beyond +-1 saturates like a force beyond the limits).

    ## Observation space
    ``Box(-inf, inf, (14,), float64)`` (``obs_dtype="float32"``: float32), the same for both players
    (``obs_frame="world"``, the default):

    | index | name | meaning | unit |
    |---|---|---|---|
    | 0-2 | e_x, e_y, e_psi | ``eta - eta_d``, heading wrapped to (-pi, pi] | m, m, rad |
    | 3-5 | theta_u, theta_v, theta_r | ``nu - nu_d``, ``nu_d = J' (-Gamma1 e + eta_d_dot)`` | m/s, m/s, rad/s |
    | 6-8 | u, v, r | body velocity ``nu`` | m/s, m/s, rad/s |
    | 9-11 | u_ref, v_ref, r_ref | ``J(psi)' eta_d_dot``, the reference velocity in the body frame | m/s, m/s, rad/s |
    | 12-13 | cos_psi, sin_psi | heading | - |

    ``obs_frame="body"`` (:func:`usv_envs.tracking.body_frame_observation`) gives the agent the same
    state without its absolute pose: components 0-1 are the position error in the body frame,
    ``J(psi)' [e_x, e_y]`` (``e_surge, e_sway``, m), and 12-13 are ``cos e_psi, sin e_psi``; the others
    are as above (the absolute heading is dropped, so with waves from a fixed direction or an
    earth-frame current the layout is not a full state). The other player still sees the raw observation.

    ## Rewards
    Running costs of the paper (eqs. 6-7), evaluated at the start of the step with
    the applied (saturated) forces and multiplied by ``dt`` (so an episode's return is
    minus the integral cost):

    - leader: ``-r2 dt``, ``r2 = theta' Q theta + pi_rc' R pi_rc (+ e' Qe e with the scenario's costs.Qe) (+ Pi)``;
    - follower: ``-r1 dt``, ``r1 = pi_rd' G pi_rd + pi_rc' R pi_rd - theta' Q theta``.

    With ``control_period`` (a multiple of the scenario's ``dt`` that divides its horizon) the
    agent acts every ``control_period`` seconds: one ``step`` holds its action over
    ``control_period / dt`` simulator steps (the other player and the disturbances still act every
    ``dt``) and returns the sum of their rewards; a step that diverges ends the frame there (its state is
    the terminal observation, its reward the last counted).

    ``Pi`` (the paper's follower coupling term in r2) is off by default; pass
    ``pi_term=f(theta, pi_rc, pi_rd)`` to add it.

    ## Starting state
    The scenario's ``initial.eta`` and ``initial.nu``, spread uniformly by its ``randomize``
    section from the env's generator; disturbance randomness (wave phases, Gauss-Markov noise
    seeds) and the sensors' noise are drawn from the same generator at reset.

    ## Episode end
    Termination: divergence, a non-finite state, observation or running cost, or a position error
    beyond the scenario's ``max_position_error`` (``info["diverged"] = True``, the cause in
    ``info["diverged_reason"]``, :data:`usv_envs.simulator.DIVERGED_REASONS`; the terminal step's
    reward is then whatever the cost was, possibly not finite). Truncation: at the
    scenario's horizon, by the env itself (the registration sets no ``max_episode_steps``),
    in every API (this env, the vector envs, the SB3 VecEnv, PettingZoo). ``gym.make(...,
    max_episode_steps=N)`` adds Gymnasium's ``TimeLimit``, which can end an episode earlier; to run
    longer, give the scenario a longer ``horizon`` (the vector envs take ``max_episode_steps``
    themselves, in agent steps, and honour it either way).

    ## Reset options
    ``options={"eta": [x, y, psi], "nu": [u, v, r]}`` (either or both) starts the episode from that
    state instead of the scenario's draw (its disturbances and noise stay the seed's); other keys
    are warned about and ignored. The same in the vector envs (a row per run, or one for all) and
    the PettingZoo envs.

    ## Info
    ``t``, ``eta``, ``nu``, ``eta_ref`` (+ ``_dot``, ``_ddot``), ``e``, ``theta``, ``tau``
    (applied leader force), ``tau_follower``, ``tau_env`` (the scenario's disturbance
    force that entered the dynamics over the step), ``current`` (earth-frame current
    velocity), ``r1``, ``r2``, ``leader_saturated``, ``follower_saturated``,
    ``diverged``.

    ## Arguments
    ``scenario``: a built-in name (``paper``, ``calm``, ``waves``, ``current``,
    ``gusts``, ``realistic``), a YAML path, a dict or a :class:`Scenario`. ``agent``: ``"leader"``
    or ``"follower"``. ``follower`` / ``leader``: the other player (see
    :func:`usv_envs.policies.as_policy`; it sees the raw observation and info every ``dt`` and
    returns physical forces); default none (no force). ``pi_term``: the optional Pi coupling.
    ``control_period`` (s), ``normalize_actions``, ``obs_dtype``, ``obs_frame``: the RL-ready options above
    (``USVStackelbergRL-v0`` registers them at 0.1 s, true, float32). ``render_mode``: ``"human"``
    or ``"rgb_array"``.

    ## Version history
    - v0: initial release. 0.4: the env truncates at the scenario's horizon itself (before, the
      registration's 10,000-step ``TimeLimit`` did, whatever the scenario); the RL-ready options.
      0.6: ``obs_frame``.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 25}

    @property
    def spec(self):
        """Gymnasium's spec of this env (set by ``gym.make``); a :class:`Scenario` passed as a kwarg is kept
        as its resolved config dict, so ``spec.to_json()`` works and ``gym.make(spec)`` rebuilds the env."""
        return self.__dict__.get("_spec")

    @spec.setter
    def spec(self, value) -> None:
        if value is not None and isinstance(value.kwargs.get("scenario"), Scenario):
            value = dataclasses.replace(value, kwargs={**value.kwargs, "scenario": value.kwargs["scenario"].config})
        self.__dict__["_spec"] = value

    def __init__(
        self,
        scenario: str | Scenario | dict | None = "paper",
        agent: str = "leader",
        follower: Any = None,
        leader: Any = None,
        *,
        pi_term=None,
        render_mode: str | None = None,
        control_period: float | None = None,
        normalize_actions: bool = False,
        obs_dtype: str = "float64",
        obs_frame: str = "world",
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} or None, got {render_mode!r}")
        self.scenario = load_scenario(scenario)
        self.agent = agent
        self.other, other_policy = other_player(agent, follower, leader)
        self._other_policy, self._other_reset = as_policy(other_policy, self.other)
        self.sim = Simulator(self.scenario, None, pi_term)
        self.sim_state = None  # the simulator's state (usv_envs.simulator.SimState) after reset
        self.frame = frame_steps(self.scenario, control_period)
        self._horizon = self.scenario.horizon_steps
        self.action_space, self.observation_space = player_spaces(self.scenario, agent, normalize_actions, obs_dtype)
        self._scale = player_limits(self.scenario, agent).tolist() if normalize_actions else None
        self._dtype = self.observation_space.dtype
        self.obs_frame = choice("obs_frame", obs_frame, OBS_FRAMES)
        # a video of one frame per step plays in simulated time (RecordVideo reads render_fps)
        self.metadata = {**type(self).metadata, "render_fps": render_fps(self.scenario.dt * self.frame)}
        self.render_mode = render_mode
        self._renderer = None
        self._obs = None
        self._info: dict = {}
        self._sim_steps = 0

    def _observation(self):
        obs = body_frame_observation(self._obs) if self.obs_frame == "body" else self._obs
        return obs if self._dtype == np.float64 else obs.astype(self._dtype)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed_value("reset: seed", seed))
        self._sim_steps = 0
        self.sim_state = apply_reset_options(self.sim, self.sim.reset(self.np_random), options)
        if self._other_reset is not None:
            self._other_reset()
        self._obs, self._info = self.sim.observation_and_info(self.sim_state)
        if self._renderer is not None:
            self._renderer.reset(self.sim.time_offset(0))
        if self.render_mode == "human":
            self.render()
        return self._observation(), self._info

    def step(self, action):
        if self._obs is None:
            raise RuntimeError("call reset() before step()")
        mine = validate_action(self.agent, action, None)
        if self._scale is not None:
            mine = (mine[0] * self._scale[0], mine[1] * self._scale[1], mine[2] * self._scale[2])
        total, alive = 0.0, True
        for _ in range(self.frame):
            if self._other_policy is None:
                theirs = None  # no force from the other player
            else:
                theirs = validate_action(self.other, self._other_policy(self._obs, self._info), None)
            s, reward = play_step(self.sim, self.sim_state, self.agent, mine, theirs)
            total += float(reward[0])  # the frame's reward counts up to and including the step that diverged
            alive = not s.diverged[0]
            self.sim_state = s
            self._obs, self._info = self.sim.observation_and_info(s)
            if self._renderer is not None:
                self._renderer.record(s)
            if not alive:  # the episode ends at the step that diverged: its state is the terminal one
                break
        self._sim_steps += self.frame
        terminated = not alive
        truncated = not terminated and self._sim_steps >= self._horizon  # the horizon rule
        if self.render_mode == "human":
            self.render()
        return self._observation(), total, terminated, truncated, self._info

    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array' or 'human'")
        return RenderedEnv.render(self)

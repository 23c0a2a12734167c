"""Batched environments: N vessels stepped by one numpy core (the same equations as one env).

- :class:`USVStackelbergVectorEnv`: a Gymnasium ``VectorEnv``, created by
  ``gym.make_vec("USVStackelberg-v0", num_envs=N, vectorization_mode="vector_entry_point")``.
  Next-step autoreset (Gymnasium's default): a run that ended is reset on the next
  call to ``step`` and its action then is ignored.
- :class:`usv_envs.sb3.USVStackelbergSB3VecEnv`: the same core behind Stable-Baselines3's ``VecEnv``
  interface (same-step autoreset, ``terminal_observation`` and
  ``TimeLimit.truncated`` in the per-env infos), for training SB3 leaders.

Seeding follows Gymnasium: ``reset(seed=s)`` seeds run ``i`` with ``s + i``, so run
``i`` produces the same numbers as ``gym.make("USVStackelberg-v0").reset(seed=s + i)``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from .actions import as_array, validate_action
from .gym_env import apply_reset_options, frame_steps, other_player, play_step, player_limits, player_spaces, render_fps
from .policies import _Call
from .render import Renderer
from .scenario import Scenario, load_scenario
from .simulator import RUN_FIELDS, SimState, Simulator
from .tracking import OBS_FRAMES, body_frame_observation
from .validation import choice, positive_int, seed_value

__all__ = ["USVStackelbergVectorEnv"]


def _batched_policy(obj: Any, role: str):
    """``(policy(obs, info) -> (n, 3), reset_all, reset_runs)`` of the other player of a batch: a controller
    object (``act(obs, info)`` on the batch, :class:`usv_envs.controller.Controller`; its ``reset`` and
    optional ``reset_runs``), an SB3-style model (``predict``) or a callable ``f(obs)``."""
    if obj is None:
        return None, None, None
    if hasattr(obj, "act") and callable(obj.act):
        reset, runs = getattr(obj, "reset", None), getattr(obj, "reset_runs", None)
        return _Call(obj, "act"), (reset if callable(reset) else None), (runs if callable(runs) else None)
    if hasattr(obj, "predict") and callable(obj.predict):
        return _Call(obj, "predict"), None, None
    if callable(obj):
        return _Call(obj, "obs"), None, None
    raise ValueError(
        f"{role} must be None, a controller with act(obs, info), a callable f(obs_batch) -> (n, 3) "
        f"or an SB3-style model"
    )


# runs one batched env may hold: a run's state, record and generator take a few kB, so this bounds one env at a
# few GB; a larger request is refused by name before anything is allocated (a module attribute: change it here)
MAX_NUM_ENVS = 1_000_000


class _Batch:
    """What both vector envs share: the simulator, per-run generators, the other player, rewards."""

    def __init__(
        self,
        num_envs: int = 1,
        scenario: str | Scenario | dict | None = "paper",
        agent: str = "leader",
        follower: Any = None,
        leader: Any = None,
        *,
        max_episode_steps: int | None = None,
        pi_term=None,
        control_period: float | None = None,
        normalize_actions: bool = False,
        obs_dtype: str = "float64",
        obs_frame: str = "world",
    ) -> None:
        if positive_int("num_envs", num_envs) > MAX_NUM_ENVS:
            raise ValueError(
                f"num_envs must be at most {MAX_NUM_ENVS:,} (usv_envs.vector.MAX_NUM_ENVS), got {num_envs:,}"
            )
        self.scenario = load_scenario(scenario)
        self.agent = agent
        self.other, other = other_player(agent, follower, leader)
        self.other_policy, self._other_reset, self._other_reset_runs = _batched_policy(other, self.other)
        self._other_name = type(other).__name__
        self.frame = frame_steps(self.scenario, control_period)
        if max_episode_steps is not None:
            positive_int("max_episode_steps", max_episode_steps)
        # agent steps per episode: the scenario's horizon (in control periods) unless the caller sets one
        self.max_steps = self.scenario.horizon_steps // self.frame if max_episode_steps is None else max_episode_steps
        self.n = num_envs
        self.sim = Simulator(self.scenario, num_envs, pi_term)
        self.state: SimState | None = None
        self.rngs = [seeding.np_random(None)[0] for _ in range(num_envs)]
        self.steps = np.zeros(num_envs, dtype=np.int64)
        self.single_action_space, self.single_observation_space = player_spaces(
            self.scenario, agent, normalize_actions, obs_dtype
        )
        self.scale = player_limits(self.scenario, agent) if normalize_actions else None
        self.dtype = self.single_observation_space.dtype
        self.obs_frame = choice("obs_frame", obs_frame, OBS_FRAMES)

    def seed_runs(self, seed, indices) -> None:
        if seed is None:
            for i in indices:
                self.rngs[i] = seeding.np_random(None)[0]
            return
        single = isinstance(seed, (int, np.integer)) and not isinstance(seed, bool)
        seeds = [int(seed) + i for i in indices] if single else list(seed) if isinstance(seed, (list, tuple)) else None
        if (
            seeds is None
            or len(seeds) != len(indices)
            or not all(isinstance(s, (int, np.integer)) and not isinstance(s, bool) and s >= 0 for s in seeds)
        ):
            raise ValueError(f"seed must be an int >= 0 or a list of {len(indices)} such ints, got {seed!r}")
        for i, s in zip(indices, seeds):
            self.rngs[i] = seeding.np_random(s)[0]

    def reset_runs(self, indices, options: dict | None = None) -> None:
        self.state = apply_reset_options(self.sim, self.sim.reset(self.rngs, indices, self.state), options)
        self.steps[indices] = 0
        if len(indices) == self.n or self.state is None:
            if self._other_reset is not None:
                self._other_reset()
        elif self._other_reset_runs is not None:
            self._other_reset_runs(list(indices))
        elif self._other_reset is not None:
            raise ValueError(
                f"the {self.other} ({self._other_name}) cannot restart single runs (it has no "
                f"reset_runs(indices)), and runs {list(indices)} ended before the others"
            )

    def observation(self) -> np.ndarray:
        """The batch's observation in the env's dtype."""
        obs = self.sim.observation(self.state)
        if self.obs_frame == "body":
            obs = body_frame_observation(obs)
        return obs if self.dtype == np.float64 else obs.astype(self.dtype)

    def step(self, actions, obs, info):
        """One agent step of every run: ``control_period / dt`` simulator steps under ``actions``; the
        other player acts every simulator step on the raw observation and info (``obs``, ``info``:
        those at the start; runs that diverged get no force from it). Returns ``(reward, terminated,
        truncated)``, the reward summed over the frame up to and including a step that diverged; such a
        run's record stays the one of that step (its terminal observation), as in the single env."""
        mine = validate_action(self.agent, actions, self.n)
        if self.scale is not None:
            mine = mine * self.scale
        total, alive = np.zeros(self.n), np.ones(self.n, dtype=bool)
        terminal, frozen = None, np.zeros(self.n, dtype=bool)  # rows of runs that diverged inside the frame
        for j in range(self.frame):
            if self.other_policy is None:
                theirs = None
            else:
                if j:
                    obs, info = self.sim.observation(self.state), self.sim.info(self.state)
                theirs = self.other_policy(obs, info)
                arr = as_array(self.other, theirs)
                if not alive.all() and arr.shape == (self.n, 3) and arr.dtype.kind in "fiu":
                    theirs = np.where(alive[:, None], arr, 0.0)  # a diverged run gets no force (its obs is not finite)
                theirs = validate_action(self.other, theirs, self.n)
            s, reward = play_step(self.sim, self.state, self.agent, mine, theirs)
            total += np.where(alive, reward, 0.0)
            died = alive & np.asarray(s.diverged)
            if died.any() and j < self.frame - 1:
                if terminal is None:  # every per-run field of the state: data, step, time, reference, ...
                    terminal = {name: np.empty_like(getattr(s, name)) for name in RUN_FIELDS}
                for name, t in terminal.items():
                    t[died] = getattr(s, name)[died]
                frozen |= died
            alive &= ~died
            self.state = s
        if terminal is not None:  # a run that diverged inside the frame ends there, as in the single env
            fields = {}
            for name, t in terminal.items():
                f = np.array(getattr(self.state, name), copy=True)
                f[frozen] = t[frozen]
                fields[name] = f
            self.state = self.state._replace(**fields)  # the processes and the noise go on (reset restarts them)
        self.steps += 1
        terminated = ~alive
        truncated = (self.steps >= self.max_steps) & ~terminated
        return total, terminated, truncated


class BatchViews:
    """The simulator and its state, for an env that holds a ``_Batch`` as ``_b``."""

    @property
    def sim(self) -> Simulator:
        return self._b.sim

    @property
    def sim_state(self) -> SimState:
        """The simulator's state of every run (``usv_envs.simulator.SimState``)."""
        return self._b.state


class USVStackelbergVectorEnv(BatchViews, VectorEnv):
    """``num_envs`` copies of ``USVStackelberg-v0`` in one batched core (see the module docstring).

    Arguments as :class:`usv_envs.gym_env.USVStackelbergEnv` (``scenario``, ``agent``, ``follower``,
    ``leader``, ``pi_term``, ``render_mode``, ``control_period``, ``normalize_actions``, ``obs_dtype``, ``obs_frame``;
    keywords), plus ``num_envs`` and ``max_episode_steps`` (agent steps; default: the scenario's
    horizon). The other player, if any,
    is called once per step on the whole batch: ``f(obs) -> (num_envs, 3)``.
    Infos are dicts of arrays with a leading batch axis (and Gymnasium's ``_key``
    masks, all true).
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": ["rgb_array"]}

    def __init__(self, num_envs: int = 1, scenario="paper", *, render_mode: str | None = None, **kwargs) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be 'rgb_array' or None, got {render_mode!r}")
        self._b = _Batch(num_envs, scenario, **kwargs)
        self.scenario = self._b.scenario
        self.num_envs = num_envs
        self.single_action_space = self._b.single_action_space
        self.single_observation_space = self._b.single_observation_space
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.render_mode = render_mode
        self.metadata = {**type(self).metadata, "render_fps": render_fps(self.scenario.dt * self._b.frame)}
        self._autoreset = np.zeros(num_envs, dtype=bool)
        self._mask = np.ones(num_envs, dtype=bool)
        self._mask.setflags(write=False)  # the same "_key" mask object in every info
        self._obs = None
        self._info: dict = {}
        self._renderers: list = []

    def _infos(self) -> dict:
        info = self._b.sim.info(self._b.state)
        for k in list(info):
            info["_" + k] = self._mask
        return info

    def reset(self, *, seed: int | Sequence[int] | None = None, options: dict | None = None):
        many = isinstance(seed, (list, tuple))
        if many:
            seed = [seed_value(f"reset: seed[{i}]", s) for i, s in enumerate(seed)]
            if None in seed:
                raise ValueError(f"reset: a list of seeds must hold {self.num_envs} integers >= 0, got None in it")
        else:
            seed = seed_value("reset: seed (or a list of one seed per run)", seed)
        super().reset(seed=seed[0] if many and len(seed) else None if many else seed)  # the env's own generator
        idx = list(range(self.num_envs))
        self._b.seed_runs(seed, idx)  # an int seeds run i with seed + i, a list one seed per run
        self._b.reset_runs(idx, options)
        self._autoreset[:] = False
        self._obs = self._b.observation()
        self._info = self._infos()
        for i, r in enumerate(self._renderers):
            r.reset(self._b.sim.time_offset(i))
        return self._obs, self._info

    def step(self, actions):
        if self._obs is None:
            raise RuntimeError("call reset() before step()")
        with np.errstate(invalid="ignore", over="ignore"):  # a diverged run's NaNs are reported, then reset
            raw = self._b.sim.observation(self._b.state)  # the other player sees the raw observation
            reward, terminated, truncated = self._b.step(actions, raw, self._info)
        done_before = np.flatnonzero(self._autoreset)
        if done_before.size:
            self._b.reset_runs(done_before)
            for i in done_before:
                if self._renderers:
                    self._renderers[i].reset(self._b.sim.time_offset(i))
            reward[done_before] = 0.0
            terminated[done_before] = False
            truncated[done_before] = False
        self._autoreset = terminated | truncated
        self._obs = self._b.observation()
        self._info = self._infos()
        for r in self._renderers:
            r.record(self._b.state)
        return self._obs, reward, terminated, truncated, self._info

    def render(self):
        """One frame per run, as a tuple (Gymnasium's vector envs' convention); each run has its own trail."""
        if self.render_mode is None:
            return None
        if not self._renderers:
            self._renderers = [Renderer(self.scenario, self.render_mode, run=i) for i in range(self.num_envs)]
            for i, r in enumerate(self._renderers):
                r.reset(self._b.sim.time_offset(i))
                r.record(self._b.state)
        return tuple(r.render(self._b.state) for r in self._renderers)

    def close_extras(self, **kwargs):
        for r in self._renderers:
            r.close()
        self._renderers = []

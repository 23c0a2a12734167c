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

from .actions import validate_action
from .env import other_player, play_step, player_spaces, warn_time_limit
from .render import Renderer
from .scenario import Scenario, load_scenario
from .simulator import SimState, Simulator
from .validation import positive_int

__all__ = ["USVStackelbergVectorEnv"]


def _batched_policy(obj: Any, role: str):
    if obj is None:
        return None
    if hasattr(obj, "predict") and callable(obj.predict):
        return lambda obs, info: obj.predict(obs, deterministic=True)[0]
    if callable(obj):
        return lambda obs, info: obj(obs)
    raise ValueError(f"{role} must be None, a callable f(obs_batch) -> (n, 3) or an SB3-style model")


class _Batch:
    """What both vector envs share: the simulator, per-run generators, the other player, rewards."""

    def __init__(
        self,
        num_envs: int = 1,
        scenario: str | Scenario | dict | None = "paper",
        agent: str = "leader",
        follower: Any = None,
        leader: Any = None,
        max_episode_steps: int | None = None,
        pi_term=None,
    ) -> None:
        positive_int("num_envs", num_envs)
        self.scenario = load_scenario(scenario)
        self.agent = agent
        self.other, other = other_player(agent, follower, leader)
        self.other_policy = _batched_policy(other, self.other)
        self.max_steps = self.scenario.horizon_steps if max_episode_steps is None else int(max_episode_steps)
        warn_time_limit(max_episode_steps, self.scenario)
        if self.max_steps < 1:
            raise ValueError(f"max_episode_steps must be >= 1, got {max_episode_steps!r}")
        self.n = num_envs
        self.sim = Simulator(self.scenario, num_envs, pi_term)
        self.state: SimState | None = None
        self.rngs = [seeding.np_random(None)[0] for _ in range(num_envs)]
        self.steps = np.zeros(num_envs, dtype=np.int64)
        self.single_action_space, self.single_observation_space = player_spaces(self.scenario, agent)

    def seed_runs(self, seed, indices) -> None:
        if seed is None:
            for i in indices:
                self.rngs[i] = seeding.np_random(None)[0]
            return
        seeds = [seed + i for i in indices] if isinstance(seed, int) else list(seed)
        if len(seeds) != len(indices):
            raise ValueError(f"seed must be an int or a list of {len(indices)} ints, got {seed!r}")
        for i, s in zip(indices, seeds):
            self.rngs[i] = seeding.np_random(s)[0]

    def reset_runs(self, indices) -> None:
        self.state = self.sim.reset(self.rngs, indices, self.state)
        self.steps[indices] = 0

    def step(self, actions, obs, info):
        mine = validate_action(self.agent, actions, self.n)
        if self.other_policy is None:
            theirs = None
        else:
            theirs = validate_action(self.other, self.other_policy(obs, info), self.n)
        s, reward = play_step(self.sim, self.state, self.agent, mine, theirs)
        self.state = s
        self.steps += 1
        terminated = np.asarray(s.diverged).copy()
        truncated = (self.steps >= self.max_steps) & ~terminated
        return np.asarray(reward, dtype=np.float64), terminated, truncated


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

    Arguments as :class:`usv_envs.env.USVStackelbergEnv` (``scenario``, ``agent``, ``follower``,
    ``leader``, ``pi_term``, ``render_mode``; keywords), plus ``num_envs`` and ``max_episode_steps``
    (default: the scenario's horizon). The other player, if any,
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
        self._autoreset = np.zeros(num_envs, dtype=bool)
        self._mask = np.ones(num_envs, dtype=bool)
        self._mask.setflags(write=False)  # the same "_key" mask object in every info
        self._obs = None
        self._info: dict = {}
        self._renderer = None

    def _infos(self) -> dict:
        info = self._b.sim.info(self._b.state)
        for k in list(info):
            info["_" + k] = self._mask
        return info

    def reset(self, *, seed: int | Sequence[int] | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if options:
            raise ValueError(f"reset options are not supported, got {sorted(options)}")
        idx = list(range(self.num_envs))
        self._b.seed_runs(seed, idx)
        self._b.reset_runs(idx)
        self._autoreset[:] = False
        self._obs = self._b.sim.observation(self._b.state)
        self._info = self._infos()
        if self._renderer is not None:
            self._renderer.reset()
        return self._obs, self._info

    def step(self, actions):
        if self._obs is None:
            raise RuntimeError("call reset() before step()")
        with np.errstate(invalid="ignore", over="ignore"):  # a diverged run's NaNs are reported, then reset
            reward, terminated, truncated = self._b.step(actions, self._obs, self._info)
        done_before = np.flatnonzero(self._autoreset)
        if done_before.size:
            self._b.reset_runs(done_before)
            reward[done_before] = 0.0
            terminated[done_before] = False
            truncated[done_before] = False
        self._autoreset = terminated | truncated
        self._obs = self._b.sim.observation(self._b.state)
        self._info = self._infos()
        if self._renderer is not None:
            self._renderer.record(self._b.state)
        return self._obs, reward, terminated, truncated, self._info

    def render(self):
        if self.render_mode is None:
            return None
        if self._renderer is None:
            self._renderer = Renderer(self.scenario, self.render_mode)
        return self._renderer.render(self._b.state)

    def close_extras(self, **kwargs):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

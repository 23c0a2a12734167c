"""Stable-Baselines3 adapter: the batched core behind SB3's ``VecEnv`` interface.

Kept apart from :mod:`usv_envs.vector` so that importing the environments does not
import Stable-Baselines3 (and torch).
"""

from __future__ import annotations

import numpy as np
from stable_baselines3.common.vec_env import VecEnv

from .validation import seed_value
from .vector import BatchViews, _Batch

__all__ = ["USVStackelbergSB3VecEnv"]


class USVStackelbergSB3VecEnv(BatchViews, VecEnv):
    """The batched simulator behind Stable-Baselines3's ``VecEnv`` (same-step autoreset).

    Arguments (keywords) as :class:`usv_envs.vector.USVStackelbergVectorEnv` without ``render_mode``.

    Per-env infos hold ``diverged`` and, for runs that ended, ``terminal_observation``
    and ``TimeLimit.truncated``; the full physical info of the last step is in
    :attr:`last_info` (dict of arrays) to keep the per-step cost independent of it.
    """

    def __init__(self, num_envs: int = 1, scenario="paper", **kwargs) -> None:
        self._b = _Batch(num_envs, scenario, **kwargs)
        self.scenario = self._b.scenario
        self.obs_frame = self._b.obs_frame
        self.render_mode = None
        super().__init__(num_envs, self._b.single_observation_space, self._b.single_action_space)
        self._actions = None
        self._obs = None
        self.last_info: dict = {}

    def seed(self, seed: int | None = None):
        """SB3's ``VecEnv.seed`` (run ``i`` gets ``seed + i`` at the next reset), the seed checked first."""
        return super().seed(seed_value("seed", seed))

    def reset(self):
        idx = list(range(self.num_envs))
        if all(s is None for s in self._seeds):
            self._b.seed_runs(None, idx)
        else:
            for i, s in enumerate(self._seeds):
                self._b.seed_runs(s if s is None else [s], [i])
        self._reset_seeds()
        options = self._options[0] if self._options else {}
        if any(o != options for o in self._options):
            raise ValueError(
                "USVStackelbergSB3VecEnv.reset: per-env reset options must be the same for every env "
                "(pass rows of 3 in one dict for per-run states)"
            )
        self._reset_options()
        self._b.reset_runs(idx, options or None)
        self._obs = self._b.observation()
        self.last_info = self._info_now = self._b.sim.info(self._b.state)
        self.reset_infos = [{} for _ in range(self.num_envs)]
        return self._obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self):
        if self._obs is None:
            raise RuntimeError("call reset() before step()")
        with np.errstate(invalid="ignore", over="ignore"):
            reward, terminated, truncated = self._b.step(
                self._actions, self._b.sim.observation(self._b.state), self._info_now
            )
        self.last_info = self._b.sim.info(self._b.state)
        obs = self._b.observation()
        done = terminated | truncated
        infos: list[dict] = [{"diverged": bool(d)} for d in terminated]
        ended = np.flatnonzero(done)
        if ended.size:
            for i in ended:
                infos[i]["terminal_observation"] = obs[i].copy()
                infos[i]["TimeLimit.truncated"] = bool(truncated[i])
            self._b.reset_runs(ended)
            obs = self._b.observation()
        # what the other player sees next: the current state (restarted runs' new episodes included)
        self._info_now = self._b.sim.info(self._b.state) if ended.size else self.last_info
        self._obs = obs
        return obs, reward.astype(np.float32), done, infos

    def close(self) -> None:
        pass

    def get_attr(self, attr_name: str, indices=None) -> list:
        return [getattr(self, attr_name) for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value, indices=None) -> None:
        raise AttributeError(f"{type(self).__name__} does not support setting per-env attributes ({attr_name})")

    def env_method(self, method_name: str, *args, indices=None, **kwargs) -> list:
        raise AttributeError(f"{type(self).__name__} has no per-env methods ({method_name})")

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]

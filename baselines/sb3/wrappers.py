"""The SB3 ``VecEnv`` wrappers every agent here trains in, and what a policy reads back from them.

:func:`wrap_env` stacks, from the inside out: :class:`VecRescaleAction` (the agent acts in
``[-1, 1]``, the env in physical units), ``VecMonitor`` (episode statistics, physical),
:class:`VecScaleReward` (the hyperparameter ``reward_scale``) and ``VecNormalize`` (the hyperparameter
``normalize``). :func:`physical_box` and :func:`training_obs_frame` find the action box and the
observation layout inside such a stack.
"""

from __future__ import annotations

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.vec_env import VecEnvWrapper, VecMonitor, VecNormalize

from usv_envs.sb3 import USVStackelbergSB3VecEnv
from usv_envs.validation import number

from .hyperparams import normalize_options

__all__ = ["VecRescaleAction", "VecScaleReward", "physical_box", "training_obs_frame", "wrap_env"]


class VecScaleReward(VecEnvWrapper):
    """Rewards times a constant ``scale`` (the hyperparameter ``reward_scale``): the game's ``-r2 dt`` in
    other units, the same optimum; the episode statistics ``VecMonitor`` logs below it stay physical."""

    def __init__(self, venv, scale: float) -> None:
        super().__init__(venv)
        self.scale = number("VecScaleReward.scale", scale, positive=True)

    def reset(self):
        return self.venv.reset()

    def step_wait(self):
        obs, reward, done, infos = self.venv.step_wait()
        return obs, (np.asarray(reward, dtype=np.float64) * self.scale).astype(np.float32), done, infos


class VecRescaleAction(VecEnvWrapper):
    """Expose ``Box(-1, 1)`` actions and rescale them to the wrapped env's physical box:
    ``low + (a + 1) (high - low) / 2``."""

    def __init__(self, venv) -> None:
        self.low = np.asarray(venv.action_space.low, dtype=np.float64)
        self.high = np.asarray(venv.action_space.high, dtype=np.float64)
        box = spaces.Box(-1.0, 1.0, shape=venv.action_space.shape, dtype=np.float32)
        super().__init__(venv, action_space=box)

    def step_async(self, actions: np.ndarray) -> None:
        a = np.asarray(actions, dtype=np.float64)
        self.venv.step_async(self.low + 0.5 * (a + 1.0) * (self.high - self.low))

    def reset(self):
        return self.venv.reset()

    def step_wait(self):
        return self.venv.step_wait()


def _wrapped(venv, cls):
    """The ``cls`` instance inside ``venv``'s wrappers (``venv`` itself included)."""
    v = venv
    while not isinstance(v, cls):
        if not hasattr(v, "venv"):
            raise ValueError(f"{type(venv).__name__}: no {cls.__name__} inside its wrappers")
        v = v.venv
    return v


def physical_box(venv):
    """``(low, high)`` of the physical action box behind a :class:`VecRescaleAction` in ``venv``'s wrappers."""
    v = _wrapped(venv, VecRescaleAction)
    return v.low, v.high


def training_obs_frame(venv) -> str:
    """The ``obs_frame`` of the :class:`USVStackelbergSB3VecEnv` inside ``venv``'s wrappers (the layout a policy
    trained in it sees)."""
    return _wrapped(venv, USVStackelbergSB3VecEnv).obs_frame


def wrap_env(venv, hp: dict):
    """The wrappers every SB3 agent here trains in: actions in ``[-1, 1]`` (:class:`VecRescaleAction`),
    episode statistics (``VecMonitor``), a constant reward scale (:class:`VecScaleReward`, the
    hyperparameter ``reward_scale``, if given) and ``VecNormalize`` as the hyperparameter ``normalize`` says."""
    env = VecMonitor(VecRescaleAction(venv))  # episode return and length (physical) in TensorBoard
    norm = normalize_options(hp.get("normalize", True))
    if "reward_scale" in hp:
        scale = number("hyperparameter reward_scale", hp["reward_scale"], positive=True)
        if norm["norm_reward"] and scale != 1.0:  # VecNormalize divides by a running return std: the scale cancels
            raise ValueError(
                "hyperparameter reward_scale has no effect with normalize's norm_reward (VecNormalize "
                "rescales the reward itself); set normalize: {norm_obs: true, norm_reward: false}"
            )
        env = VecScaleReward(env, scale) if scale != 1.0 else env
    if norm["norm_obs"] or norm["norm_reward"]:
        env = VecNormalize(env, gamma=float(hp.get("gamma", 0.99)), **norm)
    return env

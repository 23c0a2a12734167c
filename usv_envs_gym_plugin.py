"""Registers ``USVStackelberg-v0`` with Gymnasium the moment Gymnasium is imported.

Gymnasium 1.x has no plugin entry points, so ``gym.make("USVStackelberg-v0")`` in a
fresh interpreter would not find the id unless ``usv_envs`` was imported first. The
installed ``usv_stackelberg.pth`` imports this small module at start-up; it adds an
import hook that, once ``gymnasium`` has finished importing, registers the id with
string entry points (nothing heavy is imported until the env is made). The
distribution also declares the ``gymnasium.envs`` entry point that Gym 0.26-style
plugin loaders read.
"""

from __future__ import annotations

import sys
import warnings
from importlib.abc import MetaPathFinder

ENV_ID = "USVStackelberg-v0"
RL_ENV_ID = "USVStackelbergRL-v0"
# the RL-ready variant: act every 0.1 s (10 simulator steps), actions in [-1, 1], float32 observations
RL_KWARGS = {"control_period": 0.1, "normalize_actions": True, "obs_dtype": "float32"}


def register(gym=None) -> None:
    """Register the envs with ``gym`` (the gymnasium module); idempotent. No ``max_episode_steps``:
    every env truncates at its scenario's horizon itself (a ``TimeLimit`` of a fixed length would
    contradict any scenario of another horizon)."""
    if gym is None:
        import gymnasium as gym
    for env_id, kwargs in ((ENV_ID, {}), (RL_ENV_ID, RL_KWARGS)):
        if env_id in gym.registry:
            continue
        gym.register(
            id=env_id,
            entry_point="usv_envs.gym_env:USVStackelbergEnv",
            vector_entry_point="usv_envs.vector:USVStackelbergVectorEnv",
            kwargs=dict(kwargs),
        )


def register_envs() -> None:
    """Entry point for plugin loaders (``gymnasium.envs`` group)."""
    register()


class _GymnasiumHook(MetaPathFinder):
    def find_spec(self, fullname, path, target=None):
        if fullname != "gymnasium":
            return None
        sys.meta_path.remove(self)
        from importlib.util import find_spec

        spec = find_spec(fullname)
        if spec is None or spec.loader is None or not hasattr(spec.loader, "exec_module"):
            return spec
        original = spec.loader.exec_module

        def exec_module(module):
            original(module)
            try:
                register(module)
            except Exception as err:  # never break the import of gymnasium itself
                warnings.warn(f"usv-stackelberg: could not register {ENV_ID}: {err}", stacklevel=2)

        spec.loader.exec_module = exec_module
        return spec


def install() -> None:
    """Register now if Gymnasium is loaded, else when it is first imported."""
    if "gymnasium" in sys.modules and hasattr(sys.modules["gymnasium"], "registry"):
        register(sys.modules["gymnasium"])
    elif not any(isinstance(f, _GymnasiumHook) for f in sys.meta_path):
        sys.meta_path.insert(0, _GymnasiumHook())

"""usv_envs: a 3-DOF surface-vessel simulator and the USVStackelberg environments.

- :func:`parallel_env`: the PettingZoo parallel env with agents ``leader`` and ``follower``;
  :func:`env`: the same game as a PettingZoo AEC env (PettingZoo's convention: ``module.env()``);
- ``gym.make("USVStackelberg-v0", scenario=..., follower=...)``: one player's view (physical
  forces, float64, a step every ``dt``); ``gym.make("USVStackelbergRL-v0", ...)``: the same with the
  RL-ready options (a 0.1 s control period, actions in [-1, 1], float32 observations);
- ``gym.make_vec("USVStackelberg-v0", num_envs=N, vectorization_mode="vector_entry_point")``:
  N vessels in one batched numpy core;
- :class:`usv_envs.sb3.USVStackelbergSB3VecEnv`: that core for Stable-Baselines3.

The physics lives in :mod:`usv_envs.vessel` (parameters), :mod:`usv_envs.dynamics`
(equations and integrators), :mod:`usv_envs.references`, :mod:`usv_envs.disturbances`
and :mod:`usv_envs.scenario`; :mod:`usv_envs.simulator` steps it (a state value and a
pure ``step``) and every env is a thin shell around that. This package imports nothing
of ``baselines`` or ``stackelberg_irl``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from usv_envs_gym_plugin import ENV_ID, RL_ENV_ID, install  # noqa: E402  (the one registration)

from .lazy import lazy_exports

# The public names and the module each lives in. They are imported when first used (PEP 562), so that
# ``import usv_envs`` (and the command line's help) does not load Gymnasium, PettingZoo or the compiled
# kernels before something needs them.
_EXPORTS = {
    "Controller": "controller",
    "INTEGRATORS": "dynamics",
    "integrate": "dynamics",
    "vessel_derivative": "dynamics",
    "rotation": "frames",
    "USVStackelbergEnv": "gym_env",
    "USVStackelbergParallelEnv": "parallel",
    "aec_env": "parallel",
    "env": "parallel",  # PettingZoo's convention: usv_envs.env() is the AEC env
    "parallel_env": "parallel",
    "BUILTIN_SCENARIOS": "scenario",
    "Scenario": "scenario",
    "load_scenario": "scenario",
    "SimState": "simulator",
    "Simulator": "simulator",
    "OBS_NAMES": "tracking",
    "OBS_NAMES_BODY": "tracking",
    "body_frame_observation": "tracking",
    "running_costs": "tracking",
    "tracking_errors": "tracking",
    "virtual_control_derivative": "tracking",
    "USVStackelbergVectorEnv": "vector",
    "VesselParams": "vessel",
    "cybership2": "vessel",
    "scaled": "vessel",
}

__all__ = [
    "BUILTIN_SCENARIOS",
    "Controller",
    "ENV_ID",
    "INTEGRATORS",
    "OBS_NAMES",
    "OBS_NAMES_BODY",
    "RL_ENV_ID",
    "Scenario",
    "SimState",
    "Simulator",
    "USVStackelbergEnv",
    "USVStackelbergParallelEnv",
    "USVStackelbergVectorEnv",
    "VesselParams",
    "aec_env",
    "body_frame_observation",
    "cybership2",
    "env",
    "integrate",
    "load_scenario",
    "make",
    "parallel_env",
    "register_envs",
    "rotation",
    "running_costs",
    "scaled",
    "tracking_errors",
    "vessel_derivative",
    "virtual_control_derivative",
]

__version__ = "0.7.0"

if TYPE_CHECKING:  # what the lazy names are, for type checkers and documentation tools
    from .controller import Controller
    from .dynamics import INTEGRATORS, integrate, vessel_derivative
    from .frames import rotation
    from .gym_env import USVStackelbergEnv
    from .parallel import USVStackelbergParallelEnv, aec_env, parallel_env
    from .scenario import BUILTIN_SCENARIOS, Scenario, load_scenario
    from .simulator import SimState, Simulator
    from .tracking import (
        OBS_NAMES,
        OBS_NAMES_BODY,
        body_frame_observation,
        running_costs,
        tracking_errors,
        virtual_control_derivative,
    )
    from .vector import USVStackelbergVectorEnv
    from .vessel import VesselParams, cybership2, scaled


__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, globals(), __all__)


def register_envs() -> None:
    """Register ``USVStackelberg-v0`` and ``USVStackelbergRL-v0`` with Gymnasium (idempotent): now if Gymnasium
    is loaded, else the moment it is imported."""
    install()


def make(scenario="paper", **kwargs):
    """``gym.make(ENV_ID, scenario=scenario, **kwargs)`` (the env truncates at the scenario's horizon)."""
    import gymnasium as gym

    from .scenario import load_scenario

    register_envs()
    return gym.make(ENV_ID, scenario=load_scenario(scenario), **kwargs)


register_envs()

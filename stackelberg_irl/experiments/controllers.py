"""The controller registry: every name the CLI, the evaluation and the benchmark accept, as data.

Each entry says how to build the controller fresh for a scenario and how to load a saved
one; ``ppo`` and ``sac`` have no fresh form and, without a model, use the leader shipped
for a built-in scenario (``baselines/pretrained``). Every controller implements
:class:`usv_envs.controller.Controller`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

from baselines import DOBSMC, DOBSMCGains
from baselines.sb3_leaders import SB3Leader, pretrained_path
from usv_envs.controller import Controller
from usv_envs.scenario import Scenario, load_scenario

from ..learner import IRLConfig
from ..vessel import IRLController, USVIRLConfig

__all__ = ["CONTROLLERS", "REGISTRY", "ControllerSpec", "make_controller"]


@dataclass(frozen=True)
class ControllerSpec:
    """How to get one controller: ``build(scenario)`` (None: a trained model is needed) and
    ``load(path, scenario)``."""

    name: str
    description: str
    build: Callable[[Scenario], Controller] | None
    load: Callable[[str, Scenario], Controller]


def _sb3_load(algo: str) -> Callable[[str, Scenario], Controller]:
    def load(path: str, scenario: Scenario) -> Controller:
        leader = SB3Leader.load(path, scenario=scenario)
        if leader.name != algo:
            raise ValueError(f"{path} holds a {leader.name} leader, not {algo}")
        return leader

    return load


def _irl(name: str, description: str, **settings) -> ControllerSpec:
    """An IRL variant: the default :class:`USVIRLConfig` with ``settings`` (``leader`` goes to the learner).
    A saved model keeps its own settings, except that ``learning=False`` variants load frozen."""
    leader = settings.pop("leader", None)
    base = USVIRLConfig()
    learner = settings.pop("learner", base.learner)
    cfg = replace(base, learner=learner if leader is None else replace(learner, leader=leader), **settings)
    frozen = False if cfg.learning is False else None
    return ControllerSpec(name, description, lambda sc: IRLController(sc, cfg),
                          lambda path, sc: IRLController.load(path, learning=frozen, scenario=sc))  # fmt: skip


REGISTRY: dict[str, ControllerSpec] = {
    spec.name: spec
    for spec in (
        _irl("irl", "online IRL, feedback Stackelberg leader (stackelberg_irl.usv.IRLController; learned-feedback "
             "split from the prior)"),
        _irl("irl-nash", "online IRL, Nash leader (the paper's eq. 15)", leader="nash"),
        _irl("irl-commitment", "IRL with the commitment leader: the nominal game's commitment gain, critics online",
             leader="commitment"),
        _irl("irl-no-learning", "the irl controller with its actor-critic learning off (the prior and the "
             "identifier alone)", learning=False),
        _irl("irl-backstepping", "the 0.2 IRL controller: the backstepping value split (known part = a complete "
             "backstepping law, a learned residual on top) with the paper's gradient laws",
             value_split="backstepping", learner=IRLConfig()),
        ControllerSpec("dob-smc", "disturbance observer + sliding-mode control (baselines.DOBSMC), gains matched to "
                       "the IRL loop (DOBSMCGains.matched)", DOBSMC, lambda path, sc: DOBSMC.load(path, scenario=sc)),
        ControllerSpec("dob-smc-paper", "DOB-SMC with method.md section 6's gains (DOBSMCGains.paper)",
                       lambda sc: DOBSMC(sc, DOBSMCGains.paper()), lambda path, sc: DOBSMC.load(path, scenario=sc)),
        ControllerSpec("ppo", "a trained Stable-Baselines3 PPO leader (baselines.sb3_leaders)", None, _sb3_load("ppo")),
        ControllerSpec("sac", "a trained Stable-Baselines3 SAC leader (baselines.sb3_leaders)", None, _sb3_load("sac")),
    )
}  # fmt: skip
CONTROLLERS = tuple(REGISTRY)


def make_controller(name: str, scenario, model: str | Path | None = None) -> Controller:
    """The controller ``name`` for ``scenario``; with ``model``, loaded from that file or folder
    (ppo and sac without one use the leader shipped for a built-in scenario, if any)."""
    if name not in REGISTRY:
        raise ValueError(f"controller must be one of {list(CONTROLLERS)}, got {name!r}")
    spec = REGISTRY[name]
    sc = load_scenario(scenario)
    if model is None and spec.build is None:
        model = pretrained_path(name, sc)
        if model is None:
            raise ValueError(
                f"controller {name} needs --model (a folder written by 'usv-stackelberg train {name}'); "
                f"no pre-trained {name} leader ships for scenario {sc.name!r}"
            )
    return spec.build(sc) if model is None else spec.load(str(model), sc)

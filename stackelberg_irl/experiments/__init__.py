"""The experiments layer: evaluation, the controller registry, benchmark, sweeps, adversarial
evaluation, the paper reproduction, reports and plots.

This is the only code that imports both the baselines (:mod:`baselines`) and the learner
(:mod:`stackelberg_irl`); the CLI (:mod:`stackelberg_irl.cli`) parses arguments and calls it.

- :mod:`.controllers`: the registry of controllers (``irl``, ``dob-smc``, ``ppo``, ``sac``, ...) and what
  each needs; :func:`register` adds one;
- :mod:`.evaluation`: :func:`evaluate`, one evaluation path for every controller;
- :mod:`.benchmark`: controllers x scenarios x seeds (x mismatch), local pool or Ray (:class:`BenchmarkSpec`);
- :mod:`.sweep`: hyperparameter and seed sweeps of the SB3 leaders, configuration sweeps of DOB-SMC and IRL
  (local pool or Ray Tune; :class:`SweepSpec`);
- :mod:`.adversarial`: a trained worst-case follower against a fixed leader;
- :mod:`.model_free`: training the SB3 leaders against the CLI's followers;
- :mod:`.paper`: the paper reproduction; :mod:`.simulate`: one episode's outputs;
- :mod:`.executors`, :mod:`.report`, :mod:`.plots`: where jobs run, tables, figures.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from usv_envs.lazy import lazy_exports

# imported on first use (PEP 562), so that a light module of this package (.report) loads nothing heavy
_EXPORTS = {
    "CONTROLLERS": "controllers",
    "REGISTRY": "controllers",
    "ControllerSpec": "controllers",
    "make_controller": "controllers",
    "register": "controllers",
    "register_controller": "controllers",
    "resolve": "controllers",
    "evaluate": "evaluation",
    "parse_seeds": "evaluation",
}

__all__ = [
    "CONTROLLERS",
    "REGISTRY",
    "ControllerSpec",
    "evaluate",
    "make_controller",
    "parse_seeds",
    "register",
    "register_controller",
    "resolve",
]

if TYPE_CHECKING:
    from .controllers import (
        CONTROLLERS,
        REGISTRY,
        ControllerSpec,
        make_controller,
        register,
        register_controller,
        resolve,
    )
    from .evaluation import evaluate, parse_seeds


__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, globals(), __all__)

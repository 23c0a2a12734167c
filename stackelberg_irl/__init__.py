"""stackelberg_irl: the integral-RL Stackelberg learner, its ground truth and the vessel controller.

- :mod:`stackelberg_irl.laws`: basis and update laws as pure array functions (readable numpy; their
  compiled twins, which the learner runs, in :mod:`stackelberg_irl._fast`);
- :class:`StackelbergIRL`: critics and actors of both players for any control-affine
  system, batched over independent runs;
- :mod:`stackelberg_irl.lq`: the model-based LQ game (:func:`solve_lq_game`);
- :mod:`stackelberg_irl.vessel`: the online controller for the vessel environments (:class:`IRLController`).

These modules import :mod:`usv_envs` only. The drivers live in :mod:`stackelberg_irl.experiments`
(training, :mod:`stackelberg_irl.experiments.training`; the model-free learning of the LQ game,
:mod:`stackelberg_irl.experiments.lq_learning`; the experiments that compare the learner with the
baselines); the command line in :mod:`stackelberg_irl.cli`.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

# imported on first use (PEP 562): ``import stackelberg_irl.cli`` (the command line's help) loads neither
# torch nor the compiled kernels
_EXPORTS = {
    "IRLConfig": "learner",
    "StackelbergIRL": "learner",
    "LQGameSolution": "lq",
    "solve_lq_game": "lq",
    "IRLController": "vessel",
    "USVIRLConfig": "vessel",
}

__all__ = ["IRLConfig", "IRLController", "LQGameSolution", "StackelbergIRL", "USVIRLConfig", "solve_lq_game"]

if TYPE_CHECKING:
    from .learner import IRLConfig, StackelbergIRL
    from .lq import LQGameSolution, solve_lq_game
    from .vessel import IRLController, USVIRLConfig


def __getattr__(name: str):
    """A public name on first use (its module imported then), or a subpackage (``stackelberg_irl.lq``)."""
    if name in _EXPORTS:
        value = getattr(importlib.import_module(f".{_EXPORTS[name]}", __name__), name)
        globals()[name] = value
        return value
    try:
        return importlib.import_module(f".{name}", __name__)
    except ModuleNotFoundError as err:
        if err.name != f"{__name__}.{name}":
            raise
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}") from None


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})

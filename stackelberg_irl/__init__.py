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

from typing import TYPE_CHECKING

from usv_envs.lazy import lazy_exports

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


__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, globals(), __all__)

"""stackelberg_irl: the integral-RL Stackelberg learner, its ground truth and the vessel controller.

- :mod:`stackelberg_irl.laws`: basis and update laws as pure array functions (numpy, compiled loops);
- :class:`StackelbergIRL`: critics and actors of both players for any control-affine
  system, batched over independent runs;
- :mod:`stackelberg_irl.lq`: the model-based LQ game (:func:`solve_lq_game`) and the
  model-free learner on it (:func:`learn_lq_game`);
- :class:`IRLController`: the online controller for the vessel environments;
- :func:`stackelberg_irl.training.train_irl`: training over episodes with checkpoints.

These modules import :mod:`usv_envs` only. The experiments that compare the learner with
the baselines live in :mod:`stackelberg_irl.experiments`; the command line in
:mod:`stackelberg_irl.cli`.
"""

from .learner import IRLConfig, StackelbergIRL
from .lq import LQGameSolution, learn_lq_game, solve_lq_game
from .usv import IRLController, USVIRLConfig

__all__ = [
    "IRLConfig",
    "IRLController",
    "LQGameSolution",
    "StackelbergIRL",
    "USVIRLConfig",
    "learn_lq_game",
    "solve_lq_game",
]

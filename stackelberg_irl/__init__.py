"""stackelberg_irl: the integral-RL Stackelberg learner, its ground truth, and the command line.

- :mod:`stackelberg_irl.laws`: basis and update laws as pure tensor functions;
- :class:`StackelbergIRL`: critics and actors of both players for any control-affine
  system, batched over independent runs;
- :mod:`stackelberg_irl.lq`: the model-based LQ game (:func:`solve_lq_game`) and the
  model-free learner on it (:func:`learn_lq_game`);
- :class:`IRLController`: the online controller for the vessel environments;
- :func:`evaluate`: one evaluation path for every controller;
- :mod:`stackelberg_irl.cli`: ``usv-stackelberg``.
"""

from .evaluation import evaluate, make_controller
from .learner import IRLConfig, StackelbergIRL
from .lq import LQGameSolution, learn_lq_game, solve_lq_game
from .usv import IRLController, USVIRLConfig

__all__ = [
    "IRLConfig",
    "IRLController",
    "LQGameSolution",
    "StackelbergIRL",
    "USVIRLConfig",
    "evaluate",
    "learn_lq_game",
    "make_controller",
    "solve_lq_game",
]

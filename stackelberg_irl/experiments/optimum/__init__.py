"""The perfect-knowledge optimum of an episode's J2 (the yardstick of every controller) and its regret.

- :mod:`.episode`: what the oracle knows of an episode (the true plant, the initial state, the realized
  disturbances), recorded from the simulator for a seed;
- :mod:`.problem`: the episode's optimal-control program (direct multiple shooting on the simulator's own
  steps, CasADi + IPOPT), compiled and cached;
- :mod:`.oracle`: :func:`optimum` (solve, with a disk cache), :func:`replay` (its forces through the
  simulator) and :class:`OptimumError`.
"""

from .episode import Episode, UnsupportedDisturbance, record_episode
from .oracle import Optimum, OptimumError, optima, optimum, replay
from .problem import cache_dir

__all__ = [
    "Episode",
    "Optimum",
    "OptimumError",
    "UnsupportedDisturbance",
    "cache_dir",
    "optima",
    "optimum",
    "record_episode",
    "replay",
]

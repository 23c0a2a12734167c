"""The perfect-knowledge optimum of an episode's J2 (the yardstick of every controller) and its regret.

- :mod:`.episode`: what the oracle knows of an episode (the true plant, the initial state, the realized
  disturbances), recorded from the simulator for a seed;
- :mod:`.problem`: the episode's optimal-control program (direct multiple shooting on the simulator's own
  steps, CasADi + IPOPT), compiled and cached;
- :mod:`.oracle`: :func:`optimum` (solve, with a disk cache), :func:`replay` (its forces through the
  simulator) and :class:`OptimumError`;
- :mod:`.regret`: :func:`add_regret`, an evaluation's runs beside their optima.
"""

from .episode import Episode, UnsupportedDisturbance, record_episode, started_on_reference
from .oracle import Optimum, OptimumError, optima, optimum, replay, steady_state
from .problem import cache_dir
from .regret import REGRET_KEYS, add_regret, regret

__all__ = [
    "Episode",
    "Optimum",
    "REGRET_KEYS",
    "OptimumError",
    "UnsupportedDisturbance",
    "add_regret",
    "cache_dir",
    "optima",
    "optimum",
    "record_episode",
    "regret",
    "replay",
    "started_on_reference",
    "steady_state",
]

"""The IRL Stackelberg controller for the vessel, one module per job.

- :mod:`~stackelberg_irl.vessel.controller`: :class:`IRLController` (the method, step by step);
- :mod:`~stackelberg_irl.vessel.config`: its settings, :class:`USVIRLConfig`;
- :mod:`~stackelberg_irl.vessel.identifier` and :mod:`~stackelberg_irl.vessel.split`: the identifier, the
  known part of the leader's value and the command, as readable numpy (the specification of the compiled
  step in :mod:`stackelberg_irl._fast.vessel`);
- :mod:`~stackelberg_irl.vessel.game`: the ground truth of the learned-feedback split (:func:`canceled_game`,
  :func:`value_error`);
- :mod:`~stackelberg_irl.vessel.disturbance_game`: the vessel's game with a disturbance state (the known drift
  cancelled but its kinematic part, a harmonic load model), discounted, and its analytic value
  (:func:`disturbance_game`); :mod:`~stackelberg_irl.vessel.disturbance_split`: the value split that plays it
  (``value_split="disturbance"``: the load observer, the switch, the learned (theta, J'e) block);
  :mod:`~stackelberg_irl.vessel.load_frequency`: its load model's frequency, estimated online (a filter bank);
- :mod:`~stackelberg_irl.vessel.checkpoint`: the file format (:func:`read_checkpoint`, migrations);
  :mod:`~stackelberg_irl.vessel.upgrade`: ``upgrade-model`` for IRL files.
"""

from .checkpoint import FORMAT, FORMAT_VERSION, read_checkpoint
from .config import VALUE_SPLITS, DisturbanceConfig, USVIRLConfig
from .controller import IRLController
from .disturbance_game import disturbance_game
from .game import canceled_game, value_error

__all__ = [
    "FORMAT",
    "FORMAT_VERSION",
    "VALUE_SPLITS",
    "DisturbanceConfig",
    "IRLController",
    "USVIRLConfig",
    "canceled_game",
    "disturbance_game",
    "read_checkpoint",
    "value_error",
]

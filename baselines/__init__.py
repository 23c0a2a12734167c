"""baselines: controllers to compare against the IRL learner.

- :class:`baselines.dob_smc.DOBSMC`: disturbance observer + sliding-mode control
  (the paper's comparison, docs/method.md section 6), built on the scenario's nominal model.
- :class:`baselines.nmpc.NMPC`: nonlinear model-predictive control on the nominal model with a predicting
  disturbance observer (``nmpc``), and its true-model, known-future reference (``nmpc-oracle``); imported on
  demand (it loads CasADi).
- :mod:`baselines.sb3`: Stable-Baselines3 PPO and SAC leaders (training, the saved folder format,
  the shipped models of ``baselines/pretrained/``); imported on demand (it loads torch and SB3).
"""

from .dob_smc import DOBSMC, DOBSMCGains

__all__ = ["DOBSMC", "DOBSMCGains"]

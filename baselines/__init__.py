"""baselines: controllers to compare against the IRL learner.

- :class:`baselines.dob_smc.DOBSMC`: disturbance observer + sliding-mode control
  (the paper's comparison, method.md section 6), built on the scenario's nominal model.
"""

from .dob_smc import DOBSMC, DOBSMCGains

__all__ = ["DOBSMC", "DOBSMCGains"]

"""stackelberg_irl: the integral-RL Stackelberg learner and the command line.

The learner (critics and actors for both players, the identifier, alternating
updates) is specified in the issue "The integral-RL Stackelberg learner, the DOB-SMC
baseline, and the paper reproduction"; this package holds the command line
(:mod:`stackelberg_irl.cli`) until it lands.
"""

__all__: list[str] = []
